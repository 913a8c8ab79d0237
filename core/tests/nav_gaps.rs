//! Link gaps (BLE disconnects, lost frames): what a user sees after the stream resumes.
//! A disconnect in mid-swing must not corrupt the attitude (and with it every later stride),
//! and the 1-sigma shown must grow for what was not observed.

use plasys_core::nav::{navigate, NavConfig, NavSummary, StrideRecord};
use plasys_core::sim::{simulate, Gait, Scenario, SimWalk, WalkSpec};
use plasys_core::ImuSample;

fn walk(scenario: Scenario, d: f64, gait: Gait, seed: u64) -> SimWalk {
    simulate(&WalkSpec::new(scenario, d, gait, seed)).expect("valid spec")
}

/// Samples with `[from, from + len)` cut out.
fn cut(w: &SimWalk, from: f64, len: f64) -> Vec<ImuSample> {
    w.samples
        .iter()
        .copied()
        .filter(|s| s.t_s < from || s.t_s >= from + len)
        .collect()
}

/// Horizontal end-position error against the truth. Our frame has the first stride along +x,
/// the simulator's first stride is along +east too (straight start), so they compare directly.
fn end_error_m(s: &NavSummary, w: &SimWalk) -> f64 {
    let [e, n, _] = s.final_position_m;
    let [te, tn, _] = w.truth.displacement_m;
    (e - te).hypot(n - tn)
}

fn horizontal_sigma(r: &StrideRecord) -> f64 {
    r.sigma_m[0].hypot(r.sigma_m[1])
}

/// The true horizontal distance the module covered in `[a, b]` (from the truth path).
fn truth_path_m(w: &SimWalk, a: f64, b: f64) -> f64 {
    let pts: Vec<&[f64; 4]> = w
        .truth
        .path_m
        .iter()
        .filter(|p| p[0] >= a && p[0] <= b)
        .collect();
    pts.windows(2)
        .map(|p| (p[1][1] - p[0][1]).hypot(p[1][2] - p[0][2]))
        .sum()
}

/// A gap of `len` s starting `into_swing` s after a toe-off near `t`.
fn gap_start(w: &SimWalk, t: f64, into_swing: f64) -> f64 {
    let toe_off = w
        .truth
        .toe_off_s
        .iter()
        .copied()
        .find(|&x| x >= t)
        .expect("a toe-off after t");
    toe_off + into_swing
}

#[test]
fn a_disconnect_in_mid_swing_costs_about_the_missed_strides_only() {
    let cfg = NavConfig::default();
    for (scenario, d, gait, seed, t) in [
        (Scenario::Loop, 60.0, Gait::Normal, 1u64, 12.0),
        (Scenario::Straight, 40.0, Gait::Slow, 5, 15.0),
        (Scenario::Loop, 60.0, Gait::Fast, 9, 10.0),
    ] {
        let w = walk(scenario, d, gait, seed);
        let clean = navigate(&cfg, &w.samples).expect("navigates");
        let clean_err = end_error_m(&clean, &w);
        for into_swing in [0.1, 0.2, 0.3] {
            let from = gap_start(&w, t, into_swing);
            let len = 1.2;
            let s = navigate(&cfg, &cut(&w, from, len)).expect("navigates");
            let err = end_error_m(&s, &w);
            // What the filter could not see: the walk from the gap start to the first stance
            // after it (the module's path; the held position already contains the swing up to
            // the gap).
            let resume = w
                .truth
                .stance_s
                .iter()
                .find(|st| st[1] > from + len)
                .map(|st| st[0].max(from + len))
                .expect("a stance after the gap");
            let missed = truth_path_m(&w, from, resume);
            eprintln!(
                "{scenario} {gait} gap at {from:.2} s: end error {err:.2} m (no gap {clean_err:.2} m), missed {missed:.2} m"
            );
            assert!(
                err <= clean_err + missed + 0.5,
                "{scenario} {gait} gap at {from:.2} s: end error {err:.2} m, without the gap \
                 {clean_err:.2} m, missed {missed:.2} m"
            );
            assert!(s.gap_s > 1.1 && s.gap_s < 1.3, "gap {}", s.gap_s);
        }
    }
}

#[test]
fn the_sigma_grows_across_a_gap_and_covers_the_error() {
    let cfg = NavConfig::default();
    let w = walk(Scenario::Loop, 60.0, Gait::Normal, 1);
    let from = gap_start(&w, 12.0, 0.2);
    let len = 1.2;
    let s = navigate(&cfg, &cut(&w, from, len)).expect("navigates");
    let before = s
        .track
        .iter()
        .rev()
        .find(|r| r.t_s < from)
        .expect("a stride before the gap");
    let after = s
        .track
        .iter()
        .find(|r| r.t_s > from + len)
        .expect("a stride after the gap");
    let (sb, sa) = (horizontal_sigma(before), horizontal_sigma(after));
    // About a stride length per second not observed (>= 1.2 s): at least a metre more.
    assert!(
        sa > sb + 1.0,
        "horizontal sigma {sb:.2} m before the gap, {sa:.2} m after"
    );
    // Without a gap the sigma at the same place stays small.
    let clean = navigate(&cfg, &w.samples).expect("navigates");
    let same = clean
        .track
        .iter()
        .find(|r| r.t_s > from + len)
        .expect("a stride");
    assert!(
        horizontal_sigma(same) < sb + 0.3,
        "{}",
        horizontal_sigma(same)
    );
    // The smoother breaks its chain at the gap and keeps the same strides.
    let sm_cfg = NavConfig {
        method: plasys_core::nav::Method::EkfSmoothed,
        ..NavConfig::default()
    };
    let sm = navigate(&sm_cfg, &cut(&w, from, len)).expect("smoother navigates");
    assert_eq!(sm.strides, s.strides);
    assert!(
        end_error_m(&sm, &w) < end_error_m(&s, &w) + 0.5,
        "smoothed end error {:.2} m, filter {:.2} m",
        end_error_m(&sm, &w),
        end_error_m(&s, &w)
    );
    // The sigma shown at the end is honest: the end error is within 3 sigma.
    let last = s.track.last().expect("strides");
    let err = end_error_m(&s, &w);
    assert!(
        err < 3.0 * horizontal_sigma(last),
        "end error {err:.2} m, sigma {:.2} m",
        horizontal_sigma(last)
    );
}

