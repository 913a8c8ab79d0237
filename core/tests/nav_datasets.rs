//! The EKF on real recordings (skipped with a message when ../shared/datasets is absent).

use std::path::PathBuf;

use plasys_core::nav::{navigate, NavConfig, ZuptGyroBias};
use plasys_core::recording::{import_csv, ImportOptions, Preset};

fn dir() -> Option<PathBuf> {
    let d = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ));
    if d.exists() {
        Some(d)
    } else {
        println!("SKIPPED: datasets folder {} not found", d.display());
        None
    }
}

fn load(p: &std::path::Path, o: &ImportOptions) -> Vec<plasys_core::ImuSample> {
    let f = std::fs::File::open(p).expect("open");
    import_csv(std::io::BufReader::new(f), "test", o)
        .expect("import")
        .samples
}

#[test]
fn footprint_walk_31_distance_and_strides() {
    let Some(d) = dir() else { return };
    let o = Preset::SensorconnectScaled.options();
    let s = navigate(
        &NavConfig::default(),
        &load(
            &d.join("gdins-microstrain-gcp/raw/SensorConnectData_31.csv"),
            &o,
        ),
    )
    .expect("navigates");
    // Ground truth: 33 strides, GCP polyline 47.85 m.
    assert_eq!(s.strides, 33);
    assert!(
        (s.distance_m / 47.85 - 1.0).abs() < 0.05,
        "distance {}",
        s.distance_m
    );
}

#[test]
fn xio_short_loop_closes() {
    let Some(d) = dir() else { return };
    let o = Preset::Ngimu.options();
    let s = navigate(
        &NavConfig::default(),
        &load(&d.join("xio-ngimu-loop-walks/short_walk.csv"), &o),
    )
    .expect("navigates");
    let closure = s.final_position_m[0].hypot(s.final_position_m[1]);
    // Start = end; ~25 m walked. x-io's own method: 0.082 m.
    assert!(
        s.distance_m > 20.0 && s.distance_m < 30.0,
        "distance {}",
        s.distance_m
    );
    assert!(closure < 0.5, "closure {closure}");
}

/// The gaitmap walk ends with the subject standing for about 2 s. While the foot stands the
/// filter's zero-rate updates revise the gyro bias, and with it the heading and the position of
/// the whole walk (up to 1 m here): that moves the path, but nobody walked it, so it must not
/// count as distance. Truth: the heel marker's horizontal displacements between consecutive
/// foot-flat phases (what `plasys eval` computes from mocap_sample.csv): 40.83 m left,
/// 40.85 m right.
#[test]
fn standing_at_the_end_adds_no_distance() {
    let Some(d) = dir() else { return };
    let path = d.join("gaitmap-mocap-2x20m/imu_sample.csv");
    let distance_m = |preset: Preset, cfg: &NavConfig| {
        navigate(cfg, &load(&path, &preset.options()))
            .expect("navigates")
            .distance_m
    };
    let mut whole_stance = NavConfig::default();
    whole_stance.stance_params.stand_after_s = f64::MAX;
    for (preset, truth_m) in [(Preset::GaitmapLeft, 40.83), (Preset::GaitmapRight, 40.85)] {
        let ours = distance_m(preset, &NavConfig::default());
        let counted = distance_m(preset, &whole_stance);
        println!(
            "{}: {ours:.2} m, {counted:.2} m counting the stand's correction, truth {truth_m} m",
            preset.name()
        );
        assert!(
            (ours / truth_m - 1.0).abs() <= 0.01,
            "{}: {ours:.2} m vs {truth_m} m",
            preset.name()
        );
        assert!(
            counted - ours > 0.2,
            "{}: the stand moved the estimate by {:.2} m only",
            preset.name(),
            counted - ours
        );
    }
}

