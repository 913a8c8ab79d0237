//! The fusion filter: the navigator's strides and the accepted GPS fixes in, positions on
//! Earth and the INS's error parameters out.
//!
//! ## States (an extended Kalman filter, one prediction per stride)
//! | index | state | unit |
//! |---|---|---|
//! | [`POS_E`], [`POS_N`] | position east/north in the local frame (origin: first good fix) | m |
//! | [`HEADING`] | rotation from the INS frame to east/north (heading vs north) | rad |
//! | [`SCALE`] | distance scale correction: true = (1 + s) x INS stride | - |
//! | [`DRIFT`] | heading drift rate (residual gyro bias about vertical) | rad/s |
//! | [`TURN`] | heading error per radian turned (effective yaw scale factor) | rad/rad |
//! | [`BIAS_E`], [`BIAS_N`] | GPS correlated (multipath) error, Gauss-Markov | m |
//!
//! Prediction over a stride with INS increment `d` (m, INS frame), heading change `dpsi` and
//! duration `dt`: `theta += omega dt + kappa dpsi`, `p += (1 + s) R(theta) d`, `b *= exp(-dt/tau)`.
//! A GPS fix measures `p + b + v dt_since_stride` with white noise. Its Doppler velocity, when
//! it has one, measures the walking speed `(1 + s) |d| / dt` (the scale) and, walking straight
//! and fast enough on a track laid on Earth, the course `theta + atan2(d)` (the heading).
//!
//! Heading vs north is unobservable without GPS: until the INS track is long enough to lay on
//! the fixes ([`FusionConfig::align_min_extent_m`]) the filter runs in the INS frame
//! (corrected by the priors) and holds the fixes; then a robust least-squares fit (rotation +
//! translation, outliers removed) anchors it, and the held strides come out again on Earth.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::error::LearnError;
use super::gate::{self, GateConfig, GateCounts, GateDecision, RejectReason};
use super::profile::CadenceBand;
use crate::geo::{GeoPoint, LocalFrame};
use crate::nav::StrideRecord;
use crate::types::{GpsFix, GpsVelocity};

/// Number of states.
pub const N: usize = 8;
/// East position, m.
pub const POS_E: usize = 0;
/// North position, m.
pub const POS_N: usize = 1;
/// INS frame heading vs east/north, rad.
pub const HEADING: usize = 2;
/// Distance scale correction.
pub const SCALE: usize = 3;
/// Heading drift rate, rad/s.
pub const DRIFT: usize = 4;
/// Heading error per radian turned.
pub const TURN: usize = 5;
/// GPS bias east, m.
pub const BIAS_E: usize = 6;
/// GPS bias north, m.
pub const BIAS_N: usize = 7;

type Vec8 = SVector<f64, N>;
type Mat8 = SMatrix<f64, N, N>;

/// Before anchoring, at most this many fixes (the most recent) are held for the alignment
/// (10 minutes at 1 Hz); older ones are counted as left out of it.
const MAX_HELD_FIXES: usize = 600;

/// The longest a stride lasts, s: a longer one was a pause and then a stride.
const MAX_STRIDE_S: f64 = crate::nav::steps::MAX_STRIDE_INTERVAL_S;

/// A learned quantity with its 1-sigma uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// 1-sigma.
    pub sigma: f64,
}

/// What the filter starts from for the INS's error parameters (from a [`super::Profile`] or
/// [`Priors::default`], which knows nothing about the module).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Priors {
    /// Distance scale correction per cadence band (applied to each stride by its cadence).
    pub scale_by_band: [Estimate; 4],
    /// Heading drift rate, rad/s.
    pub drift_rad_s: Estimate,
    /// Heading error per radian turned.
    pub turn_gain: Estimate,
    /// True when the values come from a learned profile.
    pub from_profile: bool,
}

impl Default for Priors {
    fn default() -> Self {
        let s = Estimate {
            value: 0.0,
            sigma: 0.03,
        };
        Self {
            scale_by_band: [s; 4],
            drift_rad_s: Estimate {
                value: 0.0,
                sigma: 5e-5,
            },
            turn_gain: Estimate {
                value: 0.0,
                sigma: 0.02,
            },
            from_profile: false,
        }
    }
}

/// Tuning of the fusion filter (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FusionConfig {
    /// The GPS gate.
    pub gate: GateConfig,
    /// INS track extent (largest distance between fix positions on it) needed to anchor, m.
    pub align_min_extent_m: f64,
    /// Fixes needed to anchor (after outliers are removed).
    pub align_min_fixes: usize,
    /// Time constant of the GPS correlated error, s.
    pub gps_bias_tau_s: f64,
    /// Share of the GPS error variance that is correlated (the rest is white), 0-1.
    pub gps_bias_share: f64,
    /// INS stride noise: 1 sigma per axis as a fraction of the stride length.
    pub stride_noise_frac: f64,
    /// INS heading random walk, rad/sqrt(s) (the gyro's unlearnable part).
    pub heading_walk_rad_per_sqrt_s: f64,
    /// Random walk of the drift rate, rad/s per sqrt(s).
    pub drift_walk_rad_s_per_sqrt_s: f64,
    /// Keep the per-stride filter history for [`Fusion::smooth`].
    pub keep_history: bool,
    /// Use the fixes' Doppler speed as a measurement of the distance scale.
    pub doppler_speed: bool,
    /// Use the fixes' Doppler course as a heading measurement (walking straight and fast
    /// enough, once the track is on Earth).
    pub doppler_bearing: bool,
    /// Slowest Doppler and stride speed for a speed measurement, m/s.
    pub speed_min_mps: f64,
    /// Slowest Doppler and stride speed for a course measurement, m/s.
    pub bearing_min_speed_mps: f64,
    /// Largest heading change over each of the last two strides for a course measurement, rad.
    pub bearing_max_turn_rad: f64,
    /// Poorest reported course accuracy used, degrees.
    pub bearing_max_acc_deg: f64,
    /// Chi-square threshold of the 1-D Doppler speed and course tests.
    pub doppler_chi2: f64,
    /// The stride's speed vs the body's at the fix (gait variation within a stride), 1 sigma as
    /// a fraction of the speed.
    pub stride_speed_noise_frac: f64,
    /// The stride's direction vs the body's course at the fix, 1 sigma, rad.
    pub stride_course_noise_rad: f64,
    /// The reported distance moves off the INS's (with the priors' band scales) only as far as
    /// the trip's evidence supports: the INS distance times `1 + s_d`, where `s_d` is the
    /// scale the GPS evidence alone gives (the filter's scale with its prior taken out),
    /// combined with the INS distance's own accuracy `ins_distance_sigma_frac` (or the prior's,
    /// when a profile makes it smaller) as its prior: 0 with no evidence, the filter's scale
    /// once the evidence is much better than the INS. Off: each stride's length with the scale
    /// of its time, summed.
    pub distance_by_evidence: bool,
    /// The foot navigation's distance accuracy without a profile, 1 sigma, as a fraction: what
    /// `plasys eval` measures on the simulator and on real recordings of other IMUs and walkers
    /// (0.2-0.9 % mean error, one walk at 2.7 %). Looser than that is the scale prior the filter
    /// estimates with (`Priors::scale_by_band`, 3 %), which lets it learn a module that is worse.
    pub ins_distance_sigma_frac: f64,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            gate: GateConfig::default(),
            align_min_extent_m: 30.0,
            align_min_fixes: 10,
            gps_bias_tau_s: 30.0,
            gps_bias_share: 0.85,
            stride_noise_frac: 0.01,
            heading_walk_rad_per_sqrt_s: 2.5e-3,
            drift_walk_rad_s_per_sqrt_s: 2e-7,
            keep_history: false,
            doppler_speed: false,
            doppler_bearing: true,
            speed_min_mps: 0.5,
            bearing_min_speed_mps: 0.9,
            bearing_max_turn_rad: 1.5f64.to_radians(),
            bearing_max_acc_deg: 15.0,
            doppler_chi2: 10.8,
            stride_speed_noise_frac: 0.04,
            stride_course_noise_rad: 3f64.to_radians(),
            distance_by_evidence: true,
            ins_distance_sigma_frac: 0.01,
        }
    }
}

