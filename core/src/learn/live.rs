//! GPS fusion in a live trip: the navigator's strides and the phone's fixes in arrival order,
//! fused positions and the fusion's state out.
//!
//! [`LiveFusion`] puts the two streams in order ([`TimeMerge`]), runs them through the gate
//! and the live filter ([`Fusion`], started from the module's learned profile when there is
//! one) and reports:
//! - a [`LivePoint`] per stride (position with its 1-sigma radius, on Earth once anchored,
//!   and the corrected running distance), once the stride may be fused;
//! - a [`LiveFusionStatus`] whenever the [`FusionPhase`] or the gate's counts change;
//! - a [`LiveFusionEvent::Revised`] when positions already handed out changed: at anchoring
//!   (the strides before it were in the foot navigation's frame; now every one is on Earth)
//!   and at a re-anchoring after GPS came back far from the coasting track (the strides since
//!   the last good fix take their share of the correction). The revised track is
//!   [`LiveFusion::track`] (a map redraws the trip so far from it); the count is
//!   [`LiveFusionStatus::track_revision`].
//!
//! Phases: `Off` (no fix received: foot navigation, corrected by the profile if one is
//! applied), `Waiting` (fixes arrive, the track is not yet laid on them), `Fusing` (an
//! accepted fix within [`LiveFusionConfig::gps_lost_after_s`]), `Coasting` (anchored, but no
//! accepted fix for that long: GPS lost, the filter goes on with the errors it learned, from
//! this trip's GPS and the profile). A rejected fix never moves the position.
//!
//! [`LiveFusion::finish`] flushes what is held and gives the trip's [`FusionResult`];
//! [`fused_summary`] turns it and the navigator's summary into the summary to store (the same
//! step `trips reprocess` with a profile uses).

use serde::{Deserialize, Serialize};

use super::error::LearnError;
use super::fusion::{FusedPoint, Fusion, FusionConfig, FusionResult, Priors};
use super::gate::{GateCounts, GateDecision};
use super::merge::{Merged, TimeMerge, DEFAULT_MAX_FIX_DELAY_S};
use crate::nav::{NavSummary, StrideRecord};
use crate::types::GpsFix;

/// Tuning of the live fusion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LiveFusionConfig {
    /// The filter and its gate.
    pub fusion: FusionConfig,
    /// How long a stride waits for a fix after its time, s (see [`TimeMerge`]).
    pub max_fix_delay_s: f64,
    /// No accepted fix for this long (data time) after anchoring: GPS lost, coasting, s.
    pub gps_lost_after_s: f64,
}

impl Default for LiveFusionConfig {
    fn default() -> Self {
        Self {
            fusion: FusionConfig::default(),
            max_fix_delay_s: DEFAULT_MAX_FIX_DELAY_S,
            gps_lost_after_s: 10.0,
        }
    }
}

/// What the fusion is doing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "phase")]
pub enum FusionPhase {
    /// No GPS fix received yet: foot navigation (with the profile's corrections if applied).
    #[default]
    Off,
    /// Fixes arrive but the track is not laid on them yet (walk on with good GPS).
    Waiting,
    /// GPS and foot navigation are fused.
    Fusing {
        /// How far the newest accepted fix moved the position, m.
        last_correction_m: f64,
    },
    /// GPS lost after anchoring: coasting on the learned errors.
    Coasting {
        /// Data time of the last accepted fix, s.
        since_t_s: f64,
    },
}

impl FusionPhase {
    fn same_kind(&self, o: &FusionPhase) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(o)
    }
}

/// The fusion's state and the gate's counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LiveFusionStatus {
    /// The phase.
    pub phase: FusionPhase,
    /// Every gate decision so far.
    pub counts: GateCounts,
    /// Fixes received (including those still waiting for their stride).
    pub fixes_received: u64,
    /// True when the filter started from a learned profile.
    pub profile_applied: bool,
    /// How many times positions already handed out were revised ([`LiveFusionEvent::Revised`]).
    #[serde(default)]
    pub track_revision: u64,
}

