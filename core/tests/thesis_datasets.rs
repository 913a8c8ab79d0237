//! The thesis's step detector on real recordings nobody tuned it on (bonus check).
//! Skips with a message when `../shared/datasets` is absent.

use plasys_core::nav::calib::{SetupCalibration, StillCalibrator};
use plasys_core::nav::config::StanceParams;
use plasys_core::nav::stance::StanceDetector;
use plasys_core::nav::steps::{StepDetector, StepDetectorConfig, StepLengthModel, StepNav};
use plasys_core::nav::thesis::{ThesisIns, ThesisMethod};
use plasys_core::nav::{NavConfig, StanceKind};
use plasys_core::recording::csv_import::{import_csv, ImportOptions};
use plasys_core::recording::Preset;
use plasys_core::ImuSample;
use std::path::PathBuf;

fn datasets() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: datasets folder {} is absent; the real-recording step counts did not run",
            dir.display()
        );
        None
    }
}

fn load(path: &PathBuf, opts: &ImportOptions) -> Vec<ImuSample> {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    import_csv(
        std::io::BufReader::new(file),
        &path.display().to_string(),
        opts,
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .samples
}

/// MicroStrain format A (exp 31-40): accelerometer in g, 200 Hz.
fn format_a() -> ImportOptions {
    Preset::SensorconnectScaled.options()
}

/// MicroStrain format B (exp 43, 45): m/s^2, 250 Hz.
fn format_b() -> ImportOptions {
    Preset::SensorconnectEstimated.options()
}

fn count(samples: &[ImuSample]) -> u32 {
    let mut d = StepDetector::new(StepDetectorConfig::default());
    samples.iter().filter_map(|s| d.push(s)).count() as u32
}

/// Distance (m) from the steps methods with a 1.80 m user (the walkers' heights are unknown).
fn step_distances(samples: &[ImuSample]) -> [f64; 2] {
    [
        StepLengthModel::Zhao { height_m: 1.8 },
        StepLengthModel::Thesis { height_m: 1.8 },
    ]
    .map(|m| {
        let mut nav = StepNav::new(m, StepDetectorConfig::default());
        for s in samples {
            nav.push(s);
        }
        nav.finish().distance_m
    })
}

#[test]
fn gdins_stride_counts() {
    let Some(d) = datasets() else { return };
    let root = d.join("gdins-microstrain-gcp");
    let table = std::fs::read_to_string(root.join("gcp/experiments.csv")).expect("experiments.csv");
    let (format_a, format_b) = (format_a(), format_b());
    let mut total_true = 0u32;
    let mut total_abs_err = 0u32;
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let exp: u32 = f[0].parse().expect("exp id");
        let truth: u32 = f[1].parse().expect("strides");
        let opts = if exp >= 43 { &format_b } else { &format_a };
        let samples = load(&root.join(format!("raw/SensorConnectData_{exp}.csv")), opts);
        let n = count(&samples);
        let poly: f64 = f[5].parse().expect("polyline length");
        let [dz, dt] = step_distances(&samples);
        println!(
            "gdins exp {exp}: counted {n} strides, true {truth}; footprint path {poly:.1} m, \
             steps-zhao {dz:.1} m ({:+.0}%), steps-thesis {dt:.1} m ({:+.0}%) for a 1.80 m user",
            100.0 * (dz - poly) / poly,
            100.0 * (dt - poly) / poly
        );
        total_true += truth;
        total_abs_err += n.abs_diff(truth);
        assert!(
            n.abs_diff(truth) <= 3,
            "exp {exp}: {n} strides counted, {truth} true"
        );
    }
    let pct = 100.0 * f64::from(total_abs_err) / f64::from(total_true);
    println!("gdins: {total_abs_err} strides off of {total_true} ({pct:.1}%)");
    assert!(pct < 2.0, "{pct:.1}% stride count error");
}

/// Set-up calibration with the navigation engineer's still-period detector and defaults.
fn calibrate(samples: &[ImuSample]) -> Option<SetupCalibration> {
    let c = NavConfig::default().calib;
    let mut cal = StillCalibrator::new(c.min_still_s, c.gyro_dev_rad_s, c.accel_dev_mps2);
    for s in samples {
        if let Some(k) = cal.push(s) {
            return Some(k);
        }
    }
    cal.current()
}

/// Distance (m) of a thesis method with a stance detector from `nav::stance`.
fn ins_distance(
    samples: &[ImuSample],
    calib: &SetupCalibration,
    m: ThesisMethod,
    k: StanceKind,
) -> f64 {
    let mut ins = ThesisIns::new(m, calib);
    let mut det = StanceDetector::new(k, &StanceParams::default(), calib);
    let mut decided = Vec::new();
    for s in samples {
        det.push(s, &mut decided);
        for (x, st) in decided.drain(..) {
            ins.push(&x, st);
        }
    }
    ins.distance_m()
}

