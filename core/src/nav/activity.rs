//! What the walker was doing, stride by stride, and which floor they are on.
//!
//! Each stride is classified from its own geometry and timing: horizontal length, height
//! change, duration (and so speed), and the direction it went relative to where the foot
//! points. Floors come from the cumulative height change of the stair strides only (a slope
//! walked is not a floor), in storeys of [`FLOOR_HEIGHT_M`]. The rules and their limits are in
//! `docs/navigation.md`.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::ekf::wrap_pi;
use super::output::StrideRecord;

/// What a stride was.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activity {
    /// The foot lifted and came down about where it was (shuffling, stepping in place), or the
    /// start of the trip.
    Still,
    /// Walking on the level (or a slope).
    #[default]
    Walk,
    /// Running.
    Run,
    /// Climbing stairs.
    StairsUp,
    /// Going down stairs.
    StairsDown,
    /// A step to the side (the foot moved across the way it points).
    SideStep,
    /// A step backwards.
    Backwards,
}

impl Activity {
    /// Every activity.
    pub const ALL: [Activity; 7] = [
        Activity::Still,
        Activity::Walk,
        Activity::Run,
        Activity::StairsUp,
        Activity::StairsDown,
        Activity::SideStep,
        Activity::Backwards,
    ];

    /// The name used in JSON, the database and tables.
    pub fn name(self) -> &'static str {
        match self {
            Activity::Still => "still",
            Activity::Walk => "walk",
            Activity::Run => "run",
            Activity::StairsUp => "stairs-up",
            Activity::StairsDown => "stairs-down",
            Activity::SideStep => "side-step",
            Activity::Backwards => "backwards",
        }
    }

    /// A stair stride.
    pub fn is_stairs(self) -> bool {
        matches!(self, Activity::StairsUp | Activity::StairsDown)
    }
}

impl fmt::Display for Activity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name given is not an activity.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown activity {got:?}; expected one of: {expected}")]
pub struct UnknownActivity {
    /// What was given.
    pub got: String,
    /// The accepted names.
    pub expected: String,
}

impl FromStr for Activity {
    type Err = UnknownActivity;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Activity::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| UnknownActivity {
                got: s.to_owned(),
                expected: Activity::ALL.map(Activity::name).join(", "),
            })
    }
}

/// Height of one storey, m (residential 2.7-3.0 m, offices 3-4 m).
pub const FLOOR_HEIGHT_M: f64 = 3.0;
/// A stride shorter than this (horizontally) with little height change is [`Activity::Still`], m.
pub const STILL_MAX_STRIDE_M: f64 = 0.15;
/// A stride that rises or falls more than this is on stairs (two risers of at least 0.1 m per
/// stride of one foot) ...
pub const STAIR_MIN_RISE_M: f64 = 0.15;
/// ... and is steeper than this (rise over run; ramps are at most 1:12, streets below 0.2).
pub const STAIR_MIN_GRADE: f64 = 0.25;
/// Running: faster than this, m/s (the walk-run transition is near 2 m/s) ...
pub const RUN_MIN_SPEED_M_S: f64 = 2.2;
/// ... with a stride shorter than this, s (running cadence is 150+ steps/min).
pub const RUN_MAX_STRIDE_S: f64 = 0.9;
/// A stride that went more than this far off the foot's direction is a side step, rad.
pub const SIDE_MIN_ANGLE_RAD: f64 = 60.0 * std::f64::consts::PI / 180.0;
/// A stride that went more than this far off the foot's direction is a step backwards, rad.
pub const BACK_MIN_ANGLE_RAD: f64 = 135.0 * std::f64::consts::PI / 180.0;
/// Shortest stride duration used for the speed, s (guards a division by a tiny interval).
const MIN_STRIDE_S: f64 = 0.2;

/// The activity of the stride from `prev` to `cur` (consecutive stance positions of one track).
/// `cur.heading_rad` is the foot's direction: the first stride defines the frame, so a trip that
/// starts with a side step reads its later forward strides as side steps.
pub fn classify(prev: &StrideRecord, cur: &StrideRecord) -> Activity {
    let [de, dn, du] = [0, 1, 2].map(|i| cur.position_m[i] - prev.position_m[i]);
    let horizontal = de.hypot(dn);
    if du.abs() >= STAIR_MIN_RISE_M && du.abs() >= STAIR_MIN_GRADE * horizontal {
        return if du > 0.0 {
            Activity::StairsUp
        } else {
            Activity::StairsDown
        };
    }
    if horizontal < STILL_MAX_STRIDE_M {
        return Activity::Still;
    }
    let off = wrap_pi(dn.atan2(de) - cur.heading_rad).abs();
    if off >= BACK_MIN_ANGLE_RAD {
        return Activity::Backwards;
    }
    if off >= SIDE_MIN_ANGLE_RAD {
        return Activity::SideStep;
    }
    let dt = (cur.t_s - prev.t_s).max(MIN_STRIDE_S);
    if horizontal / dt >= RUN_MIN_SPEED_M_S && dt <= RUN_MAX_STRIDE_S {
        Activity::Run
    } else {
        Activity::Walk
    }
}

/// The floor (storeys from the start, up positive) after a net stair height of `stairs_m`.
pub fn floor_of(stairs_m: f64) -> i32 {
    let f = (stairs_m / FLOOR_HEIGHT_M).round();
    if f.is_finite() {
        f.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    } else {
        0
    }
}