/// Positions already handed out were revised: redraw the trip from [`LiveFusion::track`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackRevision {
    /// The revision count ([`LiveFusionStatus::track_revision`]).
    pub revision: u64,
    /// Strides in the revised track.
    pub strides: u64,
    /// Time of the first stride whose position changed, s.
    pub from_t_s: f64,
}

/// A fused position, per stride.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LivePoint {
    /// The position (`geo` once anchored on GPS).
    pub point: FusedPoint,
    /// Distance walked so far, corrected (scale from the profile and GPS), m.
    pub distance_m: f64,
}

/// What [`LiveFusion`] hands out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LiveFusionEvent {
    /// The newest fused position.
    Position(LivePoint),
    /// The phase or the counts changed.
    Status(LiveFusionStatus),
    /// Positions handed out before were revised (see the module docs).
    Revised(TrackRevision),
}

/// The live fusion of one trip (see the module docs).
#[derive(Clone, Debug)]
pub struct LiveFusion {
    cfg: LiveFusionConfig,
    fusion: Fusion,
    merge: TimeMerge,
    profile_applied: bool,
    phase: FusionPhase,
    last_counts: GateCounts,
    last_accepted_t_s: Option<f64>,
    last_stride_t_s: f64,
    pushed_strides: u64,
    /// The newest stride through the filter: its navigator record, its fused point and the
    /// distance then (what [`LiveFusion::project`] starts from).
    last_fused: Option<(StrideRecord, LivePoint)>,
}

impl LiveFusion {
    /// A live fusion starting from `priors` (a module's [`super::Profile::priors`], or
    /// [`Priors::default`]).
    ///
    /// # Errors
    /// [`LearnError::InvalidConfig`] for a configuration or priors out of range.
    pub fn new(cfg: LiveFusionConfig, priors: Priors) -> Result<Self, LearnError> {
        if !(cfg.gps_lost_after_s.is_finite() && cfg.gps_lost_after_s > 0.0) {
            return Err(LearnError::InvalidConfig {
                field: "gps_lost_after_s",
                got: cfg.gps_lost_after_s,
                expected: "> 0",
            });
        }
        let profile_applied = priors.from_profile;
        let fusion = Fusion::new(cfg.fusion.clone(), priors)?;
        Ok(Self {
            merge: TimeMerge::new(cfg.max_fix_delay_s),
            cfg,
            fusion,
            profile_applied,
            phase: FusionPhase::Off,
            last_counts: GateCounts::default(),
            last_accepted_t_s: None,
            last_stride_t_s: f64::NEG_INFINITY,
            pushed_strides: 0,
            last_fused: None,
        })
    }

    /// True when the fused positions differ from the navigator's: a fix was received or a
    /// profile is applied. (Otherwise the navigator's own positions are the trip's.)
    pub fn is_active(&self) -> bool {
        self.profile_applied || self.merge.fixes_seen() > 0
    }

    /// True when the filter started from a learned profile.
    pub fn profile_applied(&self) -> bool {
        self.profile_applied
    }

    /// The state now.
    pub fn status(&self) -> LiveFusionStatus {
        LiveFusionStatus {
            phase: self.phase,
            counts: self.fusion.counts(),
            fixes_received: self.merge.fixes_seen(),
            profile_applied: self.profile_applied,
            track_revision: self.fusion.track_revision(),
        }
    }

    /// The fused track so far, one point per stride, in the filter's current frame (on Earth,
    /// `geo`, once anchored): after a [`LiveFusionEvent::Revised`], what a map redraws.
    pub fn track(&self) -> &[FusedPoint] {
        self.fusion.points()
    }

