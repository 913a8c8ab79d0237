//! Synthetic foot motion for the thesis-method tests: a foot that stands still, then swings
//! forward stride by stride with known kinematics, seen by an ideal (or noisy, biased) IMU.
#![allow(dead_code)]

use nalgebra::{Rotation3, Vector3};
use plasys_core::nav::calib::SetupCalibration;
use plasys_core::nav::tilt::accel_roll_pitch_rad;
use plasys_core::ImuSample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

/// Gravity used by the generator, m/s^2.
pub const G: f64 = 9.81;

/// A synthetic walk.
#[derive(Clone, Debug)]
pub struct Gait {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Stride length of the instrumented foot, m.
    pub stride_m: f64,
    /// Stride period, s.
    pub stride_s: f64,
    /// Swing duration, s (the rest of the stride the foot is flat and still).
    pub swing_s: f64,
    /// Number of strides.
    pub strides: usize,
    /// Still period at the start (set-up), s.
    pub still_start_s: f64,
    /// Still period at the end, s.
    pub still_end_s: f64,
    /// Mounting tilt of the module on the foot (roll, pitch), rad.
    pub mount_rad: (f64, f64),
    /// Amplitude of the foot's pitch during swing, rad.
    pub pitch_amp_rad: f64,
    /// Foot lift, m.
    pub lift_m: f64,
    /// Gyroscope bias, rad/s (sensor frame).
    pub gyro_bias_rad_s: [f64; 3],
    /// Gyroscope white noise, rad/s.
    pub gyro_noise_rad_s: f64,
    /// Accelerometer white noise, m/s^2.
    pub accel_noise_mps2: f64,
    /// Force sensors present.
    pub fsr: bool,
    /// Noise seed.
    pub seed: u64,
}

impl Gait {
    /// A normal walk: 1.4 m strides every 1.1 s, 0.42 s swing, level mounting, no noise.
    pub fn normal(rate_hz: f64, strides: usize) -> Self {
        Self {
            rate_hz,
            stride_m: 1.4,
            stride_s: 1.1,
            swing_s: 0.42,
            strides,
            still_start_s: 2.0,
            still_end_s: 1.0,
            mount_rad: (0.0, 0.0),
            pitch_amp_rad: 0.6,
            lift_m: 0.12,
            gyro_bias_rad_s: [0.0; 3],
            gyro_noise_rad_s: 0.0,
            accel_noise_mps2: 0.0,
            fsr: false,
            seed: 1,
        }
    }

    /// Slow walk: 1.0 m strides every 1.5 s.
    pub fn slow(rate_hz: f64, strides: usize) -> Self {
        Self {
            stride_m: 1.0,
            stride_s: 1.5,
            swing_s: 0.5,
            pitch_amp_rad: 0.4,
            ..Self::normal(rate_hz, strides)
        }
    }

    /// Fast walk / jog: 1.8 m strides every 0.8 s.
    pub fn fast(rate_hz: f64, strides: usize) -> Self {
        Self {
            stride_m: 1.8,
            stride_s: 0.8,
            swing_s: 0.45,
            pitch_amp_rad: 0.8,
            ..Self::normal(rate_hz, strides)
        }
    }

    /// Walked distance, m.
    pub fn distance_m(&self) -> f64 {
        self.stride_m * self.strides as f64
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.still_start_s + self.stride_s * self.strides as f64 + self.still_end_s
    }

    /// Time (s) at which stride k (0-based) swing starts.
    pub fn swing_start_s(&self, k: usize) -> f64 {
        self.still_start_s + k as f64 * self.stride_s
    }
}

/// The generated samples with their true stance flags.
pub struct Walk {
    /// Samples.
    pub samples: Vec<ImuSample>,
    /// True stance flag per sample (foot flat and still).
    pub stationary: Vec<bool>,
    /// True final position, m.
    pub final_position_m: [f64; 3],
}

/// Minimum-jerk profile s(tau) and its first two derivatives.
fn min_jerk(tau: f64) -> (f64, f64, f64) {
    let t2 = tau * tau;
    let t3 = t2 * tau;
    (
        10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2,
        30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2,
        60.0 * tau - 180.0 * t2 + 120.0 * t3,
    )
}

