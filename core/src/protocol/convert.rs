//! Raw counts to SI, once, at the edge; and the saturation check.

use super::device_info::DeviceInfoError;
use super::frame::Frame;
use super::types::{DeviceInfo, RawSample};
use crate::types::ImuSample;

/// A reading within this fraction of the full-scale range counts as saturated (1 %).
pub const SATURATION_MARGIN: f64 = 0.01;

/// Converts decoded frames of one module to [`ImuSample`]s in SI units.
///
/// Time: `t_s` is seconds since sample 0 of the first frame converted; sample `i` of a frame
/// is at `t0_us + i * period`, period from the device info's sample rate.
#[derive(Clone, Debug)]
pub struct SampleConverter {
    accel_mps2_per_lsb: f64,
    gyro_rad_s_per_lsb: f64,
    period_us: f64,
    has_force: bool,
    origin_us: Option<u64>,
    limits: SaturationLimits,
}

impl SampleConverter {
    /// A converter for the module described by `info`; fails when the device info is unusable
    /// (see [`DeviceInfo::validate`]).
    pub fn new(info: &DeviceInfo) -> Result<Self, DeviceInfoError> {
        info.validate()?;
        Ok(Self {
            accel_mps2_per_lsb: info.accel_scale_mps2_per_lsb(),
            gyro_rad_s_per_lsb: info.gyro_scale_rad_s_per_lsb(),
            period_us: info.sample_period_us(),
            has_force: info.has_force_sensors(),
            origin_us: None,
            limits: SaturationLimits::new(info),
        })
    }

    /// Device time (unwrapped, microseconds) that `t_s = 0` refers to, once a frame was
    /// converted.
    pub fn origin_us(&self) -> Option<u64> {
        self.origin_us
    }

    /// Sets the time origin explicitly (e.g. to share it between modules), device
    /// microseconds.
    pub fn set_origin_us(&mut self, origin_us: u64) {
        self.origin_us = Some(origin_us);
    }

    /// The saturation limits of this module.
    pub fn limits(&self) -> &SaturationLimits {
        &self.limits
    }

    /// Converts one raw sample measured at `t_s`.
    pub fn convert_sample(&self, t_s: f64, raw: &RawSample) -> ImuSample {
        let a = |v: i16| f64::from(v) * self.accel_mps2_per_lsb;
        let g = |v: i16| f64::from(v) * self.gyro_rad_s_per_lsb;
        ImuSample {
            t_s,
            accel_mps2: [a(raw.accel[0]), a(raw.accel[1]), a(raw.accel[2])],
            gyro_rad_s: [g(raw.gyro[0]), g(raw.gyro[1]), g(raw.gyro[2])],
            fsr_heel: self.has_force.then_some(f64::from(raw.fsr_heel)),
            fsr_toe: self.has_force.then_some(f64::from(raw.fsr_toe)),
        }
    }

    /// Appends the frame's samples, in SI units, to `out`. The first frame converted sets the
    /// time origin.
    pub fn convert(&mut self, frame: &Frame, out: &mut Vec<ImuSample>) {
        let origin = *self.origin_us.get_or_insert(frame.t0_us);
        // Signed difference: a frame before an explicitly set origin gets negative times.
        let t0_s = (frame.t0_us as f64 - origin as f64) * 1e-6;
        let period_s = self.period_us * 1e-6;
        out.reserve(frame.samples.len());
        for (i, raw) in frame.samples.iter().enumerate() {
            out.push(self.convert_sample(t0_s + i as f64 * period_s, raw));
        }
    }
}

/// Which channels of one sample are at (or beyond) the sensor's range limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Saturation {
    /// Accelerometer x, y, z saturated.
    pub accel: [bool; 3],
    /// Gyroscope x, y, z saturated.
    pub gyro: [bool; 3],
    /// Heel force sensor at ADC full scale.
    pub fsr_heel: bool,
    /// Toe force sensor at ADC full scale.
    pub fsr_toe: bool,
}

impl Saturation {
    /// True when any channel is saturated.
    pub fn any(&self) -> bool {
        self.accel.iter().chain(&self.gyro).any(|&b| b) || self.fsr_heel || self.fsr_toe
    }

    /// True when an inertial (accelerometer or gyroscope) channel is saturated.
    pub fn any_inertial(&self) -> bool {
        self.accel.iter().chain(&self.gyro).any(|&b| b)
    }
}

/// Saturated sample counts per channel, accumulated over a recording (for `plasys inspect`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SaturationCounts {
    /// Samples seen.
    pub samples: u64,
    /// Samples with any channel saturated.
    pub any: u64,
    /// Per accelerometer axis.
    pub accel: [u64; 3],
    /// Per gyroscope axis.
    pub gyro: [u64; 3],
    /// Heel force sensor.
    pub fsr_heel: u64,
    /// Toe force sensor.
    pub fsr_toe: u64,
}

