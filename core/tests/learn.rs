//! The learning layer end to end on the simulator: fusion accuracy against the truth (never
//! against GPS), the gate under outliers and bad input, re-anchoring after an outage, the
//! profile applied to a trip without GPS, the calibration walk's refusals.

use plasys_core::geo::{GeoPoint, LocalFrame};
use plasys_core::learn::{
    fuse_trip, CalibrationConfig, CalibrationMessage, CalibrationOutcome, CalibrationWalk, Fusion,
    FusionConfig, FusionResult, GateDecision, Priors, Profile, RefusalReason,
};
use plasys_core::nav::{navigate, Activity, NavConfig, NavSummary, StrideRecord};
use plasys_core::sim::{self, gps::geodetic_to_enu, Gait, Scenario, SimWalk, WalkSpec};
use plasys_core::GpsFix;

/// An outdoor walk on module 7 with GPS throughout (2 m sigma, `outliers` of the fixes wild).
fn sim_walk(distance_m: f64, seed: u64, outliers: f64) -> SimWalk {
    let mut spec = WalkSpec::new(Scenario::Outdoor, distance_m, Gait::Normal, seed);
    spec.module_seed = Some(7);
    spec.gps_outages = false;
    spec.gps_quality.outlier_rate = outliers;
    spec.gps_quality.sigma_m = Some(2.0);
    sim::simulate(&spec).expect("sim")
}

/// [`sim_walk`] navigated with the default configuration.
fn walk(distance_m: f64, seed: u64, outliers: f64) -> (SimWalk, NavSummary) {
    let w = sim_walk(distance_m, seed, outliers);
    let s = navigate(&NavConfig::default(), &w.samples).expect("nav");
    (w, s)
}

fn truth_at(w: &SimWalk, t: f64) -> [f64; 2] {
    let p = &w.truth.path_m;
    let i = ((t * sim::TRUTH_PATH_RATE_HZ).round() as usize).min(p.len() - 1);
    [p[i][1], p[i][2]]
}

