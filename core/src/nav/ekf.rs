//! The production filter: an error-state Kalman filter on a strapdown mechanisation with
//! quaternion attitude (15 error states: position, velocity, attitude, accelerometer bias,
//! gyroscope bias), zero-velocity and zero-angular-rate pseudo-measurements during stance.
//!
//! Frames: the navigation frame is a local level frame with z up (ENU once rotated for output);
//! the attitude quaternion rotates sensor-frame vectors into it. The attitude error is expressed
//! in the navigation frame: `R_true = exp([dθ]x) R_est`.
//!
//! By default ([`ZuptGyroBias::Tilt`]) the rotation about the sensor's vertical integrates a
//! separate estimate of the gyro bias about the flat foot's vertical, learnt from the still
//! period and ZARU only: what the zero-velocity updates take for bias turns roll and pitch, not
//! the heading.
//!
//! Covariance propagation exploits the block sparsity of the transition matrix
//! `F = I + E` where only four 3x3 blocks of `E` are non-zero (`POS<-VEL`, `VEL<-ATT`,
//! `VEL<-BA`, `ATT<-BG`), so `F P F^T` costs a handful of 3x3 by 3x15 products instead of two
//! dense 15x15 products. Updates use the Joseph form, written out for selection matrices.

use super::config::{EkfParams, ZuptGyroBias};
use super::error::NavError;
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Offset of the position error in the state vector.
pub const POS: usize = 0;
/// Offset of the velocity error.
pub const VEL: usize = 3;
/// Offset of the attitude error (navigation frame, rad).
pub const ATT: usize = 6;
/// Offset of the accelerometer bias error.
pub const BA: usize = 9;
/// Offset of the gyroscope bias error.
pub const BG: usize = 12;
/// Number of error states.
pub const N: usize = 15;

/// Error-state covariance.
pub type Cov = SMatrix<f64, N, N>;
/// Error-state vector.
pub type ErrState = SVector<f64, N>;

/// The nominal (full) state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalState {
    /// Position in the navigation frame, m.
    pub pos_m: Vector3<f64>,
    /// Velocity in the navigation frame, m/s.
    pub vel_m_s: Vector3<f64>,
    /// Attitude: sensor frame to navigation frame.
    pub att: UnitQuaternion<f64>,
    /// Accelerometer bias, m/s^2, sensor frame.
    pub accel_bias_mps2: Vector3<f64>,
    /// Gyroscope bias, rad/s, sensor frame.
    pub gyro_bias_rad_s: Vector3<f64>,
}

/// Skew-symmetric (cross-product) matrix.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The 99.9 % point of the chi-square distribution with 3 degrees of freedom (ZARU gate).
const CHI2_3DOF_999: f64 = 16.27;
/// Initial position variance, m^2: tiny, not zero, so the smoother can invert the covariance.
const INIT_POS_VAR_M2: f64 = 1e-8;

/// The transition of one propagation step, kept for the smoother: the non-zero blocks of `E`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Time step, s.
    pub dt_s: f64,
    /// `-[R f]x dt` (velocity from attitude error).
    pub f_va: Matrix3<f64>,
    /// `-R dt` (attitude error from gyro bias).
    pub f_ag: Matrix3<f64>,
    /// Velocity from accelerometer bias: `-R dt`, plus `z u^T dt` when the gravity magnitude is
    /// taken from the still period's bias-corrected reading (`u` its direction, sensor frame).
    pub f_vba: Matrix3<f64>,
}

impl Transition {
    /// `F * M` for a 15-row matrix `M` with `C` columns.
    pub fn apply_left<const C: usize>(&self, m: &SMatrix<f64, N, C>) -> SMatrix<f64, N, C> {
        let mut a = *m;
        let vel = m.fixed_rows::<3>(VEL);
        let mut pos = a.fixed_rows_mut::<3>(POS);
        pos += vel * self.dt_s;
        let dv = self.f_va * m.fixed_rows::<3>(ATT) + self.f_vba * m.fixed_rows::<3>(BA);
        let mut v = a.fixed_rows_mut::<3>(VEL);
        v += dv;
        let da = self.f_ag * m.fixed_rows::<3>(BG);
        let mut at = a.fixed_rows_mut::<3>(ATT);
        at += da;
        a
    }