impl FusionConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), LearnError> {
        self.gate.validate()?;
        let c = |field, got: f64, ok: bool, expected| {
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
        c(
            "ins_distance_sigma_frac",
            self.ins_distance_sigma_frac,
            self.ins_distance_sigma_frac > 0.0 && self.ins_distance_sigma_frac < 1.0,
            "in (0, 1)",
        )?;
        c(
            "align_min_extent_m",
            self.align_min_extent_m,
            self.align_min_extent_m > 0.0,
            "> 0",
        )?;
        c(
            "align_min_fixes",
            self.align_min_fixes as f64,
            self.align_min_fixes >= 3,
            ">= 3",
        )?;
        c(
            "gps_bias_tau_s",
            self.gps_bias_tau_s,
            self.gps_bias_tau_s > 0.0,
            "> 0",
        )?;
        c(
            "gps_bias_share",
            self.gps_bias_share,
            (0.0..1.0).contains(&self.gps_bias_share),
            "0 <= share < 1",
        )?;
        c(
            "stride_noise_frac",
            self.stride_noise_frac,
            self.stride_noise_frac >= 0.0,
            ">= 0",
        )?;
        c(
            "heading_walk_rad_per_sqrt_s",
            self.heading_walk_rad_per_sqrt_s,
            self.heading_walk_rad_per_sqrt_s >= 0.0,
            ">= 0",
        )?;
        c(
            "drift_walk_rad_s_per_sqrt_s",
            self.drift_walk_rad_s_per_sqrt_s,
            self.drift_walk_rad_s_per_sqrt_s >= 0.0,
            ">= 0",
        )?;
        for (field, v, ok, exp) in [
            (
                "speed_min_mps",
                self.speed_min_mps,
                self.speed_min_mps >= 0.0,
                ">= 0",
            ),
            (
                "bearing_min_speed_mps",
                self.bearing_min_speed_mps,
                self.bearing_min_speed_mps > 0.0,
                "> 0",
            ),
            (
                "bearing_max_turn_rad",
                self.bearing_max_turn_rad,
                self.bearing_max_turn_rad >= 0.0,
                ">= 0",
            ),
            (
                "bearing_max_acc_deg",
                self.bearing_max_acc_deg,
                self.bearing_max_acc_deg > 0.0 && self.bearing_max_acc_deg <= 180.0,
                "0 < acc <= 180",
            ),
            (
                "doppler_chi2",
                self.doppler_chi2,
                self.doppler_chi2 > 0.0,
                "> 0",
            ),
            (
                "stride_speed_noise_frac",
                self.stride_speed_noise_frac,
                self.stride_speed_noise_frac >= 0.0,
                ">= 0",
            ),
            (
                "stride_course_noise_rad",
                self.stride_course_noise_rad,
                self.stride_course_noise_rad >= 0.0,
                ">= 0",
            ),
        ] {
            c(field, v, ok, exp)?;
        }
        Ok(())
    }
}

/// One fused position, per stride.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FusedPoint {
    /// Time, s (the stride's).
    pub t_s: f64,
    /// Position, m: east/north from the local frame's origin once anchored, else in the INS
    /// frame from the start (corrected by the priors).
    pub position_m: [f64; 2],
    /// Altitude from the INS (m above the start; on Earth: the origin's altitude plus it).
    pub up_m: f64,
    /// On Earth, once anchored on GPS.
    pub geo: Option<GeoPoint>,
    /// 1-sigma horizontal radius (the larger axis of the covariance ellipse), m.
    pub sigma_m: f64,
    /// Heading of the foot, rad, counter-clockwise from east (from the INS frame's +x before
    /// anchoring).
    pub heading_rad: f64,
}

/// A stride's cadence and GPS-scaled step length (for the step-length model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepSample {
    /// Body steps per second (2 per stride).
    pub cadence_steps_per_s: f64,
    /// Body step length (half the corrected stride), m.
    pub step_length_m: f64,
}

/// The INS's error parameters as the filter sees them now.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorEstimate {
    /// Distance scale correction (true = (1 + s) x INS), including the prior's band value.
    pub scale: Estimate,
    /// Heading drift rate, rad/s.
    pub drift_rad_s: Estimate,
    /// Heading error per radian turned.
    pub turn_gain: Estimate,
    /// INS frame heading vs east (once anchored), rad.
    pub heading_rad: Estimate,
    /// The cadence band most strides were in.
    pub band: CadenceBand,
}

/// The whole trip through the filter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FusionResult {
    /// One point per stride, anchored where GPS allowed.
    pub points: Vec<FusedPoint>,
    /// The local frame (origin: first good fix), if anchored.
    pub frame: Option<LocalFrame>,
    /// Gate decisions.
    pub counts: GateCounts,
    /// Error parameters at the end.
    pub estimate: ErrorEstimate,
    /// Distance walked while GPS was good (an accepted fix within 5 s), m.
    pub gps_distance_m: f64,
    /// Distance walked (corrected), m.
    pub distance_m: f64,
    /// Longest straight stretch walked with good GPS (heading change < 10 degrees), m.
    pub longest_straight_gps_m: f64,
    /// Turning done with good GPS, rad: to the left (counter-clockwise) and to the right, each
    /// a sum of magnitudes. The turn gain needs both: turns one way only at a steady pace look
    /// like a drift.
    #[serde(default)]
    pub turned_gps_rad: [f64; 2],
    /// The steps behind the step-length model (strides walked with good GPS; their lengths
    /// with the trip's scale at the end).
    pub step_samples: Vec<StepSample>,
    /// Whether the priors came from a profile.
    pub profile_applied: bool,
}

#[derive(Clone, Debug)]
struct HistoryEntry {
    /// State and covariance after the prediction to this stride (before its fixes).
    x_pred: Vec8,
    p_pred: Mat8,
    /// Transition from the previous stride's filtered state.
    f: Mat8,
    /// After this stride's fixes (updated when a fix arrives before the next stride).
    x_filt: Vec8,
    p_filt: Mat8,
    up_m: f64,
    ins_heading_rad: f64,
}

#[derive(Clone, Copy, Debug)]
struct PendingFix {
    t_s: f64,
    enu: [f64; 2],
    sigma: f64,
    h_acc_m: f64,
}

