//! Tilt from the accelerometer and its fusion with the gyroscope (thesis 7.2.3, eqs. 45-48).
//!
//! The thesis tried two filters to stop the gyroscope's angles drifting: a complementary filter
//! (low-pass on the accelerometer angle, high-pass on the integrated gyroscope, Fig. 57) and a
//! 2-state Kalman filter with state `[angle, gyro bias]` and the accelerometer angle as the
//! measurement (eqs. 45-48). Both only hold while the accelerometer sees gravity alone, i.e.
//! when the foot is still; mid-swing the motion acceleration dominates (thesis Fig. 60). They are
//! kept here as building blocks, unit-tested on their own, and selectable in the thesis ladder
//! through [`crate::nav::thesis::TiltFusion`].
//!
//! Angle convention: the rotation from sensor to navigation frame is
//! `R = Rz(yaw) Ry(pitch) Rx(roll)` (thesis eq. 12), navigation z up. At rest the accelerometer
//! reads `f = R^T [0, 0, g]`, so `roll = atan2(f_y, f_z)` and `pitch = atan2(-f_x, hypot(f_y, f_z))`.

use nalgebra::{Matrix2, Vector2};

/// Roll and pitch (rad) of the sensor from a specific-force reading taken at rest (m/s^2).
///
/// Returns `None` when the reading is not finite or too small to carry a direction
/// (free fall, |f| < 1e-6 m/s^2).
pub fn accel_roll_pitch_rad(accel_mps2: [f64; 3]) -> Option<(f64, f64)> {
    let [fx, fy, fz] = accel_mps2;
    if !(fx.is_finite() && fy.is_finite() && fz.is_finite()) {
        return None;
    }
    if (fx * fx + fy * fy + fz * fz).sqrt() < 1e-6 {
        return None;
    }
    let roll = fy.atan2(fz);
    let pitch = (-fx).atan2(fy.hypot(fz));
    Some((roll, pitch))
}

/// Complementary filter for one angle (thesis Fig. 57): the gyroscope rate integrated and
/// high-passed, the accelerometer angle low-passed, with the same time constant.
///
/// Discrete form: `angle = a (angle + rate dt) + (1 - a) accel_angle`, `a = tau / (tau + dt)`,
/// so the crossover is set in seconds and does not depend on the sample rate.
#[derive(Clone, Debug, PartialEq)]
pub struct ComplementaryFilter {
    tau_s: f64,
    angle_rad: Option<f64>,
}

impl ComplementaryFilter {
    /// A filter with crossover time constant `tau_s` (s; values <= 0 make it follow the
    /// accelerometer alone).
    pub fn new(tau_s: f64) -> Self {
        Self {
            tau_s: if tau_s.is_finite() {
                tau_s.max(0.0)
            } else {
                0.0
            },
            angle_rad: None,
        }
    }

    /// The current estimate, rad (`None` before the first update).
    pub fn angle_rad(&self) -> Option<f64> {
        self.angle_rad
    }

    /// Set the estimate (e.g. to an angle reset), rad.
    pub fn set_angle_rad(&mut self, angle_rad: f64) {
        self.angle_rad = Some(angle_rad);
    }

    /// One step: gyroscope rate of this angle (rad/s), accelerometer angle (rad), time step (s).
    /// The first call initialises from the accelerometer. Returns the new estimate, rad.
    pub fn update(&mut self, rate_rad_s: f64, accel_angle_rad: f64, dt_s: f64) -> f64 {
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        let next = match self.angle_rad {
            None => accel_angle_rad,
            Some(prev) => {
                let a = if self.tau_s + dt > 0.0 {
                    self.tau_s / (self.tau_s + dt)
                } else {
                    0.0
                };
                a * (prev + rate_rad_s * dt) + (1.0 - a) * accel_angle_rad
            }
        };
        if next.is_finite() {
            self.angle_rad = Some(next);
        }
        self.angle_rad.unwrap_or(0.0)
    }
}

/// Noise parameters of [`TiltKalman`], as standard deviations (the thesis's eq. 47-48 write
/// `sigma`; the filter squares them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltKalmanConfig {
    /// Gyroscope white noise, rad/s per sample (1 sigma). Angle process noise per step is
    /// `(gyro_noise_rad_s * dt)^2`.
    pub gyro_noise_rad_s: f64,
    /// Bias random walk, rad/s per sqrt(s) (1 sigma). Bias process noise per step is
    /// `bias_walk_rad_s_sqrt_s^2 * dt`.
    pub bias_walk_rad_s_sqrt_s: f64,
    /// Noise of the accelerometer angle, rad (1 sigma); eq. 48's `R` is its square.
    pub accel_angle_noise_rad: f64,
    /// Initial 1-sigma uncertainty of the gyroscope bias, rad/s.
    pub initial_bias_sigma_rad_s: f64,
}

