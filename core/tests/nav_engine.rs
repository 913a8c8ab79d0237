//! Behaviour of the streaming navigator that a user relies on: accuracy on simulated walks,
//! streaming = batch, gaps and bad samples, rate independence, every method dispatches.

use plasys_core::nav::{
    navigate, Activity, Method, NavConfig, NavError, NavEvent, Navigator, StanceKind,
};
use plasys_core::sim::{simulate, Gait, LowPass, Scenario, WalkSpec};
use plasys_core::ImuSample;

fn walk(
    scenario: Scenario,
    d: f64,
    gait: Gait,
    seed: u64,
    rate_hz: f64,
) -> plasys_core::sim::SimWalk {
    let mut spec = WalkSpec::new(scenario, d, gait, seed);
    spec.rate_hz = rate_hz;
    simulate(&spec).expect("valid spec")
}

#[test]
fn ekf_on_simulated_straight_walks_counts_every_stride_and_measures_distance() {
    for (i, gait) in [Gait::Slow, Gait::Normal, Gait::Fast, Gait::Run]
        .into_iter()
        .enumerate()
    {
        let w = walk(Scenario::Straight, 10.0, gait, 40 + i as u64, 100.0);
        let s = navigate(&NavConfig::default(), &w.samples).expect("navigates");
        assert_eq!(s.strides, w.truth.strides, "{gait}: stride count");
        let err = (s.distance_m - w.truth.distance_m).abs() / w.truth.distance_m;
        assert!(
            err < 0.05,
            "{gait}: distance {} vs {}",
            s.distance_m,
            w.truth.distance_m
        );
        // First stride defines +east: the end of a straight walk lies near the +east axis.
        let [e, n, _] = s.final_position_m;
        assert!(e > 9.0 && n.abs() < 1.0, "{gait}: end at [{e}, {n}]");
    }
}

#[test]
fn ideal_signals_give_an_almost_exact_distance() {
    let mut spec = WalkSpec::new(Scenario::Straight, 10.0, Gait::Normal, 3);
    spec.sensor_errors = false;
    let w = simulate(&spec).expect("valid spec");
    let s = navigate(&NavConfig::default(), &w.samples).expect("navigates");
    let err = (s.distance_m - w.truth.distance_m).abs() / w.truth.distance_m;
    assert!(
        err < 0.005,
        "distance {} vs {}",
        s.distance_m,
        w.truth.distance_m
    );
}

#[test]
fn streaming_equals_batch_and_emits_events_in_order() {
    let w = walk(Scenario::Turns, 30.0, Gait::Normal, 9, 100.0);
    let cfg = NavConfig::default();
    let batch = navigate(&cfg, &w.samples).expect("batch");
    let mut nav = Navigator::new(cfg).expect("config");
    let mut events = Vec::new();
    for s in &w.samples {
        nav.push(s, &mut events).expect("push");
    }
    let stream = nav.finish().expect("finish");
    assert_eq!(batch, stream);
    assert!(matches!(events.first(), Some(NavEvent::Calibrated(_))));
    let strides = events
        .iter()
        .filter(|e| matches!(e, NavEvent::Stride(_)))
        .count() as u32;
    // The last stance closes at finish (no event), every other stride is announced.
    assert!(
        strides + 1 >= stream.strides && strides <= stream.strides,
        "{strides} events vs {}",
        stream.strides
    );
    let mut last_t = f64::NEG_INFINITY;
    for e in &events {
        if let NavEvent::StanceStart { t_s } | NavEvent::StanceEnd { t_s } = e {
            assert!(*t_s >= last_t, "stance events out of order");
            last_t = *t_s;
        }
    }
    for r in &stream.track {
        assert!(r.sigma_m.iter().all(|v| v.is_finite() && *v >= 0.0));
    }
}

