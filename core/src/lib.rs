//! # plasys-core
//!
//! Everything that knows about feet, frames and navigation:
//!
//! - [`protocol`]: the shoe module's (foot BSU) BLE wire format: frames, push decoder, encoder,
//!   CRC, device info, conversion of raw counts to SI.
//! - [`recording`]: recordings on disk: CSV import of foreign IMU files, raw frame logs.
//! - [`sim`]: the simulated shoe module (gait, sensors, GPS, ground truth), deterministic from a seed.
//! - [`nav`]: set-up calibration, stance detectors, steps, step length, strapdown, the thesis
//!   methods, the error-state Kalman filter and its smoother.
//! - `link` (feature `ble`): the only module that does I/O: the transport to the shoe module.
//!
//! Outside `link` this crate is sans-IO and deterministic: no clock, no threads, no files
//! (the recording module parses readers and byte slices handed to it). Time arrives with the data.
//! Units are SI everywhere inside (m, s, m/s^2, rad/s).

pub mod types;
pub use types::{GpsFix, GpsVelocity, ImuSample, SensorFilters};

mod dsp;

pub mod geo;
pub mod learn;
pub mod nav;
pub mod protocol;
pub mod recording;
pub mod sim;

#[cfg(feature = "ble")]
pub mod link;
