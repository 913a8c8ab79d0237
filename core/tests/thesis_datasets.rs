//! The thesis's step detector on real recordings nobody tuned it on (bonus check).
//! Skips with a message when `../shared/datasets` is absent.

use plasys_core::nav::steps::{StepDetector, StepDetectorConfig, StepLengthModel, StepNav};
use plasys_core::recording::csv_import::{import_csv, AccelUnit, GyroUnit, ImportOptions};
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
    let format_a = ImportOptions {
        accel_unit: AccelUnit::G,
        columns: Some(
            "t=Time,ax=scaledAccelX,ay=scaledAccelY,az=scaledAccelZ,gx=scaledGyroX,gy=scaledGyroY,gz=scaledGyroZ"
                .parse()
                .expect("spec"),
        ),
        ..ImportOptions::default()
    };
    let format_b = ImportOptions {
        columns: Some(
            "t=Time,ax=estCompensatedAccelX,ay=estCompensatedAccelY,az=estCompensatedAccelZ,\
             gx=estAngularRateX,gy=estAngularRateY,gz=estAngularRateZ"
                .parse()
                .expect("spec"),
        ),
        ..ImportOptions::default()
    };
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
        let opts = ImportOptions {
            gyro_unit: GyroUnit::Dps,
            rate_hz: Some(204.8),
            columns: Some(
                format!(
                    "t=,ax={name}/acc_x,ay={name}/acc_y,az={name}/acc_z,gx={name}/gyr_x,gy={name}/gyr_y,gz={name}/gyr_z"
                )
                .parse()
                .expect("spec"),
            ),
            ..ImportOptions::default()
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