    /// `P <- F P F^T` in place. Exact: each block row (column) update reads only blocks that
    /// are updated later or never (POS reads VEL, VEL reads ATT and BA, ATT reads BG).
    pub fn propagate_cov(&self, p: &mut Cov) {
        let dt = self.dt_s;
        for c in 0..N {
            for i in 0..3 {
                p[(POS + i, c)] += dt * p[(VEL + i, c)];
            }
            let a = Vector3::new(p[(ATT, c)], p[(ATT + 1, c)], p[(ATT + 2, c)]);
            let b = Vector3::new(p[(BA, c)], p[(BA + 1, c)], p[(BA + 2, c)]);
            let g = Vector3::new(p[(BG, c)], p[(BG + 1, c)], p[(BG + 2, c)]);
            let dv = self.f_va * a + self.f_vba * b;
            let da = self.f_ag * g;
            for i in 0..3 {
                p[(VEL + i, c)] += dv[i];
                p[(ATT + i, c)] += da[i];
            }
        }
        for r in 0..N {
            for i in 0..3 {
                p[(r, POS + i)] += dt * p[(r, VEL + i)];
            }
            let a = Vector3::new(p[(r, ATT)], p[(r, ATT + 1)], p[(r, ATT + 2)]);
            let b = Vector3::new(p[(r, BA)], p[(r, BA + 1)], p[(r, BA + 2)]);
            let g = Vector3::new(p[(r, BG)], p[(r, BG + 1)], p[(r, BG + 2)]);
            let dv = self.f_va * a + self.f_vba * b;
            let da = self.f_ag * g;
            for i in 0..3 {
                p[(r, VEL + i)] += dv[i];
                p[(r, ATT + i)] += da[i];
            }
        }
    }

    /// `M * F^T` for a 15x15 matrix.
    pub fn apply_right_t(&self, m: &Cov) -> Cov {
        let mut a = *m;
        let vel = m.fixed_columns::<3>(VEL);
        let mut pos = a.fixed_columns_mut::<3>(POS);
        pos += vel * self.dt_s;
        let dv = m.fixed_columns::<3>(ATT) * self.f_va.transpose()
            + m.fixed_columns::<3>(BA) * self.f_vba.transpose();
        let mut v = a.fixed_columns_mut::<3>(VEL);
        v += dv;
        let da = m.fixed_columns::<3>(BG) * self.f_ag.transpose();
        let mut at = a.fixed_columns_mut::<3>(ATT);
        at += da;
        a
    }
}

/// The error-state Kalman filter.
#[derive(Clone, Debug)]
pub struct Ekf {
    /// Nominal state.
    pub x: NominalState,
    /// Error-state covariance.
    pub p: Cov,
    gravity: Vector3<f64>,
    q_vel: f64,
    q_att: f64,
    q_ba: f64,
    q_bg: f64,
    r_zupt: f64,
    r_zaru: f64,
    /// Time constant of the position's correlation with the other states, s (0 = never fades).
    position_correlation_s: f64,
    zupt_lever_m: f64,
    /// Height of the sensor above the point the foot rolls about during stance, m.
    zupt_contact_height_m: f64,
    /// ZARU is applied only while the bias-corrected rate is below this, rad/s.
    zaru_gate_rad_s: f64,
    /// ZARU noise grows by this factor times the residual (soft down-weighting).
    zaru_rate_weight: f64,
    /// Previous bias-corrected rate and navigation-frame acceleration (trapezoid rule).
    prev: Option<(Vector3<f64>, Vector3<f64>)>,
    /// The still period's mean accelerometer reading (sensor frame) when the gravity magnitude
    /// follows the bias estimate (see [`Ekf::couple_accel_bias_to_still`]).
    still_accel: Option<Vector3<f64>>,
    /// Zero-velocity updates may correct the yaw (see `EkfParams::zupt_corrects_yaw`).
    zupt_corrects_yaw: bool,
    /// What of the gyro bias the zero-velocity updates correct.
    zupt_gyro_bias: ZuptGyroBias,
    /// With [`ZuptGyroBias::Tilt`]: the bias about the stance's vertical that turns the
    /// heading, learnt from ZARU only.
    heading_bias: Option<HeadingBias>,
}

/// The gyro bias about the sensor's vertical in stance as the heading integrates it
/// ([`ZuptGyroBias::Tilt`]): a scalar Kalman estimate fed by the still period and the
/// zero-angular-rate updates, never by the zero-velocity updates.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeadingBias {
    /// The sensor's vertical in the still period (unit, sensor frame): the flat foot's.
    axis: Vector3<f64>,
    /// The bias about `axis`, rad/s.
    rate_rad_s: f64,
    /// Its variance, (rad/s)^2.
    var: f64,
}

/// How a measurement's gain is restricted (Schmidt "consider" parts: not corrected, their
/// uncertainty still counted; the Joseph form is exact for any gain).
#[derive(Clone, Copy, Debug, Default)]
struct GainMask {
    /// This state's gain row is zeroed.
    frozen: Option<usize>,
    /// The gyro bias correction is kept orthogonal to this unit vector (sensor frame).
    bg_orthogonal_to: Option<Vector3<f64>>,
    /// The gyro bias is not corrected at all.
    bg_frozen: bool,
}

