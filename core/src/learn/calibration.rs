//! Calibration walks: the guided GPS walk as a sans-IO state machine, and the known-distance
//! walk without GPS.
//!
//! [`CalibrationWalk`] takes fixes and strides (time order) and hands out a
//! [`CalibrationProgress`] after each: the phase, metres walked with good GPS, the parameters'
//! sigmas and messages for the walker. Phases: `CheckingGps` (before walking: fix rate and
//! accuracy, says what is wrong) -> `Walking` -> `Converged` (scale sigma and drift sigma at
//! their targets, enough good-GPS metres, a straight stretch and turns both ways), or, at
//! [`CalibrationWalk::finish`], refused with a [`RefusalReason`].

use serde::{Deserialize, Serialize};

use super::error::LearnError;
use super::fusion::{Estimate, Fusion, FusionConfig, FusionResult, Priors, StepSample};
use super::gate::GateDecision;
use super::profile::CadenceBand;
use crate::nav::StrideRecord;
use crate::types::GpsFix;

/// When a calibration walk is good enough.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrationConfig {
    /// The filter's tuning.
    pub fusion: FusionConfig,
    /// Target 1-sigma of the distance scale (0.003 = 0.3 %): reaching it (with the other
    /// targets) is `Converged`, the walker may stop.
    pub target_scale_sigma: f64,
    /// A walk that ends without reaching the target is still accepted up to this scale sigma
    /// (the profile combines walks; each teaches with its own sigma).
    pub max_accept_scale_sigma: f64,
    /// Target 1-sigma of the heading drift rate, rad/s.
    pub target_drift_sigma_rad_s: f64,
    /// Good-GPS metres needed.
    pub min_gps_distance_m: f64,
    /// A straight stretch (heading change < 10 degrees) with good GPS at least this long, m.
    pub min_straight_m: f64,
    /// Turning with good GPS needed in each direction (left and right), degrees. The turn gain
    /// (the heading error per radian turned, the gyroscope's scale about the vertical) is seen
    /// only in turns, and told apart from the drift only when they go both ways. Needed for
    /// `Converged`; a walk without it is still accepted at its end (its turn gain then
    /// teaches with its own, large, sigma).
    pub min_turned_each_way_deg: f64,
    /// Most of the fixes that may be rejected, 0-1.
    pub max_rejected_fraction: f64,
    /// GPS check: worst median accuracy accepted, m.
    pub max_median_h_acc_m: f64,
    /// GPS check: lowest fix rate accepted, Hz.
    pub min_fix_rate_hz: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            fusion: FusionConfig::default(),
            target_scale_sigma: 0.003,
            max_accept_scale_sigma: 0.01,
            target_drift_sigma_rad_s: 1e-4,
            min_gps_distance_m: 200.0,
            min_straight_m: 40.0,
            min_turned_each_way_deg: 180.0,
            max_rejected_fraction: 0.4,
            max_median_h_acc_m: 10.0,
            min_fix_rate_hz: 0.5,
        }
    }
}

/// Where a calibration walk is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationPhase {
    /// Waiting for good GPS before walking.
    CheckingGps,
    /// Walking, learning.
    Walking,
    /// The parameters are known well enough: the walker may stop.
    Converged,
}

/// A message for the walker.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "message")]
pub enum CalibrationMessage {
    /// The GPS accuracy is poor: wait in the open, away from buildings and trees.
    GpsPoor {
        /// Median accuracy over the last 10 s, m.
        median_h_acc_m: f64,
    },
    /// Too few fixes arrive.
    GpsRateLow {
        /// Fixes per second over the last 10 s.
        rate_hz: f64,
    },
    /// GPS good: start walking.
    StartWalking,
    /// Keep walking.
    KeepWalking {
        /// Good-GPS metres still needed (at least).
        remaining_m: f64,
    },
    /// Enough metres, but the parameters are not known well enough yet: keep walking.
    Refining {
        /// Scale sigma now.
        scale_sigma: f64,
        /// Target.
        target: f64,
    },
    /// Walk a straight stretch (the distance scale needs one).
    WalkStraight {
        /// Needed, m.
        needed_m: f64,
    },
    /// Turn both ways (a loop to the left and one to the right, or a figure of eight): the
    /// turn gain needs turns in both directions.
    TurnBothWays {
        /// Turned to the left so far, degrees.
        left_deg: f64,
        /// Turned to the right so far, degrees.
        right_deg: f64,
        /// Needed each way, degrees.
        needed_deg: f64,
    },
    /// Many fixes are rejected.
    ManyRejected {
        /// Fraction rejected so far.
        fraction: f64,
    },
    /// Done: you can stop.
    Converged,
}