/// The live fusion filter. Push strides and fixes in time order (a fix older than the last
/// stride by more than one stride is rejected as out of order).
#[derive(Clone, Debug)]
pub struct Fusion {
    cfg: FusionConfig,
    priors: Priors,
    x: Vec8,
    p: Mat8,
    frame: Option<LocalFrame>,
    anchored: bool,
    counts: GateCounts,
    /// Last stride seen (INS).
    last_ins: Option<StrideRecord>,
    /// Corrected increment of the last stride (current frame), m, and its duration, s.
    last_step: ([f64; 2], f64),
    last_fix_t_s: Option<f64>,
    last_accepted: Option<(f64, [f64; 2], f64)>,
    last_accepted_t_s: f64,
    /// Points so far (re-emitted in the anchored frame at alignment).
    points: Vec<FusedPoint>,
    /// Before anchoring: fixes held for the alignment.
    held: Vec<PendingFix>,
    /// Consecutive innovation rejections (for re-anchoring).
    rejected_run: Vec<PendingFix>,
    history: Vec<HistoryEntry>,
    gps_distance_m: f64,
    distance_m: f64,
    straight_m: f64,
    straight_turn_rad: f64,
    longest_straight_gps_m: f64,
    turned_gps_rad: [f64; 2],
    band_counts: [u32; 4],
    step_samples: Vec<StepSample>,
    sigma_gps_ema: f64,
    /// The last stride in the INS frame: its course (rad), its speed with the band's prior
    /// scale (m/s, before the scale state) and the heading changes of the last two strides.
    last_ins_course_rad: f64,
    last_ins_speed_mps: f64,
    last_turns_rad: [f64; 2],
    /// Distance of the INS with the priors' band scales, m.
    ins_band_distance_m: f64,
    /// Times the points already emitted were revised (anchoring, re-anchoring).
    track_revision: u64,
    /// Time of the first point the last revision moved, s.
    revised_from_t_s: f64,
}

/// A fix's Doppler velocity with its accuracies filled in and checked: `None` when a number is
/// not finite or out of range (speed 0-50 m/s, accuracies above 0 and at most 50 m/s / 180
/// degrees). Missing accuracies are taken as a poor receiver's: 0.3 m/s, and the course's from
/// it and the speed.
struct CheckedVelocity {
    speed_mps: f64,
    speed_acc_mps: f64,
    /// Course (degrees clockwise from north) and its accuracy (degrees).
    bearing: Option<(f64, f64)>,
}

fn checked_velocity(v: &GpsVelocity) -> Option<CheckedVelocity> {
    const DEFAULT_SPEED_ACC_MPS: f64 = 0.3;
    let ok = |x: f64, lo: f64, hi: f64| x.is_finite() && x > lo && x <= hi;
    if !(v.speed_mps.is_finite() && (0.0..=50.0).contains(&v.speed_mps)) {
        return None;
    }
    let speed_acc_mps = match v.speed_acc_mps {
        Some(a) if ok(a, 0.0, 50.0) => a,
        Some(_) => return None,
        None => DEFAULT_SPEED_ACC_MPS,
    };
    let bearing = match v.bearing_deg {
        None => None,
        Some(b) if !(b.is_finite() && (-360.0..=360.0).contains(&b)) => return None,
        Some(b) => {
            let acc = match v.bearing_acc_deg {
                Some(a) if ok(a, 0.0, 180.0) => a,
                Some(_) => return None,
                None => (speed_acc_mps / v.speed_mps.max(1e-3)).atan().to_degrees(),
            };
            Some((b, acc))
        }
    };
    Some(CheckedVelocity {
        speed_mps: v.speed_mps,
        speed_acc_mps,
        bearing,
    })
}