impl Ekf {
    /// A filter at rest at the origin with the given attitude and gyro bias.
    pub fn new(
        params: &EkfParams,
        att: UnitQuaternion<f64>,
        gyro_bias_rad_s: Vector3<f64>,
        gravity_mps2: f64,
    ) -> Self {
        let mut p = Cov::zeros();
        let set = |p: &mut Cov, off: usize, var: [f64; 3]| {
            for (i, v) in var.iter().enumerate() {
                p[(off + i, off + i)] = *v;
            }
        };
        let t2 = params.init_tilt_sigma_rad.powi(2);
        // Tiny, not zero: keeps the covariance invertible for the smoother.
        set(&mut p, POS, [INIT_POS_VAR_M2; 3]);
        set(&mut p, VEL, [1e-4; 3]);
        set(&mut p, ATT, [t2, t2, t2]);
        let ba2 = params.init_accel_bias_sigma_mps2.powi(2);
        set(&mut p, BA, [ba2; 3]);
        let bg2 = params.init_gyro_bias_sigma_rad_s.powi(2);
        set(&mut p, BG, [bg2; 3]);
        Self {
            x: NominalState {
                pos_m: Vector3::zeros(),
                vel_m_s: Vector3::zeros(),
                att,
                accel_bias_mps2: Vector3::zeros(),
                gyro_bias_rad_s,
            },
            p,
            gravity: Vector3::new(0.0, 0.0, gravity_mps2),
            q_vel: params.accel_noise_mps2_rthz.powi(2),
            q_att: params.gyro_noise_rad_s_rthz.powi(2),
            q_ba: params.accel_bias_rw.powi(2),
            q_bg: params.gyro_bias_rw.powi(2),
            r_zupt: params.zupt_sigma_m_s.powi(2),
            r_zaru: params.zaru_sigma_rad_s.powi(2),
            position_correlation_s: params.position_correlation_s,
            zupt_lever_m: params.zupt_lever_m,
            zupt_contact_height_m: params.zupt_contact_height_m,
            prev: None,
            still_accel: None,
            zupt_corrects_yaw: params.zupt_corrects_yaw,
            zaru_gate_rad_s: f64::INFINITY,
            zaru_rate_weight: params.zaru_rate_weight,
            zupt_gyro_bias: params.zupt_gyro_bias,
            heading_bias: (params.zupt_gyro_bias == ZuptGyroBias::Tilt).then(|| {
                let axis = att.inverse() * Vector3::z();
                HeadingBias {
                    axis,
                    rate_rad_s: axis.dot(&gyro_bias_rad_s),
                    var: bg2,
                }
            }),
        }
    }

    /// Strapdown mechanisation and covariance propagation over `dt_s` with one sample.
    /// Returns the transition used (for a smoother).
    pub fn propagate(
        &mut self,
        accel: &Vector3<f64>,
        gyro: &Vector3<f64>,
        dt_s: f64,
    ) -> Transition {
        let mut w = gyro - self.x.gyro_bias_rad_s;
        if let Some(hb) = self.heading_bias.as_mut() {
            hb.var += self.q_bg * dt_s;
            // The rate about the sensor's current vertical (which turns the heading) takes the
            // heading's own estimate of the bias about the stance vertical instead of the
            // filter's: the part of the two axes that coincide.
            let up = self.x.att.inverse() * Vector3::z();
            let excess = hb.rate_rad_s - hb.axis.dot(&self.x.gyro_bias_rad_s);
            w -= up * (up.dot(&hb.axis) * excess);
        }
        let f = accel - self.x.accel_bias_mps2;
        // Trapezoid rule (thesis 6.2.2.2) for the rate: the mean of this and the previous
        // sample over the step, so that the attitude does not lead by half a sample.
        let w_step = match self.prev {
            Some((w0, _)) => (w0 + w) * 0.5,
            None => w,
        };
        self.x.att *= UnitQuaternion::from_scaled_axis(w_step * dt_s);
        // The sample's specific force belongs to the attitude at its own time (end of the step).
        let r_end = self.x.att.to_rotation_matrix().into_inner();
        let f_n = r_end * f;
        let a_n = f_n - self.gravity;
        let a_step = match self.prev {
            Some((_, a0)) => (a0 + a_n) * 0.5,
            None => a_n,
        };
        self.prev = Some((w, a_n));
        let v_old = self.x.vel_m_s;
        self.x.vel_m_s += a_step * dt_s;
        self.x.pos_m += (v_old + self.x.vel_m_s) * (0.5 * dt_s);

        let minus_r_dt = r_end * (-dt_s);
        let f_vba = match self.still_accel {
            Some(fs) => {
                let u = (fs - self.x.accel_bias_mps2).normalize();
                minus_r_dt + Vector3::z() * u.transpose() * dt_s
            }
            None => minus_r_dt,
        };
        let tr = Transition {
            dt_s,
            f_va: skew(&f_n) * (-dt_s),
            f_ag: minus_r_dt,
            f_vba,
        };
        tr.propagate_cov(&mut self.p);
        self.fade_position_correlation(dt_s);
        for i in 0..3 {
            self.p[(VEL + i, VEL + i)] += self.q_vel * dt_s;
            self.p[(ATT + i, ATT + i)] += self.q_att * dt_s;
            self.p[(BA + i, BA + i)] += self.q_ba * dt_s;
            self.p[(BG + i, BG + i)] += self.q_bg * dt_s;
        }
        tr
    }