/// Progress of a calibration walk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationProgress {
    /// The phase.
    pub phase: CalibrationPhase,
    /// Time since the first input, s.
    pub elapsed_s: f64,
    /// Metres walked with good GPS.
    pub gps_distance_m: f64,
    /// 1-sigma of the distance scale now.
    pub scale_sigma: f64,
    /// 1-sigma of the heading drift rate now, rad/s.
    pub drift_sigma_rad_s: f64,
    /// 1-sigma of the turn gain now (heading error per radian turned).
    pub turn_gain_sigma: f64,
    /// Turning done with good GPS so far, degrees: `[left, right]`.
    pub turned_deg: [f64; 2],
    /// Fixes used / rejected so far.
    pub gps_used: u32,
    /// Fixes rejected so far.
    pub gps_rejected: u32,
    /// What to tell the walker now.
    pub messages: Vec<CalibrationMessage>,
}

/// Why a calibration walk does not count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum RefusalReason {
    /// No fix could be used.
    NoGps,
    /// Too few good-GPS metres.
    TooShort {
        /// Walked with good GPS, m.
        gps_distance_m: f64,
        /// Needed, m.
        needed_m: f64,
    },
    /// Too many fixes rejected.
    TooManyRejected {
        /// Fraction rejected.
        fraction: f64,
        /// Most allowed.
        max: f64,
    },
    /// No straight stretch long enough.
    NoStraightStretch {
        /// Longest, m.
        longest_m: f64,
        /// Needed, m.
        needed_m: f64,
    },
    /// The parameters did not get good enough.
    NotConverged {
        /// Scale sigma reached.
        scale_sigma: f64,
        /// Target.
        target: f64,
        /// Drift sigma reached, rad/s.
        drift_sigma_rad_s: f64,
        /// Target, rad/s.
        target_rad_s: f64,
    },
}

impl RefusalReason {
    /// A sentence for the user.
    pub fn describe(&self) -> String {
        match self {
            RefusalReason::NoGps => "no usable GPS fix".into(),
            RefusalReason::TooShort {
                gps_distance_m,
                needed_m,
            } => format!(
                "too short: {gps_distance_m:.0} m walked with good GPS, {needed_m:.0} m needed"
            ),
            RefusalReason::TooManyRejected { fraction, max } => format!(
                "too many GPS fixes rejected: {:.0} % (at most {:.0} %)",
                100.0 * fraction,
                100.0 * max
            ),
            RefusalReason::NoStraightStretch {
                longest_m,
                needed_m,
            } => format!(
                "no straight stretch: the longest is {longest_m:.0} m, {needed_m:.0} m needed"
            ),
            RefusalReason::NotConverged {
                scale_sigma,
                target,
                drift_sigma_rad_s,
                target_rad_s,
            } => format!(
                "not converged: scale sigma {:.2} % (target {:.2} %), drift sigma {:.1} deg/h (target {:.1} deg/h)",
                100.0 * scale_sigma,
                100.0 * target,
                drift_sigma_rad_s.to_degrees() * 3600.0,
                target_rad_s.to_degrees() * 3600.0
            ),
        }
    }
}

/// A finished calibration walk that counts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationResult {
    /// The fusion over the walk (estimate, counts, track).
    pub fusion: FusionResult,
    /// Time from the first input to convergence, s (`None`: accepted at the end without
    /// reaching the targets early).
    pub converged_after_s: Option<f64>,
    /// Duration, s.
    pub duration_s: f64,
}

/// How a calibration walk ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum CalibrationOutcome {
    /// It counts: teach the profile with `result.fusion`.
    Accepted(Box<CalibrationResult>),
    /// It does not.
    Refused {
        /// Why.
        reason: RefusalReason,
        /// The fusion over the walk anyway (for display).
        fusion: Box<FusionResult>,
    },
}

