//! Set-up calibration (thesis 6.2.2.2, 7.2.4): what the still period at the start tells.

use serde::{Deserialize, Serialize};

/// The result of a still-period calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetupCalibration {
    /// Gyroscope zero-rate output R0 (mean at rest), rad/s, sensor frame.
    pub gyro_bias_rad_s: [f64; 3],
    /// Gyroscope dead band (3 x std at rest), rad/s, per axis.
    pub gyro_deadband_rad_s: [f64; 3],
    /// Mean accelerometer reading at rest, m/s^2, sensor frame.
    pub accel_mean_mps2: [f64; 3],
    /// Standard deviation of the accelerometer at rest, m/s^2, per axis.
    pub accel_std_mps2: [f64; 3],
    /// Magnitude of the mean accelerometer reading at rest (local gravity as this sensor sees it), m/s^2.
    pub gravity_mps2: f64,
    /// Initial roll from gravity, rad.
    pub roll_rad: f64,
    /// Initial pitch from gravity, rad.
    pub pitch_rad: f64,
    /// Number of samples the calibration used.
    pub samples: usize,
    /// Start and end of the still period, s.
    pub still_from_s: f64,
    /// End of the still period, s.
    pub still_to_s: f64,
}
