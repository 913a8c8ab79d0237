//! The thesis's inertial navigation ladder (R. Terra, ISEP 2013, sections 6.2.2.2 and 7.2).
//!
//! These methods reproduce the thesis so that users can see how far the field has come; they
//! are not the default (the default is the error-state Kalman filter). Each method is the
//! thesis's strapdown chain (Fig. 55):
//!
//! 1. gyroscope minus the zero-rate output `R0` measured at set-up, readings inside the dead band
//!    (3 sigma at rest) set to zero (6.2.2.2);
//! 2. attitude by integrating the rate (trapezoid rule), `R = Rz(psi) Ry(theta) Rx(phi)` (eq. 12);
//! 3. accelerations projected to the navigation frame (z up), gravity removed;
//! 4. the offset measured at set-up removed (the navigation-frame residual of the still period);
//! 5. threshold: navigation-frame components inside 3 sigma of the at-rest noise set to zero;
//! 6. integrated twice (trapezoid rule), or, for method 6, a Kalman filter per axis with the
//!    Wiener-process white-noise-jerk model (eqs. 35-37).
//!
//! and applies, while the foot is stationary (the flag comes from outside, one per sample):
//!
//! | method | set-up angles | when stationary |
//! |---|---|---|
//! | [`ThesisMethod::InsZupt`] (1) | zero | ZUPT: velocity reset |
//! | [`ThesisMethod::InsZuptZaru`] (2) | zero | ZUPT + ZARU: angular rate reset |
//! | [`ThesisMethod::InsZuptZaupt`] (3) | zero | ZUPT + ZAUPT: roll and pitch reset to zero |
//! | [`ThesisMethod::InsZuptZauptInit`] (4) | accelerometer tilt | ZUPT + ZAUPT: roll and pitch reset to zero |
//! | [`ThesisMethod::InsZuptAupt`] (5) | accelerometer tilt | ZUPT + AUPT: roll and pitch reset to the set-up tilt |
//! | [`ThesisMethod::KalmanZuptAupt`] (6) | accelerometer tilt | ZUPT (as a Kalman measurement) + AUPT |
//!
//! Interpretation choices (the thesis's figures are missing from the text):
//! - "Only the drifting angles" (7.2.3) are roll and pitch: yaw is never reset, because it is
//!   the heading that carries the path; resetting it would make every walk a straight line.
//! - With zero set-up angles (methods 1-3) the gravity the tilted sensor sees lands in the
//!   set-up offset, as in the thesis; that is why those methods suffer once the foot turns.
//! - Method 4 starts from the accelerometer tilt but ZAUPT still resets to zero, literally as
//!   7.2.4 describes it.
//! - While stationary the navigation-frame acceleration is taken as zero (ZUPT).
//! - Gaps in time longer than [`ThesisConfig::max_gap_s`] are not integrated across; velocity is
//!   reset after them and their length is reported by [`ThesisIns::gap_s`].
//! - Method 6 runs one 3-state filter per navigation axis, measured by the thresholded
//!   navigation-frame acceleration (1 sigma: the at-rest standard deviation) and, while
//!   stationary, by zero velocity (1 sigma 1 mm/s). The zero-velocity update also corrects the
//!   displacement through the covariance, which is why it beats plain integration; the result
//!   hardly depends on `S_w` (1e1-1e5 m^2/s^5 give the same distances on the simulator).
//!
//! What the reproduction shows (tests `thesis_sim_eval`, `thesis_datasets`): methods 3 and 5
//! are each self-consistent (zero angles with the tilt in the offset, or the measured tilt);
//! method 4 mixes them (starts from the measured tilt, resets to zero) and pays
//! `g sin(tilt)` of false acceleration in every swing, so it is only as good as the others on
//! a level module (as the thesis's apparently was); methods 1-3 assume a roughly level module
//! and fail on one mounted at 35 degrees.

use nalgebra::{Rotation3, Vector3};