/// `w`'s samples with whole frames of `frame` samples lost, each with probability `pct` %
/// (a fixed pseudo-random pattern). Runs of lost frames make holes of 0.1-0.3 s.
fn drop_frames(w: &SimWalk, frame: usize, pct: u64, seed: u64) -> Vec<ImuSample> {
    let mut x = seed;
    let keep: Vec<bool> = (0..w.samples.len() / frame + 1)
        .map(|_| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (x >> 33) % 100 >= pct
        })
        .collect();
    w.samples
        .iter()
        .enumerate()
        .filter(|(i, _)| keep[i / frame])
        .map(|(_, s)| *s)
        .collect()
}

#[test]
fn short_losses_below_the_gap_threshold_are_integrated_across() {
    // The demo's link at 5 % lost notifications loses about 20 % of its frames (a frame spans
    // several notifications). Holes up to 0.25 s are integrated across (trapezoid rule); the
    // former 0.05 s limit made most of them gaps and gave up the rest of each such stride.
    let cfg = NavConfig::default();
    let mut old = NavConfig::default();
    old.filter.gap_min_s = 0.05;
    for (gait, seed, rate, frame) in [
        (Gait::Normal, 1u64, 100.0, 5usize),
        (Gait::Slow, 4, 100.0, 5),
        (Gait::Fast, 9, 100.0, 5),
        (Gait::Normal, 1, 400.0, 20),
    ] {
        let mut spec = WalkSpec::new(Scenario::Loop, 60.0, gait, seed);
        spec.rate_hz = rate;
        let w = simulate(&spec).expect("valid spec");
        let clean = navigate(&cfg, &w.samples).expect("navigates");
        let (mut now, mut before, mut dist) = (0.0, 0.0, 0.0);
        let n = 5;
        for k in 0..n {
            let lossy = drop_frames(&w, frame, 20, 100 * seed + k);
            assert!(lossy.len() < w.samples.len() * 85 / 100);
            let s = navigate(&cfg, &lossy).expect("navigates");
            let o = navigate(&old, &lossy).expect("navigates");
            // A hole over a short (fast-gait) stance can hide that stance: the two strides
            // merge. Never invented.
            assert!(
                s.strides + 3 >= clean.strides && s.strides <= clean.strides,
                "{gait} {rate} Hz: strides {} vs {}",
                s.strides,
                clean.strides
            );
            now += end_error_m(&s, &w) / n as f64;
            before += end_error_m(&o, &w) / n as f64;
            dist += ((s.distance_m - clean.distance_m) / clean.distance_m).abs() / n as f64;
        }
        let e0 = end_error_m(&clean, &w);
        eprintln!(
            "{gait} {rate} Hz, 20 % frames lost: mean end error {now:.2} m (0.05 s limit: \
             {before:.2} m; no loss {e0:.2} m), mean |distance change| {:.1} %",
            100.0 * dist
        );
        // At least halves the error of giving up (measured: 2.2 vs 11.6 m normal, 1.3 vs 16.5 m
        // slow, 5.7 vs 13.6 m fast at 100 Hz), and the distance stays within 6 %.
        assert!(
            now < 0.5 * before,
            "{gait} {rate} Hz: {now:.2} m vs {before:.2} m when giving up"
        );
        assert!(dist < 0.06, "{gait} {rate} Hz: distance changed {dist}");
    }
}

#[test]
fn a_disconnect_at_400_hz_costs_about_the_missed_strides_only() {
    let mut spec = WalkSpec::new(Scenario::Loop, 60.0, Gait::Normal, 1);
    spec.rate_hz = 400.0;
    let w = simulate(&spec).expect("valid spec");
    let cfg = NavConfig::default();
    let clean = navigate(&cfg, &w.samples).expect("navigates");
    let from = gap_start(&w, 12.0, 0.2);
    let s = navigate(&cfg, &cut(&w, from, 1.2)).expect("navigates");
    let resume = w
        .truth
        .stance_s
        .iter()
        .find(|st| st[1] > from + 1.2)
        .map(|st| st[0].max(from + 1.2))
        .expect("a stance after the gap");
    let missed = truth_path_m(&w, from, resume);
    let (e0, e1) = (end_error_m(&clean, &w), end_error_m(&s, &w));
    assert!(
        e1 <= e0 + missed + 0.5,
        "400 Hz: end error {e1:.2} m, without the gap {e0:.2} m, missed {missed:.2} m"
    );
}