/// Every method publishes one `Stride` event per stride with the running step count and
/// distance, and the summary's distance is the last published one plus at most the stride the
/// trip's end closes (the smoother may move it further: it re-estimates the whole track).
#[test]
fn every_method_publishes_one_stride_event_per_stride_with_the_running_distance() {
    let w = walk(Scenario::Straight, 20.0, Gait::Normal, 21, 100.0);
    for m in Method::ALL {
        let cfg = NavConfig {
            method: m,
            height_m: w.truth.height_m,
            ..NavConfig::default()
        };
        let mut nav = Navigator::new(cfg).expect("config");
        let mut events = Vec::new();
        for s in &w.samples {
            nav.push(s, &mut events).expect("push");
        }
        let sum = nav.finish().expect("finish");
        let strides: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                NavEvent::Stride(st) => Some(*st),
                _ => None,
            })
            .collect();
        assert!(!strides.is_empty(), "{m}: no stride events");
        for (k, st) in strides.iter().enumerate() {
            assert_eq!(st.strides, k as u32 + 1, "{m}: stride numbering");
            assert!(st.steps >= 2 * st.strides - 1, "{m}: {} steps", st.steps);
            assert_eq!(st.record.is_some(), !m.name().starts_with("steps"), "{m}");
        }
        for pair in strides.windows(2) {
            assert!(
                pair[1].distance_m >= pair[0].distance_m,
                "{m}: distance went down"
            );
        }
        let last = strides[strides.len() - 1];
        assert!(
            sum.strides - last.strides <= 1,
            "{m}: {} vs {}",
            sum.strides,
            last.strides
        );
        if m != Method::EkfSmoothed && sum.strides == last.strides && !m.name().starts_with("steps")
        {
            assert!(
                (sum.distance_m - last.distance_m).abs() < 0.5,
                "{m}: summary {} vs published {}",
                sum.distance_m,
                last.distance_m
            );
        }
        let published = events.iter().rev().find_map(|e| match e {
            NavEvent::Position { distance_m, .. } => Some(*distance_m),
            _ => None,
        });
        if let Some(d) = published {
            assert!(
                d <= sum.distance_m + 1e-9 || m == Method::EkfSmoothed,
                "{m}: {d}"
            );
        }
    }
}

#[test]
fn non_finite_and_repeated_samples_are_skipped_and_counted() {
    let w = walk(Scenario::Straight, 10.0, Gait::Normal, 11, 100.0);
    let mut samples = w.samples.clone();
    let n = samples.len();
    samples[n / 2].accel_mps2[0] = f64::NAN;
    samples[n / 3].gyro_rad_s[2] = f64::INFINITY;
    let dup = samples[n / 4];
    samples.insert(n / 4, dup);
    let clean = navigate(&NavConfig::default(), &w.samples).expect("clean");
    let s = navigate(&NavConfig::default(), &samples).expect("dirty");
    assert_eq!(s.skipped_samples, 3);
    assert!(s.distance_m.is_finite() && s.final_position_m.iter().all(|v| v.is_finite()));
    assert_eq!(s.strides, clean.strides);
    assert!((s.distance_m - clean.distance_m).abs() < 0.3);
}

#[test]
fn a_link_gap_is_not_integrated_across_and_is_counted() {
    let w = walk(Scenario::Straight, 20.0, Gait::Normal, 12, 100.0);
    // Drop 3 s of samples in the middle of the walk (a BLE disconnect).
    let t_mid = w.truth.duration_s / 2.0;
    let samples: Vec<ImuSample> = w
        .samples
        .iter()
        .copied()
        .filter(|s| s.t_s < t_mid || s.t_s > t_mid + 3.0)
        .collect();
    let s = navigate(&NavConfig::default(), &samples).expect("navigates");
    assert!(s.gap_s > 2.9 && s.gap_s < 3.2, "gap {}", s.gap_s);
    assert!(s.final_position_m.iter().all(|v| v.is_finite()));
    // Held, not integrated: the distance is what was walked outside the gap, never more.
    assert!(
        s.distance_m < w.truth.distance_m * 1.05,
        "distance {}",
        s.distance_m
    );
    assert!(
        s.distance_m > w.truth.distance_m * 0.5,
        "distance {}",
        s.distance_m
    );
}