/// The guided calibration walk.
#[derive(Clone, Debug)]
pub struct CalibrationWalk {
    cfg: CalibrationConfig,
    fusion: Fusion,
    phase: CalibrationPhase,
    first_t_s: Option<f64>,
    last_t_s: f64,
    /// Recent fixes (time, accuracy) for the GPS check.
    recent: std::collections::VecDeque<(f64, f64)>,
    converged_after_s: Option<f64>,
}

impl CalibrationWalk {
    /// A calibration walk (the filter starts from [`Priors::default`]: a calibration measures
    /// the module, it does not lean on an old profile).
    pub fn new(cfg: CalibrationConfig) -> Result<Self, LearnError> {
        let fusion = Fusion::new(cfg.fusion.clone(), Priors::default())?;
        Ok(Self {
            cfg,
            fusion,
            phase: CalibrationPhase::CheckingGps,
            first_t_s: None,
            last_t_s: 0.0,
            recent: Default::default(),
            converged_after_s: None,
        })
    }

    fn note_time(&mut self, t: f64) {
        if t.is_finite() {
            self.first_t_s.get_or_insert(t);
            self.last_t_s = self.last_t_s.max(t);
        }
    }

    /// One fix.
    pub fn push_fix(&mut self, fix: &GpsFix) -> CalibrationProgress {
        self.note_time(fix.t_s);
        let d = self.fusion.push_fix(fix);
        if fix.t_s.is_finite() && fix.h_acc_m.is_finite() {
            let h = if matches!(d, GateDecision::Rejected { .. }) && fix.h_acc_m <= 0.0 {
                f64::INFINITY
            } else {
                fix.h_acc_m
            };
            self.recent.push_back((fix.t_s, h));
        }
        while self
            .recent
            .front()
            .is_some_and(|(t, _)| *t < self.last_t_s - 10.0)
        {
            self.recent.pop_front();
        }
        self.step()
    }

    /// One stride.
    pub fn push_stride(&mut self, s: &StrideRecord) -> CalibrationProgress {
        self.note_time(s.t_s);
        self.fusion.push_stride(s);
        self.step()
    }