    /// The navigator's position `ins_position_m` (its frame, at `t_s`, e.g. a sample's or a
    /// stride's that is still waiting for its fix) carried onto the fused track: from the
    /// newest fused stride, the navigator's displacement since it rotated by the filter's
    /// heading correction and scaled by its distance scale. The distance stays the newest fused
    /// stride's (it grows stride by stride, so it never runs ahead of the trip's final, stored
    /// distance). `None` before the first fused stride. This is what a map shows between fused
    /// strides, at the navigator's rate.
    pub fn project(&self, t_s: f64, ins_position_m: [f64; 3]) -> Option<LivePoint> {
        let (ins, lp) = self.last_fused.as_ref()?;
        let k = 1.0 + self.fusion.estimate().scale.value;
        let rot = lp.point.heading_rad - ins.heading_rad;
        let d = [
            ins_position_m[0] - ins.position_m[0],
            ins_position_m[1] - ins.position_m[1],
        ];
        let (sn, cs) = rot.sin_cos();
        let de = k * (cs * d[0] - sn * d[1]);
        let dn = k * (sn * d[0] + cs * d[1]);
        let mut point = lp.point;
        point.t_s = t_s;
        point.position_m = [point.position_m[0] + de, point.position_m[1] + dn];
        point.up_m += ins_position_m[2] - ins.position_m[2];
        point.heading_rad = lp.point.heading_rad;
        point.geo = self
            .fusion
            .frame()
            .filter(|_| self.fusion.is_anchored())
            .map(|f| f.to_geo([point.position_m[0], point.position_m[1], point.up_m]));
        Some(LivePoint {
            point,
            distance_m: lp.distance_m,
        })
    }

    /// The first fused point's position (the start, in the filter's current frame), m.
    pub fn start_position_m(&self) -> Option<[f64; 2]> {
        self.fusion.points().first().map(|p| p.position_m)
    }

    /// Time of the newest stride that went into the filter, s.
    pub fn last_fused_t_s(&self) -> Option<f64> {
        (self.pushed_strides > 0).then_some(self.last_stride_t_s)
    }

    /// A fix from the phone (any order; `t_s` on the trip's clock).
    pub fn push_fix(&mut self, fix: &GpsFix, out: &mut Vec<LiveFusionEvent>) {
        self.merge.push_fix(*fix);
        self.run(false, out);
    }

    /// A stride from the navigator.
    pub fn push_stride(&mut self, s: &StrideRecord, out: &mut Vec<LiveFusionEvent>) {
        self.merge.push_stride(*s);
        self.run(false, out);
    }

    /// The data reached `t_s` (the newest sample's time): strides waiting for a fix may go.
    pub fn advance(&mut self, t_s: f64, out: &mut Vec<LiveFusionEvent>) {
        self.merge.advance(t_s);
        self.run(false, out);
    }

    fn run(&mut self, finishing: bool, out: &mut Vec<LiveFusionEvent>) {
        loop {
            let next = if finishing {
                self.merge.finish()
            } else {
                self.merge.pop()
            };
            let Some(item) = next else { break };
            let revision = self.fusion.track_revision();
            match item {
                Merged::Fix(f) => self.fuse_fix(&f),
                Merged::Stride(s) => {
                    let was_anchored = self.fusion.is_anchored();
                    let pts = self.fusion.push_stride(&s);
                    if s.t_s.is_finite() {
                        self.last_stride_t_s = self.last_stride_t_s.max(s.t_s);
                    }
                    self.pushed_strides += 1;
                    if !was_anchored && self.fusion.is_anchored() {
                        // Anchored on the held fixes, which end at about this stride.
                        self.last_accepted_t_s = Some(self.last_stride_t_s);
                    }
                    if let Some(p) = pts.last() {
                        let lp = LivePoint {
                            point: *p,
                            distance_m: self.fusion.distance_m(),
                        };
                        self.last_fused = Some((s, lp));
                        out.push(LiveFusionEvent::Position(lp));
                    }
                }
            }
            if self.fusion.track_revision() != revision {
                out.push(LiveFusionEvent::Revised(TrackRevision {
                    revision: self.fusion.track_revision(),
                    strides: self.fusion.points().len() as u64,
                    from_t_s: self.fusion.revised_from_t_s(),
                }));
            }
            self.update_phase(out);
        }
        self.update_phase(out);
    }