#[test]
fn strides_are_exact_at_100_and_400_hz_with_the_same_defaults() {
    for rate in [100.0, 200.0, 400.0] {
        let w = walk(Scenario::Straight, 10.0, Gait::Fast, 21, rate);
        let s = navigate(&NavConfig::default(), &w.samples).expect("navigates");
        assert_eq!(s.strides, w.truth.strides, "{rate} Hz");
    }
}

#[test]
fn every_stance_detector_and_method_runs() {
    let w = walk(Scenario::Straight, 10.0, Gait::Normal, 31, 100.0);
    for stance in StanceKind::ALL {
        let cfg = NavConfig {
            stance,
            ..NavConfig::default()
        };
        let s = navigate(&cfg, &w.samples).expect("navigates");
        assert!(s.strides > 0, "{stance}: no strides");
    }
    for m in Method::ALL {
        let cfg = NavConfig {
            method: m,
            ..NavConfig::default()
        };
        match navigate(&cfg, &w.samples) {
            Ok(s) => assert!(s.distance_m.is_finite() && s.method == m, "{m}"),
            Err(e) => panic!("{m}: {e}"),
        }
    }
}

#[test]
fn a_recording_without_a_still_period_is_a_typed_error() {
    let samples: Vec<ImuSample> = (0..300)
        .map(|i| {
            let t = i as f64 * 0.01;
            ImuSample::new(
                t,
                [3.0 * (t * 20.0).sin(), 0.0, 9.8],
                [0.0, 4.0 * (t * 17.0).cos(), 0.0],
            )
        })
        .collect();
    let e = navigate(&NavConfig::default(), &samples).expect_err("no still period");
    assert!(matches!(e, NavError::NoStillPeriod { .. }), "{e}");
}

