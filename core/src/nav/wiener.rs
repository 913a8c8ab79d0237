//! Wiener-process acceleration models for a Kalman filter on one axis (thesis 5.6.1).
//!
//! State `x = [d (m), v (m/s), a (m/s^2)]`. The *white-noise jerk* model (eqs. 33-37) drives the
//! acceleration's derivative with continuous white noise of power spectral density `S_w`
//! (m^2/s^5); the *Wiener-sequence acceleration* model (eqs. 38-39) lets the acceleration step by
//! a discrete white increment of variance `sigma_w^2` each period.

use nalgebra::{Matrix3, RowVector3, Vector3};

/// Index of the displacement in the state.
pub const DIS: usize = 0;
/// Index of the velocity in the state.
pub const VEL: usize = 1;
/// Index of the acceleration in the state.
pub const ACC: usize = 2;

/// State transition over `t_s` seconds (eq. 36): `[[1, T, T^2/2], [0, 1, T], [0, 0, 1]]`.
pub fn transition(t_s: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, t_s, 0.5 * t_s * t_s, 0.0, 1.0, t_s, 0.0, 0.0, 1.0)
}

/// Process noise of the white-noise jerk model (eq. 37), `S_w` in m^2/s^5:
/// `S_w [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]]`.
pub fn q_white_noise_jerk(sw_m2_s5: f64, t_s: f64) -> Matrix3<f64> {
    let t = t_s;
    let (t2, t3, t4, t5) = (t * t, t * t * t, t * t * t * t, t * t * t * t * t);
    Matrix3::new(
        t5 / 20.0,
        t4 / 8.0,
        t3 / 6.0,
        t4 / 8.0,
        t3 / 3.0,
        t2 / 2.0,
        t3 / 6.0,
        t2 / 2.0,
        t,
    ) * sw_m2_s5
}

/// Process noise of the Wiener-sequence acceleration model (eq. 39), `sigma_w` the 1-sigma
/// acceleration increment per period, m/s^2: `sigma_w^2 G G^T` with `G = [T^2/2, T, 1]`.
pub fn q_wiener_sequence(sigma_w_mps2: f64, t_s: f64) -> Matrix3<f64> {
    let g = Vector3::new(0.5 * t_s * t_s, t_s, 1.0);
    g * g.transpose() * (sigma_w_mps2 * sigma_w_mps2)
}

/// Which of the two process-noise models to use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WienerModel {
    /// White-noise jerk (eq. 37), power spectral density `S_w`, m^2/s^5.
    WhiteNoiseJerk {
        /// Jerk power spectral density, m^2/s^5.
        sw_m2_s5: f64,
    },
    /// Wiener-sequence acceleration (eq. 39), 1-sigma acceleration increment per period, m/s^2.
    WienerSequence {
        /// 1-sigma acceleration increment per sample period, m/s^2.
        sigma_w_mps2: f64,
    },
}

/// A 3-state `[d, v, a]` Kalman filter on one axis, measured by an accelerometer and by
/// zero-velocity pseudo-measurements.
#[derive(Clone, Debug, PartialEq)]
pub struct WienerAxis {
    model: WienerModel,
    x: Vector3<f64>,
    p: Matrix3<f64>,
}

impl WienerAxis {
    /// A filter at rest at the origin, known exactly.
    pub fn new(model: WienerModel) -> Self {
        Self {
            model,
            x: Vector3::zeros(),
            p: Matrix3::zeros(),
        }
    }

    /// The state `[d, v, a]`.
    pub fn state(&self) -> Vector3<f64> {
        self.x
    }

    /// The covariance of the state.
    pub fn covariance(&self) -> Matrix3<f64> {
        self.p
    }

    /// Time update over `t_s` seconds (ignored unless `t_s` is finite and positive).
    pub fn predict(&mut self, t_s: f64) {
        if !(t_s.is_finite() && t_s > 0.0) {
            return;
        }
        let f = transition(t_s);
        let q = match self.model {
            WienerModel::WhiteNoiseJerk { sw_m2_s5 } => q_white_noise_jerk(sw_m2_s5, t_s),
            WienerModel::WienerSequence { sigma_w_mps2 } => q_wiener_sequence(sigma_w_mps2, t_s),
        };
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + q;
    }

