//! Sensor error models of the thesis's parts: ADXL345 accelerometer, L3G4200D gyroscope,
//! Tekscan A201 force sensors behind a 10-bit ADC, and the count conversion the decoder uses.

use rand::Rng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::force::ChannelBehaviour;
use crate::types::STANDARD_GRAVITY_MPS2;

fn normal(rng: &mut ChaCha20Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Largest count magnitude a sensor with this range and scale can report.
pub fn max_counts(range: f32, scale_per_lsb: f32) -> i16 {
    let m = (f64::from(range) / f64::from(scale_per_lsb)).floor();
    m.clamp(1.0, f64::from(i16::MAX)) as i16
}

/// Quantises `value` (in the sensor's unit, e.g. g) to counts of `scale_per_lsb`, rounding to
/// the nearest count and saturating at `+-max`.
pub fn quantize(value: f64, scale_per_lsb: f32, max: i16) -> i16 {
    let c = (value / f64::from(scale_per_lsb)).round();
    if c.is_nan() {
        return 0;
    }
    c.clamp(-f64::from(max), f64::from(max)) as i16
}

/// The error parameters drawn for one simulated module (the truth a calibration can be
/// checked against). Sensor frame, SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorErrors {
    /// Accelerometer bias, m/s^2.
    pub accel_bias_mps2: [f64; 3],
    /// Accelerometer scale-factor error (reading = (1 + s) x true), per axis.
    pub accel_scale_error: [f64; 3],
    /// Accelerometer white noise, 1 sigma per sample, m/s^2.
    pub accel_noise_mps2: [f64; 3],
    /// Gyroscope turn-on bias, rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// Gyroscope bias random walk, rad/s per sqrt(s).
    pub gyro_bias_walk_rad_s_per_sqrt_s: f64,
    /// Gyroscope scale-factor error, per axis.
    pub gyro_scale_error: [f64; 3],
    /// Gyroscope axis misalignment (off-diagonal cross-coupling), row-major 3x3, identity-free
    /// (reading = (I + M) diag(1 + s) true).
    pub gyro_misalignment: [[f64; 3]; 3],
    /// Gyroscope white noise, 1 sigma per sample, rad/s.
    pub gyro_noise_rad_s: f64,
}

impl SensorErrors {
    /// Draws a module's errors (datasheet-typical magnitudes, see `docs/sim.md`) for `rate_hz`.
    pub(crate) fn draw(rng: &mut ChaCha20Rng, rate_hz: f64) -> Self {
        let g = STANDARD_GRAVITY_MPS2;
        // ADXL345: offsets of tens of mg, sensitivity within a few %, noise ~1 LSB rms at 100 Hz,
        // growing with the output data rate (bandwidth = rate/2).
        let noise_k = (rate_hz / 100.0).sqrt();
        let accel_bias_mps2 = [0.02, 0.02, 0.03].map(|s: f64| s * g * normal(rng));
        let accel_scale_error = [0.0; 3].map(|_: f64| 0.01 * normal(rng));
        let accel_noise_mps2 = [
            0.004 * g * noise_k,
            0.004 * g * noise_k,
            0.006 * g * noise_k,
        ];
        // L3G4200D: turn-on zero-rate level of a few dps, rate noise density 0.03 dps/sqrt(Hz).
        let gyro_bias_rad_s = [0.0; 3].map(|_: f64| 2.0f64.to_radians() * normal(rng));
        let gyro_scale_error = [0.0; 3].map(|_: f64| 0.01 * normal(rng));
        let mut gyro_misalignment = [[0.0; 3]; 3];
        for (i, row) in gyro_misalignment.iter_mut().enumerate() {
            for (j, m) in row.iter_mut().enumerate() {
                if i != j {
                    *m = 0.5f64.to_radians() * normal(rng);
                }
            }
        }
        let gyro_noise_rad_s = 0.03f64.to_radians() * (rate_hz / 2.0).sqrt();
        let gyro_bias_walk_rad_s_per_sqrt_s = 0.004f64.to_radians() * rng.random_range(0.5..1.5);
        Self {
            accel_bias_mps2,
            accel_scale_error,
            accel_noise_mps2,
            gyro_bias_rad_s,
            gyro_bias_walk_rad_s_per_sqrt_s,
            gyro_scale_error,
            gyro_misalignment,
            gyro_noise_rad_s,
        }
    }
}

