//! The thesis's step detector and step-length tables on synthetic gaits.

mod thesis_common;

use plasys_core::nav::steps::{StepDetector, StepDetectorConfig, StepDistance, StepLengthModel};
use thesis_common::{generate, Gait};

fn detect(g: &Gait) -> Vec<f64> {
    let walk = generate(g);
    let mut d = StepDetector::new(StepDetectorConfig::default());
    walk.samples.iter().filter_map(|s| d.push(s)).collect()
}

#[test]
fn counts_a_periodic_gait_exactly_at_100_and_400_hz() {
    for make in [Gait::slow, Gait::normal, Gait::fast] {
        for rate_hz in [100.0, 200.0, 400.0] {
            for fsr in [false, true] {
                let mut g = make(rate_hz, 20);
                g.accel_noise_mps2 = 0.05;
                g.gyro_noise_rad_s = 0.005;
                g.fsr = fsr;
                let t = detect(&g);
                assert_eq!(
                    t.len(),
                    20,
                    "stride {} s at {rate_hz} Hz fsr {fsr}: {t:?}",
                    g.stride_s
                );
                // One detection inside each swing.
                for (k, &tk) in t.iter().enumerate() {
                    let s0 = g.swing_start_s(k);
                    assert!(
                        tk >= s0 && tk <= s0 + g.swing_s,
                        "stride {k} at {tk}, swing from {s0}"
                    );
                }
            }
        }
    }
}

#[test]
fn detection_times_do_not_depend_on_the_rate() {
    let mut a = Gait::normal(100.0, 10);
    a.accel_noise_mps2 = 0.0;
    let mut b = a.clone();
    b.rate_hz = 400.0;
    let (ta, tb) = (detect(&a), detect(&b));
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        assert!((x - y).abs() < 0.015, "{x} vs {y}");
    }
}

#[test]
fn standing_still_counts_nothing() {
    let mut g = Gait::normal(100.0, 0);
    g.still_end_s = 30.0;
    g.accel_noise_mps2 = 0.1;
    assert!(detect(&g).is_empty());
}

#[test]
fn force_sensors_block_counting_on_the_ground() {
    // Stance impacts while the foot is on the ground are ignored when force sensors say so:
    // add a large acceleration spike in the middle of every stance.
    let mut g = Gait::normal(100.0, 10);
    g.fsr = true;
    let mut walk = generate(&g);
    for s in walk.samples.iter_mut() {
        let rel = s.t_s - g.still_start_s;
        if rel > 0.0 {
            let ph = rel % g.stride_s;
            if (ph - 0.8).abs() < 0.02 {
                s.accel_mps2[2] += 30.0;
            }
        }
    }
    let mut d = StepDetector::new(StepDetectorConfig::default());
    let n = walk.samples.iter().filter_map(|s| d.push(s)).count();
    assert_eq!(n, 10);
    assert_eq!(d.body_steps(), 20);
}

/// Steps evenly at `n` per 2 s for `secs`, off the window boundaries.
fn steps_at(n: u32, secs: f64) -> Vec<f64> {
    let p = 2.0 / f64::from(n);
    let count = (secs / p).round() as usize;
    (0..count)
        .map(|k| 5.0 + k as f64 * p + if k > 0 { 0.01 } else { 0.0 })
        .collect()
}

fn distance(model: StepLengthModel, steps: &[f64]) -> f64 {
    let mut d = StepDistance::new(model, 2.0);
    for &t in steps {
        d.push_step(t);
    }
    let end = steps.last().copied().unwrap_or(0.0) + 0.02;
    d.finish(end);
    assert_eq!(d.steps() as usize, steps.len());
    d.distance_m()
}

#[test]
fn tables_map_cadence_to_step_length() {
    let h = 1.8;
    let zhao = [
        h / 5.0,
        h / 4.0,
        h / 3.0,
        h / 2.0,
        h / 1.2,
        h,
        h,
        1.2 * h,
        1.2 * h,
    ];
    let thesis = [
        0.0,
        h / 3.0,
        h / 3.0,
        h / 2.5,
        h / 2.0,
        h / 1.5,
        h / 1.5,
        h / 1.5,
        h / 1.5,
    ];
    for n in 1..=9u32 {
        let st = steps_at(n, 20.0);
        let total = st.len() as f64;
        let dz = distance(StepLengthModel::Zhao { height_m: h }, &st);
        let dt = distance(StepLengthModel::Thesis { height_m: h }, &st);
        let idx = (n - 1) as usize;
        assert!(
            (dz - total * zhao[idx]).abs() < 1e-9,
            "Zhao n={n}: {dz} vs {}",
            total * zhao[idx]
        );
        assert!(
            (dt - total * thesis[idx]).abs() < 1e-9,
            "thesis n={n}: {dt} vs {}",
            total * thesis[idx]
        );
        let dc = distance(
            StepLengthModel::Calibrated {
                a_m: 0.3,
                b_m_s: 0.25,
            },
            &st,
        );
        let cad = f64::from(n) / 2.0;
        let want = if n < 2 {
            0.0
        } else {
            total * (0.3 + 0.25 * cad)
        };
        assert!((dc - want).abs() < 1e-6, "calibrated n={n}: {dc} vs {want}");
    }
}