use crate::nav::calib::SetupCalibration;
use crate::nav::output::{Method, NavEvent, NavSummary, StrideEvent, StrideRecord};
use crate::nav::tilt::{accel_roll_pitch_rad, ComplementaryFilter, TiltKalman, TiltKalmanConfig};
use crate::nav::wiener::{WienerAxis, WienerModel, DIS, VEL};
use crate::types::ImuSample;

/// Largest specific force accepted, m/s^2 (200 g; MEMS foot modules saturate far below).
const MAX_ACCEL_MPS2: f64 = 2000.0;
/// Largest angular rate accepted, rad/s (about 11,000 deg/s).
const MAX_GYRO_RAD_S: f64 = 200.0;

/// A sample no real module can produce is skipped rather than integrated into overflow.
fn plausible(s: &ImuSample) -> bool {
    s.accel_mps2.iter().all(|v| v.abs() <= MAX_ACCEL_MPS2)
        && s.gyro_rad_s.iter().all(|v| v.abs() <= MAX_GYRO_RAD_S)
}

/// One rung of the thesis's ladder (Table 15), numbered as in the thesis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ThesisMethod {
    /// Method 1: integration with zero-velocity updates (7.2.2).
    InsZupt,
    /// Method 2: + zero angular rate updates (7.2.3).
    InsZuptZaru,
    /// Method 3: ZUPT + zero angle updates of roll and pitch (7.2.3; 9.423% in Table 15).
    InsZuptZaupt,
    /// Method 4: method 3 started from the accelerometer tilt (7.2.4; 9.340%).
    InsZuptZauptInit,
    /// Method 5: ZUPT + angle updates to the set-up tilt (7.2.4; 9.235%).
    InsZuptAupt,
    /// Method 6: Kalman filter, white-noise jerk, ZUPT + AUPT (7.2.5; 9.192%).
    KalmanZuptAupt,
}

impl ThesisMethod {
    /// All six, in the thesis's order.
    pub const ALL: [ThesisMethod; 6] = [
        ThesisMethod::InsZupt,
        ThesisMethod::InsZuptZaru,
        ThesisMethod::InsZuptZaupt,
        ThesisMethod::InsZuptZauptInit,
        ThesisMethod::InsZuptAupt,
        ThesisMethod::KalmanZuptAupt,
    ];

    /// The thesis's number for the method (1-6).
    pub fn number(self) -> u8 {
        match self {
            ThesisMethod::InsZupt => 1,
            ThesisMethod::InsZuptZaru => 2,
            ThesisMethod::InsZuptZaupt => 3,
            ThesisMethod::InsZuptZauptInit => 4,
            ThesisMethod::InsZuptAupt => 5,
            ThesisMethod::KalmanZuptAupt => 6,
        }
    }

    /// The matching navigation [`Method`].
    pub fn method(self) -> Method {
        match self {
            ThesisMethod::InsZupt => Method::InsZupt,
            ThesisMethod::InsZuptZaru => Method::InsZuptZaru,
            ThesisMethod::InsZuptZaupt => Method::InsZuptZaupt,
            ThesisMethod::InsZuptZauptInit => Method::InsZuptZauptInit,
            ThesisMethod::InsZuptAupt => Method::InsZuptAupt,
            ThesisMethod::KalmanZuptAupt => Method::KalmanZuptAupt,
        }
    }

    /// The thesis method for a navigation [`Method`], if it is one of the ladder.
    pub fn from_method(m: Method) -> Option<Self> {
        ThesisMethod::ALL.into_iter().find(|t| t.method() == m)
    }

    /// The thesis's mean error on its 10 m walks (Table 15), percent of distance, if reported.
    /// Methods 1 and 2 diverged on 10 m and have no entry.
    pub fn thesis_error_pct(self) -> Option<f64> {
        match self {
            ThesisMethod::InsZupt | ThesisMethod::InsZuptZaru => None,
            ThesisMethod::InsZuptZaupt => Some(9.423),
            ThesisMethod::InsZuptZauptInit => Some(9.340),
            ThesisMethod::InsZuptAupt => Some(9.235),
            ThesisMethod::KalmanZuptAupt => Some(9.192),
        }
    }

