//! The thesis's INS ladder on synthetic walks with known kinematics.

mod thesis_common;

use plasys_core::nav::calib::SetupCalibration;
use plasys_core::nav::thesis::{ThesisConfig, ThesisIns, ThesisMethod, TiltFusion};
use plasys_core::nav::tilt::TiltKalmanConfig;
use plasys_core::ImuSample;
use thesis_common::{calib_from_still, generate, Gait, Walk};

fn run(method: ThesisMethod, walk: &Walk, calib: &SetupCalibration) -> ThesisIns {
    run_cfg(method, walk, calib, ThesisConfig::default())
}

fn run_cfg(
    method: ThesisMethod,
    walk: &Walk,
    calib: &SetupCalibration,
    cfg: ThesisConfig,
) -> ThesisIns {
    let mut ins = ThesisIns::with_config(method, calib, cfg);
    for (s, &st) in walk.samples.iter().zip(&walk.stationary) {
        ins.push(s, st);
    }
    ins
}

fn rel_err(ins: &ThesisIns, g: &Gait) -> f64 {
    (ins.distance_m() - g.distance_m()).abs() / g.distance_m()
}

#[test]
fn constant_rotation_gives_attitude() {
    let calib = calib_from_still(&[ImuSample::new(0.0, [0.0, 0.0, 9.81], [0.0; 3])], 1.0);
    // Roll at 0.3 rad/s for 2 s, at 100 Hz and 400 Hz: roll = 0.6 rad exactly (constant rate,
    // trapezoid on a rotation vector is exact).
    for rate_hz in [100.0, 400.0] {
        let mut ins = ThesisIns::new(ThesisMethod::InsZupt, &calib);
        let n = (2.0 * rate_hz) as usize;
        for k in 0..=n {
            let s = ImuSample::new(k as f64 / rate_hz, [0.0, 0.0, 9.81], [0.3, 0.0, 0.0]);
            ins.push(&s, false);
        }
        let [r, p, y] = ins.attitude_rad();
        assert!(
            (r - 0.6).abs() < 1e-9 && p.abs() < 1e-9 && y.abs() < 1e-9,
            "{r} {p} {y}"
        );
    }
}

#[test]
fn every_method_recovers_a_clean_level_walk() {
    for rate_hz in [100.0, 400.0] {
        let g = Gait::normal(rate_hz, 8);
        let walk = generate(&g);
        let calib = calib_from_still(&walk.samples, g.still_start_s);
        for m in ThesisMethod::ALL {
            let ins = run(m, &walk, &calib);
            let e = rel_err(&ins, &g);
            assert!(
                e < 0.01,
                "{m:?} at {rate_hz} Hz: {:.3} m for {:.1} m",
                ins.distance_m(),
                g.distance_m()
            );
            let p = ins.position_m();
            assert!(
                (p[0] - g.distance_m()).abs() < 0.02 * g.distance_m(),
                "{m:?} {p:?}"
            );
            assert!(p[1].abs() < 0.05 && p[2].abs() < 0.05, "{m:?} {p:?}");
            assert_eq!(ins.strides(), 8, "{m:?}");
            assert_eq!(ins.track().len(), 8);
        }
    }
}

#[test]
fn stance_resets_bound_the_error_of_integration() {
    // Without ZUPT the same profile would integrate the small accelerometer noise forever; with
    // ZUPT each stride starts from zero velocity. A known acceleration profile with a noisy
    // accelerometer: each stride must come out within a few cm.
    let mut g = Gait::normal(100.0, 10);
    g.accel_noise_mps2 = 0.02;
    g.gyro_noise_rad_s = 0.002;
    g.seed = 7;
    let walk = generate(&g);
    let calib = calib_from_still(&walk.samples, g.still_start_s);
    let ins = run(ThesisMethod::InsZuptAupt, &walk, &calib);
    let track = ins.track();
    assert_eq!(track.len(), 10);
    let mut prev = [0.0; 3];
    for r in track {
        let d = (r.position_m[0] - prev[0]).hypot(r.position_m[1] - prev[1]);
        assert!(
            (d - g.stride_m).abs() < 0.05,
            "stride {d:.3} m vs {} m",
            g.stride_m
        );
        prev = r.position_m;
    }
    assert!(rel_err(&ins, &g) < 0.02);
}