    /// Lets the position's cross-covariance with every other state fade over `dt_s` (a
    /// first-order Gauss-Markov decorrelation with [`EkfParams::position_correlation_s`]). The
    /// result is `a P + (1 - a) blockdiag(P_pos, P_rest)`, so it stays positive semi-definite;
    /// the position's own variance is not touched here.
    fn fade_position_correlation(&mut self, dt_s: f64) {
        if self.position_correlation_s <= 0.0 || dt_s <= 0.0 {
            return;
        }
        let a = (-dt_s / self.position_correlation_s).exp();
        for i in POS..POS + 3 {
            for j in VEL..N {
                self.p[(i, j)] *= a;
                self.p[(j, i)] *= a;
            }
        }
    }

    /// A 3-dimensional measurement of the states at offset `off` (selection matrix `H`),
    /// residual `r`, isotropic noise variance `var`. Joseph form:
    /// `P = (I-KH) P (I-KH)^T + K R K^T`, written out as
    /// `P - K Ph^T - Ph K^T + K (H P H^T + R) K^T` with `Ph = P H^T`.
    /// With `frozen`, that state's gain row is zeroed (a Schmidt "consider" state: not corrected,
    /// its uncertainty still counted; the Joseph form below is exact for any gain).
    fn update3(
        &mut self,
        off: usize,
        r: Vector3<f64>,
        var: f64,
        mask: GainMask,
        stage: &'static str,
        t_s: f64,
    ) -> Result<(), NavError> {
        let ph: SMatrix<f64, N, 3> = self.p.fixed_columns::<3>(off).into_owned();
        let s = ph.fixed_rows::<3>(off).into_owned() + Matrix3::identity() * var;
        let s_inv = s
            .cholesky()
            .map(|c| c.inverse())
            .ok_or(NavError::Numerical { stage, t_s })?;
        let mut k = ph * s_inv;
        if let Some(i) = mask.frozen {
            k.row_mut(i).fill(0.0);
        }
        if mask.bg_frozen {
            k.fixed_rows_mut::<3>(BG).fill(0.0);
        } else if let Some(u) = mask.bg_orthogonal_to {
            let proj = Matrix3::identity() - u * u.transpose();
            let kb = proj * k.fixed_rows::<3>(BG);
            k.fixed_rows_mut::<3>(BG).copy_from(&kb);
        }
        let dx = k * r;
        if !dx.iter().all(|v| v.is_finite()) {
            return Err(NavError::Numerical { stage, t_s });
        }
        // Joseph form, upper triangle only and mirrored (the result is symmetric):
        // P_ij - (K Ph^T)_ij - (K Ph^T)_ji + (K S K^T)_ij.
        let ks = k * s;
        // Column-major slices: element (i, c) of a 15x3 matrix is at c * N + i.
        let (kk, hh, ss) = (k.as_slice(), ph.as_slice(), ks.as_slice());
        let p = self.p.as_mut_slice();
        for j in 0..N {
            let (k0, k1, k2) = (kk[j], kk[N + j], kk[2 * N + j]);
            let (h0, h1, h2) = (hh[j], hh[N + j], hh[2 * N + j]);
            let col = &mut p[j * N..j * N + j + 1];
            for (i, v) in col.iter_mut().enumerate() {
                *v += -kk[i] * h0 - kk[N + i] * h1 - kk[2 * N + i] * h2
                    + (ss[i] - hh[i]) * k0
                    + (ss[N + i] - hh[N + i]) * k1
                    + (ss[2 * N + i] - hh[2 * N + i]) * k2;
            }
        }
        for j in 0..N {
            for i in 0..j {
                p[i * N + j] = p[j * N + i];
            }
        }
        self.inject(&dx);
        Ok(())
    }

    /// Scalar measurement of state `idx` (selection), residual `r`, variance `var`.
    fn update1(
        &mut self,
        idx: usize,
        r: f64,
        var: f64,
        stage: &'static str,
        t_s: f64,
    ) -> Result<(), NavError> {
        let ph: SVector<f64, N> = self.p.column(idx).into_owned();
        let s = ph[idx] + var;
        if !(s > 0.0 && s.is_finite()) {
            return Err(NavError::Numerical { stage, t_s });
        }
        let k = ph / s;
        let dx = k * r;
        let kpt = k * ph.transpose();
        let p_new = self.p - kpt - kpt.transpose() + k * k.transpose() * s;
        self.p = (p_new + p_new.transpose()) * 0.5;
        self.inject(&dx);
        Ok(())
    }

    fn inject(&mut self, dx: &ErrState) {
        self.x.pos_m += dx.fixed_rows::<3>(POS);
        self.x.vel_m_s += dx.fixed_rows::<3>(VEL);
        let dth: Vector3<f64> = dx.fixed_rows::<3>(ATT).into_owned();
        self.x.att = UnitQuaternion::from_scaled_axis(dth) * self.x.att;
        self.x.accel_bias_mps2 += dx.fixed_rows::<3>(BA);
        self.x.gyro_bias_rad_s += dx.fixed_rows::<3>(BG);
        self.update_gravity();
    }

    fn update_gravity(&mut self) {
        if let Some(fs) = self.still_accel {
            self.gravity.z = (fs - self.x.accel_bias_mps2).norm();
        }
    }

