//! Set-up calibration (thesis 6.2.2.2, 7.2.4): what the still period at the start tells.

use crate::types::ImuSample;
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

impl SetupCalibration {
    /// Sampling period seen during the still period, s (0 if it had a single sample).
    pub fn period_s(&self) -> f64 {
        if self.samples > 1 {
            (self.still_to_s - self.still_from_s) / (self.samples - 1) as f64
        } else {
            0.0
        }
    }

    /// Gyro reading corrected by the zero-rate output R0 (and the dead band if `deadband`).
    pub fn correct_gyro(&self, gyro_rad_s: [f64; 3], deadband: bool) -> [f64; 3] {
        let mut g = [0.0; 3];
        for i in 0..3 {
            let r = gyro_rad_s[i] - self.gyro_bias_rad_s[i];
            g[i] = if deadband && r.abs() < self.gyro_deadband_rad_s[i] {
                0.0
            } else {
                r
            };
        }
        g
    }
}

/// Running mean and variance (Welford) of a 3-vector.
#[derive(Clone, Copy, Debug, Default)]
struct Welford3 {
    n: usize,
    mean: [f64; 3],
    m2: [f64; 3],
}

impl Welford3 {
    fn push(&mut self, x: [f64; 3]) {
        self.n += 1;
        let n = self.n as f64;
        for (i, &xi) in x.iter().enumerate() {
            let d = xi - self.mean[i];
            self.mean[i] += d / n;
            self.m2[i] += d * (xi - self.mean[i]);
        }
    }
    fn std(&self) -> [f64; 3] {
        let d = (self.n.max(2) - 1) as f64;
        [
            (self.m2[0] / d).sqrt(),
            (self.m2[1] / d).sqrt(),
            (self.m2[2] / d).sqrt(),
        ]
    }
}

/// Finds still periods in a stream of samples and measures them (thesis 6.2.2.2, 7.2.4):
/// the gyro zero-rate output R0 from the mean, its 3-sigma dead band, the accelerometer mean
/// (the offset relative to gravity), roll and pitch from gravity.
///
/// A sample extends the current still period while every gyro axis stays within
/// `gyro_dev_rad_s` and every accelerometer axis within `accel_dev_mps2` of the running means
/// (so a large zero-rate offset does not prevent detection). When a sample breaks the period and
/// it lasted at least `min_still_s`, the calibration is returned.
#[derive(Clone, Debug)]
pub struct StillCalibrator {
    min_still_s: f64,
    gyro_dev: f64,
    accel_dev: f64,
    acc: Welford3,
    gyr: Welford3,
    from_s: f64,
    to_s: f64,
}

impl StillCalibrator {
    /// A calibrator with the given thresholds.
    pub fn new(min_still_s: f64, gyro_dev_rad_s: f64, accel_dev_mps2: f64) -> Self {
        Self {
            min_still_s,
            gyro_dev: gyro_dev_rad_s,
            accel_dev: accel_dev_mps2,
            acc: Welford3::default(),
            gyr: Welford3::default(),
            from_s: 0.0,
            to_s: 0.0,
        }
    }

    /// Duration of the current still candidate, s.
    pub fn still_s(&self) -> f64 {
        if self.acc.n == 0 {
            0.0
        } else {
            self.to_s - self.from_s
        }
    }

    fn fits(&self, s: &ImuSample) -> bool {
        if self.acc.n == 0 {
            return true;
        }
        (0..3).all(|i| {
            (s.gyro_rad_s[i] - self.gyr.mean[i]).abs() <= self.gyro_dev
                && (s.accel_mps2[i] - self.acc.mean[i]).abs() <= self.accel_dev
        })
    }

    /// Feeds one (finite) sample. Returns a calibration when a still period of at least
    /// `min_still_s` has just ended with this sample.
    pub fn push(&mut self, s: &ImuSample) -> Option<SetupCalibration> {
        if self.fits(s) {
            if self.acc.n == 0 {
                self.from_s = s.t_s;
            }
            self.acc.push(s.accel_mps2);
            self.gyr.push(s.gyro_rad_s);
            self.to_s = s.t_s;
            return None;
        }
        let out = self.current();
        self.acc = Welford3::default();
        self.gyr = Welford3::default();
        self.acc.push(s.accel_mps2);
        self.gyr.push(s.gyro_rad_s);
        self.from_s = s.t_s;
        self.to_s = s.t_s;
        out
    }

    /// The calibration of the current still candidate if it is already long enough.
    pub fn current(&self) -> Option<SetupCalibration> {
        if self.acc.n < 2 || self.still_s() < self.min_still_s {
            return None;
        }
        let a = self.acc.mean;
        let g = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if g.is_nan() || g <= 1.0 {
            return None;
        }
        let gstd = self.gyr.std();
        Some(SetupCalibration {
            gyro_bias_rad_s: self.gyr.mean,
            gyro_deadband_rad_s: [3.0 * gstd[0], 3.0 * gstd[1], 3.0 * gstd[2]],
            accel_mean_mps2: a,
            accel_std_mps2: self.acc.std(),
            gravity_mps2: g,
            roll_rad: a[1].atan2(a[2]),
            pitch_rad: (-a[0]).atan2((a[1] * a[1] + a[2] * a[2]).sqrt()),
            samples: self.acc.n,
            still_from_s: self.from_s,
            still_to_s: self.to_s,
        })
    }
}