impl Default for TiltKalmanConfig {
    /// Values for a MEMS gyroscope like the thesis's L3G4200D at 100 Hz: 0.01 rad/s noise,
    /// 0.001 rad/s/sqrt(s) bias walk, 0.03 rad accelerometer angle noise, 0.05 rad/s initial bias.
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: 0.01,
            bias_walk_rad_s_sqrt_s: 0.001,
            accel_angle_noise_rad: 0.03,
            initial_bias_sigma_rad_s: 0.05,
        }
    }
}

/// The thesis's 2-state Kalman filter for one tilt angle (eqs. 45-48).
///
/// State `x = [angle (rad), gyro bias (rad/s)]`, input the gyroscope rate `u`:
/// `x_k = [[1, -dt], [0, 1]] x_{k-1} + [dt, 0]^T u_{k-1}` (eq. 45); measurement the accelerometer
/// angle, `z = [1, 0] x` (eq. 46); `Q = diag((sigma_w dt)^2, sigma_b^2 dt)` (eq. 47, as
/// variances), `R = sigma_accel^2` (eq. 48).
#[derive(Clone, Debug, PartialEq)]
pub struct TiltKalman {
    cfg: TiltKalmanConfig,
    /// State [angle, bias].
    x: Vector2<f64>,
    /// Covariance.
    p: Matrix2<f64>,
    initialised: bool,
}

/// Index of the angle in the [`TiltKalman`] state.
const ANGLE: usize = 0;
/// Index of the gyroscope bias in the [`TiltKalman`] state.
const BIAS: usize = 1;

impl TiltKalman {
    /// A filter with the given noise parameters.
    pub fn new(cfg: TiltKalmanConfig) -> Self {
        let b0 = cfg.initial_bias_sigma_rad_s;
        Self {
            cfg,
            x: Vector2::zeros(),
            p: Matrix2::new(cfg.accel_angle_noise_rad.powi(2), 0.0, 0.0, b0 * b0),
            initialised: false,
        }
    }

    /// The current angle estimate, rad.
    pub fn angle_rad(&self) -> f64 {
        self.x[ANGLE]
    }

    /// The current gyroscope bias estimate, rad/s.
    pub fn bias_rad_s(&self) -> f64 {
        self.x[BIAS]
    }

    /// The 1-sigma uncertainty of the angle, rad.
    pub fn angle_sigma_rad(&self) -> f64 {
        self.p[(ANGLE, ANGLE)].max(0.0).sqrt()
    }

    /// Set the angle (an angle reset, AUPT/ZAUPT), keeping the bias; its variance becomes
    /// `sigma_rad^2`.
    pub fn set_angle_rad(&mut self, angle_rad: f64, sigma_rad: f64) {
        self.x[ANGLE] = angle_rad;
        self.p[(ANGLE, ANGLE)] = sigma_rad * sigma_rad;
        self.p[(ANGLE, BIAS)] = 0.0;
        self.p[(BIAS, ANGLE)] = 0.0;
        self.initialised = true;
    }