    fn starts_from_accel_tilt(self) -> bool {
        matches!(
            self,
            ThesisMethod::InsZuptZauptInit
                | ThesisMethod::InsZuptAupt
                | ThesisMethod::KalmanZuptAupt
        )
    }
}

/// Continuous fusion of roll and pitch with the accelerometer angle (thesis 7.2.3, the
/// alternative the thesis tried before the angle resets; off in the ladder by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TiltFusion {
    /// Gyroscope only (the ladder as in Table 15).
    None,
    /// Complementary filter with this crossover time constant, s.
    Complementary {
        /// Crossover time constant, s.
        tau_s: f64,
    },
    /// The 2-state Kalman filter of eqs. 45-48.
    Kalman(TiltKalmanConfig),
}

/// Tuning of [`ThesisIns`]; the defaults follow the thesis where it gives numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisConfig {
    /// Acceleration threshold in multiples of the at-rest standard deviation (thesis: 3).
    pub accel_threshold_sigmas: f64,
    /// Lower bound of the acceleration threshold, m/s^2 (keeps a noise-free calibration usable).
    pub accel_threshold_min_mps2: f64,
    /// Method 6: the process model, by default the white-noise jerk model of eq. 37 with
    /// `S_w = 1e4 m^2/s^5` (a foot's acceleration changes by tens of m/s^2 within 0.1 s);
    /// the Wiener-sequence model of eqs. 38-39 is the alternative.
    pub kalman_model: WienerModel,
    /// Method 6: lower bound of the accelerometer measurement 1-sigma, m/s^2 (otherwise the
    /// calibration's at-rest standard deviation).
    pub accel_sigma_min_mps2: f64,
    /// Method 6: 1-sigma of the zero-velocity pseudo-measurement, m/s.
    pub zupt_sigma_mps: f64,
    /// Longest time step integrated, s; longer gaps are skipped and velocity reset.
    pub max_gap_s: f64,
    /// Optional continuous tilt fusion (off in the thesis's ladder).
    pub tilt_fusion: TiltFusion,
    /// A stance that starts less than this after the previous one ended is the same stance
    /// (a flicker of the stationary flag during heel or toe roll), not a new stride, s. The
    /// same debounce as the EKF's stride bookkeeping (`StanceParams::min_swing_s`).
    pub min_swing_s: f64,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        Self {
            accel_threshold_sigmas: 3.0,
            accel_threshold_min_mps2: 0.01,
            kalman_model: WienerModel::WhiteNoiseJerk { sw_m2_s5: 1.0e4 },
            accel_sigma_min_mps2: 0.02,
            zupt_sigma_mps: 0.001,
            max_gap_s: 0.25,
            tilt_fusion: TiltFusion::None,
            min_swing_s: 0.3,
        }
    }
}

/// The state of a fusion filter for roll and pitch.
#[derive(Clone, Debug)]
enum TiltState {
    None,
    Complementary([ComplementaryFilter; 2]),
    Kalman(Box<[TiltKalman; 2]>),
}

/// The previous sample, for the trapezoid rule.
#[derive(Clone, Copy, Debug)]
struct Prev {
    t_s: f64,
    rate: Vector3<f64>,
    acc_nav: Vector3<f64>,
}