impl SaturationCounts {
    /// Counts one sample's saturation.
    pub fn add(&mut self, s: &Saturation) {
        self.samples += 1;
        self.any += u64::from(s.any());
        for k in 0..3 {
            self.accel[k] += u64::from(s.accel[k]);
            self.gyro[k] += u64::from(s.gyro[k]);
        }
        self.fsr_heel += u64::from(s.fsr_heel);
        self.fsr_toe += u64::from(s.fsr_toe);
    }
}

/// The raw-count limits beyond which a module's readings are saturated.
///
/// An inertial reading is saturated when its magnitude is at least
/// `(1 - SATURATION_MARGIN) * range / scale` counts, or at the i16 extremes (-32768, 32767);
/// a force reading when it is at least `2^bits - 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaturationLimits {
    /// Accelerometer magnitude limit, counts.
    pub accel_counts: f64,
    /// Gyroscope magnitude limit, counts.
    pub gyro_counts: f64,
    /// Force sensor limit, counts (`None` without force sensors).
    pub force_counts: Option<u16>,
}

impl SaturationLimits {
    /// The limits of the module described by `info`. Non-positive scales give limits at the
    /// i16 extremes only.
    pub fn new(info: &DeviceInfo) -> Self {
        let lim = |range: f32, scale: f32| {
            let c = f64::from(range) / f64::from(scale) * (1.0 - SATURATION_MARGIN);
            if c.is_finite() && c > 0.0 {
                c.min(f64::from(i16::MAX))
            } else {
                f64::from(i16::MAX)
            }
        };
        Self {
            accel_counts: lim(info.accel_range_g, info.accel_scale_g_per_lsb),
            gyro_counts: lim(info.gyro_range_dps, info.gyro_scale_dps_per_lsb),
            force_counts: info
                .has_force_sensors()
                .then(|| info.force_full_scale_counts()),
        }
    }

    /// Which channels of `raw` are saturated.
    pub fn check(&self, raw: &RawSample) -> Saturation {
        let sat = |v: i16, lim: f64| v == i16::MIN || v == i16::MAX || f64::from(v).abs() >= lim;
        let force = |v: u16| self.force_counts.is_some_and(|lim| v >= lim);
        Saturation {
            accel: raw.accel.map(|v| sat(v, self.accel_counts)),
            gyro: raw.gyro.map(|v| sat(v, self.gyro_counts)),
            fsr_heel: force(raw.fsr_heel),
            fsr_toe: force(raw.fsr_toe),
        }
    }
}

impl RawSample {
    /// Which channels are saturated for the module described by `info` (builds the limits
    /// each call; keep a [`SaturationLimits`] for many samples).
    pub fn saturation(&self, info: &DeviceInfo) -> Saturation {
        SaturationLimits::new(info).check(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::STANDARD_GRAVITY_MPS2;

    #[test]
    fn one_g_and_time() {
        let info = DeviceInfo::thesis_module([0; 8]);
        let mut c = SampleConverter::new(&info).expect("valid");
        let raw = RawSample {
            accel: [0, 0, 256],
            gyro: [1000, 0, -1000],
            fsr_heel: 5,
            fsr_toe: 6,
        };
        let f = |t0_us| Frame {
            version: 1,
            flags: 0,
            seq: 0,
            t0_us_raw: 0,
            t0_us,
            samples: vec![raw; 3],
        };
        let mut out = Vec::new();
        c.convert(&f(1_000_000), &mut out);
        c.convert(&f(1_030_000), &mut out);
        assert_eq!(out.len(), 6);
        let ts: Vec<f64> = out.iter().map(|s| s.t_s).collect();
        for (i, t) in ts.iter().enumerate() {
            assert!((t - i as f64 * 0.01).abs() < 1e-12, "{ts:?}");
        }
        assert!((out[0].accel_mps2[2] - 256.0 * 0.0039 * STANDARD_GRAVITY_MPS2).abs() < 1e-6);
        assert!((out[0].gyro_rad_s[0] - 70f64.to_radians()).abs() < 1e-6);
        assert_eq!(out[0].fsr_heel, Some(5.0));
    }

    #[test]
    fn saturation_limits() {
        let info = DeviceInfo::thesis_module([0; 8]);
        let l = SaturationLimits::new(&info);
        let mut raw = RawSample::default();
        assert!(!l.check(&raw).any());
        raw.accel[1] = -4096; // ADXL345 +-16 g full resolution end
        raw.gyro[2] = i16::MAX;
        raw.fsr_toe = 1023;
        let s = l.check(&raw);
        assert_eq!(s.accel, [false, true, false]);
        assert_eq!(s.gyro, [false, false, true]);
        assert!(s.fsr_toe && !s.fsr_heel);
        raw.accel[1] = 2000; // 7.8 g
        assert!(!l.check(&raw).accel[1]);
    }
}