    fn fuse_fix(&mut self, f: &GpsFix) {
        let before = self.fusion.position_m();
        let was_anchored = self.fusion.is_anchored();
        let d = self.fusion.push_fix(f);
        let after = self.fusion.position_m();
        match d {
            GateDecision::Accepted { .. } | GateDecision::Reanchored => {
                self.last_accepted_t_s = Some(f.t_s);
                // The fix corrected the newest stride (it comes after it): project from there.
                if let (Some((_, lp)), Some(p), true) = (
                    self.last_fused.as_mut(),
                    self.fusion.points().last(),
                    self.fusion.is_anchored(),
                ) {
                    lp.point = *p;
                }
                if was_anchored {
                    self.phase = FusionPhase::Fusing {
                        last_correction_m: (after[0] - before[0]).hypot(after[1] - before[1]),
                    };
                }
            }
            GateDecision::Pending | GateDecision::Rejected { .. } => {}
        }
    }

    fn update_phase(&mut self, out: &mut Vec<LiveFusionEvent>) {
        let counts = self.fusion.counts();
        let received = self.merge.fixes_seen();
        let new = if !self.fusion.is_anchored() {
            if received == 0 {
                FusionPhase::Off
            } else {
                FusionPhase::Waiting
            }
        } else {
            let last = self.last_accepted_t_s.unwrap_or(self.last_stride_t_s);
            if self.last_stride_t_s - last > self.cfg.gps_lost_after_s {
                FusionPhase::Coasting { since_t_s: last }
            } else {
                match self.phase {
                    FusionPhase::Fusing { .. } => self.phase,
                    _ => FusionPhase::Fusing {
                        last_correction_m: 0.0,
                    },
                }
            }
        };
        let changed = !new.same_kind(&self.phase) || counts != self.last_counts;
        self.phase = new;
        if changed {
            self.last_counts = counts;
            out.push(LiveFusionEvent::Status(self.status()));
        }
    }

    /// The end of the trip: everything held is fused; the trip's result and the final status.
    pub fn finish(mut self, out: &mut Vec<LiveFusionEvent>) -> (FusionResult, LiveFusionStatus) {
        self.run(true, out);
        let status = self.status();
        (self.fusion.finish(), status)
    }
}

