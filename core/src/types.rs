//! Value types shared by every layer: one IMU sample in SI units, one GPS fix.

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s^2 (used to convert accelerometer readings given in g).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// One sample of the foot module in SI units, after conversion at the edge.
///
/// The sensor frame is the module's own (whatever the mounting); navigation estimates the
/// mounting from gravity during the still period at the start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Time of the sample, s, from the start of the recording (monotonic).
    pub t_s: f64,
    /// Specific force (accelerometer reading) in the sensor frame, m/s^2. At rest with an axis
    /// pointing up, that axis reads about +9.81.
    pub accel_mps2: [f64; 3],
    /// Angular rate in the sensor frame, rad/s, right-handed.
    pub gyro_rad_s: [f64; 3],
    /// Force sensor under the heel, raw ADC counts (higher = more pressure), if the module has one.
    pub fsr_heel: Option<f64>,
    /// Force sensor under the toe/forefoot, raw ADC counts, if the module has one.
    pub fsr_toe: Option<f64>,
}

impl ImuSample {
    /// A sample with no force sensors.
    pub fn new(t_s: f64, accel_mps2: [f64; 3], gyro_rad_s: [f64; 3]) -> Self {
        Self {
            t_s,
            accel_mps2,
            gyro_rad_s,
            fsr_heel: None,
            fsr_toe: None,
        }
    }

    /// True when every number in the sample is finite (no NaN, no infinity).
    pub fn is_finite(&self) -> bool {
        self.t_s.is_finite()
            && self.accel_mps2.iter().all(|v| v.is_finite())
            && self.gyro_rad_s.iter().all(|v| v.is_finite())
            && self.fsr_heel.is_none_or(f64::is_finite)
            && self.fsr_toe.is_none_or(f64::is_finite)
    }
}

/// One GPS fix as the phone reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpsFix {
    /// Time of the fix on the same time base as the IMU samples, s.
    pub t_s: f64,
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees (WGS84).
    pub lon_deg: f64,
    /// Altitude above the ellipsoid, m.
    pub alt_m: f64,
    /// Estimated horizontal accuracy (1 sigma), m.
    pub h_acc_m: f64,
    /// The receiver's Doppler velocity with the fix, when it reports one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<GpsVelocity>,
}

/// The Doppler velocity a receiver reports with a fix (Android: `getSpeed()`,
/// `getBearing()`, `getSpeedAccuracyMetersPerSecond()`, `getBearingAccuracyDegrees()`, each a
/// 68 % confidence). Checked where it is used: a value that is not finite or out of range is
/// ignored and counted, never trusted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpsVelocity {
    /// Horizontal speed over ground, m/s.
    pub speed_mps: f64,
    /// Speed accuracy (68 %), m/s; `None` when the receiver does not say.
    pub speed_acc_mps: Option<f64>,
    /// Course over ground, degrees clockwise from north; `None` when the receiver has none.
    pub bearing_deg: Option<f64>,
    /// Course accuracy (68 %), degrees; `None` when the receiver does not say.
    pub bearing_acc_deg: Option<f64>,
}

/// The low-pass filters a module's parts apply before their samples, as far as a receiver knows
/// them: the cut-offs (a datasheet rarely gives the order; second-order responses are assumed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFilters {
    /// The gyroscope's cut-off (-3 dB), Hz.
    pub gyro_cutoff_hz: f64,
    /// The accelerometer's cut-off (-3 dB), Hz.
    pub accel_cutoff_hz: f64,
    /// The output rate the filters run at, Hz.
    pub rate_hz: f64,
}

impl SensorFilters {
    /// How much the gyroscope's output lags the accelerometer's at low frequency (the stride's
    /// band), s: the difference of their group delays `sqrt(2) / (2 pi fc)`, at least 0.
    pub fn gyro_lag_s(&self) -> f64 {
        use crate::dsp::butterworth2_group_delay_s as delay;
        (delay(self.gyro_cutoff_hz) - delay(self.accel_cutoff_hz)).max(0.0)
    }
}