#[test]
fn gdins_ins_ladder_distance() {
    let Some(d) = datasets() else { return };
    let root = d.join("gdins-microstrain-gcp");
    let table = std::fs::read_to_string(root.join("gcp/experiments.csv")).expect("experiments.csv");
    let methods = [
        ThesisMethod::InsZuptZaupt,
        ThesisMethod::InsZuptAupt,
        ThesisMethod::KalmanZuptAupt,
    ];
    let mut errs: [Vec<f64>; 3] = Default::default();
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let exp: u32 = f[0].parse().expect("exp id");
        let poly: f64 = f[5].parse().expect("polyline length");
        let opts = if exp >= 43 { format_b() } else { format_a() };
        let samples = load(
            &root.join(format!("raw/SensorConnectData_{exp}.csv")),
            &opts,
        );
        let calib = calibrate(&samples).expect("a still period at the start");
        let e: Vec<f64> = methods
            .iter()
            .map(|&m| 100.0 * (ins_distance(&samples, &calib, m, StanceKind::Accel) - poly) / poly)
            .collect();
        println!(
            "gdins exp {exp}: footprint path {poly:.1} m; distance error, thesis (a) accel stance: \
             ins-zupt-zaupt {:+.1}%, ins-zupt-aupt {:+.1}%, kalman-zupt-aupt {:+.1}%",
            e[0], e[1], e[2]
        );
        for (a, v) in errs.iter_mut().zip(&e) {
            assert!(v.is_finite());
            a.push(v.abs());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
    let means = [mean(&errs[0]), mean(&errs[1]), mean(&errs[2])];
    let medians = [
        median(&mut errs[0]),
        median(&mut errs[1]),
        median(&mut errs[2]),
    ];
    println!(
        "gdins |error| mean / median: ins-zupt-zaupt {:.1}% / {:.1}%, ins-zupt-aupt {:.1}% / \
         {:.1}%, kalman-zupt-aupt {:.1}% / {:.1}%",
        means[0], medians[0], means[1], medians[1], means[2], medians[2]
    );
    // The thesis's best method with its own stance detector on these 40-116 m walks with
    // turns: within the thesis's success criterion (90-95% of the distance) on a typical walk.
    // (The running walk, exp 35, defeats the accel detector; ZAUPT to zero angles on a module
    // tilted by 35 degrees is meaningless, as the thesis's method assumes a level module.)
    assert!(
        medians[2] < 10.0,
        "kalman-zupt-aupt median {:.1}%",
        medians[2]
    );
}

#[test]
fn gaitmap_stride_counts() {
    let Some(d) = datasets() else { return };
    let root = d.join("gaitmap-mocap-2x20m");
    let borders =
        std::fs::read_to_string(root.join("stride_borders_sample.csv")).expect("stride borders");
    for (foot, name) in [("left", "left_sensor"), ("right", "right_sensor")] {
        let labelled = borders
            .lines()
            .filter(|l| l.split(',').nth(1) == Some(foot))
            .count() as u32;
        let opts = if name == "left_sensor" {
            Preset::GaitmapLeft.options()
        } else {
            Preset::GaitmapRight.options()
        };
        let n = count(&load(&root.join("imu_sample.csv"), &opts));
        println!("gaitmap {foot}: counted {n} strides, {labelled} hand-labelled (turn strides may be unlabelled)");
        // The labels cover the straight strides; the turns and the first/last strides add a few.
        assert!(
            n >= labelled && n <= labelled + 6,
            "{foot}: {n} vs {labelled}"
        );
    }
}

#[test]
fn xio_loops_at_400_hz() {
    let Some(d) = datasets() else { return };
    let opts = Preset::Ngimu.options();
    for (file, approx_m) in [("short_walk.csv", 25.0), ("long_walk.csv", 60.0)] {
        let samples = load(&d.join("xio-ngimu-loop-walks").join(file), &opts);
        let calib = calibrate(&samples).expect("a still period at the start");
        let strides = count(&samples);
        let mut ins = ThesisIns::new(ThesisMethod::KalmanZuptAupt, &calib);
        let mut det = StanceDetector::new(StanceKind::Accel, &StanceParams::default(), &calib);
        let mut decided = Vec::new();
        for s in &samples {
            det.push(s, &mut decided);
            for (x, st) in decided.drain(..) {
                ins.push(&x, st);
            }
        }
        let p = ins.position_m();
        let closure = p[0].hypot(p[1]);
        let ekf = plasys_core::nav::navigate(&NavConfig::default(), &samples).expect("navigates");
        println!(
            "xio {file}: {strides} strides counted, {} by the default navigator; \
             kalman-zupt-aupt (accel stance) {:.1} m of ~{approx_m} m, loop closure {closure:.2} m",
            ekf.strides,
            ins.distance_m()
        );
        // The step detector and the default navigator's stance phases agree at 400 Hz.
        assert!(
            strides.abs_diff(ekf.strides) <= 2,
            "{file}: {strides} vs {}",
            ekf.strides
        );
    }
}
