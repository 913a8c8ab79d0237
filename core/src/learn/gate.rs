//! The GPS gate: which fixes the fusion may use, and the count of every decision.
//!
//! In order, a fix is rejected when
//! 1. a number is not finite or out of range, or the accuracy is not positive
//!    ([`RejectReason::Invalid`]);
//! 2. its reported accuracy is worse than [`GateConfig::max_h_acc_m`] ([`RejectReason::PoorAccuracy`]);
//! 3. its time does not advance past the previous fix's ([`RejectReason::OutOfOrder`]);
//! 4. reaching it from the last accepted fix (within [`GateConfig::speed_window_s`]) needs more
//!    than [`GateConfig::max_speed_mps`] plus three sigmas of both fixes ([`RejectReason::Speed`]);
//! 5. once the filter is anchored, its innovation `nu` against the predicted track fails the
//!    chi-square test `nu^T S^-1 nu <= chi2_threshold` (2 degrees of freedom; 13.8 = 99.9 %)
//!    ([`RejectReason::Innovation`]).
//!
//! Never a lock-out: when [`GateConfig::reanchor_after`] consecutive fixes over at least
//! [`GateConfig::reanchor_min_s`] fail only the innovation test and agree with each other
//! (spread within [`GateConfig::reanchor_spread_sigmas`] of their accuracy), the filter trusts
//! them over its prediction and re-anchors on them ([`GateCounts::reanchors`]).

use serde::{Deserialize, Serialize};

use super::error::LearnError;
use crate::types::GpsFix;

/// The gate's thresholds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GateConfig {
    /// Chi-square threshold on the 2-D innovation (13.8 = 99.9 %, 9.21 = 99 %).
    pub chi2_threshold: f64,
    /// Worst reported horizontal accuracy (68 % radius) that is used, m.
    pub max_h_acc_m: f64,
    /// Fastest plausible pedestrian speed, m/s (running included).
    pub max_speed_mps: f64,
    /// The speed test looks back at most this far to the last accepted fix, s.
    pub speed_window_s: f64,
    /// Consecutive innovation rejections that re-anchor the filter.
    pub reanchor_after: u32,
    /// ... spanning at least this long, s.
    pub reanchor_min_s: f64,
    /// ... whose positions agree within this many sigmas of their accuracy.
    pub reanchor_spread_sigmas: f64,
}

impl Default for GateConfig {
    fn default() -> Self {
        Self {
            chi2_threshold: 13.8,
            max_h_acc_m: 30.0,
            max_speed_mps: 7.0,
            speed_window_s: 30.0,
            reanchor_after: 8,
            reanchor_min_s: 6.0,
            reanchor_spread_sigmas: 3.0,
        }
    }
}

impl GateConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), LearnError> {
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
            "gate.chi2_threshold",
            self.chi2_threshold,
            self.chi2_threshold > 0.0,
            "> 0",
        )?;
        c(
            "gate.max_h_acc_m",
            self.max_h_acc_m,
            self.max_h_acc_m > 0.0,
            "> 0",
        )?;
        c(
            "gate.max_speed_mps",
            self.max_speed_mps,
            self.max_speed_mps > 0.0,
            "> 0",
        )?;
        c(
            "gate.speed_window_s",
            self.speed_window_s,
            self.speed_window_s >= 0.0,
            ">= 0",
        )?;
        c(
            "gate.reanchor_after",
            f64::from(self.reanchor_after),
            self.reanchor_after >= 2,
            ">= 2",
        )?;
        c(
            "gate.reanchor_min_s",
            self.reanchor_min_s,
            self.reanchor_min_s >= 0.0,
            ">= 0",
        )?;
        c(
            "gate.reanchor_spread_sigmas",
            self.reanchor_spread_sigmas,
            self.reanchor_spread_sigmas > 0.0,
            "> 0",
        )
    }
}

/// Why a fix was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// A number not finite or out of range, or a non-positive accuracy.
    Invalid,
    /// Reported accuracy worse than the limit.
    PoorAccuracy,
    /// Time not after the previous fix's.
    OutOfOrder,
    /// Implausibly far from the last accepted fix for the time between them.
    Speed,
    /// Failed the chi-square test against the predicted track.
    Innovation,
    /// Left out when the track was first laid on the fixes: an outlier of the fit, or older
    /// than the fixes the alignment keeps (the last 10 minutes).
    AlignmentOutlier,
}

/// What the gate did with one fix.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "decision")]
pub enum GateDecision {
    /// Used by the filter.
    Accepted {
        /// Normalised innovation squared (chi-square, 2 dof).
        chi2: f64,
    },
    /// Used after a run of consistent rejections: the filter re-anchored on it.
    Reanchored,
    /// Held until the track is long enough to lay on the fixes (heading still unknown).
    Pending,
    /// Not used.
    Rejected {
        /// Why.
        reason: RejectReason,
    },
}

/// Every decision of the gate, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GateCounts {
    /// Fixes seen.
    pub seen: u32,
    /// Fixes used (re-anchoring ones included).
    pub accepted: u32,
    /// Rejected: invalid numbers.
    pub invalid: u32,
    /// Rejected: poor accuracy.
    pub poor_accuracy: u32,
    /// Rejected: time not advancing.
    pub out_of_order: u32,
    /// Rejected: implausible speed.
    pub speed: u32,
    /// Rejected: chi-square innovation test.
    pub innovation: u32,
    /// Rejected: outlier of the initial alignment.
    pub alignment_outlier: u32,
    /// Re-anchorings after a run of consistent rejected fixes.
    pub reanchors: u32,
    /// Fixes still pending (received before the track could be anchored and not yet decided).
    pub pending: u32,
    /// What the fusion did with the fixes' Doppler speed and course.
    #[serde(default)]
    pub doppler: DopplerCounts,
}