impl SensorErrors {
    /// Draws the errors of a walk on a module whose persistent errors come from `module_rng`
    /// (the same module seed gives the same module on every walk): accelerometer and gyroscope
    /// scale factors, gyroscope misalignment and 60 % of the gyroscope bias (the part that
    /// repeats from one power-up to the next). `walk_rng` draws the rest: accelerometer bias
    /// (temperature), the turn-on part of the gyroscope bias, the bias walk.
    pub(crate) fn draw_for_module(
        module_rng: &mut ChaCha20Rng,
        walk_rng: &mut ChaCha20Rng,
        rate_hz: f64,
    ) -> Self {
        let module = Self::draw(module_rng, rate_hz);
        let walk = Self::draw(walk_rng, rate_hz);
        let gyro_bias_rad_s = std::array::from_fn(|i| {
            0.6 * module.gyro_bias_rad_s[i] + 0.4 * walk.gyro_bias_rad_s[i]
        });
        Self {
            accel_bias_mps2: walk.accel_bias_mps2,
            accel_scale_error: module.accel_scale_error,
            accel_noise_mps2: walk.accel_noise_mps2,
            gyro_bias_rad_s,
            gyro_bias_walk_rad_s_per_sqrt_s: walk.gyro_bias_walk_rad_s_per_sqrt_s,
            gyro_scale_error: module.gyro_scale_error,
            gyro_misalignment: module.gyro_misalignment,
            gyro_noise_rad_s: walk.gyro_noise_rad_s,
        }
    }
}

/// Which of the gyroscope's error sources a simulated walk has (all by default). For
/// experiments that separate what each error does to the heading (`plasys eval --heading`);
/// switching one off zeroes it after the draw, so every other error and every random stream
/// stays bit-identical.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct GyroErrorSources {
    /// White rate noise.
    pub noise: bool,
    /// The turn-on (constant) zero-rate offset.
    pub bias: bool,
    /// The bias random walk.
    pub bias_walk: bool,
    /// Scale-factor errors and axis misalignment.
    pub scale_misalignment: bool,
}

impl Default for GyroErrorSources {
    fn default() -> Self {
        Self::ALL
    }
}

impl GyroErrorSources {
    /// Every error source (the default).
    pub const ALL: Self = Self {
        noise: true,
        bias: true,
        bias_walk: true,
        scale_misalignment: true,
    };
    /// No gyroscope error (a perfect gyroscope; the accelerometer keeps its errors).
    pub const NONE: Self = Self {
        noise: false,
        bias: false,
        bias_walk: false,
        scale_misalignment: false,
    };

    /// Zeroes the sources that are off.
    pub(crate) fn apply(&self, e: &mut SensorErrors) {
        if !self.noise {
            e.gyro_noise_rad_s = 0.0;
        }
        if !self.bias {
            e.gyro_bias_rad_s = [0.0; 3];
        }
        if !self.bias_walk {
            e.gyro_bias_walk_rad_s_per_sqrt_s = 0.0;
        }
        if !self.scale_misalignment {
            e.gyro_scale_error = [0.0; 3];
            e.gyro_misalignment = [[0.0; 3]; 3];
        }
    }
}

/// The running state of the error models (noise streams, bias walk).
pub(crate) struct SensorState {
    errors: SensorErrors,
    accel_rng: ChaCha20Rng,
    gyro_rng: ChaCha20Rng,
    gyro_walk: [f64; 3],
    dt_s: f64,
}

impl SensorState {
    pub(crate) fn new(
        errors: SensorErrors,
        accel_rng: ChaCha20Rng,
        gyro_rng: ChaCha20Rng,
        rate_hz: f64,
    ) -> Self {
        Self {
            errors,
            accel_rng,
            gyro_rng,
            gyro_walk: [0.0; 3],
            dt_s: 1.0 / rate_hz,
        }
    }

    /// Measured specific force (m/s^2) from the true one (both in the sensor frame).
    pub(crate) fn accel(&mut self, f: [f64; 3]) -> [f64; 3] {
        let e = &self.errors;
        let mut out = [0.0; 3];
        for i in 0..3 {
            out[i] = (1.0 + e.accel_scale_error[i]) * f[i]
                + e.accel_bias_mps2[i]
                + e.accel_noise_mps2[i] * normal(&mut self.accel_rng);
        }
        out
    }

