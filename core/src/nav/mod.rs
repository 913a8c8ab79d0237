//! Pedestrian navigation from a foot-mounted IMU.
//!
//! - [`Navigator`]: the streaming engine (`push(sample) -> events`, `finish() -> summary`);
//!   [`navigate`] runs it over a slice (same code path).
//! - [`config`]: the typed configuration ([`NavConfig`], [`StanceKind`]).
//! - [`calib`]: the set-up calibration and the still-period detector.
//! - [`stance`]: the zero-velocity detectors.
//! - [`ekf`]: the 15-state error-state Kalman filter.
//!
//! Shared output types live in [`output`].

pub mod activity;
pub mod calib;
pub mod config;
pub mod ekf;
pub mod error;
pub mod navigator;
pub mod output;
mod restore;
pub mod smoother;
pub mod stance;

pub use activity::{Activity, ActivityCounts};
pub use config::{NavConfig, StanceKind, ZuptGyroBias};
pub use error::NavError;
pub use navigator::{navigate, Navigator};
pub use output::{Method, NavEvent, NavSummary, StrideEvent, StrideRecord};
pub mod steps;
pub mod thesis;
pub mod tilt;
pub mod wiener;