/// The decisions on the Doppler velocity carried by fixes (speed as a scale measurement,
/// course as a heading measurement), counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DopplerCounts {
    /// Fixes that carried a velocity (of those that passed the position gate's checks 1-3).
    pub seen: u32,
    /// Velocity with a number not finite or out of range, or an absurd accuracy: ignored.
    pub invalid: u32,
    /// Speeds used as a scale measurement.
    pub speed_used: u32,
    /// Speeds not used: walking too slowly, or no stride to compare with.
    pub speed_skipped: u32,
    /// Speeds rejected by their chi-square test against the stride speed.
    pub speed_rejected: u32,
    /// Courses used as a heading measurement.
    pub bearing_used: u32,
    /// Courses not used: too slow, turning, accuracy too poor, or the track not yet on Earth.
    pub bearing_skipped: u32,
    /// Courses rejected by their chi-square test against the stride direction.
    pub bearing_rejected: u32,
}

impl GateCounts {
    /// All rejections.
    pub fn rejected(&self) -> u32 {
        self.invalid
            + self.poor_accuracy
            + self.out_of_order
            + self.speed
            + self.innovation
            + self.alignment_outlier
    }

    pub(crate) fn count_reject(&mut self, r: RejectReason) {
        match r {
            RejectReason::Invalid => self.invalid += 1,
            RejectReason::PoorAccuracy => self.poor_accuracy += 1,
            RejectReason::OutOfOrder => self.out_of_order += 1,
            RejectReason::Speed => self.speed += 1,
            RejectReason::Innovation => self.innovation += 1,
            RejectReason::AlignmentOutlier => self.alignment_outlier += 1,
        }
    }
}

/// Per-axis 1-sigma of a fix from its reported accuracy (a 68 % radius of a 2-D Gaussian is
/// 1.51 sigma per axis), m.
pub fn sigma_per_axis_m(h_acc_m: f64) -> f64 {
    h_acc_m / 1.51
}

/// Checks 1-3 of the gate (no state but the previous fix's time).
pub(crate) fn check_fix(
    cfg: &GateConfig,
    f: &GpsFix,
    prev_t_s: Option<f64>,
) -> Result<(), RejectReason> {
    let finite = [f.t_s, f.lat_deg, f.lon_deg, f.alt_m, f.h_acc_m]
        .iter()
        .all(|v| v.is_finite());
    if !finite
        || f.lat_deg.abs() > 90.0
        || f.lon_deg.abs() > 180.0
        || !(-11_000.0..=100_000.0).contains(&f.alt_m)
        || f.h_acc_m <= 0.0
        || f.h_acc_m > 10_000.0
    {
        return Err(RejectReason::Invalid);
    }
    if f.h_acc_m > cfg.max_h_acc_m {
        return Err(RejectReason::PoorAccuracy);
    }
    if prev_t_s.is_some_and(|p| f.t_s <= p) {
        return Err(RejectReason::OutOfOrder);
    }
    Ok(())
}

/// Check 4: is `d_m` metres in `dt_s` seconds between fixes of these accuracies plausible?
pub(crate) fn speed_plausible(
    cfg: &GateConfig,
    d_m: f64,
    dt_s: f64,
    h_acc_a_m: f64,
    h_acc_b_m: f64,
) -> bool {
    if dt_s > cfg.speed_window_s {
        return true;
    }
    let sa = sigma_per_axis_m(h_acc_a_m);
    let sb = sigma_per_axis_m(h_acc_b_m);
    d_m <= cfg.max_speed_mps * dt_s + 3.0 * (sa * sa + sb * sb).sqrt() * std::f64::consts::SQRT_2
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t: f64, lat: f64, h: f64) -> GpsFix {
        GpsFix {
            t_s: t,
            lat_deg: lat,
            lon_deg: 8.0,
            alt_m: 100.0,
            h_acc_m: h,
            velocity: None,
        }
    }

    #[test]
    fn bad_numbers_accuracy_and_time_are_rejected_with_their_reason() {
        let c = GateConfig::default();
        assert_eq!(check_fix(&c, &fix(1.0, 41.0, 3.0), None), Ok(()));
        assert_eq!(
            check_fix(&c, &fix(f64::NAN, 41.0, 3.0), None),
            Err(RejectReason::Invalid)
        );
        assert_eq!(
            check_fix(&c, &fix(1.0, 95.0, 3.0), None),
            Err(RejectReason::Invalid)
        );
        assert_eq!(
            check_fix(&c, &fix(1.0, 41.0, 0.0), None),
            Err(RejectReason::Invalid)
        );
        assert_eq!(
            check_fix(&c, &fix(1.0, 41.0, -2.0), None),
            Err(RejectReason::Invalid)
        );
        assert_eq!(
            check_fix(&c, &fix(1.0, 41.0, 80.0), None),
            Err(RejectReason::PoorAccuracy)
        );
        assert_eq!(
            check_fix(&c, &fix(1.0, 41.0, 3.0), Some(1.0)),
            Err(RejectReason::OutOfOrder)
        );
    }

    #[test]
    fn speed_test_allows_walking_and_fix_noise_but_not_jumps() {
        let c = GateConfig::default();
        assert!(speed_plausible(&c, 1.5, 1.0, 4.0, 4.0));
        assert!(speed_plausible(&c, 15.0, 1.0, 4.0, 4.0));
        assert!(!speed_plausible(&c, 40.0, 1.0, 4.0, 4.0));
        // After a long gap the test does not apply (re-acquisition).
        assert!(speed_plausible(&c, 400.0, 60.0, 4.0, 4.0));
    }
}