    /// Scalar measurement of state component `idx` with variance `r`.
    fn update(&mut self, idx: usize, z: f64, r: f64) {
        if !(z.is_finite() && r.is_finite() && r > 0.0) {
            return;
        }
        let mut h = RowVector3::zeros();
        h[idx] = 1.0;
        let s = (h * self.p * h.transpose())[(0, 0)] + r;
        if !(s.is_finite() && s > 0.0) {
            return;
        }
        let k = self.p * h.transpose() / s;
        let y = z - self.x[idx];
        self.x += k * y;
        // Joseph form keeps P positive semi-definite.
        let i_kh = Matrix3::identity() - k * h;
        self.p = i_kh * self.p * i_kh.transpose() + k * k.transpose() * r;
        if self.p.iter().all(|v| v.is_finite()) {
            debug_assert!(
                (self.p - self.p.transpose()).abs().max() < 1e-6 * (1.0 + self.p.abs().max())
            );
        }
    }

    /// Accelerometer measurement (m/s^2) with 1-sigma noise `sigma_mps2`.
    pub fn measure_acceleration(&mut self, a_mps2: f64, sigma_mps2: f64) {
        self.update(ACC, a_mps2, sigma_mps2 * sigma_mps2);
    }

    /// Zero-velocity update with 1-sigma `sigma_mps` (m/s).
    pub fn zero_velocity(&mut self, sigma_mps: f64) {
        self.update(VEL, 0.0, sigma_mps * sigma_mps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_matches_eq_37() {
        let (sw, t) = (3.0, 0.01);
        let q = q_white_noise_jerk(sw, t);
        assert!((q[(0, 0)] - sw * t.powi(5) / 20.0).abs() < 1e-20);
        assert!((q[(0, 1)] - sw * t.powi(4) / 8.0).abs() < 1e-18);
        assert!((q[(0, 2)] - sw * t.powi(3) / 6.0).abs() < 1e-16);
        assert!((q[(1, 1)] - sw * t.powi(3) / 3.0).abs() < 1e-16);
        assert!((q[(1, 2)] - sw * t.powi(2) / 2.0).abs() < 1e-14);
        assert!((q[(2, 2)] - sw * t).abs() < 1e-14);
        assert_eq!(q, q.transpose());
    }

    /// Eq. 37 is the exact discretisation: integral of F(s) G G^T F(s)^T ds over [0, T].
    #[test]
    fn q_is_the_integral_of_the_continuous_model() {
        let (sw, t) = (2.0, 0.05);
        let n = 20_000;
        let h = t / n as f64;
        let mut acc = Matrix3::zeros();
        let g = Vector3::new(0.0, 0.0, 1.0);
        for i in 0..n {
            let s = (i as f64 + 0.5) * h;
            let fg = transition(s) * g;
            acc += fg * fg.transpose() * (sw * h);
        }
        let q = q_white_noise_jerk(sw, t);
        assert!((acc - q).abs().max() < 1e-9, "{acc} vs {q}");
    }

    #[test]
    fn q_wiener_sequence_matches_eq_39() {
        let (s, t) = (0.5, 0.02);
        let q = q_wiener_sequence(s, t);
        let v = s * s;
        assert!((q[(0, 0)] - v * t.powi(4) / 4.0).abs() < 1e-18);
        assert!((q[(0, 1)] - v * t.powi(3) / 2.0).abs() < 1e-18);
        assert!((q[(0, 2)] - v * t.powi(2) / 2.0).abs() < 1e-18);
        assert!((q[(1, 1)] - v * t.powi(2)).abs() < 1e-18);
        assert!((q[(1, 2)] - v * t).abs() < 1e-18);
        assert!((q[(2, 2)] - v).abs() < 1e-18);
    }

    #[test]
    fn constant_acceleration_is_tracked() {
        let mut kf = WienerAxis::new(WienerModel::WhiteNoiseJerk { sw_m2_s5: 10.0 });
        let dt = 0.01;
        for _ in 0..100 {
            kf.predict(dt);
            kf.measure_acceleration(1.0, 0.01);
        }
        // d = a t^2 / 2 = 0.5 m after 1 s.
        let x = kf.state();
        assert!((x[DIS] - 0.5).abs() < 0.01, "{x}");
        assert!((x[VEL] - 1.0).abs() < 0.02, "{x}");
        kf.zero_velocity(1e-4);
        assert!(kf.state()[VEL].abs() < 1e-3);
    }
}
