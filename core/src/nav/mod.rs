//! Pedestrian navigation from a foot-mounted IMU.
//!
//! Shared output types live in [`output`]; the set-up calibration result in [`calib`].

pub mod calib;
pub mod output;
pub use output::{Method, NavEvent, NavSummary, StrideRecord};
pub mod steps;
pub mod thesis;
pub mod tilt;
pub mod wiener;