    /// Measured angular rate (rad/s) from the true one; advances the bias walk by one sample.
    pub(crate) fn gyro(&mut self, w: [f64; 3]) -> [f64; 3] {
        let e = &self.errors;
        let scaled: [f64; 3] = std::array::from_fn(|i| (1.0 + e.gyro_scale_error[i]) * w[i]);
        let mut out = [0.0; 3];
        for i in 0..3 {
            let cross: f64 = (0..3).map(|j| e.gyro_misalignment[i][j] * scaled[j]).sum();
            out[i] = scaled[i]
                + cross
                + e.gyro_bias_rad_s[i]
                + self.gyro_walk[i]
                + e.gyro_noise_rad_s * normal(&mut self.gyro_rng);
        }
        let step = e.gyro_bias_walk_rad_s_per_sqrt_s * self.dt_s.sqrt();
        for b in &mut self.gyro_walk {
            *b += step * normal(&mut self.gyro_rng);
        }
        out
    }
}

/// One force sensor: Tekscan A201 in a divider, read by the module's ADC.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForceSensor {
    /// Reading with no load, counts.
    pub offset_counts: f64,
    /// Reading at full stance load above the offset, counts.
    pub span_counts: f64,
    /// White noise, counts (1 sigma).
    pub noise_counts: f64,
    /// Full scale of the ADC, counts.
    pub full_scale_counts: f64,
}

impl ForceSensor {
    pub(crate) fn draw(rng: &mut ChaCha20Rng, adc_bits: u8, errors: bool) -> Self {
        let full = f64::from((1u32 << adc_bits.min(16)) - 1);
        Self {
            offset_counts: if errors {
                rng.random_range(0.005..0.03) * full
            } else {
                0.0
            },
            span_counts: rng.random_range(0.6..0.85) * full,
            noise_counts: if errors { 0.003 * full } else { 0.0 },
            full_scale_counts: full,
        }
    }

    /// Noise-free reading for a load in 0..1 at time `t_s` with the channel's behaviour (the
    /// A201's conductance rises sub-linearly).
    pub(crate) fn ideal(&self, load: f64, t_s: f64, b: &ChannelBehaviour) -> f64 {
        b.counts(
            self.offset_counts,
            self.span_counts,
            self.full_scale_counts,
            load,
            t_s,
        )
    }

    /// ADC counts with noise, rounded and clipped to the ADC range.
    pub(crate) fn measure(
        &self,
        load: f64,
        t_s: f64,
        b: &ChannelBehaviour,
        rng: &mut ChaCha20Rng,
    ) -> u16 {
        let v = self.ideal(load, t_s, b) + self.noise_counts * normal(rng);
        v.round().clamp(0.0, self.full_scale_counts) as u16
    }
}

/// A heel-strike impact: a short damped oscillation of the module on the shoe, shaped so that
/// it adds no net velocity (`a(t) = A exp(-t/tau) cos(w t + phi)`, `tan(phi) = 1/(w tau)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Impact {
    /// Heel strike, s.
    pub t_s: f64,
    /// Peak acceleration vector in the foot frame, m/s^2.
    pub accel_f: [f64; 3],
    /// Peak angular rate disturbance in the foot frame, rad/s.
    pub gyro_f: [f64; 3],
}

impl Impact {
    const TAU_S: f64 = 0.008;
    const FREQ_HZ: f64 = 35.0;
    /// How long after the strike it matters, s.
    pub(crate) const LENGTH_S: f64 = 8.0 * Self::TAU_S;

    /// Shape factor at time `t` (0 outside the impact).
    pub(crate) fn shape(&self, t: f64) -> f64 {
        let dt = t - self.t_s;
        if !(0.0..Self::LENGTH_S).contains(&dt) {
            return 0.0;
        }
        let w = 2.0 * std::f64::consts::PI * Self::FREQ_HZ;
        let phi = (1.0 / (w * Self::TAU_S)).atan();
        (-dt / Self::TAU_S).exp() * (w * dt + phi).cos() / phi.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impact_adds_no_net_velocity() {
        let imp = Impact {
            t_s: 1.0,
            accel_f: [0.0, 0.0, 1.0],
            gyro_f: [0.0; 3],
        };
        let dt = 1e-6;
        let v: f64 = (0..200_000)
            .map(|i| imp.shape(1.0 + i as f64 * dt) * dt)
            .sum();
        assert!(v.abs() < 1e-4, "{v}");
        assert!((imp.shape(1.0) - 1.0).abs() < 1e-12);
    }
}