    fn gps_check(&self) -> (f64, f64) {
        let window = (self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s)).clamp(1.0, 10.0);
        let rate = self.recent.len() as f64 / window;
        let mut acc: Vec<f64> = self.recent.iter().map(|r| r.1).collect();
        acc.sort_by(f64::total_cmp);
        let median = acc.get(acc.len() / 2).copied().unwrap_or(f64::INFINITY);
        (rate, median)
    }

    fn converged(&self) -> bool {
        let e = self.fusion.estimate();
        self.fusion.is_anchored()
            && e.scale.sigma <= self.cfg.target_scale_sigma
            && e.drift_rad_s.sigma <= self.cfg.target_drift_sigma_rad_s
            && self.fusion.gps_distance_m() >= self.cfg.min_gps_distance_m
            && self.fusion.longest_straight_gps_m() >= self.cfg.min_straight_m
            && self.turned_enough()
    }

    fn turned_deg(&self) -> [f64; 2] {
        self.fusion.turned_gps_rad().map(f64::to_degrees)
    }

    fn turned_enough(&self) -> bool {
        self.turned_deg()
            .iter()
            .all(|d| *d >= self.cfg.min_turned_each_way_deg)
    }

    fn step(&mut self) -> CalibrationProgress {
        let (rate, median) = self.gps_check();
        let gps_ok = rate >= self.cfg.min_fix_rate_hz && median <= self.cfg.max_median_h_acc_m;
        let mut messages = Vec::new();
        match self.phase {
            CalibrationPhase::CheckingGps => {
                if gps_ok {
                    self.phase = CalibrationPhase::Walking;
                    messages.push(CalibrationMessage::StartWalking);
                }
            }
            CalibrationPhase::Walking => {
                if self.converged() {
                    self.phase = CalibrationPhase::Converged;
                    self.converged_after_s =
                        Some(self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s));
                }
            }
            CalibrationPhase::Converged => {}
        }
        if !gps_ok {
            if rate < self.cfg.min_fix_rate_hz {
                messages.push(CalibrationMessage::GpsRateLow { rate_hz: rate });
            } else {
                messages.push(CalibrationMessage::GpsPoor {
                    median_h_acc_m: median,
                });
            }
        }
        let counts = self.fusion.counts();
        if self.phase == CalibrationPhase::Walking {
            let remaining = (self.cfg.min_gps_distance_m - self.fusion.gps_distance_m()).max(0.0);
            if remaining > 0.0 {
                messages.push(CalibrationMessage::KeepWalking {
                    remaining_m: remaining,
                });
            } else {
                messages.push(CalibrationMessage::Refining {
                    scale_sigma: self.fusion.estimate().scale.sigma,
                    target: self.cfg.target_scale_sigma,
                });
            }
            if self.fusion.longest_straight_gps_m() < self.cfg.min_straight_m
                && self.fusion.gps_distance_m() > 0.5 * self.cfg.min_gps_distance_m
            {
                messages.push(CalibrationMessage::WalkStraight {
                    needed_m: self.cfg.min_straight_m,
                });
            }
            if !self.turned_enough()
                && self.fusion.gps_distance_m() > 0.5 * self.cfg.min_gps_distance_m
            {
                let [left_deg, right_deg] = self.turned_deg();
                messages.push(CalibrationMessage::TurnBothWays {
                    left_deg,
                    right_deg,
                    needed_deg: self.cfg.min_turned_each_way_deg,
                });
            }
            if counts.seen >= 30 {
                let f = f64::from(counts.rejected()) / f64::from(counts.seen);
                if f > 0.5 * self.cfg.max_rejected_fraction {
                    messages.push(CalibrationMessage::ManyRejected { fraction: f });
                }
            }
        }
        if self.phase == CalibrationPhase::Converged {
            messages.push(CalibrationMessage::Converged);
        }
        let e = self.fusion.estimate();
        CalibrationProgress {
            phase: self.phase,
            elapsed_s: self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s),
            gps_distance_m: self.fusion.gps_distance_m(),
            scale_sigma: e.scale.sigma,
            drift_sigma_rad_s: e.drift_rad_s.sigma,
            turn_gain_sigma: e.turn_gain.sigma,
            turned_deg: self.turned_deg(),
            gps_used: counts.accepted,
            gps_rejected: counts.rejected(),
            messages,
        }
    }

    /// The progress now.
    pub fn progress(&mut self) -> CalibrationProgress {
        self.step()
    }

    /// Ends the walk: accepted when converged, or at the end when the GPS, distance and
    /// straight-stretch conditions hold and the scale sigma is within
    /// [`CalibrationConfig::max_accept_scale_sigma`]; else refused with the first reason that
    /// applies.
    pub fn finish(self) -> CalibrationOutcome {
        let converged = self.converged() || self.phase == CalibrationPhase::Converged;
        let cfg = self.cfg.clone();
        let duration_s = self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s);
        let converged_after_s = self.converged_after_s;
        let fusion = self.fusion.finish();
        let c = fusion.counts;
        let refuse = |reason| CalibrationOutcome::Refused {
            reason,
            fusion: Box::new(fusion.clone()),
        };
        if c.accepted == 0 || fusion.frame.is_none() {
            return refuse(RefusalReason::NoGps);
        }
        let frac = if c.seen > 0 {
            f64::from(c.rejected()) / f64::from(c.seen)
        } else {
            0.0
        };
        if frac > cfg.max_rejected_fraction {
            return refuse(RefusalReason::TooManyRejected {
                fraction: frac,
                max: cfg.max_rejected_fraction,
            });
        }
        if fusion.gps_distance_m < cfg.min_gps_distance_m {
            return refuse(RefusalReason::TooShort {
                gps_distance_m: fusion.gps_distance_m,
                needed_m: cfg.min_gps_distance_m,
            });
        }
        if fusion.longest_straight_gps_m < cfg.min_straight_m {
            return refuse(RefusalReason::NoStraightStretch {
                longest_m: fusion.longest_straight_gps_m,
                needed_m: cfg.min_straight_m,
            });
        }
        let acceptable = fusion.estimate.scale.sigma <= cfg.max_accept_scale_sigma
            && fusion.estimate.drift_rad_s.sigma <= cfg.target_drift_sigma_rad_s;
        if !converged && !acceptable {
            return refuse(RefusalReason::NotConverged {
                scale_sigma: fusion.estimate.scale.sigma,
                target: cfg.max_accept_scale_sigma,
                drift_sigma_rad_s: fusion.estimate.drift_rad_s.sigma,
                target_rad_s: cfg.target_drift_sigma_rad_s,
            });
        }
        CalibrationOutcome::Accepted(Box::new(CalibrationResult {
            fusion,
            converged_after_s,
            duration_s,
        }))
    }
}