    /// Models what the set-up calibration really measured: the roll and pitch and the gravity
    /// magnitude came from the still period's mean reading `still_accel_mps2` (sensor frame),
    /// which contains the accelerometer bias. So the initial tilt error is correlated with the
    /// horizontal bias (`dθ = z × (R b) / g`), and the gravity magnitude is
    /// `|still_accel - b|`, following the bias estimate. With this the zero-velocity updates
    /// after each swing (the sensor pitches by tens of degrees, separating the bias from the
    /// tilt) can learn the bias instead of trusting a tilt that absorbed it.
    pub fn couple_accel_bias_to_still(&mut self, still_accel_mps2: Vector3<f64>) {
        let g = still_accel_mps2.norm();
        if !(g.is_finite() && g > 0.0) {
            return;
        }
        self.still_accel = Some(still_accel_mps2);
        let r = self.x.att.to_rotation_matrix().into_inner();
        let a = skew(&Vector3::z()) * r / g;
        let pbb = self.p.fixed_view::<3, 3>(BA, BA).into_owned();
        let ptb = a * pbb;
        let ptt = self.p.fixed_view::<3, 3>(ATT, ATT).into_owned() + a * pbb * a.transpose();
        self.p.fixed_view_mut::<3, 3>(ATT, BA).copy_from(&ptb);
        self.p
            .fixed_view_mut::<3, 3>(BA, ATT)
            .copy_from(&ptb.transpose());
        self.p.fixed_view_mut::<3, 3>(ATT, ATT).copy_from(&ptt);
        self.update_gravity();
    }

    /// Sets the rate gate of ZARU, rad/s (see [`Ekf::zaru`]).
    pub fn set_zaru_gate(&mut self, gate_rad_s: f64) {
        self.zaru_gate_rad_s = gate_rad_s;
    }

    /// Zero-velocity pseudo-measurement (ZUPT). A foot on the ground is not rigidly still: it
    /// rolls (heel strike to foot flat, pronation, heel-off) about a point of the sole that is
    /// on the ground, below the sensor. That point is at rest, so the sensor moves at
    /// `ω × r`, with `r` from the contact point to the sensor. Its vertical part is known to be
    /// the sensor's height above the sole (`zupt_contact_height_m`, `h`), so the expected
    /// velocity is `ω_n × (h ẑ)` (`ω_n` the bias-corrected rate in the navigation frame); the
    /// rest of `r` (heel or ball, which changes during stance) stays in the noise, which grows
    /// with the angular rate (`zupt_lever_m * |ω|`). The expected velocity's dependence on the
    /// attitude and gyro bias errors (of order `h |ω| δθ`) is neglected.
    pub fn zupt(&mut self, gyro: &Vector3<f64>, t_s: f64) -> Result<(), NavError> {
        let wb = gyro - self.x.gyro_bias_rad_s;
        let v_contact = if self.zupt_contact_height_m != 0.0 {
            (self.x.att * wb).cross(&(Vector3::z() * self.zupt_contact_height_m))
        } else {
            Vector3::zeros()
        };
        let r = v_contact - self.x.vel_m_s;
        let w = wb.norm();
        let var = self.r_zupt + (self.zupt_lever_m * w).powi(2);
        let mask = GainMask {
            frozen: (!self.zupt_corrects_yaw).then_some(ATT + 2),
            bg_orthogonal_to: (self.zupt_gyro_bias == ZuptGyroBias::Horizontal)
                .then(|| self.x.att.inverse() * Vector3::z()),
            bg_frozen: self.zupt_gyro_bias == ZuptGyroBias::None,
        };
        self.update3(VEL, r, var, mask, "zero-velocity update", t_s)
    }

    /// Zero-angular-rate pseudo-measurement (ZARU): the gyro reads its bias. Gated: it is only
    /// applied when the residual passes a chi-square test (99.9 %, 3 dof), so that a foot
    /// pivoting on the ground during a turn is not mistaken for gyro bias. Returns whether it
    /// was applied.
    pub fn zaru(&mut self, gyro: &Vector3<f64>, t_s: f64) -> Result<bool, NavError> {
        let r = gyro - self.x.gyro_bias_rad_s;
        if r.norm() > self.zaru_gate_rad_s {
            return Ok(false);
        }
        let s_diag = self.r_zaru
            + self.p[(BG, BG)]
                .max(self.p[(BG + 1, BG + 1)])
                .max(self.p[(BG + 2, BG + 2)]);
        if r.norm_squared() / s_diag > CHI2_3DOF_999 {
            return Ok(false);
        }
        let extra = (self.zaru_rate_weight * r.norm()).powi(2);
        let var = self.r_zaru + extra;
        self.update3(
            BG,
            r,
            var,
            GainMask::default(),
            "zero-angular-rate update",
            t_s,
        )?;
        if let Some(hb) = self.heading_bias.as_mut() {
            let s = hb.var + var;
            let k = hb.var / s;
            hb.rate_rad_s += k * (hb.axis.dot(gyro) - hb.rate_rad_s);
            hb.var *= 1.0 - k;
        }
        Ok(true)
    }

