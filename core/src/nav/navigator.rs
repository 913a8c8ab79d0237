//! The streaming navigation engine: `Navigator::push(sample) -> events`. A batch replay
//! ([`navigate`]) is the same code path.
//!
//! Sample handling (documented contract):
//! - A sample with a NaN or infinite number is **skipped and counted**
//!   ([`NavSummary::skipped_samples`]); it never reaches the filter.
//! - A sample whose time does not advance (repeated timestamp) or goes backwards is skipped and
//!   counted the same way.
//! - A time step larger than `gap_factor` nominal periods (and at least `gap_min_s`) is a gap:
//!   nothing is integrated across it, the state is held, the gap is added to
//!   [`NavSummary::gap_s`], and navigation resumes at the next stance phase: velocity reset,
//!   attitude re-levelled from the accelerometer (heading kept), position and yaw uncertainty
//!   grown for the time not observed. Shorter holes (lost frames) are integrated across.
//!
//! Output frame: ENU from the start, the origin at the foot's position during the initial still
//! period, and the horizontal axes rotated so that the first stride's horizontal displacement
//! points along +east (the mounting yaw is unknown, so this defines "initial heading").

use super::activity;
use super::calib::{SetupCalibration, StillCalibrator};
use super::config::NavConfig;
use super::ekf::{attitude_from_gravity, wrap_pi, Ekf, POS};
use super::error::NavError;
use super::output::{Activity, Method, NavEvent, NavSummary, StrideEvent, StrideRecord};
use super::smoother::SmootherLog;
use super::stance::StanceDetector;
use super::steps::{StepDetectorConfig, StepLengthModel, StepNav};
use super::thesis::{ThesisConfig, ThesisIns, ThesisMethod};
use crate::types::ImuSample;
use nalgebra::{Matrix3, Vector3};

/// A stance position in the navigation frame (rotated on output).
#[derive(Clone, Copy, Debug)]
struct TrackPoint {
    /// When the stance ended, s.
    t_s: f64,
    /// Position, m.
    pos_m: Vector3<f64>,
    /// Filter yaw, rad.
    yaw_rad: f64,
    /// Position covariance, m^2.
    pos_cov_m2: Matrix3<f64>,
    /// Index of the smoother log entry it was taken at (`ekf-smoothed`).
    log_idx: Option<usize>,
}

/// Where the foot is in its stride, as the debounced stance detector sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// The foot moves.
    Swing,
    /// At rest since `since_t_s`, not yet for `min_stance_s`.
    Resting {
        /// Start of the rest, s.
        since_t_s: f64,
    },
    /// A stance phase since `since_t_s`. `new_stride`: it ends a stride (false for the stance
    /// that continues the set-up still period and for a stance merged with the previous one
    /// after too short a swing).
    Stance {
        /// Start of the stance, s.
        since_t_s: f64,
        /// Its end closes a new stride.
        new_stride: bool,
    },
}

impl Phase {
    fn since_t_s(self) -> Option<f64> {
        match self {
            Phase::Swing => None,
            Phase::Resting { since_t_s } | Phase::Stance { since_t_s, .. } => Some(since_t_s),
        }
    }
}

/// What integrates the samples, chosen by the method.
#[derive(Clone, Debug)]
enum Engine {
    /// The error-state Kalman filter (`ekf`, `ekf-smoothed`).
    Ekf,
    /// One of the thesis's INS methods 1-6, driven by our stance flag once calibrated.
    Thesis(Option<ThesisIns>),
    /// Step counting with a step-length model (no calibration, no stance detector).
    Steps(StepNav),
}

/// The trip so far: the stance positions, the stride count and the running distance.
#[derive(Clone, Debug, Default)]
struct Trip {
    /// Stance positions in the navigation frame (the first is the start).
    track: Vec<TrackPoint>,
    /// Strides counted.
    strides: u32,
    /// Running distance, m.
    distance_m: f64,
}