fn errors(w: &SimWalk, r: &FusionResult) -> Vec<f64> {
    r.points
        .iter()
        .filter_map(|p| {
            let g = p.geo?;
            let e = geodetic_to_enu(w.gps_origin, [g.lat_deg, g.lon_deg, g.alt_m]);
            let t = truth_at(w, p.t_s);
            Some((e[0] - t[0]).hypot(e[1] - t[1]))
        })
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// The live filter over a walk with the default tuning and priors (no profile).
fn fuse_plain(track: &[StrideRecord], fixes: &[GpsFix]) -> FusionResult {
    fuse_trip(
        &FusionConfig::default(),
        Priors::default(),
        track,
        fixes,
        false,
    )
    .expect("fuse")
}

#[test]
fn fused_track_beats_the_gps_and_the_smoother_beats_the_live_filter() {
    let (w, s) = walk(400.0, 11, 0.01);
    let live = fuse_plain(&s.track, &w.gps);
    let smooth = fuse_trip(
        &FusionConfig::default(),
        Priors::default(),
        &s.track,
        &w.gps,
        true,
    )
    .expect("fuse");
    assert!(live.frame.is_some(), "not anchored");
    // Every stride on Earth, from the first.
    assert_eq!(errors(&w, &live).len(), s.track.len());
    let gps: Vec<f64> = w
        .gps
        .iter()
        .filter(|f| !w.truth.gps_outlier_t_s.contains(&f.t_s))
        .map(|f| {
            let e = geodetic_to_enu(w.gps_origin, [f.lat_deg, f.lon_deg, f.alt_m]);
            let t = truth_at(&w, f.t_s);
            (e[0] - t[0]).hypot(e[1] - t[1])
        })
        .collect();
    let (l, sm, g) = (
        rms(&errors(&w, &live)),
        rms(&errors(&w, &smooth)),
        rms(&gps),
    );
    assert!(l < g, "live fused RMS {l:.2} m vs GPS {g:.2} m");
    assert!(sm <= l * 1.02, "smoothed {sm:.2} m vs live {l:.2} m");
    // The reported sigma is honest: most errors within 3 sigma.
    let within = live
        .points
        .iter()
        .zip(errors(&w, &live))
        .filter(|(p, e)| *e <= 3.0 * p.sigma_m.max(0.5))
        .count();
    assert!(
        within as f64 >= 0.9 * live.points.len() as f64,
        "{within}/{}",
        live.points.len()
    );
}

#[test]
fn rejected_fixes_never_move_the_track_and_half_outliers_do_not_break_it() {
    for rate in [0.3, 0.5] {
        let (w, s) = walk(400.0, 12, rate);
        let mut f = Fusion::new(FusionConfig::default(), Priors::default()).expect("new");
        let mut j = 0;
        for st in &s.track {
            while j < w.gps.len() && w.gps[j].t_s <= st.t_s {
                let before = f.position_m();
                let d = f.push_fix(&w.gps[j]);
                if matches!(d, GateDecision::Rejected { .. }) {
                    assert_eq!(before, f.position_m(), "a rejected fix moved the state");
                }
                j += 1;
            }
            f.push_stride(st);
        }
        let r = f.finish();
        let c = r.counts;
        assert_eq!(c.seen as usize, w.gps.len());
        assert_eq!(c.accepted + c.rejected() + c.pending, c.seen, "{c:?}");
        // Most outliers are caught.
        let outliers = w.truth.gps_outlier_t_s.len() as u32;
        assert!(
            c.rejected() >= outliers * 8 / 10,
            "{c:?} vs {outliers} outliers"
        );
        let e = rms(&errors(&w, &r));
        assert!(e < 5.0, "rate {rate}: fused RMS {e:.2} m");
    }
}

#[test]
fn gps_is_never_locked_out_after_a_long_outage() {
    let (w, s) = walk(700.0, 13, 0.0);
    // GPS for 2 minutes, none for 5 minutes, then back.
    let fixes: Vec<GpsFix> = w
        .gps
        .iter()
        .copied()
        .filter(|f| f.t_s < 120.0 || f.t_s > 420.0)
        .collect();
    let r = fuse_plain(&s.track, &fixes);
    let end = errors(&w, &r);
    let tail = &end[end.len() - 20..];
    assert!(rms(tail) < 5.0, "after GPS came back: {:.2} m", rms(tail));
    assert!(
        r.counts.accepted as usize > fixes.len() * 8 / 10,
        "{:?}",
        r.counts
    );
}

#[test]
fn bad_fixes_are_counted_not_fatal() {
    let (w, s) = walk(150.0, 14, 0.0);
    let mut fixes = w.gps.clone();
    let good = fixes[10];
    let bad = [
        GpsFix {
            lat_deg: f64::NAN,
            ..good
        },
        GpsFix {
            lon_deg: 400.0,
            ..good
        },
        GpsFix {
            h_acc_m: 0.0,
            ..good
        },
        GpsFix {
            h_acc_m: -3.0,
            ..good
        },
        GpsFix {
            h_acc_m: f64::INFINITY,
            ..good
        },
        GpsFix {
            t_s: f64::NAN,
            ..good
        },
    ];
    for (k, b) in bad.iter().enumerate() {
        fixes.insert(20 + 2 * k, *b);
    }
    // A fix back in time (out of order).
    fixes.insert(40, GpsFix { t_s: 1.0, ..good });
    let r = fuse_plain(&s.track, &fixes);
    assert!(r.counts.invalid >= 6, "{:?}", r.counts);
    assert!(r.counts.out_of_order >= 1, "{:?}", r.counts);
    assert!(r.frame.is_some());
}

#[test]
fn a_profile_corrects_a_trip_without_gps_and_its_sigma_stays_honest() {
    let (w, s) = walk(500.0, 15, 0.0);
    let calib = fuse_plain(&s.track, &w.gps);
    let mut profile = Profile::new();
    profile.learn(&calib);
    assert_eq!(profile.walks, 1);
    let priors = profile.priors();
    assert!(priors.from_profile);
    // Another walk, no GPS at all: a local track, corrected, no position on Earth.
    let (_, s2) = walk(200.0, 16, 0.0);
    let r = fuse_trip(&FusionConfig::default(), priors, &s2.track, &[], false).expect("fuse");
    assert!(r.frame.is_none() && r.points.iter().all(|p| p.geo.is_none()));
    assert!(r.profile_applied);
    // Uncertainty grows along the walk (no GPS to hold it).
    let first = r.points[10].sigma_m;
    let last = r.points[r.points.len() - 1].sigma_m;
    assert!(last > first, "{first} -> {last}");
    // The corrected distance is the INS distance times the learned scale.
    let k = 1.0 + profile.scale_by_band.values().next().expect("band").value;
    assert!((r.distance_m / (k * s2.distance_m) - 1.0).abs() < 0.01);
}

#[test]
fn calibration_walk_refuses_with_reasons_and_says_what_is_wrong() {
    // Poor GPS: 50 m accuracy.
    let (w, s) = walk(300.0, 17, 0.0);
    let poor: Vec<GpsFix> = w
        .gps
        .iter()
        .map(|f| GpsFix {
            h_acc_m: 50.0,
            ..*f
        })
        .collect();
    let mut cal = CalibrationWalk::new(CalibrationConfig::default()).expect("cal");
    let mut said_poor = false;
    for f in poor.iter().take(20) {
        let p = cal.push_fix(f);
        said_poor |= p
            .messages
            .iter()
            .any(|m| matches!(m, CalibrationMessage::GpsPoor { .. }));
    }
    assert!(said_poor);
    match cal.finish() {
        CalibrationOutcome::Refused { reason, .. } => assert_eq!(reason, RefusalReason::NoGps),
        other => panic!("{other:?}"),
    }
    // Good GPS but too short.
    let mut cal = CalibrationWalk::new(CalibrationConfig::default()).expect("cal");
    let mut j = 0;
    for st in s.track.iter().take(60) {
        while j < w.gps.len() && w.gps[j].t_s <= st.t_s {
            cal.push_fix(&w.gps[j]);
            j += 1;
        }
        cal.push_stride(st);
    }
    match cal.finish() {
        CalibrationOutcome::Refused { reason, .. } => {
            assert!(
                matches!(reason, RefusalReason::TooShort { .. }),
                "{reason:?}"
            )
        }
        other => panic!("{other:?}"),
    }
}

/// Strides walking `loops` times around a circle of `radius_m` (1 stride/s, 1.2 m each) and
/// 1 Hz fixes on the same circle turned by 0.3 rad and placed at 41 N 8 W (INS and GPS
/// frames differ only by a rotation: a perfect alignment is possible).
fn circle_walk(radius_m: f64, loops: usize) -> (Vec<StrideRecord>, Vec<GpsFix>) {
    let frame = LocalFrame::new(GeoPoint::new(41.0, -8.0, 100.0).expect("origin"));
    let per_loop = (std::f64::consts::TAU * radius_m / 1.2).round() as usize;
    let (mut strides, mut fixes) = (Vec::new(), Vec::new());
    for k in 0..=per_loop * loops {
        let a = std::f64::consts::TAU * k as f64 / per_loop as f64;
        let p = [radius_m * a.sin(), radius_m * (1.0 - a.cos())];
        let (st, fix) = stride_and_fix(&frame, p, a, k as f64);
        strides.push(st);
        fixes.push(fix);
    }
    (strides, fixes)
}

/// A stride at INS position `p` (m) with heading `h` (rad) at `t_s`, and a perfect fix of it
/// (3 m accuracy) in a GPS frame turned by 0.3 rad from the INS frame.
fn stride_and_fix(frame: &LocalFrame, p: [f64; 2], h: f64, t_s: f64) -> (StrideRecord, GpsFix) {
    let (s, c) = 0.3f64.sin_cos();
    let g = frame.to_geo([c * p[0] - s * p[1], s * p[0] + c * p[1], 0.0]);
    (
        StrideRecord {
            t_s,
            position_m: [p[0], p[1], 0.0],
            heading_rad: h,
            sigma_m: [0.1; 3],
            activity: Activity::default(),
            floor: 0,
        },
        GpsFix {
            t_s,
            lat_deg: g.lat_deg,
            lon_deg: g.lon_deg,
            alt_m: g.alt_m,
            h_acc_m: 3.0,
            velocity: None,
        },
    )
}

#[test]
fn a_walk_round_a_small_block_anchors_on_gps() {
    // A 24 m wide loop: never 30 m from its start, but 34 m across its corners.
    let (strides, fixes) = circle_walk(12.0, 4);
    let r = fuse_plain(&strides, &fixes);
    assert!(r.frame.is_some(), "the loop never anchored: {:?}", r.counts);
    assert!(
        r.counts.accepted as f64 >= 0.95 * fixes.len() as f64,
        "{:?}",
        r.counts
    );
}

#[test]
fn fixes_held_before_anchoring_stay_bounded() {
    // 40 minutes pacing round a 6 m circle: too small to lay the track on the fixes, so
    // nothing anchors; the held fixes (and each stride's alignment attempt) stay bounded.
    let (strides, fixes) = circle_walk(3.0, 150);
    assert!(fixes.len() > 2000);
    let mut f = Fusion::new(FusionConfig::default(), Priors::default()).expect("fusion");
    let mut j = 0;
    for s in &strides {
        while j < fixes.len() && fixes[j].t_s <= s.t_s {
            f.push_fix(&fixes[j]);
            j += 1;
        }
        f.push_stride(s);
        assert!(f.counts().pending <= 600, "{:?}", f.counts());
    }
    assert!(!f.is_anchored());
    let c = f.counts();
    assert_eq!(c.seen, c.pending + c.alignment_outlier, "{c:?}");
}

fn walk_doppler(
    distance_m: f64,
    seed: u64,
    doppler: sim::gps::DopplerQuality,
) -> (SimWalk, NavSummary) {
    let mut spec = WalkSpec::new(Scenario::Outdoor, distance_m, Gait::Normal, seed);
    spec.module_seed = Some(7);
    spec.gps_outages = false;
    spec.gps_quality.sigma_m = Some(2.0);
    spec.gps_quality.doppler = doppler;
    let w = sim::simulate(&spec).expect("sim");
    let s = navigate(&NavConfig::default(), &w.samples).expect("nav");
    (w, s)
}

#[test]
fn doppler_variants_are_realistic_and_leave_the_positions_alone() {
    use sim::gps::DopplerQuality;
    let (none, _) = walk_doppler(300.0, 21, DopplerQuality::None);
    let (good, _) = walk_doppler(300.0, 21, DopplerQuality::Good);
    let (poor, _) = walk_doppler(300.0, 21, DopplerQuality::Poor);
    assert!(none.gps.iter().all(|f| f.velocity.is_none()));
    // The same seed's positions, with or without Doppler.
    assert_eq!(none.gps.len(), good.gps.len());
    for (a, b) in none.gps.iter().zip(&good.gps) {
        assert_eq!((a.t_s, a.lat_deg, a.lon_deg), (b.t_s, b.lat_deg, b.lon_deg));
    }
    // Speed error against the speed of the truth's body (the receiver is carried on the body,
    // not on the stepping foot), while walking: the receiver's noise only, and unbiased.
    let speed_err = |w: &SimWalk| {
        let e: Vec<f64> = w
            .gps
            .iter()
            .filter_map(|f| {
                let v = f.velocity?;
                let body = sim::gps::body_velocity_enu(
                    |t| {
                        let p = truth_at(w, t);
                        [p[0], p[1], 0.0]
                    },
                    f.t_s,
                );
                let truth = body[0].hypot(body[1]);
                let acc = v.speed_acc_mps.unwrap_or(0.3);
                // The norm of a noisy velocity is biased up by about acc^2 / 2v.
                (truth > 1.0).then_some(v.speed_mps - acc * acc / (2.0 * v.speed_mps) - truth)
            })
            .collect();
        assert!(e.len() > 100, "{}", e.len());
        (rms(&e), e.iter().sum::<f64>() / e.len() as f64)
    };
    let ((g, g_mean), (p, _)) = (speed_err(&good), speed_err(&poor));
    assert!(g < 0.12, "good speed rms {g}");
    assert!(g_mean.abs() < 0.015, "good speed bias {g_mean}");
    assert!(p > 2.0 * g && p < 0.8, "poor speed rms {p} vs good {g}");
    // The course's reported accuracy follows the speed's: a few degrees for a good receiver
    // at walking speed, none when standing.
    let acc: Vec<f64> = good
        .gps
        .iter()
        .filter_map(|f| f.velocity?.bearing_acc_deg)
        .collect();
    let mut sorted = acc.clone();
    sorted.sort_by(f64::total_cmp);
    let med = sorted[sorted.len() / 2];
    assert!((1.0..8.0).contains(&med), "course accuracy median {med}");
}

#[test]
fn doppler_course_is_used_gated_and_bad_velocities_are_counted() {
    use plasys_core::GpsVelocity;
    let (w, s) = walk_doppler(600.0, 22, sim::gps::DopplerQuality::Good);
    let r = fuse_plain(&s.track, &w.gps);
    let c = r.counts.doppler;
    assert!(c.bearing_used > 50, "{c:?}");
    assert!(
        c.bearing_skipped > 0,
        "turns and the start are skipped: {c:?}"
    );
    assert_eq!(c.speed_used, 0, "speed is off by default: {c:?}");
    assert!(
        c.bearing_rejected * 10 < c.bearing_used,
        "few courses fail their test: {c:?}"
    );
    // Every kind of bad velocity: counted, never used, never a panic, and the track is the one
    // without any velocity.
    let bad = [
        GpsVelocity {
            speed_mps: f64::NAN,
            speed_acc_mps: Some(0.1),
            bearing_deg: Some(10.0),
            bearing_acc_deg: Some(3.0),
        },
        GpsVelocity {
            speed_mps: 1.3,
            speed_acc_mps: Some(-1.0),
            bearing_deg: Some(10.0),
            bearing_acc_deg: Some(3.0),
        },
        GpsVelocity {
            speed_mps: 1.3,
            speed_acc_mps: Some(0.1),
            bearing_deg: Some(f64::INFINITY),
            bearing_acc_deg: Some(3.0),
        },
        GpsVelocity {
            speed_mps: 1.3,
            speed_acc_mps: Some(0.1),
            bearing_deg: Some(10.0),
            bearing_acc_deg: Some(1e9),
        },
        GpsVelocity {
            speed_mps: 400.0,
            speed_acc_mps: Some(0.1),
            bearing_deg: None,
            bearing_acc_deg: None,
        },
    ];
    let fixes: Vec<GpsFix> = w
        .gps
        .iter()
        .enumerate()
        .map(|(i, f)| GpsFix {
            velocity: Some(bad[i % bad.len()]),
            ..*f
        })
        .collect();
    let plain: Vec<GpsFix> = w
        .gps
        .iter()
        .map(|f| GpsFix {
            velocity: None,
            ..*f
        })
        .collect();
    let cfg = FusionConfig {
        doppler_speed: true,
        ..FusionConfig::default()
    };
    let rb = fuse_trip(&cfg, Priors::default(), &s.track, &fixes, false).expect("fuse");
    let rp = fuse_trip(&cfg, Priors::default(), &s.track, &plain, false).expect("fuse");
    let c = rb.counts.doppler;
    assert_eq!(c.invalid, c.seen, "{c:?}");
    assert_eq!(c.speed_used + c.bearing_used, 0);
    assert_eq!(rb.points.len(), rp.points.len());
    for (a, b) in rb.points.iter().zip(&rp.points) {
        assert_eq!(a.position_m, b.position_m);
    }
}

#[test]
fn fused_distance_moves_off_the_ins_only_with_evidence() {
    // No GPS and no profile: no evidence, the distance is the INS's exactly.
    let (w, s) = walk(300.0, 23, 0.0);
    let r = fuse_plain(&s.track, &[]);
    // The INS's strides, the walk from the navigator's origin to its first stride included.
    let first = s.track[0].position_m[0].hypot(s.track[0].position_m[1]);
    let ins: f64 = first
        + s.track
            .windows(2)
            .map(|p| {
                (p[1].position_m[0] - p[0].position_m[0])
                    .hypot(p[1].position_m[1] - p[0].position_m[1])
            })
            .sum::<f64>();
    assert!(
        (r.distance_m - ins).abs() < 1e-9 * ins,
        "{} vs {ins}",
        r.distance_m
    );
    // A 60 m walk with GPS: the fusion may not make the distance worse than the foot's by more
    // than the scale's own uncertainty allows, over several walks.
    let mut worse = 0;
    for seed in 30..36 {
        let (w, s) = walk(60.0, seed, 0.01);
        let r = fuse_plain(&s.track, &w.gps);
        let truth = w.truth.distance_m;
        let (ins, fused) = ((s.distance_m - truth).abs(), (r.distance_m - truth).abs());
        if fused > ins + 0.005 * truth {
            worse += 1;
        }
    }
    assert!(
        worse <= 1,
        "{worse} of 6 short walks worse than the foot by > 0.5 %"
    );
    let _ = w;
}

/// Strides (1 per second, 1.2 m each) along a path of legs, each `(length_m, turn_rad)`: the
/// heading turns by `turn_rad` spread evenly over the leg (0 = straight). Fixes at 1 Hz on
/// the same path turned by 0.3 rad, at 41 N 8 W, 3 m accuracy.
fn legs_walk(legs: &[(f64, f64)]) -> (Vec<StrideRecord>, Vec<GpsFix>) {
    let frame = LocalFrame::new(GeoPoint::new(41.0, -8.0, 100.0).expect("origin"));
    let (mut strides, mut fixes) = (Vec::new(), Vec::new());
    let (mut p, mut h, mut t_s) = ([0.0f64; 2], 0.0f64, 0.0f64);
    let mut push = |p: [f64; 2], h: f64, t_s: f64| {
        let (st, fix) = stride_and_fix(&frame, p, h, t_s);
        strides.push(st);
        fixes.push(fix);
    };
    push(p, h, t_s);
    for &(length_m, turn_rad) in legs {
        let n = (length_m / 1.2).round().max(1.0) as usize;
        for _ in 0..n {
            h += turn_rad / n as f64;
            p = [p[0] + 1.2 * h.cos(), p[1] + 1.2 * h.sin()];
            t_s += 1.0;
            push(p, h, t_s);
        }
    }
    (strides, fixes)
}

/// Feeds a walk to a calibration in the fusion's order; returns every progress.
fn run_calibration(
    cfg: CalibrationConfig,
    strides: &[StrideRecord],
    fixes: &[GpsFix],
) -> (
    Vec<plasys_core::learn::CalibrationProgress>,
    CalibrationOutcome,
) {
    let mut cal = CalibrationWalk::new(cfg).expect("cal");
    let (mut out, mut j) = (Vec::new(), 0);
    for st in strides {
        while j < fixes.len() && fixes[j].t_s <= st.t_s {
            out.push(cal.push_fix(&fixes[j]));
            j += 1;
        }
        out.push(cal.push_stride(st));
    }
    (out, cal.finish())
}

#[test]
fn a_calibration_walk_asks_for_turns_both_ways_before_it_is_done() {
    // Every other target easy to meet, so only the turns decide.
    let cfg = CalibrationConfig {
        target_scale_sigma: 0.05,
        target_drift_sigma_rad_s: 1e-2,
        ..CalibrationConfig::default()
    };
    let asks = |p: &plasys_core::learn::CalibrationProgress| {
        p.messages
            .iter()
            .any(|m| matches!(m, CalibrationMessage::TurnBothWays { .. }))
    };
    let tau = std::f64::consts::TAU;
    // 400 m straight: never done, and told to turn both ways.
    let (strides, fixes) = legs_walk(&[(400.0, 0.0)]);
    let (progress, outcome) = run_calibration(cfg.clone(), &strides, &fixes);
    let last = progress.last().expect("progress");
    assert!(asks(last), "{:?}", last.messages);
    assert!(
        progress
            .iter()
            .all(|p| p.phase != plasys_core::learn::CalibrationPhase::Converged),
        "converged without a turn"
    );
    assert!(
        last.turned_deg.iter().all(|d| *d < 1.0),
        "{:?}",
        last.turned_deg
    );
    // Still accepted at its end (the scale is known); its turn gain keeps a large sigma.
    match outcome {
        CalibrationOutcome::Accepted(r) => assert!(r.converged_after_s.is_none()),
        other => panic!("{other:?}"),
    }
    // Turns one way only (two loops to the left): still asked for the other way.
    let (strides, fixes) = legs_walk(&[(200.0, 0.0), (150.0, tau), (150.0, tau), (50.0, 0.0)]);
    let (progress, _) = run_calibration(cfg.clone(), &strides, &fixes);
    let last = progress.last().expect("progress");
    assert!(asks(last), "{:?}", last.messages);
    assert!(
        last.turned_deg[0] > 700.0 && last.turned_deg[1] < 1.0,
        "{:?}",
        last.turned_deg
    );
    // A figure of eight (a loop left, a loop right): done, and the turn gain is better known.
    let (strides, fixes) = legs_walk(&[(200.0, 0.0), (150.0, tau), (150.0, -tau), (50.0, 0.0)]);
    let (progress, outcome) = run_calibration(cfg, &strides, &fixes);
    let last = progress.last().expect("progress");
    assert!(!asks(last), "{:?}", last.messages);
    assert!(
        last.turned_deg.iter().all(|d| (d - 360.0).abs() < 5.0),
        "{:?}",
        last.turned_deg
    );
    assert_eq!(last.phase, plasys_core::learn::CalibrationPhase::Converged);
    let straight_sigma = {
        let (s, f) = legs_walk(&[(550.0, 0.0)]);
        run_calibration(CalibrationConfig::default(), &s, &f)
            .0
            .last()
            .expect("progress")
            .turn_gain_sigma
    };
    match outcome {
        CalibrationOutcome::Accepted(r) => {
            assert!(r.converged_after_s.is_some());
            assert!(
                r.fusion.estimate.turn_gain.sigma < 0.5 * straight_sigma,
                "turn gain sigma {} after the figure of eight, {} straight",
                r.fusion.estimate.turn_gain.sigma,
                straight_sigma
            );
        }
        other => panic!("{other:?}"),
    }
}

/// The navigator's turn error on a walk, from the truth: least squares of the stride heading's
/// error on the truth's turned angle and on time. Returns the turn gain that corrects it
/// (heading correction per radian the INS turned).
fn true_turn_gain(w: &SimWalk, s: &NavSummary) -> f64 {
    let times: Vec<f64> = w.truth.stride_positions_m.iter().map(|r| r[0]).collect();
    let walking: Vec<&StrideRecord> = s
        .track
        .iter()
        .filter(|r| r.activity == Activity::Walk)
        .collect();
    let mut unwrapped: Vec<f64> = Vec::with_capacity(walking.len());
    for r in &walking {
        let h = match unwrapped.last() {
            None => r.heading_rad,
            Some(&prev) => {
                let d = (r.heading_rad - prev + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                prev + d
            }
        };
        unwrapped.push(h);
    }
    let truth_at = |t: f64| {
        let i = times.partition_point(|x| *x <= t).saturating_sub(1);
        w.truth.heading_rad[i.min(w.truth.heading_rad.len() - 1)]
    };
    let (t0, g0, h0) = (walking[0].t_s, truth_at(walking[0].t_s), unwrapped[0]);
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut aty = nalgebra::Vector3::<f64>::zeros();
    for (r, h) in walking.iter().zip(&unwrapped) {
        let turned = truth_at(r.t_s) - g0;
        let a = nalgebra::Vector3::new(1.0, turned, r.t_s - t0);
        ata += a * a.transpose();
        aty += a * ((h - h0) - turned);
    }
    let k = ata.lu().solve(&aty).expect("regression")[1];
    -k / (1.0 + k)
}

#[test]
fn a_gps_walks_turn_gain_is_the_navigators_turn_error() {
    let w = sim_walk(1000.0, 1, 0.0);
    // As the product navigates (aligned to the module's sensors).
    let s = navigate(&NavConfig::default().aligned_to(&w.device_info), &w.samples).expect("nav");
    let truth = true_turn_gain(&w, &s);
    // Module 7's INS turns about 0.5 % short: there is something to learn.
    assert!(truth > 0.003, "true turn gain {truth}");
    let r = fuse_plain(&s.track, &w.gps);
    let e = r.estimate.turn_gain;
    assert!(e.sigma < 0.006, "the walk taught little: {e:?}");
    assert!(
        (e.value - truth).abs() < 2.5 * e.sigma,
        "learned {e:?}, true {truth}"
    );
    // And closer to the truth than half of it: a turn gain not learnt (0) fails here.
    assert!(
        (e.value - truth).abs() < 0.5 * truth,
        "learned {e:?}, true {truth}"
    );
    // A profile taught by it hands the next trip nearly that value, nearly that sure.
    let mut p = Profile::new();
    p.learn(&r);
    let prior = p.priors().turn_gain;
    assert!(
        (prior.value - e.value).abs() < 0.2 * e.value.abs() + 1e-4,
        "{prior:?} vs {e:?}"
    );
    assert!(prior.sigma < 1.6 * e.sigma, "{prior:?} vs {e:?}");
}