    /// Time update with the gyroscope rate of this angle (rad/s) over `dt_s` (s).
    pub fn predict(&mut self, rate_rad_s: f64, dt_s: f64) {
        if !(rate_rad_s.is_finite() && dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let f = Matrix2::new(1.0, -dt_s, 0.0, 1.0);
        let g = Vector2::new(dt_s, 0.0);
        self.x = f * self.x + g * rate_rad_s;
        let q = Matrix2::new(
            (self.cfg.gyro_noise_rad_s * dt_s).powi(2),
            0.0,
            0.0,
            self.cfg.bias_walk_rad_s_sqrt_s.powi(2) * dt_s,
        );
        self.p = f * self.p * f.transpose() + q;
    }

    /// Measurement update with the accelerometer angle (rad). The first call initialises.
    pub fn correct(&mut self, accel_angle_rad: f64) {
        if !accel_angle_rad.is_finite() {
            return;
        }
        if !self.initialised {
            self.x[ANGLE] = accel_angle_rad;
            self.initialised = true;
            return;
        }
        let r = self.cfg.accel_angle_noise_rad.powi(2);
        let s = self.p[(ANGLE, ANGLE)] + r;
        if !(s.is_finite() && s > 0.0) {
            return;
        }
        let k = Vector2::new(self.p[(ANGLE, ANGLE)] / s, self.p[(BIAS, ANGLE)] / s);
        let y = accel_angle_rad - self.x[ANGLE];
        self.x += k * y;
        // Joseph-free form is fine for a 2x2 with scalar measurement; keep it symmetric.
        let h_p = Vector2::new(self.p[(ANGLE, ANGLE)], self.p[(ANGLE, BIAS)]);
        self.p -= k * h_p.transpose();
        let sym = 0.5 * (self.p + self.p.transpose());
        self.p = sym;
    }

    /// One full step: predict with the gyroscope rate, then correct with the accelerometer
    /// angle. Returns the angle, rad.
    pub fn update(&mut self, rate_rad_s: f64, accel_angle_rad: f64, dt_s: f64) -> f64 {
        if self.initialised {
            self.predict(rate_rad_s, dt_s);
        }
        self.correct(accel_angle_rad);
        self.x[ANGLE]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_pitch_of_known_tilt() {
        let g = 9.81;
        let (roll, pitch) = (0.3_f64, -0.2_f64);
        // f = R^T [0,0,g]: third row of R = [-sin p, sin r cos p, cos r cos p].
        let f = [
            -g * pitch.sin(),
            g * roll.sin() * pitch.cos(),
            g * roll.cos() * pitch.cos(),
        ];
        let (r, p) = accel_roll_pitch_rad(f).expect("finite");
        assert!((r - roll).abs() < 1e-12);
        assert!((p - pitch).abs() < 1e-12);
        assert!(accel_roll_pitch_rad([0.0, 0.0, 0.0]).is_none());
        assert!(accel_roll_pitch_rad([f64::NAN, 0.0, 9.8]).is_none());
    }

    #[test]
    fn complementary_removes_gyro_bias_drift() {
        // True angle constant 0.2 rad; gyro has a 0.02 rad/s bias; accel angle is noisy-free.
        let mut cf = ComplementaryFilter::new(1.0);
        let dt = 0.01;
        let mut gyro_only = 0.2;
        for _ in 0..6000 {
            cf.update(0.02, 0.2, dt);
            gyro_only += 0.02 * dt;
        }
        // Steady-state error of a complementary filter is bias * tau.
        let a = cf.angle_rad().expect("updated");
        assert!((a - 0.2).abs() < 0.021, "angle {a}");
        assert!((gyro_only - 0.2_f64).abs() > 1.0);
    }

    #[test]
    fn complementary_rate_independent() {
        let run = |rate_hz: f64| {
            let mut cf = ComplementaryFilter::new(0.5);
            let dt = 1.0 / rate_hz;
            cf.update(0.0, 0.0, dt);
            let n = (2.0 * rate_hz) as usize;
            for _ in 0..n {
                cf.update(0.0, 1.0, dt);
            }
            cf.angle_rad().unwrap_or(f64::NAN)
        };
        let (a, b) = (run(100.0), run(400.0));
        // Step response after 2 s with tau 0.5 s: 1 - exp(-4) = 0.98.
        assert!((a - b).abs() < 0.01, "{a} vs {b}");
        assert!((a - 0.98).abs() < 0.01);
    }

    #[test]
    fn kalman_estimates_gyro_bias() {
        let mut kf = TiltKalman::new(TiltKalmanConfig::default());
        let dt = 0.01;
        let bias = 0.03;
        // True angle a sinusoid; gyro = true rate + bias; accel = true angle.
        for k in 0..30_000 {
            let t = k as f64 * dt;
            let angle = 0.3 * (0.5 * t).sin();
            let rate = 0.15 * (0.5 * t).cos();
            kf.update(rate + bias, angle, dt);
        }
        assert!(
            (kf.bias_rad_s() - bias).abs() < 0.003,
            "bias {}",
            kf.bias_rad_s()
        );
        let t = 30_000.0 * dt;
        assert!((kf.angle_rad() - 0.3 * (0.5 * (t - dt)).sin()).abs() < 0.01);
        assert!(kf.angle_sigma_rad() < 0.03);
    }

    #[test]
    fn kalman_ignores_non_finite_input() {
        let mut kf = TiltKalman::new(TiltKalmanConfig::default());
        kf.update(0.0, 0.1, 0.01);
        kf.update(f64::NAN, f64::INFINITY, 0.01);
        kf.predict(0.0, -1.0);
        assert!(kf.angle_rad().is_finite());
        assert!((kf.angle_rad() - 0.1).abs() < 1e-9);
    }
}