/// A stride shorter than this (horizontally) gives no heading reference to HDR, m.
const HDR_MIN_STRIDE_M: f64 = 0.2;
/// The nominal sample period is followed only by steps shorter than this many periods.
const PERIOD_TRACK_MAX_PERIODS: f64 = 3.0;
/// Gain of the running estimate of the sample period.
const PERIOD_TRACK_GAIN: f64 = 0.01;
/// Sample period assumed when the still period could not measure one, s.
const FALLBACK_PERIOD_S: f64 = 0.01;
/// Later still periods must last this many times the set-up's to recalibrate.
const RECAL_STILL_FACTOR: f64 = 2.0;

/// The running filter and detector once calibrated.
#[derive(Clone, Debug)]
struct Running {
    ekf: Ekf,
    det: StanceDetector,
    calib: SetupCalibration,
    nominal_dt: f64,
    last_t: f64,
    /// After a gap, integration is paused until the next stance: the time of the last sample
    /// integrated before it, s.
    gap_since_t_s: Option<f64>,
    /// The debounced stance phase.
    phase: Phase,
    last_stance_end_t: f64,
    /// Position of the last stance phase (navigation frame), m.
    last_stance_pos: Vector3<f64>,
    /// Position once the current stance has lasted `stand_after_s` (a stand), m.
    stand_pos: Option<Vector3<f64>>,
    /// Rotation of the output frame about up, rad (set at the first stride).
    frame_rot: Option<f64>,
    /// Yaw of the filter at the first stride, rad.
    yaw0: f64,
    /// Direction of the previous stride in the navigation frame (HDR reference), rad.
    prev_stride_dir: Option<f64>,
    next_position_t: f64,
    recal: StillCalibrator,
    /// Forward log for the smoother (`ekf-smoothed`).
    log: Option<SmootherLog>,
    /// Net height climbed on stairs so far (live events), m.
    stairs_m: f64,
    /// Where forward is relative to the heading (live events).
    forward: activity::ForwardEstimate,
}