#[test]
fn strides_become_two_body_steps() {
    // 10 strides at 1.1 s: 20 body steps, about 3.6 per 2 s -> thesis table 3 or 4 per window.
    let mut d = StepDistance::new(StepLengthModel::Thesis { height_m: 1.8 }, 2.0);
    for k in 0..10 {
        d.push_stride(2.0 + 1.1 * k as f64);
    }
    d.finish(2.0 + 1.1 * 9.0 + 1.0);
    assert_eq!(d.steps(), 20);
    let m = d.distance_m();
    assert!(m > 20.0 * 0.6 - 1e-9 && m < 20.0 * 0.72 + 1e-9, "{m}");
}

#[test]
fn detector_and_thesis_table_on_a_synthetic_walk() {
    // 10 strides of 1.4 m (0.7 m body steps) at 1.1 s: 3.6 steps / 2 s; table 14 gives 0.6-0.72 m.
    let g = Gait::normal(100.0, 10);
    let t = detect(&g);
    let mut d = StepDistance::new(StepLengthModel::Thesis { height_m: 1.8 }, 2.0);
    for &x in &t {
        d.push_stride(x);
    }
    d.finish(g.duration_s());
    let err = (d.distance_m() - g.distance_m()).abs() / g.distance_m();
    assert!(err < 0.15, "{} m vs {} m", d.distance_m(), g.distance_m());
}

#[test]
fn step_nav_summary() {
    use plasys_core::nav::steps::StepNav;
    use plasys_core::nav::Method;
    let g = Gait::normal(200.0, 12);
    let walk = generate(&g);
    let mut nav = StepNav::new(
        StepLengthModel::Thesis { height_m: 1.8 },
        StepDetectorConfig::default(),
    );
    let mut events = 0;
    for s in &walk.samples {
        events += usize::from(nav.push(s).is_some());
    }
    assert_eq!(events, 12, "one stride event per stride");
    let sum = nav.finish();
    assert_eq!(sum.method, Method::StepsThesis);
    assert_eq!(sum.strides, 12);
    assert_eq!(sum.steps, 24);
    assert!((sum.duration_s - g.duration_s()).abs() < 0.01);
    let err = (sum.distance_m - g.distance_m()).abs() / g.distance_m();
    assert!(err < 0.15, "{} vs {}", sum.distance_m, g.distance_m());
}

#[test]
fn force_sensors_with_offset_or_stuck_still_count() {
    // An FSR with a large unloaded offset (300 counts, 900 loaded), a weak one (0-30 counts),
    // and one that gets stuck at "pressed" after 4 strides.
    for (off, gain, stuck) in [(300.0, 1.0, false), (0.0, 0.05, false), (0.0, 1.0, true)] {
        let mut g = Gait::normal(100.0, 12);
        g.fsr = true;
        let mut walk = generate(&g);
        let t_stuck = g.swing_start_s(4);
        for s in walk.samples.iter_mut() {
            let stuck_now = stuck && s.t_s > t_stuck;
            let f = |v: Option<f64>| v.map(|v| if stuck_now { 700.0 } else { off + gain * v });
            s.fsr_heel = f(s.fsr_heel);
            s.fsr_toe = f(s.fsr_toe);
        }
        let mut d = StepDetector::new(StepDetectorConfig::default());
        let n = walk.samples.iter().filter_map(|s| d.push(s)).count();
        // A stuck sensor costs the strides until it is recognised (3 s).
        if stuck {
            assert!(d.fsr_failed());
            assert!((9..=12).contains(&n), "stuck: {n}");
        } else {
            assert_eq!(n, 12, "offset {off} gain {gain}");
            assert!(!d.fsr_failed());
        }
    }
}