#[test]
fn the_ladder_orders_as_in_the_thesis_on_a_tilted_mounting() {
    // Module tilted on the foot: methods that ignore the set-up tilt pay for it, AUPT does not.
    let mut g = Gait::normal(100.0, 8);
    g.mount_rad = (0.1, -0.35);
    let walk = generate(&g);
    let calib = calib_from_still(&walk.samples, g.still_start_s);
    let e: Vec<f64> = ThesisMethod::ALL
        .iter()
        .map(|&m| rel_err(&run(m, &walk, &calib), &g))
        .collect();
    // Method 5 (AUPT) and 6 (Kalman + AUPT) are exact up to integration error here.
    assert!(e[4] < 0.01, "{e:?}");
    assert!(e[5] < 0.01, "{e:?}");
    // Method 3 (ZAUPT to zero with zero set-up angles) and 4 (tilt at set-up, ZAUPT to zero)
    // are biased by the tilt.
    assert!(e[2] > 2.0 * e[4] && e[2] > 0.02, "{e:?}");
    assert!(e[3] > 2.0 * e[4] && e[3] > 0.02, "{e:?}");
}

#[test]
fn angle_resets_stop_gyro_bias_drift() {
    // A gyro bias that appears after set-up (temperature) is not removed by R0: integration
    // without angle resets drifts, AUPT holds.
    let mut g = Gait::normal(100.0, 30);
    g.seed = 3;
    let walk0 = generate(&g);
    let calib = calib_from_still(&walk0.samples, g.still_start_s);
    g.gyro_bias_rad_s = [0.03, -0.02, 0.0];
    let walk = generate(&g);
    let e1 = rel_err(&run(ThesisMethod::InsZupt, &walk, &calib), &g);
    let e2 = rel_err(&run(ThesisMethod::InsZuptZaru, &walk, &calib), &g);
    let e5 = rel_err(&run(ThesisMethod::InsZuptAupt, &walk, &calib), &g);
    let e6 = rel_err(&run(ThesisMethod::KalmanZuptAupt, &walk, &calib), &g);
    assert!(e5 < 0.03 && e6 < 0.03, "AUPT {e5} Kalman {e6}");
    assert!(e1 > 0.1, "ZUPT alone should diverge: {e1}");
    // ZARU stops the drift during stance only: better than ZUPT alone, worse than AUPT.
    assert!(e2 < e1 && e2 > e5, "ZUPT {e1} ZARU {e2} AUPT {e5}");
}

#[test]
fn tilt_fusion_variants_run_and_stay_close_on_a_clean_walk() {
    let g = Gait::normal(100.0, 6);
    let walk = generate(&g);
    let calib = calib_from_still(&walk.samples, g.still_start_s);
    for fusion in [
        TiltFusion::Complementary { tau_s: 1.0 },
        TiltFusion::Kalman(TiltKalmanConfig::default()),
    ] {
        let cfg = ThesisConfig {
            tilt_fusion: fusion,
            ..ThesisConfig::default()
        };
        let ins = run_cfg(ThesisMethod::InsZupt, &walk, &calib, cfg);
        // Mid-swing the accelerometer angle is wrong (thesis Fig. 60), so fusion costs some
        // accuracy, but the walk must still be recognisable.
        let e = rel_err(&ins, &g);
        assert!(e < 0.25, "{fusion:?}: {e}");
    }
}

#[test]
fn gaps_are_not_integrated() {
    let g = Gait::normal(100.0, 4);
    let mut walk = generate(&g);
    let calib = calib_from_still(&walk.samples, g.still_start_s);
    // Drop one second in the middle of the walk.
    let t_cut = g.swing_start_s(2) + 0.1;
    let keep: Vec<usize> = (0..walk.samples.len())
        .filter(|&i| walk.samples[i].t_s < t_cut || walk.samples[i].t_s > t_cut + 1.0)
        .collect();
    walk.samples = keep.iter().map(|&i| walk.samples[i]).collect();
    walk.stationary = keep.iter().map(|&i| walk.stationary[i]).collect();
    let ins = run(ThesisMethod::InsZuptAupt, &walk, &calib);
    assert!((ins.gap_s() - 1.0).abs() < 0.02, "{}", ins.gap_s());
    assert!(ins.position_m().iter().all(|v| v.is_finite()));
    // The lost swing is missing, nothing exploded.
    assert!(ins.distance_m() < g.distance_m() + 0.1);
}