/// The streaming navigator.
#[derive(Clone, Debug)]
pub struct Navigator {
    cfg: NavConfig,
    calibrator: StillCalibrator,
    run: Option<Running>,
    first_t: Option<f64>,
    last_seen_t: Option<f64>,
    samples_seen: usize,
    skipped: u32,
    gap_s: f64,
    trip: Trip,
    /// Samples the stance detector has decided (reused buffer).
    decided: Vec<(ImuSample, bool)>,
    engine: Engine,
    /// Recent accelerometer readings `(t_s, accel)` for `filter.accel_delay_s`.
    accel_history: std::collections::VecDeque<(f64, [f64; 3])>,
    /// The gyroscope's bandwidth restoration (with a known part low-pass).
    restore: Option<super::restore::GyroRestore>,
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl Navigator {
    /// A navigator with the given configuration.
    pub fn new(cfg: NavConfig) -> Result<Navigator, NavError> {
        cfg.validate()?;
        let steps = |m| {
            Engine::Steps(
                StepNav::new(m, StepDetectorConfig::default()).with_window_s(cfg.step.window_s),
            )
        };
        let engine = match cfg.method {
            Method::StepsZhao => steps(StepLengthModel::Zhao {
                height_m: cfg.height_m,
            }),
            Method::StepsThesis => steps(StepLengthModel::Thesis {
                height_m: cfg.height_m,
            }),
            Method::StepsCalibrated => steps(StepLengthModel::Calibrated {
                a_m: cfg.step.calibrated_a_m,
                b_m_s: cfg.step.calibrated_b_m_s,
            }),
            Method::Ekf | Method::EkfSmoothed => Engine::Ekf,
            Method::InsZupt
            | Method::InsZuptZaru
            | Method::InsZuptZaupt
            | Method::InsZuptZauptInit
            | Method::InsZuptAupt
            | Method::KalmanZuptAupt => Engine::Thesis(None),
        };

        let calibrator = StillCalibrator::new(
            cfg.calib.min_still_s,
            cfg.calib.gyro_dev_rad_s,
            cfg.calib.accel_dev_mps2,
        );
        let f = &cfg.filter;
        let restore = f.restored_gyro_hz().map(|to| {
            super::restore::GyroRestore::new(f.gyro_lowpass_hz, to, f.gyro_lowpass_rate_hz)
        });
        Ok(Navigator {
            cfg,
            calibrator,
            run: None,
            first_t: None,
            last_seen_t: None,
            samples_seen: 0,
            skipped: 0,
            gap_s: 0.0,
            trip: Trip::default(),
            decided: Vec::with_capacity(4),
            accel_history: std::collections::VecDeque::new(),
            restore,
            engine,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NavConfig {
        &self.cfg
    }

    /// The filter's nominal state (navigation frame, before the output rotation), once
    /// calibrated. For diagnostics.
    pub fn filter_state(&self) -> Option<&super::ekf::NominalState> {
        self.run.as_ref().map(|r| &r.ekf.x)
    }

    /// Time of the last sample the filter integrated, s, once calibrated (the stance detector
    /// looks ahead, so this lags the last sample pushed). For diagnostics, with
    /// [`Navigator::filter_state`].
    pub fn filter_t_s(&self) -> Option<f64> {
        self.run.as_ref().map(|r| r.last_t)
    }

    /// The set-up calibration, once measured.
    pub fn calibration(&self) -> Option<&SetupCalibration> {
        self.run.as_ref().map(|r| &r.calib)
    }

    fn start(&mut self, calib: SetupCalibration, out: &mut Vec<NavEvent>) {
        let att = attitude_from_gravity(calib.roll_rad, calib.pitch_rad);
        let g_known = self.cfg.filter.known_gravity_mps2;
        let still = Vector3::from(calib.accel_mean_mps2);
        let still_norm = still.norm();
        let use_known = g_known > 0.0 && still_norm.is_finite() && still_norm > 0.0;
        let gravity = if use_known {
            g_known
        } else {
            calib.gravity_mps2
        };
        let mut ekf = Ekf::new(
            &self.cfg.filter,
            att,
            Vector3::from(calib.gyro_bias_rad_s),
            gravity,
        );
        tracing::debug!(
            still_norm_mps2 = still_norm,
            gravity_mps2 = gravity,
            roll_rad = calib.roll_rad,
            pitch_rad = calib.pitch_rad,
            "set-up calibration"
        );
        if use_known {
            ekf.x.accel_bias_mps2 = still * ((still_norm - g_known) / still_norm);
        }
        if self.cfg.filter.still_bias_coupling {
            ekf.couple_accel_bias_to_still(still);
        }
        // ZARU only while the gyro reads no more than its own noise at rest (the still
        // period's spread): a foot that still turns slowly on the ground is not bias.
        let sd = calib.gyro_deadband_rad_s.map(|d| d / 3.0);
        let sd_norm = (sd[0] * sd[0] + sd[1] * sd[1] + sd[2] * sd[2]).sqrt();
        ekf.set_zaru_gate(
            (self.cfg.filter.zaru_gate_sigmas * sd_norm).max(self.cfg.filter.zaru_gate_min_rad_s),
        );

        let det = StanceDetector::new(self.cfg.stance, &self.cfg.stance_params, &calib);
        let nominal_dt = if calib.period_s() > 0.0 {
            calib.period_s()
        } else {
            FALLBACK_PERIOD_S
        };
        if let (Engine::Thesis(ins), Some(m)) =
            (&mut self.engine, ThesisMethod::from_method(self.cfg.method))
        {
            let thesis_cfg = ThesisConfig {
                min_swing_s: self.cfg.stance_params.min_swing_s,
                ..ThesisConfig::default()
            };
            *ins = Some(ThesisIns::with_config(m, &calib, thesis_cfg));
        }
        out.push(NavEvent::Calibrated(calib.clone()));
        self.trip.track.push(TrackPoint {
            t_s: calib.still_to_s,
            pos_m: Vector3::zeros(),
            yaw_rad: 0.0,
            pos_cov_m2: Matrix3::zeros(),
            log_idx: None,
        });
        self.run = Some(Running {
            ekf,
            det,
            last_t: calib.still_to_s,
            nominal_dt,
            gap_since_t_s: None,
            // The stance that continues the still period closes no stride.
            phase: Phase::Stance {
                since_t_s: calib.still_from_s,
                new_stride: false,
            },
            last_stance_end_t: calib.still_to_s,
            last_stance_pos: Vector3::zeros(),
            stand_pos: None,
            frame_rot: None,
            yaw0: 0.0,
            prev_stride_dir: None,
            next_position_t: calib.still_to_s,
            recal: StillCalibrator::new(
                self.cfg.calib.min_still_s * RECAL_STILL_FACTOR,
                self.cfg.calib.gyro_dev_rad_s,
                self.cfg.calib.accel_dev_mps2,
            ),
            log: (self.cfg.method == Method::EkfSmoothed).then(SmootherLog::default),
            stairs_m: 0.0,
            forward: activity::ForwardEstimate::default(),
            calib,
        });
    }

    /// Feeds one sample; events are appended to `out`.
    pub fn push(&mut self, s: &ImuSample, out: &mut Vec<NavEvent>) -> Result<(), NavError> {
        self.samples_seen += 1;
        if !s.is_finite() {
            self.skipped += 1;
            return Ok(());
        }
        if let Some(t) = self.last_seen_t {
            if s.t_s <= t {
                self.skipped += 1;
                return Ok(());
            }
        }
        self.last_seen_t = Some(s.t_s);
        if self.first_t.is_none() {
            self.first_t = Some(s.t_s);
        }
        let restored;
        let s = match self.restore.as_mut() {
            Some(r) => {
                restored = ImuSample {
                    gyro_rad_s: r.step(s.t_s, s.gyro_rad_s),
                    ..*s
                };
                &restored
            }
            None => s,
        };
        let aligned;
        let s = if self.cfg.filter.accel_delay_s > 0.0 {
            aligned = self.delay_accel(s);
            &aligned
        } else {
            s
        };
        if let Engine::Steps(st) = &mut self.engine {
            out.extend(st.push(s));
            return Ok(());
        }
        if self.run.is_none() {
            if let Some(c) = self.calibrator.push(s) {
                self.start(c, out);
                // This sample broke the still period: navigate it.
            } else {
                return Ok(());
            }
        }
        let mut decided = std::mem::take(&mut self.decided);
        if let Some(run) = self.run.as_mut() {
            run.det.push(s, &mut decided);
        }
        let mut result = Ok(());
        for (smp, still) in decided.drain(..) {
            if result.is_ok() {
                result = self.step(&smp, still, out);
            }
        }
        self.decided = decided;
        result
    }

    /// The sample with the accelerometer reading of `filter.accel_delay_s` earlier (linear
    /// interpolation between the readings around that time; the oldest one kept before the
    /// history reaches back that far).
    fn delay_accel(&mut self, s: &ImuSample) -> ImuSample {
        let h = &mut self.accel_history;
        h.push_back((s.t_s, s.accel_mps2));
        let target = s.t_s - self.cfg.filter.accel_delay_s;
        while h.len() >= 2 && h[1].0 <= target {
            h.pop_front();
        }
        let (t0, a0) = h[0];
        let accel = match h.get(1) {
            Some(&(t1, a1)) if t0 < target => {
                let w = (target - t0) / (t1 - t0);
                std::array::from_fn(|i| a0[i] + w * (a1[i] - a0[i]))
            }
            _ => a0,
        };
        ImuSample {
            accel_mps2: accel,
            ..*s
        }
    }

    fn step(
        &mut self,
        s: &ImuSample,
        still: bool,
        out: &mut Vec<NavEvent>,
    ) -> Result<(), NavError> {
        if let Engine::Thesis(Some(ins)) = &mut self.engine {
            let before = ins.strides();
            ins.push(s, still);
            if ins.strides() > before {
                out.push(NavEvent::Stride(ins.stride_event(s.t_s)));
            }
            return Ok(());
        }
        let cfg = &self.cfg;
        let Some(run) = self.run.as_mut() else {
            return Ok(());
        };
        let dt = s.t_s - run.last_t;
        run.last_t = s.t_s;
        let gap_limit = (cfg.filter.gap_factor * run.nominal_dt).max(cfg.filter.gap_min_s);
        if dt > gap_limit {
            self.gap_s += dt;
            run.gap_since_t_s.get_or_insert(s.t_s - dt);
        } else if dt < PERIOD_TRACK_MAX_PERIODS * run.nominal_dt {
            run.nominal_dt += (dt - run.nominal_dt) * PERIOD_TRACK_GAIN;
        }
        // Later still periods re-estimate the calibration.
        if let Some(c) = run.recal.push(s) {
            run.det.recalibrate(&c);
            out.push(NavEvent::Calibrated(c));
        }
        if let Some(gap_since_t_s) = run.gap_since_t_s {
            if !still {
                return Ok(());
            }
            run.gap_since_t_s = None;
            // Nothing was observed since the last integrated sample (the gap and the swing
            // samples after it): the attitude held may be a foot's in mid-swing, so re-level
            // from the accelerometer at rest (heading kept), and grow the uncertainty of what
            // the foot may have done meanwhile.
            let unobserved_s = (s.t_s - gap_since_t_s).max(0.0);
            let f = &cfg.filter;
            run.ekf.reset_velocity(f.zupt_sigma_m_s);
            run.ekf
                .relevel(&Vector3::from(s.accel_mps2), f.gap_tilt_sigma_rad);
            run.ekf.inflate_unobserved(
                f.gap_pos_sigma_m_s * unobserved_s,
                f.gap_up_sigma_m_s * unobserved_s,
                f.gap_yaw_sigma_rad_s * unobserved_s,
            );
            if let Some(log) = run.log.as_mut() {
                log.mark_break();
            }
        } else {
            let a = Vector3::from(s.accel_mps2);
            let mut g = Vector3::from(s.gyro_rad_s);
            if cfg.calib.deadband {
                // Thesis dead band: readings within 3 sigma of R0 read as "no rotation".
                for i in 0..3 {
                    if (g[i] - run.calib.gyro_bias_rad_s[i]).abs()
                        < run.calib.gyro_deadband_rad_s[i]
                    {
                        g[i] = run.ekf.x.gyro_bias_rad_s[i];
                    }
                }
            }
            let tr = run.ekf.propagate(&a, &g, dt.max(0.0));
            if let Some(log) = run.log.as_mut() {
                if log.is_full() {
                    return Err(NavError::SmootherCapacity {
                        max_samples: super::smoother::MAX_SMOOTHED_SAMPLES,
                    });
                }
                log.push_prior(&run.ekf.x, &run.ekf.p, tr);
            }
            if still {
                run.ekf.zupt(&g, s.t_s)?;
                run.ekf.zaru(&g, s.t_s)?;
                if let Some(log) = run.log.as_mut() {
                    log.set_posterior(&run.ekf.x, &run.ekf.p);
                }
            }
        }
        if !run.ekf.is_finite() {
            return Err(NavError::Numerical {
                stage: "propagation",
                t_s: s.t_s,
            });
        }

        // Stance phase bookkeeping (debounce: min stance duration, min swing to count a stride).
        let sp = &cfg.stance_params;
        if still {
            if run.phase == Phase::Swing {
                run.phase = Phase::Resting { since_t_s: s.t_s };
                run.stand_pos = None;
            }
            if run.stand_pos.is_none()
                && run
                    .phase
                    .since_t_s()
                    .is_some_and(|t0| s.t_s - t0 >= sp.stand_after_s)
            {
                run.stand_pos = Some(run.ekf.x.pos_m);
            }
            if let Phase::Resting { since_t_s } = run.phase {
                if s.t_s - since_t_s >= sp.min_stance_s {
                    let merged = since_t_s - run.last_stance_end_t < sp.min_swing_s;
                    run.phase = Phase::Stance {
                        since_t_s,
                        new_stride: !merged,
                    };
                    if !merged {
                        out.push(NavEvent::StanceStart { t_s: since_t_s });
                    }
                }
            }
        } else if run.phase != Phase::Swing {
            Self::end_stance(cfg, run, &mut self.trip, s.t_s, out)?;
        }
        if let Some(rot) = run.frame_rot {
            if s.t_s >= run.next_position_t {
                run.next_position_t = s.t_s + cfg.position_every_s;
                let r = rot_z(rot);
                let p = r * run.ekf.x.pos_m;
                let cov = r * run.ekf.p.fixed_view::<3, 3>(POS, POS) * r.transpose();
                out.push(NavEvent::Position {
                    t_s: s.t_s,
                    position_m: [p.x, p.y, p.z],
                    sigma_m: [
                        cov[(0, 0)].max(0.0).sqrt(),
                        cov[(1, 1)].max(0.0).sqrt(),
                        cov[(2, 2)].max(0.0).sqrt(),
                    ],
                    distance_m: self.trip.distance_m,
                });
            }
        }
        Ok(())
    }

    /// Closes the current stance phase at `t_s`: a stride if it is a new one.
    fn end_stance(
        cfg: &NavConfig,
        run: &mut Running,
        trip: &mut Trip,
        t_s: f64,
        out: &mut Vec<NavEvent>,
    ) -> Result<(), NavError> {
        let Phase::Stance { new_stride, .. } = std::mem::replace(&mut run.phase, Phase::Swing)
        else {
            // A rest too short to count.
            return Ok(());
        };
        run.last_stance_end_t = t_s;
        let pos = run.ekf.x.pos_m;
        if new_stride {
            out.push(NavEvent::StanceEnd { t_s });
        }
        // A stand ends the stride where it began; what is corrected later in it is not
        // walked (and the next stride starts from the corrected position).
        let d = run.stand_pos.take().unwrap_or(pos) - run.last_stance_pos;
        let dh = d.x.hypot(d.y);
        let point = TrackPoint {
            t_s,
            pos_m: pos,
            yaw_rad: run.ekf.yaw_rad(),
            pos_cov_m2: run.ekf.p.fixed_view::<3, 3>(POS, POS).into_owned(),
            log_idx: run.log.as_ref().and_then(|l| l.len().checked_sub(1)),
        };
        if new_stride && !trip.track.is_empty() {
            trip.strides += 1;
            trip.distance_m += dh;
            let dir = d.y.atan2(d.x);
            if run.frame_rot.is_none() {
                run.frame_rot = Some(-dir);
                run.yaw0 = run.ekf.yaw_rad();
            }
            if cfg.filter.hdr {
                if let Some(prev) = run.prev_stride_dir {
                    let diff = wrap_pi(prev - dir);
                    if diff.abs() < cfg.filter.hdr_window_rad && dh > HDR_MIN_STRIDE_M {
                        let yaw_ref = run.ekf.yaw_rad() + diff;
                        run.ekf
                            .heading_update(yaw_ref, cfg.filter.hdr_sigma_rad, t_s)?;
                    }
                }
            }
            run.prev_stride_dir = Some(dir);
            // The heading update moved the yaw: record it after.
            trip.track.push(TrackPoint {
                yaw_rad: run.ekf.yaw_rad(),
                ..point
            });
            let mut stairs_m = run.stairs_m;
            let record = record(run, &trip.track, &mut stairs_m);
            run.stairs_m = stairs_m;
            out.push(NavEvent::Stride(StrideEvent {
                t_s,
                strides: trip.strides,
                steps: 2 * trip.strides,
                distance_m: trip.distance_m,
                record,
            }));
        } else if let Some(last) = trip.track.last_mut() {
            // The stance that continues the still period, or one merged with the previous
            // stance: the last stance position moves with it.
            trip.distance_m += dh;
            *last = point;
        }
        run.last_stance_pos = pos;
        Ok(())
    }

    /// Ends the trip and returns its summary.
    pub fn finish(mut self) -> Result<NavSummary, NavError> {
        if let Engine::Steps(st) = self.engine {
            let mut sm = st.finish();
            sm.skipped_samples = self.skipped;
            return Ok(sm);
        }
        if self.run.is_none() {
            match self.calibrator.current() {
                Some(c) => {
                    let mut sink = Vec::new();
                    self.start(c, &mut sink);
                }
                None => {
                    let dur = match (self.first_t, self.last_seen_t) {
                        (Some(a), Some(b)) => b - a,
                        _ => 0.0,
                    };
                    return Err(NavError::NoStillPeriod {
                        samples: self.samples_seen,
                        duration_s: dur,
                        needed_s: self.cfg.calib.min_still_s,
                    });
                }
            }
        }
        // The detector's look-ahead: decide and navigate what is still waiting.
        let mut decided = std::mem::take(&mut self.decided);
        if let Some(run) = self.run.as_mut() {
            run.det.flush(&mut decided);
        }
        let mut sink = Vec::new();
        for (smp, still) in decided.drain(..) {
            self.step(&smp, still, &mut sink)?;
        }
        if let Engine::Thesis(Some(ins)) = &self.engine {
            let mut sm = ins.summary();
            sm.skipped_samples += self.skipped;
            return Ok(sm);
        }
        // A trip that ends standing still closes its last stance phase.
        if let Some(run) = self.run.as_mut() {
            if run.phase != Phase::Swing {
                let t = run.last_t;
                let mut sink = Vec::new();
                Self::end_stance(&self.cfg, run, &mut self.trip, t, &mut sink)?;
            }
        }
        if let Some(run) = self.run.as_mut() {
            if let Some(log) = run.log.take() {
                self.apply_smoother(&log);
            }
        }
        let rot = self.run.as_ref().and_then(|r| r.frame_rot).unwrap_or(0.0);
        let yaw0 = self.run.as_ref().map_or(0.0, |r| r.yaw0);
        let r = rot_z(rot);
        let track: Vec<StrideRecord> = self
            .trip
            .track
            .iter()
            .map(|tp| to_record(tp, &r, yaw0))
            .collect();
        let final_position_m = self.run.as_ref().map_or([0.0; 3], |run| {
            let p = r * run.ekf.x.pos_m;
            [p.x, p.y, p.z]
        });
        let duration_s = match (self.first_t, self.last_seen_t) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let mut summary = NavSummary {
            method: self.cfg.method,
            distance_m: self.trip.distance_m,
            strides: self.trip.strides,
            steps: 2 * self.trip.strides,
            duration_s,
            final_position_m,
            gap_s: self.gap_s,
            skipped_samples: self.skipped,
            track,
            activity: Default::default(),
            stairs_height_m: 0.0,
            floor: 0,
        };
        summary.annotate_activity();
        Ok(summary)
    }
}

impl Navigator {
    /// Replaces the stance positions, distance, frame and final position with the smoothed ones.
    fn apply_smoother(&mut self, log: &SmootherLog) {
        let sm = log.smooth();
        if sm.is_empty() {
            return;
        }
        for tp in self.trip.track.iter_mut() {
            if let Some((x, p)) = tp.log_idx.and_then(|i| sm.get(i)) {
                tp.pos_m = x.pos_m;
                tp.yaw_rad = x.att.euler_angles().2;
                tp.pos_cov_m2 = p.fixed_view::<3, 3>(POS, POS).into_owned();
            }
        }
        self.trip.distance_m = self
            .trip
            .track
            .windows(2)
            .map(|w| {
                let d = w[1].pos_m - w[0].pos_m;
                d.x.hypot(d.y)
            })
            .sum();
        if let Some(run) = self.run.as_mut() {
            if let (Some(start), Some(first)) = (self.trip.track.first(), self.trip.track.get(1)) {
                let d = first.pos_m - start.pos_m;
                run.frame_rot = Some(-d.y.atan2(d.x));
                run.yaw0 = first.yaw_rad;
            }
            if let Some((x, _)) = sm.last() {
                run.ekf.x.pos_m = x.pos_m;
            }
        }
    }
}

fn to_record(tp: &TrackPoint, r: &Matrix3<f64>, yaw0: f64) -> StrideRecord {
    let q = r * tp.pos_m;
    let c = r * tp.pos_cov_m2 * r.transpose();
    StrideRecord {
        t_s: tp.t_s,
        position_m: [q.x, q.y, q.z],
        heading_rad: wrap_pi(tp.yaw_rad - yaw0),
        sigma_m: [
            c[(0, 0)].max(0.0).sqrt(),
            c[(1, 1)].max(0.0).sqrt(),
            c[(2, 2)].max(0.0).sqrt(),
        ],
        activity: Activity::default(),
        floor: 0,
    }
}

/// The output record of the last stride of `track`, with its activity and floor (`stairs_m`:
/// the net stair height before it, updated).
fn record(run: &mut Running, track: &[TrackPoint], stairs_m: &mut f64) -> Option<StrideRecord> {
    let r = rot_z(run.frame_rot?);
    let mut cur = to_record(track.last()?, &r, run.yaw0);
    if let Some(prev) = track.len().checked_sub(2).and_then(|i| track.get(i)) {
        let prev = to_record(prev, &r, run.yaw0);
        if let Some(o) = activity::stride_offset_rad(&prev, &cur) {
            run.forward.push(o);
        }
        cur.activity = activity::classify(&prev, &cur, run.forward.offset_rad());
        if cur.activity.is_stairs() {
            *stairs_m += cur.position_m[2] - prev.position_m[2];
        }
    }
    cur.floor = activity::floor_of(*stairs_m);
    Some(cur)
}

/// Navigates a whole recording: the same code path as streaming.
pub fn navigate(cfg: &NavConfig, samples: &[ImuSample]) -> Result<NavSummary, NavError> {
    let mut nav = Navigator::new(cfg.clone())?;
    let mut events = Vec::with_capacity(64);
    for s in samples {
        nav.push(s, &mut events)?;
        events.clear();
    }
    nav.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, a: f64) -> ImuSample {
        ImuSample {
            t_s,
            accel_mps2: [a, 0.0, 9.8],
            gyro_rad_s: [0.0; 3],
            fsr_heel: None,
            fsr_toe: None,
        }
    }

    #[test]
    fn the_accelerometer_delay_interpolates_between_past_readings() {
        let mut cfg = NavConfig::default();
        cfg.filter.accel_delay_s = 0.015;
        let Ok(mut nav) = Navigator::new(cfg) else {
            panic!("valid configuration");
        };
        // Before the history reaches back far enough: the oldest reading.
        assert_eq!(nav.delay_accel(&sample(0.0, 1.0)).accel_mps2[0], 1.0);
        assert_eq!(nav.delay_accel(&sample(0.01, 2.0)).accel_mps2[0], 1.0);
        // 15 ms before 0.02 s lies halfway between the readings at 0 and 0.01 s.
        let a = nav.delay_accel(&sample(0.02, 3.0));
        assert!((a.accel_mps2[0] - 1.5).abs() < 1e-12, "{:?}", a.accel_mps2);
        assert_eq!(a.t_s, 0.02);
        let b = nav.delay_accel(&sample(0.03, 4.0));
        assert!((b.accel_mps2[0] - 2.5).abs() < 1e-12);
        // Only what the delay needs is kept.
        assert!(nav.accel_history.len() <= 3);
    }
}