/// Sets `activity` and `floor` of every record of a track (the first, the start, is still on
/// floor 0); returns the net height climbed on stairs, m.
pub fn annotate(track: &mut [StrideRecord]) -> f64 {
    let mut stairs_m = 0.0;
    if let Some(first) = track.first_mut() {
        first.activity = Activity::Still;
        first.floor = 0;
    }
    for k in 1..track.len() {
        let a = classify(&track[k - 1], &track[k]);
        if a.is_stairs() {
            stairs_m += track[k].position_m[2] - track[k - 1].position_m[2];
        }
        track[k].activity = a;
        track[k].floor = floor_of(stairs_m);
    }
    stairs_m
}

/// The net height of the stair strides of an annotated track, m.
pub fn stairs_height_m(track: &[StrideRecord]) -> f64 {
    track
        .windows(2)
        .filter(|w| w[1].activity.is_stairs())
        .map(|w| w[1].position_m[2] - w[0].position_m[2])
        .sum()
}

/// Strides per activity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActivityCounts {
    /// [`Activity::Still`] strides.
    pub still: u32,
    /// [`Activity::Walk`] strides.
    pub walk: u32,
    /// [`Activity::Run`] strides.
    pub run: u32,
    /// [`Activity::StairsUp`] strides.
    pub stairs_up: u32,
    /// [`Activity::StairsDown`] strides.
    pub stairs_down: u32,
    /// [`Activity::SideStep`] strides.
    pub side_step: u32,
    /// [`Activity::Backwards`] strides.
    pub backwards: u32,
}

impl ActivityCounts {
    /// Counts the strides of a track (the first record, the start, is not a stride).
    pub fn of_track(track: &[StrideRecord]) -> Self {
        let mut c = ActivityCounts::default();
        for r in track.iter().skip(1) {
            *c.get_mut(r.activity) += 1;
        }
        c
    }

    /// The count of one activity.
    pub fn get(&self, a: Activity) -> u32 {
        match a {
            Activity::Still => self.still,
            Activity::Walk => self.walk,
            Activity::Run => self.run,
            Activity::StairsUp => self.stairs_up,
            Activity::StairsDown => self.stairs_down,
            Activity::SideStep => self.side_step,
            Activity::Backwards => self.backwards,
        }
    }

    fn get_mut(&mut self, a: Activity) -> &mut u32 {
        match a {
            Activity::Still => &mut self.still,
            Activity::Walk => &mut self.walk,
            Activity::Run => &mut self.run,
            Activity::StairsUp => &mut self.stairs_up,
            Activity::StairsDown => &mut self.stairs_down,
            Activity::SideStep => &mut self.side_step,
            Activity::Backwards => &mut self.backwards,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, e: f64, n: f64, u: f64, heading: f64) -> StrideRecord {
        StrideRecord {
            t_s: t,
            position_m: [e, n, u],
            heading_rad: heading,
            sigma_m: [0.0; 3],
            activity: Activity::Walk,
            floor: 0,
        }
    }

    #[test]
    fn strides_are_classified_by_geometry_and_timing() {
        let o = rec(0.0, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(classify(&o, &rec(1.1, 1.4, 0.0, 0.0, 0.0)), Activity::Walk);
        assert_eq!(classify(&o, &rec(0.75, 2.3, 0.0, 0.0, 0.0)), Activity::Run);
        // Fast walking: long strides, but a walking cadence.
        assert_eq!(classify(&o, &rec(1.0, 2.3, 0.0, 0.0, 0.0)), Activity::Walk);
        assert_eq!(
            classify(&o, &rec(1.2, 0.56, 0.0, 0.34, 0.0)),
            Activity::StairsUp
        );
        assert_eq!(
            classify(&o, &rec(1.2, 0.56, 0.0, -0.34, 0.0)),
            Activity::StairsDown
        );
        // A steep street is not stairs.
        assert_eq!(classify(&o, &rec(1.1, 1.4, 0.0, 0.2, 0.0)), Activity::Walk);
        assert_eq!(
            classify(&o, &rec(1.0, 0.05, 0.03, 0.0, 0.0)),
            Activity::Still
        );
        assert_eq!(
            classify(&o, &rec(1.0, 0.0, 0.5, 0.0, 0.0)),
            Activity::SideStep
        );
        assert_eq!(
            classify(&o, &rec(1.0, -0.6, 0.0, 0.0, 0.0)),
            Activity::Backwards
        );
        // Forward after a turn: the foot points where it goes.
        let h: f64 = 2.0;
        assert_eq!(
            classify(&o, &rec(1.1, 1.4 * h.cos(), 1.4 * h.sin(), 0.0, h)),
            Activity::Walk
        );
    }

    #[test]
    fn floors_count_stair_height_only() {
        let mut track = vec![rec(0.0, 0.0, 0.0, 0.0, 0.0)];
        // 4 level strides up a slope of 0.1 (0.56 m), then 18 stair strides of 0.34 m (6.1 m).
        let (mut e, mut u, mut t) = (0.0, 0.0, 0.0);
        for _ in 0..4 {
            (e, u, t) = (e + 1.4, u + 0.14, t + 1.1);
            track.push(rec(t, e, 0.0, u, 0.0));
        }
        for _ in 0..18 {
            (e, u, t) = (e + 0.56, u + 0.34, t + 1.2);
            track.push(rec(t, e, 0.0, u, 0.0));
        }
        let stairs = annotate(&mut track);
        assert!((stairs - 18.0 * 0.34).abs() < 1e-9);
        assert_eq!(track.last().map(|r| r.floor), Some(2));
        let c = ActivityCounts::of_track(&track);
        assert_eq!((c.walk, c.stairs_up, c.still), (4, 18, 0));
        assert_eq!(track[0].activity, Activity::Still);
        assert_eq!("stairs-up".parse::<Activity>(), Ok(Activity::StairsUp));
        assert!("climb".parse::<Activity>().is_err());
    }
}