fn rot(a: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

fn wrap_pi(a: f64) -> f64 {
    let r = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
    r - std::f64::consts::PI
}

impl Fusion {
    /// A filter with the given tuning and priors.
    pub fn new(cfg: FusionConfig, priors: Priors) -> Result<Self, LearnError> {
        cfg.validate()?;
        for (field, e) in [
            ("priors.drift_rad_s", priors.drift_rad_s),
            ("priors.turn_gain", priors.turn_gain),
        ]
        .into_iter()
        .chain(priors.scale_by_band.iter().map(|e| ("priors.scale", *e)))
        {
            if !(e.value.is_finite() && e.sigma.is_finite() && e.sigma >= 0.0) {
                return Err(LearnError::InvalidConfig {
                    field,
                    got: if e.value.is_finite() {
                        e.sigma
                    } else {
                        e.value
                    },
                    expected: "finite value, sigma >= 0",
                });
            }
        }
        let mut x = Vec8::zeros();
        let mut p = Mat8::zeros();
        x[DRIFT] = priors.drift_rad_s.value;
        x[TURN] = priors.turn_gain.value;
        let max_scale_sigma = priors
            .scale_by_band
            .iter()
            .map(|e| e.sigma)
            .fold(0.0, f64::max);
        p[(SCALE, SCALE)] = max_scale_sigma.powi(2).max(1e-10);
        p[(DRIFT, DRIFT)] = priors.drift_rad_s.sigma.powi(2).max(1e-16);
        p[(TURN, TURN)] = priors.turn_gain.sigma.powi(2).max(1e-10);
        // Position and heading are the INS frame's own until anchored (exactly known there).
        p[(BIAS_E, BIAS_E)] = 9.0;
        p[(BIAS_N, BIAS_N)] = 9.0;
        Ok(Self {
            cfg,
            priors,
            x,
            p,
            frame: None,
            anchored: false,
            counts: GateCounts::default(),
            last_ins: None,
            last_step: ([0.0; 2], 1.0),
            last_fix_t_s: None,
            last_accepted: None,
            last_accepted_t_s: f64::NEG_INFINITY,
            points: Vec::new(),
            held: Vec::new(),
            rejected_run: Vec::new(),
            history: Vec::new(),
            gps_distance_m: 0.0,
            distance_m: 0.0,
            straight_m: 0.0,
            straight_turn_rad: 0.0,
            longest_straight_gps_m: 0.0,
            turned_gps_rad: [0.0; 2],
            band_counts: [0; 4],
            step_samples: Vec::new(),
            sigma_gps_ema: 3.0,
            last_ins_course_rad: 0.0,
            last_ins_speed_mps: 0.0,
            last_turns_rad: [f64::INFINITY; 2],
            ins_band_distance_m: 0.0,
            track_revision: 0,
            revised_from_t_s: f64::NAN,
        })
    }

    /// The gate's counts so far.
    pub fn counts(&self) -> GateCounts {
        let mut c = self.counts;
        c.pending = self.held.len() as u32;
        c
    }

    /// True once the track is anchored on GPS.
    pub fn is_anchored(&self) -> bool {
        self.anchored
    }

    /// The local frame, once a good fix has been seen.
    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// Distance walked with good GPS so far, m.
    pub fn gps_distance_m(&self) -> f64 {
        self.gps_distance_m
    }

    /// Distance walked so far (corrected), m: see [`FusionConfig::distance_by_evidence`].
    pub fn distance_m(&self) -> f64 {
        if !self.cfg.distance_by_evidence {
            return self.distance_m;
        }
        let prior_var = self
            .priors
            .scale_by_band
            .iter()
            .map(|e| e.sigma)
            .fold(0.0, f64::max)
            .powi(2)
            .max(1e-10);
        // The scale the evidence alone gives (information form: the filter's information
        // minus its prior's), then combined with the INS distance's own accuracy as its prior.
        let post_var = self.p[(SCALE, SCALE)].max(1e-12);
        let evidence_info = (1.0 / post_var - 1.0 / prior_var).max(0.0);
        if evidence_info <= 0.0 {
            return self.ins_band_distance_m;
        }
        let s_evidence = self.x[SCALE] * (1.0 / post_var) / evidence_info;
        let ins_var = self.cfg.ins_distance_sigma_frac.powi(2).min(prior_var);
        let w = evidence_info / (evidence_info + 1.0 / ins_var);
        self.ins_band_distance_m * (1.0 + w * s_evidence)
    }

    /// Longest straight stretch walked with good GPS so far, m.
    pub fn longest_straight_gps_m(&self) -> f64 {
        self.longest_straight_gps_m
    }

    /// Turning done with good GPS so far, rad: `[left, right]` (magnitudes).
    pub fn turned_gps_rad(&self) -> [f64; 2] {
        self.turned_gps_rad
    }

    /// The current position estimate (local frame once anchored, else INS frame), m.
    pub fn position_m(&self) -> [f64; 2] {
        [self.x[POS_E], self.x[POS_N]]
    }

    /// Points emitted so far (anchored where possible).
    pub fn points(&self) -> &[FusedPoint] {
        &self.points
    }

    /// How many times points already emitted were revised: each anchoring (every point so
    /// far re-expressed on Earth) and each re-anchoring (the points since the last accepted
    /// fix moved onto the new position, see [`Fusion::push_fix`]). A live map that shows the
    /// track so far redraws it from [`Fusion::points`] when this changes.
    pub fn track_revision(&self) -> u64 {
        self.track_revision
    }

    /// Time of the first point the last revision moved, s (NaN before any revision).
    pub fn revised_from_t_s(&self) -> f64 {
        self.revised_from_t_s
    }

    fn band(&self) -> CadenceBand {
        let i = (0..4).max_by_key(|&i| self.band_counts[i]).unwrap_or(1);
        CadenceBand::ALL[i]
    }

    /// The error parameters now.
    pub fn estimate(&self) -> ErrorEstimate {
        let sd = |i: usize| self.p[(i, i)].max(0.0).sqrt();
        let band = self.band();
        let band_scale = self.priors.scale_by_band[band.index()].value;
        ErrorEstimate {
            scale: Estimate {
                value: (1.0 + band_scale) * (1.0 + self.x[SCALE]) - 1.0,
                sigma: sd(SCALE),
            },
            drift_rad_s: Estimate {
                value: self.x[DRIFT],
                sigma: sd(DRIFT),
            },
            turn_gain: Estimate {
                value: self.x[TURN],
                sigma: sd(TURN),
            },
            heading_rad: Estimate {
                value: self.x[HEADING],
                sigma: if self.anchored {
                    sd(HEADING)
                } else {
                    std::f64::consts::PI
                },
            },
            band,
        }
    }

    fn gps_good_now(&self, t_s: f64) -> bool {
        self.anchored && t_s - self.last_accepted_t_s <= 5.0
    }

    fn point(&self, t_s: f64, up_m: f64, ins_heading_rad: f64) -> FusedPoint {
        let pe = self.p[(POS_E, POS_E)];
        let pn = self.p[(POS_N, POS_N)];
        let pen = self.p[(POS_E, POS_N)];
        let tr = 0.5 * (pe + pn);
        let det = pe * pn - pen * pen;
        let lmax = tr + (tr * tr - det).max(0.0).sqrt();
        let position_m = [self.x[POS_E], self.x[POS_N]];
        let geo = if self.anchored {
            self.frame
                .map(|f| f.to_geo([position_m[0], position_m[1], up_m]))
        } else {
            None
        };
        FusedPoint {
            t_s,
            position_m,
            up_m,
            geo,
            sigma_m: lmax.max(0.0).sqrt(),
            heading_rad: wrap_pi(ins_heading_rad + self.x[HEADING]),
        }
    }

    /// One stride from the navigator. Returns the points to show: this stride's, or at the
    /// moment the track is anchored, every stride so far on Earth.
    pub fn push_stride(&mut self, s: &StrideRecord) -> Vec<FusedPoint> {
        let valid = s.t_s.is_finite()
            && s.position_m.iter().all(|v| v.is_finite())
            && s.heading_rad.is_finite();
        if !valid || self.last_ins.is_some_and(|l| s.t_s < l.t_s) {
            tracing::warn!("fusion: stride with invalid numbers or going back in time ignored");
            return Vec::new();
        }
        let f = match self.last_ins {
            None => {
                self.last_ins = Some(*s);
                self.x[POS_E] = 0.0;
                self.x[POS_N] = 0.0;
                // The walk up to the first stride (the navigator's track starts at its origin):
                // in the distance, not in the filter (nothing to predict from). Leaving it out
                // cost every fused distance one stride (the phone demo's 60 m walk: 58.67 m
                // fused against the foot's 60.07 m).
                let first = s.position_m[0].hypot(s.position_m[1]);
                if first.is_finite() && first < 5.0 {
                    let k = 1.0 + self.priors.scale_by_band[CadenceBand::Normal.index()].value;
                    self.distance_m += k * first;
                    self.ins_band_distance_m += k * first;
                }
                Mat8::identity()
            }
            Some(prev) => self.predict(&prev, s),
        };
        self.last_ins = Some(*s);
        if self.cfg.keep_history {
            self.history.push(HistoryEntry {
                x_pred: self.x,
                p_pred: self.p,
                f,
                x_filt: self.x,
                p_filt: self.p,
                up_m: s.position_m[2],
                ins_heading_rad: s.heading_rad,
            });
        }
        let pt = self.point(s.t_s, s.position_m[2], s.heading_rad);
        self.points.push(pt);
        if !self.anchored && self.try_align() {
            return self.points.clone();
        }
        vec![pt]
    }

    fn predict(&mut self, prev: &StrideRecord, s: &StrideRecord) -> Mat8 {
        let dt = (s.t_s - prev.t_s).max(1e-3);
        let d_ins = [
            s.position_m[0] - prev.position_m[0],
            s.position_m[1] - prev.position_m[1],
        ];
        let len = d_ins[0].hypot(d_ins[1]);
        let dpsi = wrap_pi(s.heading_rad - prev.heading_rad);
        // Cadence band and its prior scale.
        let cadence = 2.0 / dt;
        let band = CadenceBand::of(cadence);
        let moving = len > 0.2;
        if moving {
            self.band_counts[band.index()] += 1;
        }
        let k_band = 1.0 + self.priors.scale_by_band[band.index()].value;
        let d = [k_band * d_ins[0], k_band * d_ins[1]];

        let theta = self.x[HEADING] + self.x[DRIFT] * dt + self.x[TURN] * dpsi;
        let k = 1.0 + self.x[SCALE];
        let rd = rot(theta, d);
        let de = k * rd[0];
        let dn = k * rd[1];
        let mut f = Mat8::identity();
        f[(HEADING, DRIFT)] = dt;
        f[(HEADING, TURN)] = dpsi;
        // Position rows: d/dtheta of (1+s) R(theta) d, chained through theta's dependencies.
        for (row, dpos_dtheta, dpos_ds) in [(POS_E, -dn, rd[0]), (POS_N, de, rd[1])] {
            f[(row, HEADING)] = dpos_dtheta;
            f[(row, DRIFT)] = dpos_dtheta * dt;
            f[(row, TURN)] = dpos_dtheta * dpsi;
            f[(row, SCALE)] = dpos_ds;
        }
        self.x[HEADING] = theta;
        self.x[POS_E] += de;
        self.x[POS_N] += dn;

        // GPS bias: Gauss-Markov over the stride (fixes between strides see it constant).
        let a = (-dt / self.cfg.gps_bias_tau_s).exp();
        let var_b = self.cfg.gps_bias_share * self.sigma_gps_ema.powi(2);
        f[(BIAS_E, BIAS_E)] = a;
        f[(BIAS_N, BIAS_N)] = a;
        self.x[BIAS_E] *= a;
        self.x[BIAS_N] *= a;
        let mut q = Mat8::zeros();
        q[(BIAS_E, BIAS_E)] = var_b * (1.0 - a * a);
        q[(BIAS_N, BIAS_N)] = var_b * (1.0 - a * a);
        let sp = self.cfg.stride_noise_frac * len * k_band;
        q[(POS_E, POS_E)] = sp * sp;
        q[(POS_N, POS_N)] = sp * sp;
        q[(HEADING, HEADING)] = self.cfg.heading_walk_rad_per_sqrt_s.powi(2) * dt;
        q[(DRIFT, DRIFT)] = self.cfg.drift_walk_rad_s_per_sqrt_s.powi(2) * dt;
        q[(SCALE, SCALE)] = 1e-12;
        q[(TURN, TURN)] = 1e-12;
        self.p = f * self.p * f.transpose() + q;
        self.symmetrize();

        self.last_ins_course_rad = d[1].atan2(d[0]);
        self.last_ins_speed_mps = k_band * len / dt;
        self.last_turns_rad = [self.last_turns_rad[1], dpsi.abs()];
        if !(0.6..=MAX_STRIDE_S).contains(&dt) {
            // A pause or a lost stride: the last stride says nothing of the walk now.
            self.last_turns_rad = [f64::INFINITY; 2];
            self.last_ins_speed_mps = 0.0;
        }
        let step_len = (de * de + dn * dn).sqrt();
        self.distance_m += step_len;
        self.ins_band_distance_m += k_band * len;
        self.last_step = ([de, dn], dt);
        let good = self.gps_good_now(s.t_s);
        if good {
            self.gps_distance_m += step_len;
            if moving && (0.6..=MAX_STRIDE_S).contains(&dt) {
                // The INS step with the band's prior scale; the trip's scale is applied at the
                // end (`finish`), when it is known best, not the scale of the stride's time.
                self.step_samples.push(StepSample {
                    cadence_steps_per_s: cadence,
                    step_length_m: 0.5 * k_band * len,
                });
            }
        }
        if good && moving {
            self.turned_gps_rad[usize::from(dpsi < 0.0)] += dpsi.abs();
        }
        self.straight_turn_rad += dpsi;
        if good && self.straight_turn_rad.abs() < 10f64.to_radians() {
            self.straight_m += step_len;
            self.longest_straight_gps_m = self.longest_straight_gps_m.max(self.straight_m);
        } else {
            self.straight_m = 0.0;
            self.straight_turn_rad = 0.0;
        }
        f
    }

    fn symmetrize(&mut self) {
        self.p = 0.5 * (self.p + self.p.transpose());
    }

    /// INS position (current frame) at `t_s`: the last stride's, moved on at its speed for up
    /// to one stride. When the next stride is overdue (no stride for more than the last one
    /// lasted) the walker has stopped, and a stopped walker stands over the last stance, not a
    /// stride beyond it: the offset goes back to zero over the next stride's time. (Moved on a
    /// whole stride, the fixes of every stop pulled the track, and the scale, back by up to a
    /// stride; small on the simulated walks: 0.01 %, docs/learning.md.)
    ///
    /// A fix before the last stride (the order [`super::TimeMerge`] gives: each fix after the
    /// stride after it) is placed on that stride, between the stance before and this one; a
    /// stride that lasted longer than [`MAX_STRIDE_S`] was a pause and then a stride, so the
    /// foot moved only in its last [`MAX_STRIDE_S`].
    fn predicted_offset(&self, t_s: f64) -> ([f64; 2], f64) {
        let Some(last) = self.last_ins else {
            return ([0.0; 2], 0.0);
        };
        let (d, dt) = self.last_step;
        let moving = dt.clamp(1e-3, MAX_STRIDE_S);
        let ahead = t_s - last.t_s;
        let a = if ahead <= moving {
            ahead.max(-moving) / moving
        } else {
            (2.0 - ahead / moving).max(0.0)
        };
        ([a * d[0], a * d[1]], (a * d[0]).hypot(a * d[1]))
    }

    /// One GPS fix. Returns what the gate did with it (also counted in [`Fusion::counts`]).
    pub fn push_fix(&mut self, fix: &GpsFix) -> GateDecision {
        self.counts.seen += 1;
        let decision = self.decide(fix);
        match decision {
            GateDecision::Accepted { .. } | GateDecision::Reanchored => self.counts.accepted += 1,
            GateDecision::Rejected { reason } => self.counts.count_reject(reason),
            GateDecision::Pending => {}
        }
        // The Doppler velocity of a fix whose position is used (a rejected fix changes
        // nothing).
        if let (Some(v), false) = (
            fix.velocity,
            matches!(decision, GateDecision::Rejected { .. }),
        ) {
            self.doppler(fix.t_s, &v);
        }
        if let Some(i) = self.history.len().checked_sub(1) {
            self.history[i].x_filt = self.x;
            self.history[i].p_filt = self.p;
        }
        // The fixes since the last stride correct that stride (they come after it, see
        // `predicted_offset`): its point is the filtered one. A rejected fix changes nothing.
        if self.anchored && !matches!(decision, GateDecision::Rejected { .. }) {
            if let (Some(last), Some(p)) = (self.last_ins, self.points.last()) {
                let np = self.point(p.t_s, p.up_m, last.heading_rad);
                if let Some(p) = self.points.last_mut() {
                    *p = np;
                }
            }
        }
        decision
    }

    fn decide(&mut self, fix: &GpsFix) -> GateDecision {
        let reject = |reason| GateDecision::Rejected { reason };
        if let Err(r) = gate::check_fix(&self.cfg.gate, fix, self.last_fix_t_s) {
            return reject(r);
        }
        if let (Some(last), true) = (self.last_ins, self.points.len() > 1) {
            // (Before the first step, fixes from the still start are in time.)
            if fix.t_s < last.t_s - self.last_step.1 - 1.0 {
                return reject(RejectReason::OutOfOrder);
            }
        }
        self.last_fix_t_s = Some(fix.t_s);
        let point = GeoPoint {
            lat_deg: fix.lat_deg,
            lon_deg: fix.lon_deg,
            alt_m: fix.alt_m,
        };
        let frame = *self.frame.get_or_insert_with(|| LocalFrame::new(point));
        let enu = frame.to_enu(point);
        let enu = [enu[0], enu[1]];
        if let Some((t0, p0, acc0)) = self.last_accepted {
            let d = (enu[0] - p0[0]).hypot(enu[1] - p0[1]);
            if !gate::speed_plausible(&self.cfg.gate, d, fix.t_s - t0, acc0, fix.h_acc_m) {
                return reject(RejectReason::Speed);
            }
        }
        let sigma = gate::sigma_per_axis_m(fix.h_acc_m);
        let pf = PendingFix {
            t_s: fix.t_s,
            enu,
            sigma,
            h_acc_m: fix.h_acc_m,
        };
        if !self.anchored {
            if self.last_ins.is_none() {
                // Nothing to lay on the fixes yet; keep them for the alignment.
            }
            self.held.push(pf);
            if self.held.len() > MAX_HELD_FIXES {
                // The alignment uses the most recent fixes only: a walk that stays in a small
                // area (or a bad start) would otherwise make every stride's alignment attempt
                // slower than the last.
                self.held.remove(0);
                self.counts.count_reject(RejectReason::AlignmentOutlier);
            }
            return GateDecision::Pending;
        }
        self.update(pf)
    }

    /// The fix's Doppler speed (scale) and course (heading), each gated on its own.
    fn doppler(&mut self, t_s: f64, v: &GpsVelocity) {
        let c = &mut self.counts.doppler;
        c.seen += 1;
        let Some(v) = checked_velocity(v) else {
            c.invalid += 1;
            return;
        };
        let Some(last) = self.last_ins else {
            c.speed_skipped += u32::from(self.cfg.doppler_speed);
            c.bearing_skipped += u32::from(self.cfg.doppler_bearing);
            return;
        };
        // The stride the fix falls in: the last one, unless the walker stopped since.
        let stale = t_s - last.t_s > self.last_step.1.max(0.6) + 1.0;
        let ins_speed = self.last_ins_speed_mps;
        if self.cfg.doppler_speed {
            if stale || ins_speed < self.cfg.speed_min_mps || v.speed_mps < self.cfg.speed_min_mps {
                self.counts.doppler.speed_skipped += 1;
            } else {
                let k = 1.0 + self.x[SCALE];
                let zhat = k * ins_speed;
                // A receiver's speed is the norm of a noisy velocity: the noise across the
                // motion adds sigma^2 / (2 v) on average (2.5 % for 0.3 m/s at 1.35 m/s).
                let z = v.speed_mps - v.speed_acc_mps.powi(2) / (2.0 * v.speed_mps.max(0.3));
                let r = v.speed_acc_mps.powi(2) + (self.cfg.stride_speed_noise_frac * zhat).powi(2);
                let mut h = SMatrix::<f64, 1, N>::zeros();
                h[(0, SCALE)] = ins_speed;
                match self.update1(h, z - zhat, r) {
                    true => self.counts.doppler.speed_used += 1,
                    false => self.counts.doppler.speed_rejected += 1,
                }
            }
        }
        if self.cfg.doppler_bearing {
            let straight = self
                .last_turns_rad
                .iter()
                .all(|a| *a <= self.cfg.bearing_max_turn_rad);
            let usable = self.anchored
                && !stale
                && straight
                && ins_speed >= self.cfg.bearing_min_speed_mps
                && v.speed_mps >= self.cfg.bearing_min_speed_mps;
            match v.bearing {
                Some((b_deg, acc_deg)) if usable && acc_deg <= self.cfg.bearing_max_acc_deg => {
                    // Degrees clockwise from north -> radians counter-clockwise from east.
                    let course = std::f64::consts::FRAC_PI_2 - b_deg.to_radians();
                    let zhat = self.x[HEADING] + self.last_ins_course_rad;
                    let r = acc_deg.to_radians().powi(2) + self.cfg.stride_course_noise_rad.powi(2);
                    let mut h = SMatrix::<f64, 1, N>::zeros();
                    h[(0, HEADING)] = 1.0;
                    match self.update1(h, wrap_pi(course - zhat), r) {
                        true => self.counts.doppler.bearing_used += 1,
                        false => self.counts.doppler.bearing_rejected += 1,
                    }
                }
                _ => self.counts.doppler.bearing_skipped += 1,
            }
        }
    }

    /// A scalar measurement with innovation `nu` and variance `r`, gated by its chi-square.
    /// Returns whether it was used.
    fn update1(&mut self, h: SMatrix<f64, 1, N>, nu: f64, r: f64) -> bool {
        let s = (h * self.p * h.transpose())[(0, 0)] + r;
        if !(s > 0.0 && nu.is_finite()) || nu * nu / s > self.cfg.doppler_chi2 {
            return false;
        }
        let k = self.p * h.transpose() / s;
        self.x += k * nu;
        let ikh = Mat8::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * k.transpose() * r;
        self.symmetrize();
        true
    }

    fn accept_bookkeeping(&mut self, f: &PendingFix) {
        self.last_accepted = Some((f.t_s, f.enu, f.h_acc_m));
        self.last_accepted_t_s = f.t_s;
        self.sigma_gps_ema = 0.9 * self.sigma_gps_ema + 0.1 * f.sigma;
    }

    fn update(&mut self, f: PendingFix) -> GateDecision {
        let (off, off_len) = self.predicted_offset(f.t_s);
        let mut h = SMatrix::<f64, 2, N>::zeros();
        h[(0, POS_E)] = 1.0;
        h[(1, POS_N)] = 1.0;
        h[(0, BIAS_E)] = 1.0;
        h[(1, BIAS_N)] = 1.0;
        let white = (1.0 - self.cfg.gps_bias_share) * f.sigma * f.sigma + (0.2 * off_len).powi(2);
        let r = SMatrix::<f64, 2, 2>::identity() * white;
        let zhat = [
            self.x[POS_E] + self.x[BIAS_E] + off[0],
            self.x[POS_N] + self.x[BIAS_N] + off[1],
        ];
        let nu = nalgebra::Vector2::new(f.enu[0] - zhat[0], f.enu[1] - zhat[1]);
        let s = h * self.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return GateDecision::Rejected {
                reason: RejectReason::Invalid,
            };
        };
        let chi2 = (nu.transpose() * s_inv * nu)[(0, 0)];
        if !chi2.is_finite() {
            return GateDecision::Rejected {
                reason: RejectReason::Invalid,
            };
        }
        if chi2 > self.cfg.gate.chi2_threshold {
            self.rejected_run.push(f);
            if self.should_reanchor() {
                self.reanchor();
                return GateDecision::Reanchored;
            }
            return GateDecision::Rejected {
                reason: RejectReason::Innovation,
            };
        }
        self.rejected_run.clear();
        let k = self.p * h.transpose() * s_inv;
        self.x += k * nu;
        // Joseph form keeps P symmetric positive semi-definite.
        let ikh = Mat8::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        self.symmetrize();
        self.accept_bookkeeping(&f);
        GateDecision::Accepted { chi2 }
    }

    fn should_reanchor(&self) -> bool {
        let run = &self.rejected_run;
        let g = &self.cfg.gate;
        if (run.len() as u32) < g.reanchor_after {
            return false;
        }
        let span = run[run.len() - 1].t_s - run[0].t_s;
        if span < g.reanchor_min_s {
            return false;
        }
        // The fixes must agree with each other once the walker's own motion (the INS's
        // increments are not known per fix here, so use the recent ones: the last
        // `reanchor_after` fixes) is taken out: compare each fix with the INS-predicted motion
        // between them via the innovations' spread.
        let tail = &run[run.len() - g.reanchor_after as usize..];
        let innov: Vec<[f64; 2]> = tail
            .iter()
            .map(|f| {
                let (off, _) = self.predicted_offset(f.t_s);
                [
                    f.enu[0] - (self.x[POS_E] + off[0]),
                    f.enu[1] - (self.x[POS_N] + off[1]),
                ]
            })
            .collect();
        let n = innov.len() as f64;
        let mean = [
            innov.iter().map(|v| v[0]).sum::<f64>() / n,
            innov.iter().map(|v| v[1]).sum::<f64>() / n,
        ];
        let spread = (innov
            .iter()
            .map(|v| (v[0] - mean[0]).powi(2) + (v[1] - mean[1]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        let sigma = tail.iter().map(|f| f.sigma).sum::<f64>() / n;
        // The walker moved between the fixes; the INS offsets above only cover the last
        // stride, so allow for the distance walked over the run as well.
        let walked = self.last_step.0[0].hypot(self.last_step.0[1]) / self.last_step.1.max(0.3)
            * (tail[tail.len() - 1].t_s - tail[0].t_s);
        spread <= g.reanchor_spread_sigmas * sigma * std::f64::consts::SQRT_2 + 0.5 * walked
    }

    fn reanchor(&mut self) {
        let Some(last) = self.rejected_run.last().cloned() else {
            return;
        };
        self.counts.reanchors += 1;
        let (t_good, before) = (self.last_accepted_t_s, self.position_m());
        // The prediction was wrong: widen position (and heading, which is what usually went
        // wrong during a long outage) and restart the GPS bias, then take the newest fix.
        let (off, _) = self.predicted_offset(last.t_s);
        let nu = [
            last.enu[0] - (self.x[POS_E] + self.x[BIAS_E] + off[0]),
            last.enu[1] - (self.x[POS_N] + self.x[BIAS_N] + off[1]),
        ];
        let var = nu[0] * nu[0] + nu[1] * nu[1] + last.sigma * last.sigma;
        for i in [POS_E, POS_N, BIAS_E, BIAS_N] {
            for j in 0..N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
        }
        self.p[(POS_E, POS_E)] = var;
        self.p[(POS_N, POS_N)] = var;
        let vb = self.cfg.gps_bias_share * last.sigma * last.sigma;
        self.p[(BIAS_E, BIAS_E)] = vb;
        self.p[(BIAS_N, BIAS_N)] = vb;
        self.x[BIAS_E] = 0.0;
        self.x[BIAS_N] = 0.0;
        self.p[(HEADING, HEADING)] += 0.05f64.powi(2);
        self.rejected_run.clear();
        // Re-run the run's newest fix through the update (now well inside the gate).
        let _ = self.update(last);
        if self.last_accepted_t_s < last.t_s {
            // The update still rejected it (should not happen with the widened covariance):
            // take the fix's position directly.
            self.x[POS_E] = last.enu[0] - off[0];
            self.x[POS_N] = last.enu[1] - off[1];
            self.accept_bookkeeping(&last);
        }
        self.rubber_band(t_good, before);
    }

    /// After a re-anchoring: the points since the last good fix (`t_good`) were wrong by an
    /// error that grew from zero then to the correction now (the position moved from `before`
    /// to the state's); each takes the share of the correction its time gives (the first-order
    /// smoother of a coasting track), and the revision is counted.
    fn rubber_band(&mut self, t_good: f64, before: [f64; 2]) {
        let delta = [self.x[POS_E] - before[0], self.x[POS_N] - before[1]];
        let Some(t_end) = self.points.last().map(|p| p.t_s) else {
            return;
        };
        let span = t_end - t_good;
        if !(span > 0.0 && delta.iter().all(|d| d.is_finite())) {
            return;
        }
        let frame = self.frame;
        self.revised_from_t_s = self
            .points
            .iter()
            .find(|p| p.t_s > t_good)
            .map_or(t_end, |p| p.t_s);
        for p in self.points.iter_mut().filter(|p| p.t_s > t_good) {
            let a = ((p.t_s - t_good) / span).clamp(0.0, 1.0);
            p.position_m = [
                p.position_m[0] + a * delta[0],
                p.position_m[1] + a * delta[1],
            ];
            p.geo = frame.map(|f| f.to_geo([p.position_m[0], p.position_m[1], p.up_m]));
        }
        self.track_revision += 1;
    }

    /// INS-frame (corrected) position at `t_s`, interpolated between emitted points.
    fn track_at(&self, t_s: f64) -> Option<[f64; 2]> {
        let pts = &self.points;
        let first = pts.first()?;
        if t_s <= first.t_s {
            return Some(first.position_m);
        }
        let i = pts.partition_point(|p| p.t_s <= t_s);
        if i >= pts.len() {
            // After the last stride: extrapolate at most one stride.
            let (off, _) = self.predicted_offset(t_s);
            let l = pts[pts.len() - 1].position_m;
            return Some([l[0] + off[0], l[1] + off[1]]);
        }
        let (a, b) = (&pts[i - 1], &pts[i]);
        let w = if b.t_s > a.t_s {
            (t_s - a.t_s) / (b.t_s - a.t_s)
        } else {
            1.0
        };
        Some([
            a.position_m[0] + w * (b.position_m[0] - a.position_m[0]),
            a.position_m[1] + w * (b.position_m[1] - a.position_m[1]),
        ])
    }

    /// Tries to lay the (INS-frame) track on the held fixes; on success the filter is
    /// anchored and every point re-expressed on Earth.
    fn try_align(&mut self) -> bool {
        let last_t = match self.last_ins {
            Some(l) => l.t_s,
            None => return false,
        };
        let usable: Vec<(usize, [f64; 2])> = self
            .held
            .iter()
            .enumerate()
            .filter(|(_, f)| f.t_s <= last_t + 0.5)
            .filter_map(|(i, f)| self.track_at(f.t_s).map(|p| (i, p)))
            .collect();
        if usable.len() < self.cfg.align_min_fixes {
            return false;
        }
        // Extent of the INS track over the usable fixes: the diagonal of its bounding box (a
        // loop around a block is as good for the alignment as a straight line of its width).
        let extent = {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for (_, p) in &usable {
                for j in 0..2 {
                    lo[j] = lo[j].min(p[j]);
                    hi[j] = hi[j].max(p[j]);
                }
            }
            (hi[0] - lo[0]).hypot(hi[1] - lo[1])
        };
        if extent < self.cfg.align_min_extent_m {
            return false;
        }
        let mut inlier = vec![true; usable.len()];
        let mut fit = None;
        for _ in 0..4 {
            let Some(sol) = fit_rigid(&usable, &self.held, &inlier) else {
                return false;
            };
            let resid: Vec<f64> = usable
                .iter()
                .map(|(i, p)| {
                    let q = sol.apply(*p);
                    (q[0] - self.held[*i].enu[0]).hypot(q[1] - self.held[*i].enu[1])
                })
                .collect();
            let mut sorted: Vec<f64> = resid
                .iter()
                .zip(&inlier)
                .filter(|(_, &k)| k)
                .map(|(r, _)| *r)
                .collect();
            sorted.sort_by(f64::total_cmp);
            let med = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
            let mut changed = false;
            for (k, ((i, _), r)) in usable.iter().zip(&resid).enumerate() {
                let limit = (3.0 * 1.4826 * med).max(3.0 * self.held[*i].sigma * 1.5);
                let keep = *r <= limit;
                if keep != inlier[k] {
                    changed = true;
                    inlier[k] = keep;
                }
            }
            fit = Some((sol, resid));
            if !changed {
                break;
            }
        }
        let Some((sol, resid)) = fit else {
            return false;
        };
        let n_in = inlier.iter().filter(|&&k| k).count();
        if n_in < self.cfg.align_min_fixes {
            return false;
        }
        // Anchor: frame change of the state, covariance from the fit.
        let rms = (resid
            .iter()
            .zip(&inlier)
            .filter(|(_, &k)| k)
            .map(|(r, _)| r * r)
            .sum::<f64>()
            / n_in as f64)
            .sqrt();
        let mean_sigma = usable
            .iter()
            .zip(&inlier)
            .filter(|(_, &k)| k)
            .map(|((i, _), _)| self.held[*i].sigma)
            .sum::<f64>()
            / n_in as f64;
        let s_pos = rms.max(mean_sigma);
        let s_head = (s_pos / sol.spread_m.max(1.0)).min(0.5);
        let cur = [self.x[POS_E], self.x[POS_N]];
        let q = sol.apply(cur);
        self.x[POS_E] = q[0];
        self.x[POS_N] = q[1];
        self.x[HEADING] += sol.rotation_rad;
        for i in [POS_E, POS_N, HEADING, BIAS_E, BIAS_N] {
            for j in 0..N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
        }
        self.p[(POS_E, POS_E)] = s_pos * s_pos;
        self.p[(POS_N, POS_N)] = s_pos * s_pos;
        self.p[(HEADING, HEADING)] = s_head * s_head;
        let vb = self.cfg.gps_bias_share * mean_sigma * mean_sigma;
        self.p[(BIAS_E, BIAS_E)] = vb;
        self.p[(BIAS_N, BIAS_N)] = vb;
        self.sigma_gps_ema = mean_sigma;
        self.anchored = true;
        // Re-express the points so far on Earth.
        let frame = self.frame;
        for p in &mut self.points {
            let q = sol.apply(p.position_m);
            p.position_m = q;
            p.heading_rad = wrap_pi(p.heading_rad + sol.rotation_rad);
            p.sigma_m = (p.sigma_m.powi(2) + s_pos * s_pos).sqrt();
            p.geo = frame.map(|f| f.to_geo([q[0], q[1], p.up_m]));
        }
        self.track_revision += 1;
        self.revised_from_t_s = self.points.first().map_or(f64::NAN, |p| p.t_s);
        // The history (for the smoother) starts at the anchoring.
        self.history.clear();
        // Decide the held fixes: inliers accepted, outliers counted; later-than-last-stride
        // fixes go through the normal update.
        let held = std::mem::take(&mut self.held);
        let used: std::collections::HashSet<usize> = usable.iter().map(|(i, _)| *i).collect();
        let mut last_in: Option<&PendingFix> = None;
        for (k, (i, _)) in usable.iter().enumerate() {
            if inlier[k] {
                self.counts.accepted += 1;
                last_in = Some(&held[*i]);
            } else {
                self.counts.alignment_outlier += 1;
            }
        }
        if let Some(f) = last_in.cloned() {
            self.accept_bookkeeping(&f);
        }
        for (i, f) in held.into_iter().enumerate() {
            if !used.contains(&i) {
                match self.update(f) {
                    GateDecision::Accepted { .. } | GateDecision::Reanchored => {
                        self.counts.accepted += 1
                    }
                    GateDecision::Rejected { reason } => self.counts.count_reject(reason),
                    GateDecision::Pending => {}
                }
            }
        }
        if let Some(l) = self.last_ins {
            if self.cfg.keep_history {
                self.history.push(HistoryEntry {
                    x_pred: self.x,
                    p_pred: self.p,
                    f: Mat8::identity(),
                    x_filt: self.x,
                    p_filt: self.p,
                    up_m: l.position_m[2],
                    ins_heading_rad: l.heading_rad,
                });
            }
        }
        tracing::debug!(fixes = n_in, extent_m = extent, "fusion anchored on GPS");
        true
    }

    /// The result of the trip so far (the live filter's points).
    pub fn finish(self) -> FusionResult {
        let estimate = self.estimate();
        let counts = self.counts();
        let distance_m = self.distance_m();
        FusionResult {
            estimate,
            counts,
            frame: if self.anchored { self.frame } else { None },
            gps_distance_m: self.gps_distance_m,
            distance_m,
            longest_straight_gps_m: self.longest_straight_gps_m,
            turned_gps_rad: self.turned_gps_rad,
            step_samples: {
                let k = 1.0 + self.x[SCALE];
                self.step_samples
                    .into_iter()
                    .map(|s| StepSample {
                        step_length_m: k * s.step_length_m,
                        ..s
                    })
                    .collect()
            },
            profile_applied: self.priors.from_profile,
            points: self.points,
        }
    }

    /// The Rauch-Tung-Striebel smoother over the strides since anchoring (needs
    /// [`FusionConfig::keep_history`]; without it, the same as [`Fusion::finish`]). The
    /// points before anchoring keep their live values.
    pub fn smooth(self) -> FusionResult {
        let n = self.history.len();
        if n < 2 {
            return self.finish();
        }
        let mut xs: Vec<Vec8> = self.history.iter().map(|h| h.x_filt).collect();
        let mut ps: Vec<Mat8> = self.history.iter().map(|h| h.p_filt).collect();
        for k in (0..n - 1).rev() {
            let next = &self.history[k + 1];
            let Some(p_pred_inv) = next.p_pred.try_inverse() else {
                continue;
            };
            let c = ps[k] * next.f.transpose() * p_pred_inv;
            let dx = xs[k + 1] - next.x_pred;
            let dp = ps[k + 1] - next.p_pred;
            xs[k] += c * dx;
            ps[k] += c * dp * c.transpose();
        }
        let frame = self.frame;
        let start = self.points.len() - n;
        let mut out = self.clone();
        for (i, (x, p)) in xs.iter().zip(&ps).enumerate() {
            let h = &self.history[i];
            let pt = &mut out.points[start + i];
            pt.position_m = [x[POS_E], x[POS_N]];
            let tr = 0.5 * (p[(0, 0)] + p[(1, 1)]);
            let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(0, 1)];
            pt.sigma_m = (tr + (tr * tr - det).max(0.0).sqrt()).max(0.0).sqrt();
            pt.heading_rad = wrap_pi(h.ins_heading_rad + x[HEADING]);
            pt.geo = frame.map(|f| f.to_geo([x[POS_E], x[POS_N], h.up_m]));
        }
        out.finish()
    }
}

/// A 2-D rigid transform `q = R(rotation) (p - c_p) + c_q`.
struct Rigid {
    rotation_rad: f64,
    c_p: [f64; 2],
    c_q: [f64; 2],
    /// RMS distance of the INS points from their centroid, m.
    spread_m: f64,
}

impl Rigid {
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let r = rot(self.rotation_rad, [p[0] - self.c_p[0], p[1] - self.c_p[1]]);
        [r[0] + self.c_q[0], r[1] + self.c_q[1]]
    }
}

/// Weighted least-squares rotation + translation of the track points onto the fixes (2-D
/// Procrustes), over the inliers.
fn fit_rigid(pairs: &[(usize, [f64; 2])], fixes: &[PendingFix], inlier: &[bool]) -> Option<Rigid> {
    let mut wsum = 0.0;
    let mut cp = [0.0; 2];
    let mut cq = [0.0; 2];
    for ((i, p), &k) in pairs.iter().zip(inlier) {
        if !k {
            continue;
        }
        let w = 1.0 / fixes[*i].sigma.powi(2);
        wsum += w;
        for j in 0..2 {
            cp[j] += w * p[j];
            cq[j] += w * fixes[*i].enu[j];
        }
    }
    if wsum <= 0.0 {
        return None;
    }
    cp = cp.map(|v| v / wsum);
    cq = cq.map(|v| v / wsum);
    let (mut dot, mut cross, mut spread) = (0.0, 0.0, 0.0);
    for ((i, p), &k) in pairs.iter().zip(inlier) {
        if !k {
            continue;
        }
        let w = 1.0 / fixes[*i].sigma.powi(2);
        let a = [p[0] - cp[0], p[1] - cp[1]];
        let b = [fixes[*i].enu[0] - cq[0], fixes[*i].enu[1] - cq[1]];
        dot += w * (a[0] * b[0] + a[1] * b[1]);
        cross += w * (a[0] * b[1] - a[1] * b[0]);
        spread += w * (a[0] * a[0] + a[1] * a[1]);
    }
    if dot == 0.0 && cross == 0.0 {
        return None;
    }
    Some(Rigid {
        rotation_rad: cross.atan2(dot),
        c_p: cp,
        c_q: cq,
        spread_m: (spread / wsum).sqrt(),
    })
}

/// Runs the filter over a finished trip: strides and fixes put in time order by
/// [`super::TimeMerge`] (a fix is pushed after the first stride at or after its time, as the
/// live filter sees it; [`super::LiveFusion`] uses the same step). With `smooth`, the points since
/// anchoring come from the smoother.
pub fn fuse_trip(
    cfg: &FusionConfig,
    priors: Priors,
    track: &[StrideRecord],
    fixes: &[GpsFix],
    smooth: bool,
) -> Result<FusionResult, LearnError> {
    let mut cfg = cfg.clone();
    cfg.keep_history |= smooth;
    let mut f = Fusion::new(cfg, priors)?;
    let mut merge = super::TimeMerge::default();
    for fix in fixes {
        merge.push_fix(*fix);
    }
    for s in track {
        merge.push_stride(*s);
    }
    while let Some(item) = merge.finish() {
        match item {
            super::Merged::Fix(fix) => {
                f.push_fix(&fix);
            }
            super::Merged::Stride(s) => {
                f.push_stride(&s);
            }
        }
    }
    Ok(if smooth { f.smooth() } else { f.finish() })
}