/// One of the thesis's inertial navigation methods, fed sample by sample (sans-IO).
#[derive(Clone, Debug)]
pub struct ThesisIns {
    method: ThesisMethod,
    cfg: ThesisConfig,
    gyro_bias: Vector3<f64>,
    gyro_deadband: Vector3<f64>,
    gravity: f64,
    /// Set-up tilt from the accelerometer (roll, pitch), rad.
    setup_tilt: (f64, f64),
    /// Angles stationary updates reset roll and pitch to.
    reset_tilt: (f64, f64),
    offset_nav: Vector3<f64>,
    accel_threshold: f64,
    accel_sigma: f64,
    rot: Rotation3<f64>,
    vel: Vector3<f64>,
    pos: Vector3<f64>,
    kalman: Option<Box<[WienerAxis; 3]>>,
    tilt: TiltState,
    prev: Option<Prev>,
    was_stationary: bool,
    /// When the last stance ended, s (for the swing debounce).
    last_stance_end_s: Option<f64>,
    last_fix: Vector3<f64>,
    distance_m: f64,
    strides: u32,
    gap_s: f64,
    samples: u64,
    skipped: u64,
    first_t_s: Option<f64>,
    track: Vec<StrideRecord>,
}

impl ThesisIns {
    /// A method with the default tuning, starting at the origin, heading zero.
    pub fn new(method: ThesisMethod, calib: &SetupCalibration) -> Self {
        Self::with_config(method, calib, ThesisConfig::default())
    }

