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

use super::calib::{SetupCalibration, StillCalibrator};
use super::config::NavConfig;
use super::ekf::{attitude_from_gravity, wrap_pi, Ekf, POS};
use super::error::NavError;
use super::output::{Method, NavEvent, NavSummary, StrideEvent, StrideRecord};
use super::smoother::SmootherLog;
use super::stance::StanceDetector;
use super::steps::{StepDetectorConfig, StepLengthModel, StepNav};
use super::thesis::{ThesisConfig, ThesisIns, ThesisMethod};
use crate::types::ImuSample;
use nalgebra::{Matrix3, Vector3};

/// A stance position in the navigation frame: time, position, yaw, position covariance, and the
/// smoother log index of the step it was taken at.
type TrackPoint = (f64, Vector3<f64>, f64, Matrix3<f64>, Option<usize>);

/// The running filter and detector once calibrated.
#[derive(Clone, Debug)]
struct Running {
    ekf: Ekf,
    det: StanceDetector,
    calib: SetupCalibration,
    nominal_dt: f64,
    last_t: f64,
    /// After a gap: integration paused until the next stance.
    waiting: bool,
    /// Time of the last sample integrated before the current gap, s.
    gap_from_t: f64,
    /// Current (debounced) stance state.
    in_stance: bool,
    raw_stance: bool,
    raw_stance_from: f64,
    stance_qualified: bool,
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
    /// The stance phase that continues the initial still period has ended.
    initial_done: bool,
    recal: StillCalibrator,
    /// Forward log for the smoother (`ekf-smoothed`).
    log: Option<SmootherLog>,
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
    distance_m: f64,
    strides: u32,
    /// Track in the navigation frame (rotated on output).
    track_nav: Vec<TrackPoint>,
    /// Samples the stance detector has decided (reused buffer).
    decided: Vec<(ImuSample, bool)>,
    /// The thesis's INS (methods 1-6), driven by our stance flag, once calibrated.
    thesis: Option<ThesisIns>,
    /// The step-counting methods (no calibration needed).
    steps: Option<StepNav>,
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl Navigator {
    /// A navigator with the given configuration.
    pub fn new(cfg: NavConfig) -> Result<Navigator, NavError> {
        cfg.validate()?;
        let steps = match cfg.method {
            Method::StepsZhao => Some(StepLengthModel::Zhao {
                height_m: cfg.height_m,
            }),
            Method::StepsThesis => Some(StepLengthModel::Thesis {
                height_m: cfg.height_m,
            }),
            Method::StepsCalibrated => Some(StepLengthModel::Calibrated {
                a_m: cfg.step.calibrated_a_m,
                b_m_s: cfg.step.calibrated_b_m_s,
            }),
            _ => None,
        }
        .map(|m| StepNav::new(m, StepDetectorConfig::default()));

        let calibrator = StillCalibrator::new(
            cfg.calib.min_still_s,
            cfg.calib.gyro_dev_rad_s,
            cfg.calib.accel_dev_mps2,
        );
        Ok(Navigator {
            cfg,
            calibrator,
            run: None,
            first_t: None,
            last_seen_t: None,
            samples_seen: 0,
            skipped: 0,
            gap_s: 0.0,
            distance_m: 0.0,
            strides: 0,
            track_nav: Vec::new(),
            decided: Vec::with_capacity(4),
            thesis: None,
            steps,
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
            0.01
        };
        if let Some(m) = ThesisMethod::from_method(self.cfg.method) {
            let thesis_cfg = ThesisConfig {
                min_swing_s: self.cfg.stance_params.min_swing_s,
                ..ThesisConfig::default()
            };
            self.thesis = Some(ThesisIns::with_config(m, &calib, thesis_cfg));
        }
        out.push(NavEvent::Calibrated(calib.clone()));
        self.track_nav.push((
            calib.still_to_s,
            Vector3::zeros(),
            0.0,
            Matrix3::zeros(),
            None,
        ));
        self.run = Some(Running {
            ekf,
            det,
            last_t: calib.still_to_s,
            nominal_dt,
            waiting: false,
            gap_from_t: calib.still_to_s,
            in_stance: true,
            raw_stance: true,
            raw_stance_from: calib.still_from_s,
            stance_qualified: true,
            last_stance_end_t: calib.still_to_s,
            last_stance_pos: Vector3::zeros(),
            stand_pos: None,
            frame_rot: None,
            yaw0: 0.0,
            prev_stride_dir: None,
            next_position_t: calib.still_to_s,
            initial_done: false,
            recal: StillCalibrator::new(
                self.cfg.calib.min_still_s * 2.0,
                self.cfg.calib.gyro_dev_rad_s,
                self.cfg.calib.accel_dev_mps2,
            ),
            log: (self.cfg.method == Method::EkfSmoothed).then(SmootherLog::default),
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
        if let Some(st) = self.steps.as_mut() {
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

    fn step(
        &mut self,
        s: &ImuSample,
        still: bool,
        out: &mut Vec<NavEvent>,
    ) -> Result<(), NavError> {
        if let Some(ins) = self.thesis.as_mut() {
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
            if !run.waiting {
                run.gap_from_t = s.t_s - dt;
            }
            run.waiting = true;
        } else if dt < 3.0 * run.nominal_dt {
            run.nominal_dt += (dt - run.nominal_dt) * 0.01;
        }
        // Later still periods re-estimate the calibration.
        if let Some(c) = run.recal.push(s) {
            run.det.recalibrate(&c);
            out.push(NavEvent::Calibrated(c));
        }
        if run.waiting {
            if !still {
                return Ok(());
            }
            run.waiting = false;
            // Nothing was observed since the last integrated sample (the gap and the swing
            // samples after it): the attitude held may be a foot's in mid-swing, so re-level
            // from the accelerometer at rest (heading kept), and grow the uncertainty of what
            // the foot may have done meanwhile.
            let unobserved_s = (s.t_s - run.gap_from_t).max(0.0);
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
        if still && !run.raw_stance {
            run.raw_stance = true;
            run.raw_stance_from = s.t_s;
            run.stance_qualified = false;
            run.stand_pos = None;
        }
        if still
            && run.raw_stance
            && run.stand_pos.is_none()
            && s.t_s - run.raw_stance_from >= sp.stand_after_s
        {
            run.stand_pos = Some(run.ekf.x.pos_m);
        }
        if still
            && run.raw_stance
            && !run.stance_qualified
            && s.t_s - run.raw_stance_from >= sp.min_stance_s
        {
            run.stance_qualified = true;
            let merged = run.raw_stance_from - run.last_stance_end_t < sp.min_swing_s;
            if !merged {
                run.in_stance = true;
                out.push(NavEvent::StanceStart {
                    t_s: run.raw_stance_from,
                });
            }
        }
        if !still && run.raw_stance {
            Self::end_stance(
                cfg,
                run,
                s.t_s,
                &mut self.track_nav,
                &mut self.strides,
                &mut self.distance_m,
                out,
            )?;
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
                    distance_m: self.distance_m,
                });
            }
        }
        Ok(())
    }

    /// Closes the current stance phase at `t_s`: a stride if it is a new one.
    fn end_stance(
        cfg: &NavConfig,
        run: &mut Running,
        t_s: f64,
        track_nav: &mut Vec<TrackPoint>,
        strides: &mut u32,
        distance_m: &mut f64,
        out: &mut Vec<NavEvent>,
    ) -> Result<(), NavError> {
        run.raw_stance = false;
        if run.stance_qualified {
            run.last_stance_end_t = t_s;
            let pos = run.ekf.x.pos_m;
            // The stance that continues the calibration's still period is not a stride.
            let was_new = run.in_stance && run.initial_done;
            run.initial_done = true;
            if was_new {
                out.push(NavEvent::StanceEnd { t_s });
            }
            // A stand ends the stride where it began; what is corrected later in it is not
            // walked (and the next stride starts from the corrected position).
            let d = run.stand_pos.take().unwrap_or(pos) - run.last_stance_pos;
            let dh = (d.x * d.x + d.y * d.y).sqrt();
            let p_pos = run.ekf.p.fixed_view::<3, 3>(POS, POS).into_owned();
            if was_new && !track_nav.is_empty() {
                // A new stride.
                *strides += 1;
                *distance_m += dh;
                let dir = d.y.atan2(d.x);
                if run.frame_rot.is_none() {
                    run.frame_rot = Some(-dir);
                    run.yaw0 = run.ekf.yaw_rad();
                }
                if cfg.filter.hdr {
                    if let Some(prev) = run.prev_stride_dir {
                        let diff = wrap_pi(prev - dir);
                        if diff.abs() < cfg.filter.hdr_window_rad && dh > 0.2 {
                            let yaw_ref = run.ekf.yaw_rad() + diff;
                            run.ekf
                                .heading_update(yaw_ref, cfg.filter.hdr_sigma_rad, t_s)?;
                        }
                    }
                }
                run.prev_stride_dir = Some(dir);
                let idx = run.log.as_ref().and_then(|l| l.len().checked_sub(1));
                track_nav.push((t_s, pos, run.ekf.yaw_rad(), p_pos, idx));
                out.push(NavEvent::Stride(StrideEvent {
                    t_s,
                    strides: *strides,
                    steps: 2 * *strides,
                    distance_m: *distance_m,
                    record: record(run, track_nav.last()),
                }));
            } else if let Some(last) = track_nav.last_mut() {
                // A merged stance: the last stance position moves with it.
                *distance_m += dh;
                let idx = run.log.as_ref().and_then(|l| l.len().checked_sub(1));
                *last = (t_s, pos, run.ekf.yaw_rad(), p_pos, idx);
            }
            run.last_stance_pos = pos;
            run.in_stance = false;
        }
        Ok(())
    }

    /// Ends the trip and returns its summary.
    pub fn finish(mut self) -> Result<NavSummary, NavError> {
        if let Some(st) = self.steps.take() {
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
        if let Some(ins) = self.thesis.take() {
            let mut sm = ins.summary();
            sm.skipped_samples += self.skipped;
            return Ok(sm);
        }
        // A trip that ends standing still closes its last stance phase.
        if let Some(run) = self.run.as_mut() {
            if run.raw_stance {
                let t = run.last_t;
                let mut sink = Vec::new();
                Self::end_stance(
                    &self.cfg,
                    run,
                    t,
                    &mut self.track_nav,
                    &mut self.strides,
                    &mut self.distance_m,
                    &mut sink,
                )?;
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
            .track_nav
            .iter()
            .map(|(t, p, yaw, cov, _)| to_record(*t, p, *yaw, cov, &r, yaw0))
            .collect();
        let final_position_m = self.run.as_ref().map_or([0.0; 3], |run| {
            let p = r * run.ekf.x.pos_m;
            [p.x, p.y, p.z]
        });
        let duration_s = match (self.first_t, self.last_seen_t) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        Ok(NavSummary {
            method: self.cfg.method,
            distance_m: self.distance_m,
            strides: self.strides,
            steps: 2 * self.strides,
            duration_s,
            final_position_m,
            gap_s: self.gap_s,
            skipped_samples: self.skipped,
            track,
        })
    }
}

impl Navigator {
    /// Replaces the stance positions, distance, frame and final position with the smoothed ones.
    fn apply_smoother(&mut self, log: &SmootherLog) {
        let sm = log.smooth();
        if sm.is_empty() {
            return;
        }
        for tp in self.track_nav.iter_mut() {
            if let Some((x, p)) = tp.4.and_then(|i| sm.get(i)) {
                tp.1 = x.pos_m;
                tp.2 = x.att.euler_angles().2;
                tp.3 = p.fixed_view::<3, 3>(POS, POS).into_owned();
            }
        }
        let mut dist = 0.0;
        for w in self.track_nav.windows(2) {
            let d = w[1].1 - w[0].1;
            dist += d.x.hypot(d.y);
        }
        self.distance_m = dist;
        if let Some(run) = self.run.as_mut() {
            if let Some(first) = self.track_nav.get(1) {
                let d = first.1 - self.track_nav[0].1;
                run.frame_rot = Some(-d.y.atan2(d.x));
                run.yaw0 = first.2;
            }
            if let Some((x, _)) = sm.last() {
                run.ekf.x.pos_m = x.pos_m;
            }
        }
    }
}

fn to_record(
    t: f64,
    p: &Vector3<f64>,
    yaw: f64,
    cov: &Matrix3<f64>,
    r: &Matrix3<f64>,
    yaw0: f64,
) -> StrideRecord {
    let q = r * p;
    let c = r * cov * r.transpose();
    StrideRecord {
        t_s: t,
        position_m: [q.x, q.y, q.z],
        heading_rad: wrap_pi(yaw - yaw0),
        sigma_m: [
            c[(0, 0)].max(0.0).sqrt(),
            c[(1, 1)].max(0.0).sqrt(),
            c[(2, 2)].max(0.0).sqrt(),
        ],
    }
}

fn record(run: &Running, last: Option<&TrackPoint>) -> Option<StrideRecord> {
    let rot = run.frame_rot?;
    let (t, p, yaw, cov, _) = last?;
    Some(to_record(*t, p, *yaw, cov, &rot_z(rot), run.yaw0))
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