/// A known-distance walk (no GPS): the walker walked a measured track.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KnownDistanceResult {
    /// Distance scale correction (true = (1 + s) x INS) with its sigma.
    pub scale: Estimate,
    /// The cadence band of the walk.
    pub band: CadenceBand,
    /// Mean cadence and step length over the walk.
    pub step: StepSample,
    /// The measured length, m.
    pub true_distance_m: f64,
    /// What navigation measured, m.
    pub measured_distance_m: f64,
}

/// The thesis's per-user tuning, done by software: from a walk of known length
/// `true_distance_m` (measured to `track_sigma_m`, 1 sigma) that navigation measured as
/// `measured_distance_m` in `steps` body steps over `walking_s` seconds.
pub fn known_distance_calibration(
    true_distance_m: f64,
    track_sigma_m: f64,
    measured_distance_m: f64,
    steps: u32,
    walking_s: f64,
) -> Result<KnownDistanceResult, LearnError> {
    let check = |field, got: f64, ok: bool, expected| {
        if ok && got.is_finite() {
            Ok(())
        } else {
            Err(LearnError::InvalidConfig {
                field,
                got,
                expected,
            })
        }
    };
    check(
        "true_distance_m",
        true_distance_m,
        (10.0..=100_000.0).contains(&true_distance_m),
        "10..=100000 m (a known track of at least 10 m)",
    )?;
    check(
        "track_sigma_m",
        track_sigma_m,
        track_sigma_m >= 0.0 && track_sigma_m < 0.2 * true_distance_m,
        ">= 0 and < 20 % of the distance",
    )?;
    check(
        "measured_distance_m",
        measured_distance_m,
        measured_distance_m > 0.5 * true_distance_m && measured_distance_m < 2.0 * true_distance_m,
        "within a factor of 2 of the known distance (wrong track or wrong recording?)",
    )?;
    check("steps", f64::from(steps), steps >= 10, ">= 10 body steps")?;
    check("walking_s", walking_s, walking_s > 0.0, "> 0 s")?;
    let scale = true_distance_m / measured_distance_m - 1.0;
    // The track's own uncertainty plus the stride-to-stride noise of one walk (~1 % per
    // stride, averaging over the strides).
    let strides = f64::from(steps) / 2.0;
    let sigma = ((track_sigma_m / true_distance_m).powi(2) + (0.01f64.powi(2) / strides)).sqrt();
    let cadence = f64::from(steps) / walking_s;
    Ok(KnownDistanceResult {
        scale: Estimate {
            value: scale,
            sigma,
        },
        band: CadenceBand::of(cadence),
        step: StepSample {
            cadence_steps_per_s: cadence,
            step_length_m: true_distance_m / f64::from(steps),
        },
        true_distance_m,
        measured_distance_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_distance_gives_the_scale_and_refuses_nonsense() {
        let r = known_distance_calibration(100.0, 0.1, 98.0, 140, 75.0).expect("test value");
        assert!((r.scale.value - (100.0 / 98.0 - 1.0)).abs() < 1e-12);
        assert!(r.scale.sigma < 0.003);
        assert_eq!(r.band, CadenceBand::Normal);
        assert!(known_distance_calibration(100.0, 0.1, 30.0, 140, 75.0).is_err());
        assert!(known_distance_calibration(f64::NAN, 0.1, 98.0, 140, 75.0).is_err());
        assert!(known_distance_calibration(100.0, 0.1, 98.0, 3, 75.0).is_err());
    }
}