/// Generate the walk.
pub fn generate(g: &Gait) -> Walk {
    let mut rng = ChaCha8Rng::seed_from_u64(g.seed);
    let na = Normal::new(0.0, g.accel_noise_mps2.max(1e-300)).expect("valid std");
    let nw = Normal::new(0.0, g.gyro_noise_rad_s.max(1e-300)).expect("valid std");
    let mount = Rotation3::from_euler_angles(g.mount_rad.0, g.mount_rad.1, 0.0);
    let n = (g.duration_s() * g.rate_hz).round() as usize;
    let mut samples = Vec::with_capacity(n + 1);
    let mut stationary = Vec::with_capacity(n + 1);
    let mut final_pos = [0.0; 3];
    for i in 0..=n {
        let t = i as f64 / g.rate_hz;
        let rel = t - g.still_start_s;
        let (k, phase) = if rel < 0.0 {
            (0usize, -1.0)
        } else {
            let k = (rel / g.stride_s).floor() as usize;
            (k, rel - k as f64 * g.stride_s)
        };
        let walking = rel >= 0.0 && k < g.strides;
        let in_swing = walking && phase < g.swing_s;
        // Strides completed before this sample.
        let done = if rel < 0.0 {
            0
        } else if in_swing {
            k
        } else {
            (k + 1).min(g.strides)
        };
        let mut pos = Vector3::new(g.stride_m * done as f64, 0.0, 0.0);
        let mut acc_nav = Vector3::zeros();
        let mut pitch = 0.0;
        let mut pitch_rate = 0.0;
        if in_swing {
            let tau = phase / g.swing_s;
            let ts = g.swing_s;
            let (s, _, sdd) = min_jerk(tau);
            let zdd = 64.0
                * g.lift_m
                * (6.0 * tau - 36.0 * tau * tau + 60.0 * tau.powi(3) - 30.0 * tau.powi(4))
                / (ts * ts);
            acc_nav = Vector3::new(g.stride_m * sdd / (ts * ts), 0.0, zdd);
            pos.x += g.stride_m * s;
            pos.z = 64.0 * g.lift_m * tau.powi(3) * (1.0 - tau).powi(3);
            let sp = (PI * tau).sin();
            pitch = g.pitch_amp_rad * sp * sp;
            pitch_rate = g.pitch_amp_rad * PI * (2.0 * PI * tau).sin() / ts;
        }
        let rot = Rotation3::from_euler_angles(0.0, pitch, 0.0) * mount;
        let w_nav = Vector3::new(0.0, pitch_rate, 0.0);
        let f = rot.inverse() * (acc_nav + Vector3::new(0.0, 0.0, G));
        let w = rot.inverse() * w_nav;
        let mut s = ImuSample::new(t, [0.0; 3], [0.0; 3]);
        for a in 0..3 {
            let an = if g.accel_noise_mps2 > 0.0 {
                na.sample(&mut rng)
            } else {
                0.0
            };
            let wn = if g.gyro_noise_rad_s > 0.0 {
                nw.sample(&mut rng)
            } else {
                0.0
            };
            s.accel_mps2[a] = f[a] + an;
            s.gyro_rad_s[a] = w[a] + g.gyro_bias_rad_s[a] + wn;
        }
        if g.fsr {
            let v = if in_swing { 0.0 } else { 600.0 };
            s.fsr_heel = Some(v);
            s.fsr_toe = Some(v);
        }
        samples.push(s);
        stationary.push(!in_swing);
        final_pos = pos.into();
    }
    Walk {
        samples,
        stationary,
        final_position_m: final_pos,
    }
}

/// A set-up calibration built by hand from the still samples before `until_s` (mean, 3 sigma
/// dead band, tilt from gravity), as the thesis's set-up procedure (6.2.2.2, 7.2.4).
pub fn calib_from_still(samples: &[ImuSample], until_s: f64) -> SetupCalibration {
    let still: Vec<&ImuSample> = samples.iter().filter(|s| s.t_s < until_s).collect();
    let n = still.len().max(1) as f64;
    let mut gm = [0.0; 3];
    let mut am = [0.0; 3];
    for s in &still {
        for i in 0..3 {
            gm[i] += s.gyro_rad_s[i] / n;
            am[i] += s.accel_mps2[i] / n;
        }
    }
    let mut gs = [0.0; 3];
    let mut ast = [0.0; 3];
    for s in &still {
        for i in 0..3 {
            gs[i] += (s.gyro_rad_s[i] - gm[i]).powi(2) / n;
            ast[i] += (s.accel_mps2[i] - am[i]).powi(2) / n;
        }
    }
    let (roll, pitch) = accel_roll_pitch_rad(am).unwrap_or((0.0, 0.0));
    SetupCalibration {
        gyro_bias_rad_s: gm,
        gyro_deadband_rad_s: gs.map(|v| 3.0 * v.sqrt()),
        accel_mean_mps2: am,
        accel_std_mps2: ast.map(f64::sqrt),
        gravity_mps2: (am[0] * am[0] + am[1] * am[1] + am[2] * am[2]).sqrt(),
        roll_rad: roll,
        pitch_rad: pitch,
        samples: still.len(),
        still_from_s: 0.0,
        still_to_s: until_s,
    }
}