    /// Heading pseudo-measurement (HDR): the yaw of the sensor x axis should be `yaw_ref_rad`.
    pub fn heading_update(
        &mut self,
        yaw_ref_rad: f64,
        sigma_rad: f64,
        t_s: f64,
    ) -> Result<(), NavError> {
        let r = wrap_pi(yaw_ref_rad - self.yaw_rad());
        self.update1(ATT + 2, r, sigma_rad * sigma_rad, "heading update", t_s)
    }

    /// Yaw of the attitude (rotation about navigation z), rad.
    pub fn yaw_rad(&self) -> f64 {
        self.x.att.euler_angles().2
    }

    /// Sets the velocity to zero with the given uncertainty (after a gap).
    pub fn reset_velocity(&mut self, sigma_m_s: f64) {
        self.prev = None;
        self.x.vel_m_s = Vector3::zeros();
        for i in 0..N {
            for j in VEL..VEL + 3 {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
        }
        for j in VEL..VEL + 3 {
            self.p[(j, j)] = sigma_m_s * sigma_m_s;
        }
    }

    /// Re-levels the attitude from an accelerometer reading taken at rest (after a gap, when
    /// the held attitude may be the one of a foot in mid-swing): the smallest rotation about a
    /// horizontal axis that makes the bias-corrected reading point up, so the heading is kept.
    /// The tilt's error covariance is replaced by `tilt_sigma_rad` (its correlations with the
    /// other states are dropped: the old tilt is discarded). Returns the correction angle, rad.
    pub fn relevel(&mut self, accel: &Vector3<f64>, tilt_sigma_rad: f64) -> f64 {
        let f = accel - self.x.accel_bias_mps2;
        let up = self.x.att * f;
        let angle = match UnitQuaternion::rotation_between(&up, &Vector3::z()) {
            Some(dq) => {
                self.x.att = dq * self.x.att;
                dq.angle()
            }
            // Pointing straight down (never at rest on a foot): leave it to the updates.
            None => 0.0,
        };
        for k in ATT..ATT + 2 {
            for i in 0..N {
                self.p[(i, k)] = 0.0;
                self.p[(k, i)] = 0.0;
            }
            self.p[(k, k)] = tilt_sigma_rad * tilt_sigma_rad;
        }
        angle
    }

    /// Grows the uncertainty for what a gap did not observe: independent position noise
    /// (`pos_sigma_m` horizontal, `up_sigma_m` vertical) and yaw noise (`yaw_sigma_rad`).
    pub fn inflate_unobserved(&mut self, pos_sigma_m: f64, up_sigma_m: f64, yaw_sigma_rad: f64) {
        self.p[(POS, POS)] += pos_sigma_m * pos_sigma_m;
        self.p[(POS + 1, POS + 1)] += pos_sigma_m * pos_sigma_m;
        self.p[(POS + 2, POS + 2)] += up_sigma_m * up_sigma_m;
        self.p[(ATT + 2, ATT + 2)] += yaw_sigma_rad * yaw_sigma_rad;
    }

    /// Lets zero-velocity updates correct the yaw, or makes the yaw a consider state of them.
    pub fn set_zupt_corrects_yaw(&mut self, on: bool) {
        self.zupt_corrects_yaw = on;
    }

    /// True when the state and the covariance are finite. The covariance is checked through
    /// its trace (a NaN or infinity anywhere reaches the diagonal within a step).
    pub fn is_finite(&self) -> bool {
        self.x.pos_m.iter().all(|v| v.is_finite())
            && self.x.vel_m_s.iter().all(|v| v.is_finite())
            && self.x.att.coords.iter().all(|v| v.is_finite())
            && self.p.trace().is_finite()
    }
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let mut x = a % std::f64::consts::TAU;
    if x > std::f64::consts::PI {
        x -= std::f64::consts::TAU;
    } else if x <= -std::f64::consts::PI {
        x += std::f64::consts::TAU;
    }
    x
}

/// The attitude whose roll and pitch make `accel_mean` (a still accelerometer reading) point up;
/// yaw is zero.
pub fn attitude_from_gravity(roll_rad: f64, pitch_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_positions_correlation_fades_with_its_time_constant() {
        // A foot at rest: propagation couples the position to the velocity only, and the
        // velocity to the tilt, never the position to the heading. So what is left after one
        // time constant of the position-heading correlation is the fading alone.
        let att = UnitQuaternion::identity();
        let f = Vector3::new(0.0, 0.0, 9.81);
        let run = |tau_s: f64| {
            let params = EkfParams {
                position_correlation_s: tau_s,
                ..EkfParams::default()
            };
            let mut ekf = Ekf::new(&params, att, Vector3::zeros(), 9.81);
            ekf.p[(POS, POS)] = 4.0;
            ekf.p[(ATT + 2, ATT + 2)] = 0.01;
            ekf.p[(POS, ATT + 2)] = 0.15;
            ekf.p[(ATT + 2, POS)] = 0.15;
            for _ in 0..1000 {
                ekf.propagate(&f, &Vector3::zeros(), 0.01);
            }
            (ekf.p[(POS, ATT + 2)], ekf.p[(POS, POS)], ekf.p)
        };
        let (kept, var_kept, _) = run(0.0);
        let (faded, var_faded, p) = run(10.0);
        assert!((kept - 0.15).abs() < 1e-9, "without fading {kept}");
        assert!(
            (faded / 0.15 - (-1.0f64).exp()).abs() < 1e-6,
            "after one time constant {faded}"
        );
        // The position's own uncertainty still grows with the velocity's (a little less: the
        // position-velocity correlation that feeds it fades too).
        assert!(
            var_faded > 4.0 + 0.5 * (var_kept - 4.0),
            "{var_faded} vs {var_kept}"
        );
        // Still a covariance.
        assert!(p.cholesky().is_some(), "not positive definite");
    }

    /// A sensor rotating in place (no translation) must not gain velocity: checks the
    /// mechanisation's rotation conventions and gravity sign.
    #[test]
    fn rotation_in_place_does_not_translate() {
        let p = EkfParams::default();
        let q0 = UnitQuaternion::from_euler_angles(0.3, -0.5, 1.0);
        let w = Vector3::new(2.0, -1.0, 3.0);
        let mut ekf = Ekf::new(&p, q0, Vector3::zeros(), 9.81);
        let dt = 0.005;
        let mut q = q0;
        for _ in 0..200 {
            q *= UnitQuaternion::from_scaled_axis(w * dt);
            let f = q.inverse() * Vector3::new(0.0, 0.0, 9.81);
            ekf.propagate(&f, &w, dt);
        }
        assert!(ekf.x.vel_m_s.norm() < 0.02, "velocity {}", ekf.x.vel_m_s);
        assert!(ekf.x.att.angle_to(&q) < 1e-6);
    }

    #[test]
    fn in_place_propagation_equals_dense_f_p_ft() {
        let tr = Transition {
            dt_s: 0.01,
            f_va: skew(&Vector3::new(1.0, -2.0, 9.8)) * -0.01,
            f_ag: Matrix3::new(0.9, 0.1, 0.0, -0.1, 0.9, 0.2, 0.0, -0.2, 1.0) * -0.01,
            f_vba: Matrix3::new(0.9, 0.1, 0.3, -0.1, 0.9, 0.2, 0.0, -0.2, 1.1) * -0.01,
        };
        let mut p = Cov::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01);
        p = p * p.transpose() + Cov::identity();
        let mut f = Cov::identity();
        for i in 0..3 {
            f[(POS + i, VEL + i)] = 0.01;
        }
        f.fixed_view_mut::<3, 3>(VEL, ATT).copy_from(&tr.f_va);
        f.fixed_view_mut::<3, 3>(VEL, BA).copy_from(&tr.f_vba);
        f.fixed_view_mut::<3, 3>(ATT, BG).copy_from(&tr.f_ag);
        let dense = f * p * f.transpose();
        let mut fast = p;
        tr.propagate_cov(&mut fast);
        assert!((dense - fast).abs().max() < 1e-12);
        assert!(
            (tr.apply_right_t(&tr.apply_left::<N>(&p)) - dense)
                .abs()
                .max()
                < 1e-12
        );
    }

