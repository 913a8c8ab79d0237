//! Behaviour of the simulator that users of it rely on: determinism, ground truth, sensor
//! models, GPS.

use plasys_core::sim::gps::geodetic_to_enu;
use plasys_core::sim::sensors::{max_counts, quantize};
use plasys_core::sim::{
    simulate, Gait, LowPass, Scenario, SimError, SimWalk, WalkSpec, STAIR_RISER_M, STAIR_TREAD_M,
};
use plasys_core::types::STANDARD_GRAVITY_MPS2;

fn walk(spec: &WalkSpec) -> SimWalk {
    simulate(spec).expect("valid spec")
}

fn short(scenario: Scenario, distance_m: f64, gait: Gait, seed: u64) -> WalkSpec {
    let mut s = WalkSpec::new(scenario, distance_m, gait, seed);
    s.still_s = 2.0;
    s.end_still_s = 1.0;
    s
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

// ---------------------------------------------------------------- determinism

#[test]
fn same_seed_gives_bit_identical_output_and_another_seed_does_not() {
    let spec = short(Scenario::Turns, 12.0, Gait::Normal, 42);
    let a = walk(&spec);
    let b = walk(&spec);
    assert_eq!(a, b);
    let bits = |w: &SimWalk| -> Vec<u64> {
        w.samples
            .iter()
            .flat_map(|s| s.accel_mps2.into_iter().chain(s.gyro_rad_s))
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(
        serde_json::to_string(&a.truth).expect("serialisable"),
        serde_json::to_string(&b.truth).expect("serialisable")
    );

    let c = walk(&short(Scenario::Turns, 12.0, Gait::Normal, 43));
    assert_ne!(a.raw, c.raw);
    assert_ne!(a.truth.mounting_rpy_deg, c.truth.mounting_rpy_deg);
    assert_ne!(a.gps, c.gps);
}

#[test]
fn switching_gps_off_leaves_the_imu_data_unchanged() {
    let spec = short(Scenario::Straight, 8.0, Gait::Fast, 5);
    let mut no_gps = spec.clone();
    no_gps.gps = false;
    let (a, b) = (walk(&spec), walk(&no_gps));
    assert_eq!(a.raw, b.raw);
    assert!(!a.gps.is_empty());
    assert!(b.gps.is_empty());
}

// ---------------------------------------------------------------- truth

#[test]
fn straight_walk_covers_the_distance_with_rounded_stride_count() {
    for gait in Gait::ALL {
        let w = walk(&short(Scenario::Straight, 10.0, gait, 1));
        let t = &w.truth;
        // Stride count is the distance over the nominal stride, rounded; strides are rescaled
        // so the distance is exact.
        let expected = (10.0 / t.nominal_stride_m).round() as u32;
        assert_eq!(t.strides, expected, "{gait}");
        assert!(
            (t.distance_m - 10.0).abs() < 1e-9,
            "{gait}: {}",
            t.distance_m
        );
        assert!((t.displacement_m[0] - 10.0).abs() < 1e-9);
        assert!(t.displacement_m[1].abs() < 1e-12 && t.displacement_m[2].abs() < 1e-12);
        assert_eq!(t.steps, 2 * t.strides);
        assert_eq!(t.stance_s.len(), t.strides as usize + 1);
        assert_eq!(t.stride_positions_m.len(), t.strides as usize + 1);
        assert_eq!(t.heel_strike_s.len(), t.strides as usize);
        // The actual mean stride stays within half a stride of rounding from the nominal one.
        let mean = t.distance_m / f64::from(t.strides);
        assert!(
            (mean - t.nominal_stride_m).abs()
                <= 0.5 * t.nominal_stride_m / f64::from(t.strides) + 1e-9
        );
    }
}

#[test]
fn gait_speeds_and_stride_lengths_follow_height() {
    let tall = walk(&{
        let mut s = short(Scenario::Straight, 20.0, Gait::Normal, 3);
        s.height_m = 1.95;
        s
    });
    let small = walk(&{
        let mut s = short(Scenario::Straight, 20.0, Gait::Normal, 3);
        s.height_m = 1.55;
        s
    });
    assert!(tall.truth.nominal_stride_m > small.truth.nominal_stride_m);
    assert!(tall.truth.nominal_cadence_steps_per_min < small.truth.nominal_cadence_steps_per_min);
    let speed = |w: &SimWalk| {
        let walking = w.truth.stance_s.last().expect("stances")[0] - w.truth.stance_s[0][1];
        w.truth.distance_m / walking
    };
    let v_run = speed(&walk(&short(Scenario::Straight, 20.0, Gait::Run, 3)));
    let v_slow = speed(&walk(&short(Scenario::Straight, 20.0, Gait::Slow, 3)));
    assert!((0.6..1.1).contains(&v_slow), "{v_slow}");
    assert!((2.5..4.0).contains(&v_run), "{v_run}");
}

#[test]
fn loop_returns_exactly_to_the_start() {
    for gait in [Gait::Normal, Gait::Run] {
        let w = walk(&short(Scenario::Loop, 30.0, gait, 9));
        let t = &w.truth;
        assert_eq!(t.displacement_m, [0.0, 0.0, 0.0]);
        let last = t.stride_positions_m.last().expect("stances");
        assert_eq!(&last[1..], &[0.0, 0.0, 0.0]);
        let turn = t.heading_rad.last().expect("stances") - t.heading_rad[0];
        assert!((turn - std::f64::consts::TAU).abs() < 1e-12, "{turn}");
        // It is a real loop, not walking on the spot.
        let far = t
            .path_m
            .iter()
            .map(|p| p[1].hypot(p[2]))
            .fold(0.0, f64::max);
        assert!(far > 0.25 * t.distance_m, "{far}");
        assert!((t.distance_m - 30.0).abs() < 1e-9);
        // Every stance ends on the path the ENU stride positions say.
        let end = t.path_m.last().expect("path");
        assert!(end[1].abs() < 1e-9 && end[2].abs() < 1e-9);
    }
}

#[test]
fn stairs_climb_two_risers_per_stride() {
    let w = walk(&short(Scenario::Stairs, 5.0, Gait::Normal, 2));
    let t = &w.truth;
    let n = f64::from(t.strides);
    assert_eq!(t.strides, (5.0 / (2.0 * STAIR_TREAD_M)).round() as u32);
    assert!((t.displacement_m[2] - n * 2.0 * STAIR_RISER_M).abs() < 1e-9);
    assert!((t.distance_m - n * 2.0 * STAIR_TREAD_M).abs() < 1e-9);
    for (k, p) in t.stride_positions_m.iter().enumerate() {
        assert!((p[3] - k as f64 * 2.0 * STAIR_RISER_M).abs() < 1e-9);
    }
}

#[test]
fn turns_walk_turns_by_right_angles_and_outdoor_is_long_and_gently_sloped() {
    let w = walk(&short(Scenario::Turns, 30.0, Gait::Normal, 11));
    let h = &w.truth.heading_rad;
    let quarter = std::f64::consts::FRAC_PI_2;
    let end = h.last().expect("stances");
    assert!(((end / quarter).round() * quarter - end).abs() < 1e-9);
    let max_turn = h
        .windows(2)
        .map(|p| (p[1] - p[0]).abs())
        .fold(0.0, f64::max);
    assert!((max_turn - quarter / 2.0).abs() < 1e-9, "{max_turn}");
    assert!((w.truth.distance_m - 30.0).abs() < 1e-9);

    let o = walk(&short(Scenario::Outdoor, 300.0, Gait::Normal, 11));
    let t = &o.truth;
    let climb = t.stride_positions_m.windows(2).map(|p| {
        let d = (p[1][1] - p[0][1]).hypot(p[1][2] - p[0][2]);
        (p[1][3] - p[0][3]).abs() / d
    });
    assert!(climb.fold(0.0, f64::max) <= 0.04 + 1e-9);
    assert!((t.distance_m - 300.0).abs() < 1e-6);
    let straight_line = norm(t.displacement_m);
    assert!(straight_line < t.distance_m, "it turns");
}

#[test]
fn stride_count_matches_the_still_phases_of_the_ideal_signals() {
    for scenario in Scenario::ALL {
        let d = if scenario == Scenario::Outdoor {
            60.0
        } else {
            12.0
        };
        let w = walk(&short(scenario, d, Gait::Normal, 4));
        let still: Vec<bool> = w
            .ideal
            .iter()
            .map(|s| {
                norm(s.gyro_rad_s) < 1e-9
                    && (norm(s.accel_mps2) - STANDARD_GRAVITY_MPS2).abs() < 1e-9
            })
            .collect();
        let phases = still.windows(2).filter(|p| p[1] && !p[0]).count() + usize::from(still[0]);
        assert_eq!(phases, w.truth.strides as usize + 1, "{scenario}");
        assert_eq!(w.stance_flags().len(), w.samples.len());
        for ((s, st), flag) in w.ideal.iter().zip(&still).zip(w.stance_flags()) {
            assert_eq!(flag, w.truth.in_stance(s.t_s));
            // Exactly still in every true stance; moving elsewhere, except within a few
            // samples of a boundary where the smooth motion starts or ends.
            let near_boundary = w
                .truth
                .stance_s
                .iter()
                .any(|p| (s.t_s - p[0]).abs() < 0.03 || (s.t_s - p[1]).abs() < 0.03);
            if w.truth.in_stance(s.t_s) {
                assert!(*st, "{scenario} at {} s", s.t_s);
            } else if !near_boundary {
                assert!(!*st, "{scenario} at {} s", s.t_s);
            }
        }
    }
}

// ---------------------------------------------------------------- sensors

#[test]
fn samples_are_quantised_counts_converted_like_the_decoder() {
    let w = walk(&short(Scenario::Straight, 6.0, Gait::Normal, 8));
    let info = &w.device_info;
    assert_eq!(info.sample_rate_hz, 100.0);
    assert_eq!(info.accel_model, "ADXL345");
    let lsb_a = f64::from(info.accel_scale_g_per_lsb) * STANDARD_GRAVITY_MPS2;
    let lsb_g = f64::from(info.gyro_scale_dps_per_lsb).to_radians();
    assert!((lsb_a - 0.0039 * 9.80665).abs() < 1e-6);
    for (s, r) in w.samples.iter().zip(&w.raw) {
        for i in 0..3 {
            // The decoder's conversion, bit for bit.
            assert_eq!(
                s.accel_mps2[i],
                f64::from(r.accel[i]) * info.accel_scale_mps2_per_lsb()
            );
            assert_eq!(
                s.gyro_rad_s[i],
                f64::from(r.gyro[i]) * info.gyro_scale_rad_s_per_lsb()
            );
        }
        for v in s.gyro_rad_s {
            assert!(((v / lsb_g).round() - v / lsb_g).abs() < 1e-6);
        }
        assert_eq!(s.fsr_heel, Some(f64::from(r.fsr_heel)));
        assert!(r.fsr_heel <= 1023 && r.fsr_toe <= 1023);
    }
    // Quantisation error of the ideal signal is at most half a step plus the errors: the
    // measured values take only multiples of the step.
    let distinct: std::collections::BTreeSet<i16> = w.raw.iter().map(|r| r.accel[0]).collect();
    assert!(distinct.len() > 50);
    for (i, t) in w.samples.iter().enumerate().take(200) {
        assert_eq!(t.t_s, i as f64 / 100.0);
    }
}

#[test]
fn accelerometer_saturates_at_its_range() {
    assert_eq!(max_counts(16.0, 0.0039), 4102);
    assert_eq!(max_counts(2000.0, 0.070), 28571);
    assert_eq!(quantize(40.0, 0.0039, 4102), 4102);
    assert_eq!(quantize(-40.0, 0.0039, 4102), -4102);
    assert_eq!(quantize(0.0039 * 10.4, 0.0039, 4102), 10);
    assert_eq!(quantize(f64::NAN, 0.0039, 4102), 0);
    // Hard heel strikes while running clip at +-16 g (point-sampled: a low-pass smooths the
    // clipped peak below full scale).
    let mut spec = short(Scenario::Straight, 20.0, Gait::Run, 6);
    spec.impact_scale = 3.0;
    spec.low_pass = LowPass::None;
    let w = walk(&spec);
    let clipped = w
        .raw
        .iter()
        .filter(|r| r.accel.iter().any(|a| a.abs() == 4102))
        .count();
    assert!(clipped > 0, "no saturated sample");
    assert!(w
        .raw
        .iter()
        .all(|r| r.accel.iter().all(|a| a.abs() <= 4102)));
    let peak_g = w
        .samples
        .iter()
        .flat_map(|s| s.accel_mps2)
        .fold(0.0f64, |m, a| m.max(a.abs()))
        / STANDARD_GRAVITY_MPS2;
    assert!(peak_g <= 16.0 + 1e-9 && peak_g > 15.9, "{peak_g}");
}

#[test]
fn biases_and_noise_are_present_and_match_the_drawn_errors() {
    let mut spec = short(Scenario::Straight, 3.0, Gait::Normal, 21);
    spec.still_s = 5.0;
    let w = walk(&spec);
    let errors = w.truth.sensor_errors.clone().expect("errors on");
    let still: Vec<usize> = (0..w.samples.len())
        .filter(|&i| w.samples[i].t_s < 4.9)
        .collect();
    let n = still.len() as f64;
    for axis in 0..3 {
        let gyro_mean = still
            .iter()
            .map(|&i| w.samples[i].gyro_rad_s[axis])
            .sum::<f64>()
            / n;
        let gyro_std = (still
            .iter()
            .map(|&i| (w.samples[i].gyro_rad_s[axis] - gyro_mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        // Mean at rest = turn-on bias (+ a little bias walk); noise close to the model's.
        assert!(
            (gyro_mean - errors.gyro_bias_rad_s[axis]).abs() < 0.2f64.to_radians(),
            "axis {axis}"
        );
        assert!(
            gyro_std > 0.3 * errors.gyro_noise_rad_s && gyro_std < 2.0 * errors.gyro_noise_rad_s
        );
        // Accelerometer: measured - ideal = bias + scale error x reading.
        let diff = still
            .iter()
            .map(|&i| {
                let ideal = w.ideal[i].accel_mps2[axis];
                w.samples[i].accel_mps2[axis] - (1.0 + errors.accel_scale_error[axis]) * ideal
            })
            .sum::<f64>()
            / n;
        assert!(
            (diff - errors.accel_bias_mps2[axis]).abs() < 0.01,
            "axis {axis}: {diff}"
        );
    }
    assert!(norm(errors.gyro_bias_rad_s) > 0.0 && norm(errors.accel_bias_mps2) > 0.0);

    // Without errors the samples are exactly the ideal signals.
    spec.sensor_errors = false;
    let ideal = walk(&spec);
    assert_eq!(ideal.samples, ideal.ideal);
    assert!(ideal.truth.sensor_errors.is_none());
}

#[test]
fn still_accelerometer_sees_gravity_through_the_mounting() {
    let mut spec = short(Scenario::Straight, 3.0, Gait::Normal, 2);
    spec.mounting_rpy_deg = Some([10.0, -20.0, 30.0]);
    spec.sensor_errors = false;
    let w = walk(&spec);
    assert_eq!(w.truth.mounting_rpy_deg, [10.0, -20.0, 30.0]);
    let up = w.truth.initial_nav_from_sensor().transpose()
        * nalgebra::Vector3::new(0.0, 0.0, STANDARD_GRAVITY_MPS2);
    let s = w.ideal[10].accel_mps2;
    for i in 0..3 {
        assert!((s[i] - up[i]).abs() < 1e-12);
    }
    // Pitch of -20 deg (toe up) about the foot's y: x reads +g sin(20 deg) (roll only mixes y, z).
    assert!((s[0] - STANDARD_GRAVITY_MPS2 * 20f64.to_radians().sin()).abs() < 1e-9);
}

#[test]
fn force_sensors_are_pressed_in_stance_and_released_in_swing() {
    let w = walk(&short(Scenario::Straight, 10.0, Gait::Normal, 13));
    let t = &w.truth;
    let full = 1023.0;
    for s in &w.samples {
        let (heel, toe) = (s.fsr_heel.expect("fitted"), s.fsr_toe.expect("fitted"));
        let in_swing = t
            .toe_off_s
            .iter()
            .zip(&t.heel_strike_s)
            .any(|(&a, &b)| s.t_s > a && s.t_s < b);
        if in_swing {
            assert!(
                heel < 0.1 * full && toe < 0.1 * full,
                "swing at {}: {heel} {toe}",
                s.t_s
            );
        }
        if t.in_stance(s.t_s) {
            assert!(heel > 0.3 * full, "stance at {}: heel {heel}", s.t_s);
        }
    }
    // The toe is loaded through push-off: just before each toe-off it is pressed hard.
    for &to in &t.toe_off_s {
        let i = ((to - 0.06) * 100.0).round() as usize;
        assert!(w.samples[i].fsr_toe.expect("fitted") > 0.3 * full);
    }
    let mut spec = short(Scenario::Straight, 4.0, Gait::Normal, 13);
    spec.force_sensors = false;
    let none = walk(&spec);
    assert!(none
        .samples
        .iter()
        .all(|s| s.fsr_heel.is_none() && s.fsr_toe.is_none()));
    assert!(none.raw.iter().all(|r| r.fsr_heel == 0 && r.fsr_toe == 0));
}

#[test]
fn every_supported_rate_gives_samples_at_that_rate() {
    for rate in [50.0, 200.0, 400.0] {
        let mut spec = short(Scenario::Straight, 5.0, Gait::Normal, 3);
        spec.rate_hz = rate;
        let w = walk(&spec);
        assert_eq!(w.device_info.sample_rate_hz, rate as f32);
        assert_eq!(
            w.samples.len(),
            (w.truth.duration_s * rate).floor() as usize + 1
        );
        assert!((w.samples[1].t_s - 1.0 / rate).abs() < 1e-15);
        assert_eq!(w.samples.len(), w.raw.len());
        assert_eq!(w.samples.len(), w.ideal.len());
    }
}

#[test]
fn device_timestamps_sometimes_cross_the_u32_wrap() {
    let wrap = 1u64 << 32;
    let mut crossing = 0;
    for seed in 0..24 {
        let w = walk(&short(Scenario::Straight, 3.0, Gait::Fast, seed));
        assert!(w.t0_us < wrap);
        let end = w.timestamp_us(w.raw.len() - 1);
        if end >= wrap {
            crossing += 1;
        }
    }
    assert!(crossing > 0 && crossing < 24, "{crossing}");
}

// ---------------------------------------------------------------- GPS

#[test]
fn gps_fixes_come_at_1_hz_near_the_truth_with_honest_accuracy() {
    let w = walk(&short(Scenario::Loop, 100.0, Gait::Normal, 17));
    let fixes = &w.gps;
    assert!(fixes.len() as f64 >= w.truth.duration_s - 1.0);
    for p in fixes.windows(2) {
        assert!((p[1].t_s - p[0].t_s - 1.0).abs() < 1e-9);
    }
    let mut sq = 0.0;
    let mut acc = 0.0;
    let mut n = 0.0;
    for f in fixes {
        let truth = truth_at(&w, f.t_s);
        let enu = geodetic_to_enu(w.gps_origin, [f.lat_deg, f.lon_deg, f.alt_m]);
        let err = (enu[0] - truth[0]).hypot(enu[1] - truth[1]);
        if w.truth.gps_outlier_t_s.contains(&f.t_s) {
            assert!(err > 10.0);
            continue;
        }
        assert!(
            err < 5.0 * f.h_acc_m,
            "fix at {}: {err} m vs {}",
            f.t_s,
            f.h_acc_m
        );
        sq += err * err;
        acc += f.h_acc_m;
        n += 1.0;
    }
    let rms = (sq / n).sqrt();
    let mean_acc = acc / n;
    assert!(
        rms > 0.3 * mean_acc && rms < 2.0 * mean_acc,
        "rms {rms} vs h_acc {mean_acc}"
    );
    assert!(w.truth.gps_outages_s.is_empty());
}

/// The truth position at `t` (linear between 10 Hz path points).
fn truth_at(w: &SimWalk, t: f64) -> [f64; 3] {
    let p = &w.truth.path_m;
    let i = p.partition_point(|r| r[0] <= t).clamp(1, p.len() - 1);
    let (a, b) = (p[i - 1], p[i]);
    let u = ((t - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
    [
        a[1] + u * (b[1] - a[1]),
        a[2] + u * (b[2] - a[2]),
        a[3] + u * (b[3] - a[3]),
    ]
}

#[test]
fn outdoor_walks_have_gps_outages() {
    let w = walk(&short(Scenario::Outdoor, 400.0, Gait::Fast, 23));
    let outages = &w.truth.gps_outages_s;
    assert!(!outages.is_empty());
    for o in outages {
        assert!(o[1] - o[0] >= 10.0);
        assert!(!w.gps.iter().any(|f| f.t_s >= o[0] && f.t_s <= o[1]));
        // A gap of the outage's length in the fix times.
        let gap = w
            .gps
            .windows(2)
            .map(|p| p[1].t_s - p[0].t_s)
            .fold(0.0, f64::max);
        assert!(gap >= o[1] - o[0]);
    }
}

// ---------------------------------------------------------------- spec errors

#[test]
fn invalid_specs_are_rejected_with_evidence() {
    let mut spec = WalkSpec::new(Scenario::Straight, 10.0, Gait::Normal, 1);
    spec.rate_hz = 1000.0;
    match simulate(&spec) {
        Err(SimError::InvalidSpec { field, got, .. }) => {
            assert_eq!(field, "rate_hz");
            assert_eq!(got, 1000.0);
        }
        other => panic!("{other:?}"),
    }
    spec.rate_hz = 100.0;
    spec.distance_m = f64::NAN;
    assert!(matches!(
        simulate(&spec),
        Err(SimError::InvalidSpec {
            field: "distance_m",
            ..
        })
    ));
    let e = simulate(&WalkSpec::new(Scenario::Loop, 3.0, Gait::Normal, 1)).expect_err("too short");
    assert!(
        matches!(e, SimError::TooShort { min_strides: 6, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("loop"));
    let e =
        simulate(&WalkSpec::new(Scenario::Outdoor, 50_000.0, Gait::Slow, 1)).expect_err("too long");
    assert!(matches!(e, SimError::TooLong { .. }), "{e}");

    for s in Scenario::ALL {
        assert_eq!(s.to_string().parse::<Scenario>(), Ok(s));
    }
    for g in Gait::ALL {
        assert_eq!(g.to_string().parse::<Gait>(), Ok(g));
    }
    assert_eq!("Run".parse::<Gait>(), Ok(Gait::Run));
    assert!(matches!(
        "hop".parse::<Gait>(),
        Err(SimError::UnknownGait { .. })
    ));
    assert!(matches!(
        "maze".parse::<Scenario>(),
        Err(SimError::UnknownScenario { .. })
    ));
}

// ---------------------------------------------------------------- robustness

mod robustness {
    use super::*;
    use proptest::prelude::*;

    /// Values no field accepts (or, for 0, only some), and one far out of range; kept away
    /// from long valid walks so that the test stays fast.
    fn bad_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(-1.0),
            Just(0.0),
            Just(1e9),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        /// Any spec gives a walk or a typed error, never a panic; a walk is always finite.
        #[test]
        fn any_spec_simulates_or_is_rejected(
            scenario in prop::sample::select(Scenario::ALL.to_vec()),
            gait in prop::sample::select(Gait::ALL.to_vec()),
            distance in prop_oneof![bad_f64(), 0.0..12.0f64],
            height in prop_oneof![bad_f64(), 1.2..2.2f64],
            rate in prop_oneof![bad_f64(), 50.0..400.0f64],
            still in prop_oneof![bad_f64(), 0.0..2.0f64],
            mount in prop::option::of((prop_oneof![bad_f64(), -180.0..180.0f64], -90.0..90.0f64, -180.0..180.0f64)),
            seed in any::<u64>(),
        ) {
            let mut spec = WalkSpec::new(scenario, distance, gait, seed);
            spec.height_m = height;
            spec.rate_hz = rate;
            spec.still_s = still;
            spec.end_still_s = 0.5;
            spec.mounting_rpy_deg = mount.map(|(r, p, y)| [r, p, y]);
            if let Ok(w) = simulate(&spec) {
                prop_assert!(w.samples.iter().all(|s| s.is_finite()));
                prop_assert!(w.ideal.iter().all(|s| s.is_finite()));
                prop_assert_eq!(w.truth.stance_s.len(), w.truth.strides as usize + 1);
                prop_assert!(w.gps.iter().all(|f| f.lat_deg.abs() <= 90.0 && f.h_acc_m > 0.0));
            }
        }
    }
}

// ---------------------------------------------------------------- frames

#[test]
fn frames_decode_back_to_the_samples_across_the_clock_wrap() {
    use plasys_core::protocol::{decode_all, Decoder, SampleConverter};
    // Find a seed whose device clock wraps during the walk.
    let w = (0..40)
        .map(|seed| walk(&short(Scenario::Straight, 4.0, Gait::Normal, seed)))
        .find(|w| w.timestamp_us(w.raw.len() - 1) >= 1 << 32)
        .expect("some seed wraps the clock");
    let frames = w.frames(10);
    assert_eq!(frames.len(), w.raw.len().div_ceil(10));
    let mut decoder = Decoder::for_device(&w.device_info);
    let mut converter = SampleConverter::new(&w.device_info).expect("valid device info");
    let mut decoded = Vec::new();
    let mut t0s = Vec::new();
    for f in &frames {
        for r in decode_all(&mut decoder, f) {
            let frame = r.expect("clean frame");
            t0s.push(frame.t0_us);
            converter.convert(&frame, &mut decoded);
        }
    }
    assert_eq!(decoded.len(), w.samples.len());
    assert!(
        t0s.windows(2).all(|p| p[1] > p[0]),
        "time unwrapped monotonic"
    );
    assert_eq!(t0s[0], w.t0_us);
    for (d, s) in decoded.iter().zip(&w.samples) {
        assert_eq!(d.accel_mps2, s.accel_mps2);
        assert_eq!(d.gyro_rad_s, s.gyro_rad_s);
        assert_eq!(d.fsr_heel, s.fsr_heel);
        assert!((d.t_s - s.t_s).abs() < 2e-6, "{} vs {}", d.t_s, s.t_s);
    }
    // Without force sensors the device says so and the decoder gives None.
    let mut spec = short(Scenario::Straight, 3.0, Gait::Normal, 1);
    spec.force_sensors = false;
    let w = walk(&spec);
    assert_eq!(w.device_info.force_adc_bits, 0);
    let mut decoder = Decoder::for_device(&w.device_info);
    let bytes: Vec<u8> = w.frames(25).concat();
    let frame = decode_all(&mut decoder, &bytes)
        .remove(0)
        .expect("clean frame");
    let s = SampleConverter::new(&w.device_info)
        .expect("valid")
        .convert_sample(0.0, &frame.samples[0]);
    assert_eq!(s.fsr_heel, None);
}

// ---------------------------------------------------------------- golden

/// FNV-1a over the raw counts: a change to the model or the error streams changes it.
fn raw_digest(w: &SimWalk) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for r in &w.raw {
        for b in r
            .accel
            .iter()
            .chain(&r.gyro)
            .flat_map(|v| v.to_le_bytes())
            .chain(r.fsr_heel.to_le_bytes())
            .chain(r.fsr_toe.to_le_bytes())
        {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Pins the default 10 m straight normal walk of seed 1. Evaluations on the simulator are
/// only comparable while this holds: if a deliberate model change breaks it, update the
/// numbers here and say so in the commit message (accuracy numbers measured before change).
/// 18 Dec 2026: the default became the thesis module's sensor low-pass; the walk without a
/// low-pass keeps the digest of the simulator before (the point-sampled model is unchanged).
#[test]
fn golden_default_walk_is_unchanged() {
    let mut spec = WalkSpec::new(Scenario::Straight, 10.0, Gait::Normal, 1);
    spec.low_pass = LowPass::None;
    let w = walk(&spec);
    assert_eq!(w.raw.len(), GOLDEN_SAMPLES);
    assert_eq!(raw_digest(&w), GOLDEN_DIGEST_NO_LOW_PASS);
    let w = walk(&WalkSpec::new(Scenario::Straight, 10.0, Gait::Normal, 1));
    let t = &w.truth;
    println!(
        "strides {} samples {} duration {:.6} t0 {} digest {:#018x}",
        t.strides,
        w.raw.len(),
        t.duration_s,
        w.t0_us,
        raw_digest(&w)
    );
    assert_eq!(t.strides, 7);
    assert_eq!(w.raw.len(), GOLDEN_SAMPLES);
    assert_eq!(raw_digest(&w), GOLDEN_DIGEST);
}
/// Samples of the golden walk.
const GOLDEN_SAMPLES: usize = 1347;
/// [`raw_digest`] of the golden walk (thesis low-pass, the default since 18 Dec 2026).
const GOLDEN_DIGEST: u64 = 0x1ff9_8cfe_2852_cd6f;
/// [`raw_digest`] of the golden walk without a low-pass (the default before 18 Dec 2026).
const GOLDEN_DIGEST_NO_LOW_PASS: u64 = 0x676c_f89d_fe33_7e51;

// ---------------------------------------------------------------- gyro error sources

/// Switching gyroscope errors off (the heading experiment) leaves every other signal as it
/// was, and a perfect gyroscope without impacts reads the true rate to within a count.
#[test]
fn gyro_error_sources_switch_only_the_gyro() {
    use plasys_core::sim::GyroErrorSources;
    let mut spec = short(Scenario::Turns, 12.0, Gait::Normal, 7);
    // Point-sampled, so that the perfect gyro reads the ideal rate (a low-pass delays it).
    spec.low_pass = LowPass::None;
    let all = walk(&spec);
    let mut perfect = spec.clone();
    perfect.gyro_errors = GyroErrorSources::NONE;
    perfect.impact_scale = 0.0;
    let mut no_impacts = spec.clone();
    no_impacts.impact_scale = 0.0;
    let p = walk(&perfect);
    let n = walk(&no_impacts);
    // The accelerometer and the force sensors do not notice the gyro switch.
    for (a, b) in n.samples.iter().zip(&p.samples) {
        assert_eq!(a.accel_mps2, b.accel_mps2);
        assert_eq!((a.fsr_heel, a.fsr_toe), (b.fsr_heel, b.fsr_toe));
    }
    let lsb = f64::from(all.device_info.gyro_scale_dps_per_lsb).to_radians();
    let worst = p
        .samples
        .iter()
        .zip(&p.ideal)
        .flat_map(|(m, i)| (0..3).map(move |k| (m.gyro_rad_s[k] - i.gyro_rad_s[k]).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst <= 0.5 * lsb + 1e-12,
        "perfect gyro off by {worst} rad/s"
    );
    let errs = p.truth.sensor_errors.expect("errors on");
    assert_eq!(errs.gyro_bias_rad_s, [0.0; 3]);
    assert_eq!(errs.gyro_noise_rad_s, 0.0);
    // With every source on, the gyro reads its bias at rest.
    let e = all.truth.sensor_errors.expect("errors on");
    assert!(e.gyro_bias_rad_s.iter().any(|b| b.abs() > lsb));
}

// ---------------------------------------------------------------- sensor low-pass

fn with_low_pass(lp: LowPass, impact_scale: f64) -> SimWalk {
    let mut spec = short(Scenario::Straight, 12.0, Gait::Fast, 77);
    spec.low_pass = lp;
    spec.impact_scale = impact_scale;
    walk(&spec)
}

/// What the heel-strike impacts add to the gyro samples of a low-pass variant (the same walk
/// with and without impacts), sum of squares in the 60 ms after each heel strike.
fn impact_energy(lp: LowPass) -> f64 {
    let w = with_low_pass(lp, 1.0);
    let quiet = with_low_pass(lp, 0.0);
    let mut e = 0.0;
    for (s, i) in w.samples.iter().zip(&quiet.samples) {
        if w.truth
            .heel_strike_s
            .iter()
            .any(|h| (0.0..0.06).contains(&(s.t_s - h)))
        {
            e += (0..3)
                .map(|k| (s.gyro_rad_s[k] - i.gyro_rad_s[k]).powi(2))
                .sum::<f64>();
        }
    }
    e
}

#[test]
fn the_thesis_low_pass_is_the_default_and_cuts_the_heel_strike_ring() {
    assert_eq!(
        WalkSpec::new(Scenario::Loop, 10.0, Gait::Normal, 1).low_pass,
        LowPass::Thesis
    );
    let none = with_low_pass(LowPass::None, 1.0);
    let thesis = with_low_pass(LowPass::Thesis, 1.0);
    assert_eq!(thesis.truth.low_pass, LowPass::Thesis);
    let (en, et, ed) = (
        impact_energy(LowPass::None),
        impact_energy(LowPass::Thesis),
        impact_energy(LowPass::Dlpf42Hz),
    );
    // The 35 Hz ring is cut by the 12.5 Hz filter, less by the 42 Hz one.
    assert!(et < 0.3 * en, "thesis {et} vs none {en}");
    assert!(ed < en && ed > et, "dlpf-42 {ed}, thesis {et}, none {en}");
    // Everything that is not the IMU is the same walk.
    assert_eq!(none.truth.stance_s, thesis.truth.stance_s);
    assert_eq!(none.gps, thesis.gps);
    let fsr = |w: &SimWalk| -> Vec<(u16, u16)> {
        w.raw.iter().map(|r| (r.fsr_heel, r.fsr_toe)).collect()
    };
    assert_eq!(fsr(&none), fsr(&thesis));
    // Still at the start, the filtered gyro reads the same bias as the unfiltered one.
    let mean = |w: &SimWalk| -> [f64; 3] {
        let n = 100;
        let mut m = [0.0; 3];
        for s in &w.samples[..n] {
            for (mk, g) in m.iter_mut().zip(s.gyro_rad_s) {
                *mk += g / n as f64;
            }
        }
        m
    };
    let (a, b) = (mean(&none), mean(&thesis));
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() < 2e-3, "axis {k}: {} vs {}", a[k], b[k]);
    }
}

#[test]
fn a_filtered_gyro_lags_the_motion_by_the_filter_delay() {
    let mut spec = short(Scenario::Straight, 12.0, Gait::Normal, 5);
    spec.impact_scale = 0.0;
    spec.low_pass = LowPass::Thesis;
    let w = walk(&spec);
    // Best lag (samples) of the measured gyro against the ideal one: the 12.5 Hz
    // second-order Butterworth delays the stride's rotation by ~18 ms, two samples at 100 Hz.
    let err_at = |lag: usize| -> f64 {
        w.samples[lag..]
            .iter()
            .zip(&w.ideal)
            .map(|(s, i)| {
                (0..3)
                    .map(|k| (s.gyro_rad_s[k] - i.gyro_rad_s[k]).powi(2))
                    .sum::<f64>()
            })
            .sum()
    };
    let best = (0..6)
        .min_by(|a, b| err_at(*a).total_cmp(&err_at(*b)))
        .unwrap_or(0);
    assert_eq!(
        best,
        2,
        "lags: {:?}",
        (0..6).map(err_at).collect::<Vec<_>>()
    );
    let mut none = spec.clone();
    none.low_pass = LowPass::None;
    let w0 = walk(&none);
    let err0: f64 = w0
        .samples
        .iter()
        .zip(&w0.ideal)
        .map(|(s, i)| {
            (0..3)
                .map(|k| (s.gyro_rad_s[k] - i.gyro_rad_s[k]).powi(2))
                .sum::<f64>()
        })
        .sum();
    assert!(
        err0 < err_at(0),
        "unfiltered is not delayed: {err0} vs {}",
        err_at(0)
    );
}

#[test]
fn low_pass_names_parse_and_unknown_ones_are_rejected() {
    for lp in LowPass::ALL {
        assert_eq!(lp.to_string().parse::<LowPass>(), Ok(lp));
    }
    assert!(matches!(
        "lpf-3".parse::<LowPass>(),
        Err(SimError::UnknownLowPass { .. })
    ));
}