#[test]
fn invalid_config_is_rejected_with_the_field_name() {
    let mut cfg = NavConfig::default();
    cfg.filter.zupt_sigma_m_s = -1.0;
    match Navigator::new(cfg) {
        Err(NavError::InvalidConfig { field, .. }) => assert_eq!(field, "filter.zupt_sigma_m_s"),
        other => panic!("{other:?}"),
    }
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let mut cfg = NavConfig::default();
        cfg.filter.position_correlation_s = bad;
        match Navigator::new(cfg) {
            Err(NavError::InvalidConfig { field, .. }) => {
                assert_eq!(field, "filter.position_correlation_s")
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
}

#[test]
fn the_smoother_keeps_the_strides_and_stays_close_to_the_filter() {
    let w = walk(Scenario::Loop, 40.0, Gait::Normal, 51, 100.0);
    let f = navigate(&NavConfig::default(), &w.samples).expect("ekf");
    let cfg = NavConfig {
        method: Method::EkfSmoothed,
        ..NavConfig::default()
    };
    let s = navigate(&cfg, &w.samples).expect("smoothed");
    assert_eq!(s.method, Method::EkfSmoothed);
    assert_eq!(s.strides, f.strides);
    assert_eq!(s.track.len(), f.track.len());
    let err = (s.distance_m - w.truth.distance_m).abs() / w.truth.distance_m;
    assert!(
        err < 0.05,
        "smoothed distance {} vs {}",
        s.distance_m,
        w.truth.distance_m
    );
    assert!(s
        .track
        .iter()
        .all(|r| r.position_m.iter().all(|v| v.is_finite())));
}

#[test]
fn a_stuck_force_sensor_is_detected_and_the_imu_takes_over() {
    let w = walk(Scenario::Straight, 20.0, Gait::Normal, 61, 100.0);
    assert!(
        w.samples.iter().any(|s| s.fsr_heel.is_some()),
        "simulated walk has force sensors"
    );
    let stuck: Vec<ImuSample> = w
        .samples
        .iter()
        .map(|s| ImuSample {
            fsr_heel: Some(3.0),
            fsr_toe: Some(3.0),
            ..*s
        })
        .collect();
    for stance in [StanceKind::Adaptive, StanceKind::Fsr] {
        let cfg = NavConfig {
            stance,
            ..NavConfig::default()
        };
        let healthy = navigate(&cfg, &w.samples).expect("healthy");
        let failed = navigate(&cfg, &stuck).expect("stuck");
        // A stuck-unpressed sensor would veto every stance; after the fallback the strides are
        // found again (the first few stance phases may be lost while the failure is detected).
        assert!(
            failed.strides + 6 >= healthy.strides,
            "{stance}: {} vs {}",
            failed.strides,
            healthy.strides
        );
        assert!(failed.strides > 0);
    }
}

/// The simulated ADXL345 reads gravity 20-30 mg off. Taking that excess as the accelerometer's
/// offset (known gravity) instead of as gravity keeps it out of the horizontal channel when the
/// foot pitches in swing: on 10 m walks whose seeds `plasys eval` does not use, the mean
/// distance error stays within the 1 % target, and clearly below the model without it.
#[test]
fn the_still_periods_gravity_excess_is_learnt_as_accelerometer_offset() {
    let mean_abs_err = |cfg: &NavConfig| {
        let mut sum = 0.0;
        let mut n = 0.0;
        for (gi, gait) in [Gait::Slow, Gait::Normal, Gait::Fast]
            .into_iter()
            .enumerate()
        {
            for k in 0..6u64 {
                // The thesis module's low-pass delays the gyroscope against the
                // accelerometer: navigated with the accelerometer aligned to it.
                let spec =
                    WalkSpec::new(Scenario::Straight, 10.0, gait, 7000 + 100 * gi as u64 + k);
                let w = simulate(&spec).expect("valid spec");
                let mut cfg = cfg.clone();
                cfg.filter.accel_delay_s = spec.low_pass.gyro_lag_s(spec.rate_hz);
                let s = navigate(&cfg, &w.samples).expect("navigates");
                assert_eq!(s.strides, w.truth.strides, "{gait} seed {k}: stride count");
                sum += (s.distance_m - w.truth.distance_m).abs() / w.truth.distance_m;
                n += 1.0;
            }
        }
        100.0 * sum / n
    };
    let known = mean_abs_err(&NavConfig::default());
    let mut folded_cfg = NavConfig::default();
    folded_cfg.filter.known_gravity_mps2 = 0.0;
    let folded = mean_abs_err(&folded_cfg);
    eprintln!(
        "mean |distance error|: known gravity {known:.2} %, from the still period {folded:.2} %"
    );
    assert!(known <= 1.0, "mean |distance error| {known:.2} % > 1 %");
    assert!(
        known < 0.8 * folded,
        "known gravity {known:.2} % vs gravity from the still period {folded:.2} %"
    );
}

/// The thesis module's gyroscope (LPF2 12.5 Hz) lags its accelerometer (half-rate bandwidth)
/// by ~13.5 ms; delaying the accelerometer by that (`filter.accel_delay_s`) restores the
/// distance on walks whose seeds `plasys eval` does not use, and a delay out of range is
/// refused.
#[test]
fn delaying_the_accelerometer_by_the_gyro_lag_restores_the_distance() {
    let mut aligned = NavConfig::default();
    aligned.filter.accel_delay_s = LowPass::Thesis.gyro_lag_s(100.0);
    let (mut err_plain, mut err_aligned) = (0.0, 0.0);
    for (gi, gait) in [Gait::Slow, Gait::Normal, Gait::Fast]
        .into_iter()
        .enumerate()
    {
        for k in 0..4u64 {
            let spec = WalkSpec::new(Scenario::Straight, 10.0, gait, 7500 + 10 * gi as u64 + k);
            let w = simulate(&spec).expect("valid spec");
            for (cfg, err) in [
                (&NavConfig::default(), &mut err_plain),
                (&aligned, &mut err_aligned),
            ] {
                let s = navigate(cfg, &w.samples).expect("navigates");
                assert_eq!(s.strides, w.truth.strides);
                *err += (s.distance_m - w.truth.distance_m).abs() / w.truth.distance_m / 12.0;
            }
        }
    }
    eprintln!(
        "mean |distance error| {:.2} % unaligned, {:.2} % aligned",
        100.0 * err_plain,
        100.0 * err_aligned
    );
    assert!(
        100.0 * err_aligned < 1.0,
        "aligned {:.2} %",
        100.0 * err_aligned
    );
    assert!(err_aligned < 0.5 * err_plain);
    let mut bad = NavConfig::default();
    bad.filter.accel_delay_s = 0.5;
    assert!(matches!(
        Navigator::new(bad),
        Err(NavError::InvalidConfig { .. })
    ));
}

/// Side steps, backward strides and stairs down, simulated: every stride of each kind is
/// classified as the truth says (at least 90 % on each walk).
#[test]
fn side_steps_backwards_and_stairs_down_are_recognised() {
    for (sc, want) in [
        (Scenario::SideSteps, Activity::SideStep),
        (Scenario::Backwards, Activity::Backwards),
        (Scenario::StairsDown, Activity::StairsDown),
    ] {
        let spec = WalkSpec::new(
            sc,
            if sc == Scenario::StairsDown {
                8.0
            } else {
                30.0
            },
            Gait::Normal,
            91,
        );
        let w = simulate(&spec).expect("valid spec");
        let mut cfg = NavConfig::default();
        cfg.filter.accel_delay_s = spec.low_pass.gyro_lag_s(spec.rate_hz);
        let s = navigate(&cfg, &w.samples).expect("navigates");
        assert_eq!(s.strides, w.truth.strides, "{sc}");
        let (mut right, mut total) = (0, 0);
        for k in 1..s.track.len() {
            let is_kind = match want {
                Activity::StairsDown => true,
                Activity::SideStep => {
                    w.truth.stride_direction[k - 1] == plasys_core::sim::StrideDirection::Side
                }
                _ => w.truth.stride_direction[k - 1] == plasys_core::sim::StrideDirection::Backward,
            };
            if is_kind {
                total += 1;
                if s.track[k].activity == want {
                    right += 1;
                }
            }
        }
        assert!(total >= 4, "{sc}: {total}");
        assert!(10 * right >= 9 * total, "{sc}: {right} of {total}");
    }
}

/// Length of the track's horizontal path over its start-to-end displacement, minus one.
fn path_excess(s: &plasys_core::nav::NavSummary) -> f64 {
    let p: Vec<[f64; 3]> = s.track.iter().map(|r| r.position_m).collect();
    let path: f64 = p
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let (a, b) = (p[0], p[p.len() - 1]);
    path / (b[0] - a[0]).hypot(b[1] - a[1]) - 1.0
}

#[test]
fn a_long_straight_walk_does_not_zigzag_so_its_distance_is_not_inflated() {
    // 1.5 km (about 18 minutes) in a straight line: the truth's path is its displacement.
    let mut spec = WalkSpec::new(Scenario::Straight, 1500.0, Gait::Normal, 5);
    spec.module_seed = Some(7);
    let w = simulate(&spec).expect("valid spec");
    // As the phone and `plasys replay` run it: aligned to the module's filters.
    let cfg = NavConfig::default().aligned_to(&w.device_info);
    let s = navigate(&cfg, &w.samples).expect("navigates");
    assert_eq!(s.strides, w.truth.strides);
    // Without the fading of the position's correlations every stance moved the position
    // sideways (white jitter of 0.15 m per stride by the end): the path came out 0.41 % longer
    // than the displacement, and so did the distance.
    let mut off = cfg.clone();
    off.filter.position_correlation_s = 0.0;
    let s_off = navigate(&off, &w.samples).expect("navigates");
    let (on, without) = (path_excess(&s), path_excess(&s_off));
    assert!(
        on < 0.002,
        "path {:.3} % longer than the displacement",
        100.0 * on
    );
    assert!(without > 2.0 * on, "without fading {without}, with {on}");
    let err = (s.distance_m - w.truth.distance_m) / w.truth.distance_m;
    assert!(
        err.abs() < 0.006,
        "distance error {:.2} % ({} m)",
        100.0 * err,
        s.distance_m
    );
    println!(
        "path excess {:.3} % (without fading {:.3} %), distance {:.2} m vs {:.2} m without, truth {:.2} m",
        100.0 * on,
        100.0 * without,
        s.distance_m,
        s_off.distance_m,
        w.truth.distance_m
    );
}