    /// The in-place Joseph update equals the dense `(I - K H) P (I - K H)^T + K R K^T`, with
    /// the optimal gain and with a row of the gain zeroed (a consider state).
    #[test]
    fn in_place_joseph_update_equals_the_dense_formula() {
        let mut p0 = Cov::from_fn(|i, j| ((i * 5 + j * 2) % 13) as f64 * 0.01);
        p0 = p0 * p0.transpose() + Cov::identity() * 0.1;
        let r = Vector3::new(0.03, -0.02, 0.01);
        let var = 1e-4;
        for frozen in [None, Some(ATT + 2)] {
            let mask = GainMask {
                frozen,
                ..GainMask::default()
            };
            let mut ekf = Ekf::new(
                &EkfParams::default(),
                UnitQuaternion::identity(),
                Vector3::zeros(),
                9.81,
            );
            ekf.p = p0;
            ekf.update3(VEL, r, var, mask, "test", 0.0).expect("update");
            let mut h = SMatrix::<f64, 3, N>::zeros();
            h.fixed_view_mut::<3, 3>(0, VEL).fill_with_identity();
            let s = h * p0 * h.transpose() + Matrix3::identity() * var;
            let mut k = p0 * h.transpose() * s.try_inverse().expect("invertible");
            if let Some(i) = frozen {
                k.row_mut(i).fill(0.0);
            }
            let ikh = Cov::identity() - k * h;
            let dense = ikh * p0 * ikh.transpose() + k * k.transpose() * var;
            let err = (dense - ekf.p).abs().max();
            assert!(err < 1e-12, "{frozen:?}: max difference {err}");
        }
    }