/// In stance the foot rolls about a point of the sole on the ground, below the sensor, so the
/// sensor moves at `ω × (h up)`. The zero-velocity update that expects this velocity
/// (`filter.zupt_contact_height_m`, default 0.05 m) against one that expects the sensor itself
/// to be still (h = 0): the nine footprint walks (format A) measure their distance better, with
/// every stride count still exact. Measured 18 Dec (the heading's bias from ZARU only, the
/// default): footprints 0.87 % against 1.38 %. (The x-io loops, printed, now close a few
/// centimetres better without it: 0.054 / 0.116 m against 0.043 / 0.070 m; on 15 Dec, with the
/// ZUPT's bias in the heading, it was the other way round.)
#[test]
fn zupt_about_the_ground_contact_beats_a_still_sensor() {
    let Some(d) = dir() else { return };
    let contact = NavConfig::default();
    assert!(contact.filter.zupt_contact_height_m > 0.0);
    let mut still = NavConfig::default();
    still.filter.zupt_contact_height_m = 0.0;

    for walk in ["short_walk", "long_walk"] {
        let p = d.join(format!("xio-ngimu-loop-walks/{walk}.csv"));
        if !p.exists() {
            println!("SKIPPED: {} not found", p.display());
            return;
        }
        let samples = load(&p, &Preset::Ngimu.options());
        let closure = |cfg: &NavConfig| {
            let s = navigate(cfg, &samples).expect("navigates");
            s.final_position_m[0].hypot(s.final_position_m[1])
        };
        let (c, s) = (closure(&contact), closure(&still));
        println!("x-io {walk}: closure {c:.3} m with the contact point, {s:.3} m without");
    }

    let root = d.join("gdins-microstrain-gcp");
    let Ok(exps) = std::fs::read_to_string(root.join("gcp/experiments.csv")) else {
        println!("SKIPPED: footprint experiments not found");
        return;
    };
    let (mut err_contact, mut err_still, mut n) = (0.0, 0.0, 0);
    for line in exps.lines().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse().unwrap_or(f64::NAN))
            .collect();
        if f.len() < 6 || !(f[0] >= 31.0 && f[0] <= 40.0) {
            continue;
        }
        let (id, strides, truth_m) = (f[0] as u32, f[1] as u32, f[5]);
        let p = root.join(format!("raw/SensorConnectData_{id}.csv"));
        if !p.exists() {
            continue;
        }
        let samples = load(&p, &Preset::SensorconnectScaled.options());
        let a = navigate(&contact, &samples).expect("navigates");
        let b = navigate(&still, &samples).expect("navigates");
        assert_eq!(a.strides, strides, "walk {id}");
        err_contact += (a.distance_m / truth_m - 1.0).abs();
        err_still += (b.distance_m / truth_m - 1.0).abs();
        n += 1;
    }
    assert_eq!(n, 9, "format-A footprint walks found");
    let (a, b) = (100.0 * err_contact / 9.0, 100.0 * err_still / 9.0);
    println!(
        "footprints A: mean |distance error| {a:.2} % with the contact point, {b:.2} % without"
    );
    assert!(a < 0.9 * b, "footprints {a} % against {b} %");
}

/// The heading's drift comes from the gyro bias about the vertical. The zero-velocity updates
/// "learn" that part of the bias only through the swing's pitching, where the foot's unmodelled
/// motion looks the same, so by default (`filter.zupt_gyro_bias = "tilt"`) what they learn
/// turns roll and pitch but not the heading, whose bias comes from the still period and ZARU.
/// Against letting them turn the heading too (`all`, the default until 18 Dec): the x-io long
/// loop closes within 0.3 % of its 58 m (issue 11's target; 0.116 m against 0.281 m) and its
/// distance does not change (the tilt is what sets a stride's length). (`plasys eval`: the
/// footprint walks' mean per-stride position error 1.00 -> 0.77 m, distances 0.88 -> 0.87 %.)
#[test]
fn the_zupts_share_of_the_gyro_bias_does_not_turn_the_heading() {
    let Some(d) = dir() else { return };
    let p = d.join("xio-ngimu-loop-walks/long_walk.csv");
    if !p.exists() {
        println!("SKIPPED: {} not found", p.display());
        return;
    }
    let tilt = NavConfig::default();
    assert_eq!(tilt.filter.zupt_gyro_bias, ZuptGyroBias::Tilt);
    let mut all = NavConfig::default();
    all.filter.zupt_gyro_bias = ZuptGyroBias::All;

    let samples = load(&p, &Preset::Ngimu.options());
    let run = |cfg: &NavConfig| navigate(cfg, &samples).expect("navigates");
    let (a, b) = (run(&tilt), run(&all));
    let closure =
        |s: &plasys_core::nav::NavSummary| s.final_position_m[0].hypot(s.final_position_m[1]);
    let (ca, cb) = (closure(&a), closure(&b));
    println!(
        "x-io long: closure {ca:.3} m ({:.2} % of {:.1} m), {cb:.3} m with the ZUPT's bias in the heading",
        100.0 * ca / a.distance_m,
        a.distance_m
    );
    assert!(
        ca <= 0.003 * a.distance_m,
        "closure {ca} m of {} m",
        a.distance_m
    );
    assert!(ca < 0.6 * cb, "closure {ca} m against {cb} m");
    assert!((a.distance_m - b.distance_m).abs() < 0.01 * b.distance_m);
}