    /// A method with explicit tuning.
    pub fn with_config(method: ThesisMethod, calib: &SetupCalibration, cfg: ThesisConfig) -> Self {
        let finite3 = |v: [f64; 3]| Vector3::from(v.map(|x| if x.is_finite() { x } else { 0.0 }));
        let gyro_bias = finite3(calib.gyro_bias_rad_s);
        let gyro_deadband = finite3(calib.gyro_deadband_rad_s).map(f64::abs);
        let accel_mean = finite3(calib.accel_mean_mps2);
        let gravity = if calib.gravity_mps2.is_finite() && calib.gravity_mps2 > 1.0 {
            calib.gravity_mps2
        } else {
            accel_mean.norm().max(1.0)
        };
        // The set-up tilt is computed here from the mean at-rest reading (one convention for
        // the whole chain, eq. 12) rather than trusted from the calibration's fields.
        let setup_tilt =
            accel_roll_pitch_rad(accel_mean.into()).unwrap_or((calib.roll_rad, calib.pitch_rad));
        let setup_tilt = if setup_tilt.0.is_finite() && setup_tilt.1.is_finite() {
            setup_tilt
        } else {
            (0.0, 0.0)
        };
        let start_tilt = if method.starts_from_accel_tilt() {
            setup_tilt
        } else {
            (0.0, 0.0)
        };
        let reset_tilt = match method {
            ThesisMethod::InsZuptAupt | ThesisMethod::KalmanZuptAupt => setup_tilt,
            _ => (0.0, 0.0),
        };
        let rot = Rotation3::from_euler_angles(start_tilt.0, start_tilt.1, 0.0);
        // Offset measured at set-up: the navigation-frame residual of the still period.
        let offset_nav = rot * accel_mean - Vector3::new(0.0, 0.0, gravity);
        let accel_std = calib
            .accel_std_mps2
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0_f64, |a, b| a.max(b.abs()));
        let accel_threshold =
            (cfg.accel_threshold_sigmas * accel_std).max(cfg.accel_threshold_min_mps2);
        let accel_sigma = accel_std.max(cfg.accel_sigma_min_mps2);
        let kalman = (method == ThesisMethod::KalmanZuptAupt).then(|| {
            let m = cfg.kalman_model;
            Box::new([WienerAxis::new(m), WienerAxis::new(m), WienerAxis::new(m)])
        });
        let tilt = match cfg.tilt_fusion {
            TiltFusion::None => TiltState::None,
            TiltFusion::Complementary { tau_s } => {
                let mut f = [
                    ComplementaryFilter::new(tau_s),
                    ComplementaryFilter::new(tau_s),
                ];
                f[0].set_angle_rad(start_tilt.0);
                f[1].set_angle_rad(start_tilt.1);
                TiltState::Complementary(f)
            }
            TiltFusion::Kalman(k) => {
                let mut f = [TiltKalman::new(k), TiltKalman::new(k)];
                f[0].set_angle_rad(start_tilt.0, k.accel_angle_noise_rad);
                f[1].set_angle_rad(start_tilt.1, k.accel_angle_noise_rad);
                TiltState::Kalman(Box::new(f))
            }
        };
        tracing::debug!(
            method = method.number(),
            accel_threshold_mps2 = accel_threshold,
            "thesis INS initialised"
        );
        Self {
            method,
            cfg,
            gyro_bias,
            gyro_deadband,
            gravity,
            setup_tilt,
            reset_tilt,
            offset_nav,
            accel_threshold,
            accel_sigma,
            rot,
            vel: Vector3::zeros(),
            pos: Vector3::zeros(),
            kalman,
            tilt,
            prev: None,
            was_stationary: true,
            last_stance_end_s: None,
            last_fix: Vector3::zeros(),
            distance_m: 0.0,
            strides: 0,
            gap_s: 0.0,
            samples: 0,
            skipped: 0,
            first_t_s: None,
            track: Vec::new(),
        }
    }

    /// The method this instance runs.
    pub fn method(&self) -> ThesisMethod {
        self.method
    }

    /// Gyroscope preprocessing (6.2.2.2): minus R0, dead band to zero.
    fn rate(&self, gyro: [f64; 3]) -> Vector3<f64> {
        let mut w = Vector3::from(gyro) - self.gyro_bias;
        for i in 0..3 {
            if w[i].abs() < self.gyro_deadband[i] {
                w[i] = 0.0;
            }
        }
        w
    }

    /// Accelerations to the navigation frame, gravity and offset removed, thresholded.
    fn acc_nav(&self, f: [f64; 3]) -> Vector3<f64> {
        let mut a =
            self.rot * Vector3::from(f) - Vector3::new(0.0, 0.0, self.gravity) - self.offset_nav;
        for i in 0..3 {
            if a[i].abs() < self.accel_threshold {
                a[i] = 0.0;
            }
        }
        a
    }

    fn set_tilt(&mut self, roll: f64, pitch: f64) {
        let (_, _, yaw) = self.rot.euler_angles();
        self.rot = Rotation3::from_euler_angles(roll, pitch, yaw);
    }

    /// Continuous tilt fusion, if configured.
    fn fuse_tilt(&mut self, rate: &Vector3<f64>, f: [f64; 3], dt: f64) {
        let Some((acc_roll, acc_pitch)) = accel_roll_pitch_rad(f) else {
            return;
        };
        let (roll, pitch, _) = self.rot.euler_angles();
        // Euler angle rates from body rates (ZYX convention).
        let (p, q, r) = (rate[0], rate[1], rate[2]);
        let cp = pitch.cos();
        let tan_p = if cp.abs() > 1e-3 {
            pitch.sin() / cp
        } else {
            0.0
        };
        let roll_rate = p + (q * roll.sin() + r * roll.cos()) * tan_p;
        let pitch_rate = q * roll.cos() - r * roll.sin();
        let fused = match &mut self.tilt {
            TiltState::None => return,
            TiltState::Complementary(c) => (
                c[0].update(roll_rate, acc_roll, dt),
                c[1].update(pitch_rate, acc_pitch, dt),
            ),
            TiltState::Kalman(k) => (
                k[0].update(roll_rate, acc_roll, dt),
                k[1].update(pitch_rate, acc_pitch, dt),
            ),
        };
        if fused.0.is_finite() && fused.1.is_finite() {
            self.set_tilt(fused.0, fused.1);
        }
    }

    fn reset_fusion(&mut self, roll: f64, pitch: f64) {
        match &mut self.tilt {
            TiltState::None => {}
            TiltState::Complementary(c) => {
                c[0].set_angle_rad(roll);
                c[1].set_angle_rad(pitch);
            }
            TiltState::Kalman(k) => {
                let s = k[0].angle_sigma_rad();
                k[0].set_angle_rad(roll, s);
                k[1].set_angle_rad(pitch, s);
            }
        }
    }

    /// Feed one sample with the stance flag for it. The time step comes from successive
    /// `t_s`; the first sample only initialises. Non-finite or implausible samples (beyond
    /// 2000 m/s^2 or 200 rad/s) and samples that do not advance in time are skipped.
    pub fn push(&mut self, s: &ImuSample, stationary: bool) {
        if !s.is_finite() || !plausible(s) {
            self.skipped += 1;
            return;
        }
        let mut rate = self.rate(s.gyro_rad_s);
        let method = self.method;
        let zaru = method == ThesisMethod::InsZuptZaru;
        if stationary && zaru {
            rate = Vector3::zeros();
        }
        let Some(prev) = self.prev else {
            // First sample: initialise only.
            let acc = if stationary {
                Vector3::zeros()
            } else {
                self.acc_nav(s.accel_mps2)
            };
            self.prev = Some(Prev {
                t_s: s.t_s,
                rate,
                acc_nav: acc,
            });
            self.was_stationary = stationary;
            if !stationary {
                // Navigation starts at the end of the set-up still period: the foot just left
                // a stance.
                self.last_stance_end_s = Some(s.t_s);
            }
            self.samples += 1;
            self.first_t_s = Some(s.t_s);
            return;
        };
        let dt = s.t_s - prev.t_s;
        if dt <= 0.0 {
            self.skipped += 1;
            return;
        }
        self.samples += 1;
        if dt > self.cfg.max_gap_s {
            // Do not integrate across a gap: restart the trapezoid, velocity unknown -> zero.
            self.gap_s += dt;
            self.vel = Vector3::zeros();
            if let Some(k) = self.kalman.as_deref_mut() {
                for ax in k.iter_mut() {
                    ax.zero_velocity(self.cfg.zupt_sigma_mps);
                }
            }
            tracing::debug!(dt_s = dt, "thesis INS: gap not integrated");
            self.prev = Some(Prev {
                t_s: s.t_s,
                rate,
                acc_nav: Vector3::zeros(),
            });
            self.after_sample(s.t_s, stationary);
            return;
        }

        // Attitude: trapezoid rule on the body rate, R <- R exp([w dt]x).
        let w = 0.5 * (prev.rate + rate) * dt;
        self.rot *= Rotation3::new(w);
        self.fuse_tilt(&rate, s.accel_mps2, dt);

        // Angle updates while stationary.
        if stationary {
            match method {
                ThesisMethod::InsZuptZaupt
                | ThesisMethod::InsZuptZauptInit
                | ThesisMethod::InsZuptAupt
                | ThesisMethod::KalmanZuptAupt => {
                    let (r, p) = self.reset_tilt;
                    self.set_tilt(r, p);
                    self.reset_fusion(r, p);
                }
                ThesisMethod::InsZupt | ThesisMethod::InsZuptZaru => {}
            }
        }

        let acc = if stationary {
            Vector3::zeros()
        } else {
            self.acc_nav(s.accel_mps2)
        };

        if let Some(k) = self.kalman.as_deref_mut() {
            for (i, ax) in k.iter_mut().enumerate() {
                ax.predict(dt);
                ax.measure_acceleration(acc[i], self.accel_sigma);
                if stationary {
                    ax.zero_velocity(self.cfg.zupt_sigma_mps);
                }
            }
            let st = [k[0].state(), k[1].state(), k[2].state()];
            self.pos = Vector3::new(st[0][DIS], st[1][DIS], st[2][DIS]);
            self.vel = Vector3::new(st[0][VEL], st[1][VEL], st[2][VEL]);
        } else {
            let v_new = if stationary {
                Vector3::zeros()
            } else {
                self.vel + 0.5 * (prev.acc_nav + acc) * dt
            };
            self.pos += 0.5 * (self.vel + v_new) * dt;
            self.vel = v_new;
        }
        self.prev = Some(Prev {
            t_s: s.t_s,
            rate,
            acc_nav: acc,
        });
        self.after_sample(s.t_s, stationary);
    }

    /// [`ThesisIns::push`], and the events it caused appended to `out`: `StanceStart` /
    /// `StanceEnd` on changes of the flag, and at each stance onset after motion one `Stride`
    /// event (with the running distance and two body steps per stride).
    pub fn push_events(&mut self, s: &ImuSample, stationary: bool, out: &mut Vec<NavEvent>) {
        let (was, strides, accepted) = (self.was_stationary, self.strides, self.samples);
        self.push(s, stationary);
        if self.samples == accepted {
            return;
        }
        if stationary && !was {
            out.push(NavEvent::StanceStart { t_s: s.t_s });
        } else if !stationary && was {
            out.push(NavEvent::StanceEnd { t_s: s.t_s });
        }
        if self.strides > strides {
            out.push(NavEvent::Stride(self.stride_event(s.t_s)));
        }
    }

    /// The event for the stride just counted at `t_s`.
    pub(crate) fn stride_event(&self, t_s: f64) -> StrideEvent {
        StrideEvent {
            t_s,
            strides: self.strides,
            steps: self.strides.saturating_mul(2),
            distance_m: self.distance_m,
            record: self.track.last().copied(),
        }
    }

    /// Stance bookkeeping: a stride ends when the foot comes to rest after a swing of at
    /// least `min_swing_s`.
    fn after_sample(&mut self, t_s: f64, stationary: bool) {
        if !stationary && self.was_stationary {
            self.last_stance_end_s = Some(t_s);
        }
        let flicker = self
            .last_stance_end_s
            .is_some_and(|end| t_s - end < self.cfg.min_swing_s);
        if stationary && !self.was_stationary && !flicker {
            let d = self.pos - self.last_fix;
            self.distance_m += d.x.hypot(d.y);
            self.last_fix = self.pos;
            self.strides += 1;
            let sigma = self.sigma_m();
            self.track.push(StrideRecord {
                t_s,
                position_m: self.pos.into(),
                heading_rad: self.heading_rad(),
                sigma_m: sigma,
            });
        }
        self.was_stationary = stationary;
    }

    fn sigma_m(&self) -> [f64; 3] {
        match self.kalman.as_deref() {
            Some(k) => [0, 1, 2].map(|i| k[i].covariance()[(DIS, DIS)].max(0.0).sqrt()),
            // The integration methods carry no uncertainty: reported as 0 (not estimated).
            None => [0.0; 3],
        }
    }

    /// Position from the start, m: navigation frame x along the sensor's initial horizontal
    /// heading, z up.
    pub fn position_m(&self) -> [f64; 3] {
        self.pos.into()
    }

    /// Velocity, m/s, navigation frame.
    pub fn velocity_mps(&self) -> [f64; 3] {
        self.vel.into()
    }

    /// Heading (yaw of the sensor x axis), rad, counter-clockwise from the initial heading.
    pub fn heading_rad(&self) -> f64 {
        self.rot.euler_angles().2
    }

    /// Roll, pitch, yaw of the sensor, rad (`R = Rz(yaw) Ry(pitch) Rx(roll)`, eq. 12).
    pub fn attitude_rad(&self) -> [f64; 3] {
        let (r, p, y) = self.rot.euler_angles();
        [r, p, y]
    }

    /// The set-up tilt measured by the accelerometer (roll, pitch), rad.
    pub fn setup_tilt_rad(&self) -> (f64, f64) {
        self.setup_tilt
    }

    /// The acceleration threshold in use, m/s^2.
    pub fn accel_threshold_mps2(&self) -> f64 {
        self.accel_threshold
    }

    /// Walked distance: the sum of horizontal displacements between successive stance
    /// onsets, plus the current leg if the foot is moving, m.
    pub fn distance_m(&self) -> f64 {
        if self.was_stationary {
            self.distance_m
        } else {
            let d = self.pos - self.last_fix;
            self.distance_m + d.x.hypot(d.y)
        }
    }

    /// Stance onsets seen after motion (strides of the instrumented foot).
    pub fn strides(&self) -> u32 {
        self.strides
    }

    /// One record per stance onset.
    pub fn track(&self) -> &[StrideRecord] {
        &self.track
    }

    /// Time not integrated across because of gaps, s.
    pub fn gap_s(&self) -> f64 {
        self.gap_s
    }

    /// The trip so far as a summary (distance as [`ThesisIns::distance_m`], body steps two
    /// per stride).
    pub fn summary(&self) -> NavSummary {
        let duration_s = match (self.first_t_s, self.prev) {
            (Some(a), Some(p)) => p.t_s - a,
            _ => 0.0,
        };
        NavSummary {
            method: self.method.method(),
            distance_m: self.distance_m(),
            strides: self.strides,
            steps: self.strides.saturating_mul(2),
            duration_s,
            final_position_m: self.position_m(),
            gap_s: self.gap_s,
            skipped_samples: u32::try_from(self.skipped).unwrap_or(u32::MAX),
            track: self.track.clone(),
        }
    }

    /// Samples accepted / skipped (non-finite or not advancing in time).
    pub fn sample_counts(&self) -> (u64, u64) {
        (self.samples, self.skipped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calib_level() -> SetupCalibration {
        SetupCalibration {
            gyro_bias_rad_s: [0.0; 3],
            gyro_deadband_rad_s: [0.0; 3],
            accel_mean_mps2: [0.0, 0.0, 9.81],
            accel_std_mps2: [0.0; 3],
            gravity_mps2: 9.81,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            samples: 100,
            still_from_s: 0.0,
            still_to_s: 1.0,
        }
    }

    #[test]
    fn constant_yaw_rate_gives_heading() {
        let c = calib_level();
        let mut ins = ThesisIns::new(ThesisMethod::InsZupt, &c);
        // 0.5 rad/s about z for 2 s at 100 Hz -> 1 rad.
        for k in 0..=200 {
            let s = ImuSample::new(k as f64 * 0.01, [0.0, 0.0, 9.81], [0.0, 0.0, 0.5]);
            ins.push(&s, false);
        }
        assert!(
            (ins.heading_rad() - 1.0).abs() < 1e-9,
            "{}",
            ins.heading_rad()
        );
        assert!(ins.position_m().iter().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn zaru_blocks_rotation_when_stationary() {
        let c = calib_level();
        let mut ins = ThesisIns::new(ThesisMethod::InsZuptZaru, &c);
        for k in 0..=100 {
            let s = ImuSample::new(k as f64 * 0.01, [0.0, 0.0, 9.81], [0.0, 0.0, 0.5]);
            ins.push(&s, true);
        }
        assert!(ins.heading_rad().abs() < 1e-12);
    }

    #[test]
    fn garbage_is_skipped() {
        let c = calib_level();
        let mut ins = ThesisIns::new(ThesisMethod::KalmanZuptAupt, &c);
        ins.push(&ImuSample::new(0.0, [0.0, 0.0, 9.81], [0.0; 3]), true);
        ins.push(&ImuSample::new(f64::NAN, [0.0, 0.0, 9.81], [0.0; 3]), true);
        ins.push(&ImuSample::new(-1.0, [0.0, 0.0, 9.81], [0.0; 3]), true);
        ins.push(
            &ImuSample::new(0.01, [1e300, -1e300, 9.81], [1e300; 3]),
            false,
        );
        ins.push(&ImuSample::new(10.0, [0.0, 0.0, 9.81], [0.0; 3]), true);
        assert_eq!(ins.sample_counts(), (2, 3));
        assert!(ins.gap_s() > 9.0);
    }
}