mod no_panic {
    use plasys_core::nav::steps::{
        StepDetector, StepDetectorConfig, StepDistance, StepLengthModel,
    };
    use plasys_core::nav::thesis::{ThesisIns, ThesisMethod};
    use plasys_core::ImuSample;
    use proptest::prelude::*;

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            -20.0..20.0f64,
            any::<f64>(),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(0.0)
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn any_input_is_survived(
            rows in prop::collection::vec(
                (any_f64(), prop::array::uniform3(any_f64()), prop::array::uniform3(any_f64()),
                 prop::option::of(any_f64()), any::<bool>()),
                0..200),
            calib_vals in prop::array::uniform3(any_f64()),
        ) {
            let calib = super::thesis_common::calib_from_still(&[], 1.0);
            let mut calib = calib;
            calib.accel_mean_mps2 = calib_vals;
            calib.gyro_bias_rad_s = calib_vals;
            calib.accel_std_mps2 = calib_vals;
            calib.gravity_mps2 = calib_vals[0];
            let mut ins: Vec<ThesisIns> =
                ThesisMethod::ALL.iter().map(|&m| ThesisIns::new(m, &calib)).collect();
            let mut det = StepDetector::new(StepDetectorConfig::default());
            let mut dist = StepDistance::new(StepLengthModel::Thesis { height_m: 1.8 }, 2.0);
            for (k, (t, a, g, fsr, st)) in rows.iter().enumerate() {
                let mut s = ImuSample::new(*t + k as f64 * 0.01, *a, *g);
                s.fsr_heel = *fsr;
                for x in ins.iter_mut() {
                    x.push(&s, *st);
                }
                if let Some(t) = det.push(&s) {
                    dist.push_stride(t);
                }
                dist.push_step(*t);
            }
            dist.finish(f64::NAN);
            for x in &ins {
                let _ = (x.position_m(), x.heading_rad(), x.distance_m(), x.summary());
            }
            prop_assert!(dist.distance_m() >= 0.0 || dist.distance_m().is_nan());
        }
    }
}

#[test]
fn events_follow_the_stance_flag() {
    use plasys_core::nav::NavEvent;
    let g = Gait::normal(100.0, 5);
    let walk = generate(&g);
    let calib = calib_from_still(&walk.samples, g.still_start_s);
    let mut ins = ThesisIns::new(ThesisMethod::KalmanZuptAupt, &calib);
    let mut ev = Vec::new();
    for (s, &st) in walk.samples.iter().zip(&walk.stationary) {
        ins.push_events(s, st, &mut ev);
    }
    let count = |f: fn(&NavEvent) -> bool| ev.iter().filter(|e| f(e)).count();
    assert_eq!(count(|e| matches!(e, NavEvent::StanceEnd { .. })), 5);
    assert_eq!(count(|e| matches!(e, NavEvent::StanceStart { .. })), 5);
    assert_eq!(count(|e| matches!(e, NavEvent::Stride(_))), 5);
    let last = ev.iter().rev().find_map(|e| match e {
        NavEvent::Stride(st) => Some(*st),
        _ => None,
    });
    let last = last.expect("a stride event");
    assert_eq!((last.strides, last.steps), (5, 10));
    let sum = ins.summary();
    assert_eq!(sum.strides, 5);
    assert_eq!(sum.steps, 10);
    assert_eq!(
        last.distance_m, sum.distance_m,
        "published = summary distance"
    );
    assert_eq!(sum.track.len(), 5);
    assert!((sum.distance_m - g.distance_m()).abs() < 0.05);
    assert!(sum
        .track
        .iter()
        .all(|r| r.sigma_m.iter().all(|v| v.is_finite() && *v >= 0.0)));
}

/// Driven by the navigator's (adaptive) stance flag, the thesis's methods count the strides of
/// a slow simulated walk exactly: a flicker of the flag during heel or toe roll, or the foot
/// leaving the set-up still period, is not a stride.
#[test]
fn thesis_methods_count_strides_exactly_through_the_navigator() {
    use plasys_core::nav::{navigate, Method, NavConfig};
    use plasys_core::sim::{simulate, Gait, Scenario, WalkSpec};
    for (gait, seed) in [(Gait::Slow, 5), (Gait::Slow, 9), (Gait::Normal, 3)] {
        let walk = simulate(&WalkSpec::new(Scenario::Straight, 10.0, gait, seed)).expect("walk");
        for method in [Method::InsZuptAupt, Method::KalmanZuptAupt] {
            let cfg = NavConfig {
                method,
                ..NavConfig::default()
            };
            let summary = navigate(&cfg, &walk.samples).expect("navigates");
            assert_eq!(
                summary.strides, walk.truth.strides,
                "{method} on a {gait} walk (seed {seed})"
            );
            assert_eq!(summary.track.len() as u32, summary.strides);
        }
    }
}