    /// With `ZuptGyroBias::Horizontal` a zero-velocity update leaves the gyro bias about the
    /// stance's vertical (the heading's drift) alone, and corrects the rest as `All` does.
    #[test]
    fn horizontal_zupt_leaves_the_vertical_gyro_bias_alone() {
        let att = UnitQuaternion::from_euler_angles(0.2, -0.4, 0.7);
        let up_sensor = att.inverse() * Vector3::z();
        let run = |mode: ZuptGyroBias| {
            let params = EkfParams {
                zupt_gyro_bias: mode,
                zupt_contact_height_m: 0.0,
                ..EkfParams::default()
            };
            let mut ekf = Ekf::new(&params, att, Vector3::zeros(), 9.81);
            // A swing's worth of propagation correlates velocity, attitude and gyro bias.
            let f = att.inverse() * Vector3::new(0.5, -0.3, 9.81);
            for _ in 0..60 {
                ekf.propagate(&f, &Vector3::new(0.3, -2.0, 0.4), 0.01);
            }
            let b0 = ekf.x.gyro_bias_rad_s;
            // The sensor's vertical when the update is made.
            let u = ekf.x.att.inverse() * Vector3::z();
            ekf.zupt(&Vector3::zeros(), 1.0).expect("update");
            (ekf.x.gyro_bias_rad_s - b0, u)
        };
        let (db_all, _) = run(ZuptGyroBias::All);
        let (db_hor, u) = run(ZuptGyroBias::Horizontal);
        let (db_none, _) = run(ZuptGyroBias::None);
        assert!(db_all.dot(&up_sensor).abs() > 1e-9, "all: {db_all}");
        assert!(
            db_hor.dot(&u).abs() < 1e-12,
            "horizontal: {db_hor} along {u}"
        );
        assert!(
            db_hor.norm() > 1e-9,
            "horizontal corrects the rest: {db_hor}"
        );
        assert!(db_none.norm() == 0.0, "none: {db_none}");
    }

    /// With `ZuptGyroBias::Tilt` a gyro bias the filter learnt from anything but ZARU (the
    /// zero-velocity updates) turns roll and pitch as in `All` but not the heading, and ZARU
    /// (the foot truly still) still teaches the heading its bias.
    #[test]
    fn tilt_keeps_the_zupts_bias_out_of_the_heading() {
        let att = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.7);
        let up = att.inverse() * Vector3::z();
        let side = up.cross(&Vector3::x()).normalize();
        let gyro_reading = up * 0.01;
        let run = |mode: ZuptGyroBias, zaru: bool| {
            let params = EkfParams {
                zupt_gyro_bias: mode,
                ..EkfParams::default()
            };
            let mut ekf = Ekf::new(&params, att, Vector3::zeros(), 9.81);
            ekf.set_zaru_gate(1.0);
            // What the zero-velocity updates would have learnt: a bias about the vertical and
            // one about a horizontal axis.
            ekf.x.gyro_bias_rad_s += up * 0.005 + side * 0.002;
            let f = att.inverse() * Vector3::new(0.0, 0.0, 9.81);
            let yaw0 = ekf.yaw_rad();
            for _ in 0..500 {
                ekf.propagate(&f, &gyro_reading, 0.01);
                if zaru {
                    ekf.zaru(&gyro_reading, 3.0).expect("update");
                }
            }
            let tilt = (ekf.x.att * up).angle(&Vector3::z());
            (wrap_pi(ekf.yaw_rad() - yaw0), tilt)
        };
        let (turn_all, tilt_all) = run(ZuptGyroBias::All, false);
        let (turn_tilt, tilt_tilt) = run(ZuptGyroBias::Tilt, false);
        // 5 s at the gyro's 0.01 rad/s about the vertical: `all` takes 0.005 of it for bias.
        assert!((turn_all - 0.025).abs() < 1e-3, "all turned {turn_all} rad");
        assert!(
            (turn_tilt - 0.05).abs() < 1e-3,
            "tilt turned {turn_tilt} rad"
        );
        // The horizontal bias tilts both alike (5 s x 0.002 rad/s).
        assert!((tilt_all - 0.01).abs() < 1e-3, "all tilted {tilt_all} rad");
        assert!(
            (tilt_tilt - tilt_all).abs() < 1e-4,
            "tilt tilted {tilt_tilt} rad"
        );
        // With ZARU the heading learns that the reading is bias: it turns a quarter as much.
        let (turn_zaru, _) = run(ZuptGyroBias::Tilt, true);
        assert!(
            turn_zaru.abs() < 0.3 * 0.05,
            "with ZARU tilt turned {turn_zaru} rad"
        );
    }

    #[test]
    fn gravity_attitude_levels_the_reading() {
        let a: Vector3<f64> = Vector3::new(5.3, 1.8, -8.05);
        let roll = a.y.atan2(a.z);
        let pitch = (-a.x).atan2((a.y * a.y + a.z * a.z).sqrt());
        let up = attitude_from_gravity(roll, pitch) * a;
        assert!((up.x.abs() + up.y.abs()) < 1e-9 && up.z > 0.0, "{up}");
    }
}