/// The summary to store for a trip that was fused: the navigator's `nav` summary with the
/// fused track (positions east/north from the first fused point once anchored, else in the
/// navigator's frame corrected by the priors; heights, activity and floors from the
/// navigator) and the corrected distance. Strides are matched by time; a stride the filter
/// ignored keeps its navigator values shifted onto the fused track.
pub fn fused_summary(nav: &NavSummary, fused: &FusionResult) -> NavSummary {
    let mut out = nav.clone();
    let Some(first) = fused.points.first() else {
        return out;
    };
    let o = first.position_m;
    let mut j = 0;
    let mut track = Vec::with_capacity(nav.track.len());
    let mut last_shift: Option<[f64; 2]> = None;
    for s in &nav.track {
        while j < fused.points.len() && fused.points[j].t_s < s.t_s {
            j += 1;
        }
        match fused.points.get(j).filter(|p| p.t_s == s.t_s) {
            Some(p) => {
                let e = p.position_m[0] - o[0];
                let n = p.position_m[1] - o[1];
                last_shift = Some([e - s.position_m[0], n - s.position_m[1]]);
                track.push(StrideRecord {
                    t_s: s.t_s,
                    position_m: [e, n, s.position_m[2]],
                    heading_rad: p.heading_rad,
                    sigma_m: [p.sigma_m, p.sigma_m, s.sigma_m[2]],
                    activity: s.activity,
                    floor: s.floor,
                });
                j += 1;
            }
            None => {
                let d = last_shift.unwrap_or([0.0, 0.0]);
                let mut r = *s;
                r.position_m[0] += d[0];
                r.position_m[1] += d[1];
                track.push(r);
            }
        }
    }
    if let Some(l) = track.last() {
        out.final_position_m = l.position_m;
    }
    out.distance_m = fused.distance_m;
    out.track = track;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::{GeoPoint, LocalFrame};

    fn walk(n: usize) -> Vec<StrideRecord> {
        (0..n)
            .map(|i| StrideRecord {
                t_s: 5.0 + i as f64,
                position_m: [1.4 * i as f64, 0.0, 0.0],
                heading_rad: 0.0,
                sigma_m: [0.1; 3],
                activity: Default::default(),
                floor: 0,
            })
            .collect()
    }

    /// An error-free fix at `t` of a walker going at 1.4 m/s from the frame's origin along
    /// `heading_rad` (counter-clockwise from east), starting at t = 5 s, `side_m` to the left
    /// of that line.
    fn fix_on_line(frame: &LocalFrame, heading_rad: f64, t: f64, side_m: f64) -> GpsFix {
        let d = 1.4 * (t - 5.0).max(0.0);
        let (c, s) = (heading_rad.cos(), heading_rad.sin());
        let g = frame.to_geo([d * c - side_m * s, d * s + side_m * c, 0.0]);
        GpsFix {
            t_s: t,
            lat_deg: g.lat_deg,
            lon_deg: g.lon_deg,
            alt_m: g.alt_m,
            h_acc_m: 3.0,
            velocity: None,
        }
    }

    #[test]
    fn positions_handed_out_before_anchoring_or_a_reanchoring_are_revised() {
        let frame = LocalFrame::new(GeoPoint {
            lat_deg: 46.0,
            lon_deg: 7.0,
            alt_m: 500.0,
        });
        // True path along north-east; GPS for 60 s, none for 60 s, then back 25 m to the side
        // of where the foot navigation (which drifted) says.
        let fix_at = |t: f64, side_m: f64| fix_on_line(&frame, 0.8, t, side_m);
        let mut lf =
            LiveFusion::new(LiveFusionConfig::default(), Priors::default()).expect("test value");
        let mut out = Vec::new();
        let mut revisions = Vec::new();
        let mut previous: Vec<FusedPoint> = Vec::new();
        let mut before_reanchor: Vec<FusedPoint> = Vec::new();
        for s in &walk(200) {
            if s.t_s < 65.0 {
                lf.push_fix(&fix_at(s.t_s + 0.5, 0.0), &mut out);
            } else if s.t_s >= 125.0 {
                lf.push_fix(&fix_at(s.t_s + 0.5, 25.0), &mut out);
            }
            lf.push_stride(s, &mut out);
            lf.advance(s.t_s + 0.3, &mut out);
            for e in out.drain(..) {
                if let LiveFusionEvent::Revised(r) = e {
                    revisions.push(r);
                    if r.revision == 2 {
                        // The track as it was just before.
                        before_reanchor.clone_from(&previous);
                    }
                }
            }
            previous = lf.track().to_vec();
        }
        assert!(revisions.len() >= 2, "{revisions:?}");
        // 1: the anchoring re-expresses every stride so far on Earth.
        let r1 = revisions[0];
        assert_eq!(r1.revision, 1);
        assert_eq!(r1.from_t_s, 5.0);
        assert!(r1.strides >= 20, "{r1:?}");
        // 2: the re-anchoring when GPS came back; the strides after the last good fix moved,
        // more the later they are; those before did not.
        let r2 = revisions[1];
        assert_eq!(r2.revision, 2);
        assert!(
            (64.0..=70.0).contains(&r2.from_t_s),
            "revised from {}",
            r2.from_t_s
        );
        let track = lf.track();
        assert_eq!(lf.status().track_revision, 2);
        let moved = |t: f64| {
            let a = track.iter().find(|p| p.t_s == t).expect("stride");
            let b = before_reanchor.iter().rev().find(|p| p.t_s == t);
            b.map(|b| (a.position_m[0] - b.position_m[0]).hypot(a.position_m[1] - b.position_m[1]))
        };
        assert!(moved(40.0).is_some_and(|m| m < 1e-9), "{:?}", moved(40.0));
        let (m_mid, m_late) = (moved(95.0), moved(120.0));
        assert!(
            m_mid.zip(m_late).is_some_and(|(a, b)| a > 2.0 && b > a),
            "{m_mid:?} {m_late:?}"
        );
        // The revised points carry their position on Earth.
        assert!(track.iter().all(|p| p.geo.is_some()));
    }

    #[test]
    fn phases_go_off_waiting_fusing_coasting_and_fixes_before_strides_are_fused_in_order() {
        let frame = LocalFrame::new(GeoPoint {
            lat_deg: 46.0,
            lon_deg: 7.0,
            alt_m: 500.0,
        });
        let truth_heading: f64 = 0.6;
        let fix_at = |t: f64| fix_on_line(&frame, truth_heading, t, 0.0);
        let mut lf =
            LiveFusion::new(LiveFusionConfig::default(), Priors::default()).expect("test value");
        let mut out = Vec::new();
        let strides = walk(120);
        let mut phases = Vec::new();
        for s in &strides {
            // GPS for the first 60 s (arriving ahead of the strides), then gone.
            if s.t_s < 65.0 {
                lf.push_fix(&fix_at(s.t_s + 0.5), &mut out);
            }
            lf.push_stride(s, &mut out);
            lf.advance(s.t_s + 0.3, &mut out);
        }
        let (res, end) = lf.clone().finish(&mut out);
        assert_eq!(end.counts, res.counts);
        for e in &out {
            if let LiveFusionEvent::Status(st) = e {
                if phases
                    .last()
                    .is_none_or(|p: &FusionPhase| !p.same_kind(&st.phase))
                {
                    phases.push(st.phase);
                }
            }
        }
        let kinds: Vec<&str> = phases
            .iter()
            .map(|p| match p {
                FusionPhase::Off => "off",
                FusionPhase::Waiting => "waiting",
                FusionPhase::Fusing { .. } => "fusing",
                FusionPhase::Coasting { .. } => "coasting",
            })
            .collect();
        assert_eq!(kinds, vec!["waiting", "fusing", "coasting"]);
        assert!(res.frame.is_some());
        assert_eq!(res.counts.rejected(), 0, "{:?}", res.counts);
        assert!(res.counts.accepted >= 55, "{:?}", res.counts);
        // The heading vs north was learned: the last position lies along the true heading.
        let last = res.points.last().expect("test value");
        let bearing = last.position_m[1].atan2(last.position_m[0]);
        assert!((bearing - truth_heading).abs() < 0.03, "{bearing}");
        // Every stride came out once, in time order, and the stored distance is the last one
        // published.
        let published: Vec<&LivePoint> = out
            .iter()
            .filter_map(|e| match e {
                LiveFusionEvent::Position(p) => Some(p),
                _ => None,
            })
            .collect();
        assert!(published
            .windows(2)
            .all(|w| w[0].point.t_s < w[1].point.t_s));
        let nav = NavSummary {
            method: crate::nav::Method::Ekf,
            distance_m: 1.4 * 119.0,
            strides: 120,
            steps: 240,
            duration_s: 125.0,
            final_position_m: strides[119].position_m,
            gap_s: 0.0,
            skipped_samples: 0,
            track: strides.clone(),
            activity: Default::default(),
            stairs_height_m: 0.0,
            floor: 0,
        };
        let stored = fused_summary(&nav, &res);
        assert_eq!(stored.track.len(), strides.len());
        assert_eq!(
            published.last().map(|p| p.distance_m),
            Some(stored.distance_m)
        );
    }

    #[test]
    fn positions_between_fused_strides_are_carried_onto_the_fused_track() {
        let mut lf =
            LiveFusion::new(LiveFusionConfig::default(), Priors::default()).expect("test value");
        let mut out = Vec::new();
        assert!(lf.project(1.0, [0.0; 3]).is_none());
        let w = walk(3);
        for s in &w {
            lf.push_stride(s, &mut out);
        }
        // Not anchored, no profile: the fused track is the navigator's own; half a stride on.
        let p = lf.project(7.5, [2.8 + 0.7, 0.0, 0.0]).expect("test value");
        assert!((p.point.position_m[0] - 3.5).abs() < 1e-9, "{p:?}");
        assert!((p.distance_m - 2.8).abs() < 1e-9, "{p:?}");
        assert!(p.point.geo.is_none());
    }

    #[test]
    fn without_gps_or_profile_the_fusion_is_not_active() {
        let lf =
            LiveFusion::new(LiveFusionConfig::default(), Priors::default()).expect("test value");
        assert!(!lf.is_active());
        assert_eq!(lf.status().phase, FusionPhase::Off);
        let p = Priors {
            from_profile: true,
            ..Priors::default()
        };
        assert!(LiveFusion::new(LiveFusionConfig::default(), p)
            .expect("test value")
            .is_active());
    }
}
