//! Every real recording in `../shared/datasets` loads with import options only (no conversion
//! script), with the rate, duration and rest gravity its SOURCE.md states. Skips with a message
//! when the datasets folder is absent.

use std::path::PathBuf;

use plasys_core::recording::{import_csv, AccelUnit, GyroUnit, ImportOptions};

fn datasets() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: datasets folder {} is absent; the real-recording import checks did not run",
            dir.display()
        );
        None
    }
}

fn load(path: &PathBuf, opts: &ImportOptions) -> plasys_core::recording::Recording {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    import_csv(
        std::io::BufReader::new(file),
        &path.display().to_string(),
        opts,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn rest_gravity(rec: &plasys_core::recording::Recording) -> f64 {
    let n = 50.min(rec.samples.len());
    let mean: [f64; 3] = std::array::from_fn(|i| {
        rec.samples[..n]
            .iter()
            .map(|s| s.accel_mps2[i])
            .sum::<f64>()
            / n as f64
    });
    (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt()
}

fn median_rate(rec: &plasys_core::recording::Recording) -> f64 {
    let mut dts: Vec<f64> = rec
        .samples
        .windows(2)
        .map(|w| w[1].t_s - w[0].t_s)
        .collect();
    dts.sort_by(f64::total_cmp);
    1.0 / dts[dts.len() / 2]
}

#[test]
fn xio_loops_load_with_flags() {
    let Some(d) = datasets() else { return };
    let opts = ImportOptions {
        accel_unit: AccelUnit::G,
        gyro_unit: GyroUnit::Dps,
        columns: Some(
            "t=Time (s),ax=Accelerometer X (g),ay=Accelerometer Y (g),az=Accelerometer Z (g),\
             gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s)"
                .parse()
                .expect("spec"),
        ),
        ..ImportOptions::default()
    };
    for (file, rows, duration_s) in [
        ("short_walk.csv", 16_539, 41.6),
        ("long_walk.csv", 28_132, 70.7),
    ] {
        let rec = load(&d.join("xio-ngimu-loop-walks").join(file), &opts);
        assert_eq!(rec.report.rows, rows, "{file}");
        // repeated timestamps are dropped and counted, not fatal
        assert!(rec.report.dropped_timestamps > 0, "{file}");
        assert_eq!(rec.samples.len() + rec.report.dropped_timestamps, rows);
        let dur = rec.samples.last().map(|s| s.t_s).unwrap_or(0.0);
        assert!((dur - duration_s).abs() < 0.2, "{file}: {dur}");
        assert!((median_rate(&rec) - 400.0).abs() < 5.0, "{file}");
        assert!((rest_gravity(&rec) - 9.81).abs() < 0.15, "{file}");
        assert!(rec.samples.windows(2).all(|w| w[1].t_s > w[0].t_s));
    }
}

#[test]
fn gdins_footprint_walks_load_with_flags() {
    let Some(d) = datasets() else { return };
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
    for exp in [31, 32, 33, 34, 35, 36, 38, 39, 40, 43, 45] {
        let (opts, rate) = if exp >= 43 {
            (&format_b, 250.0)
        } else {
            (&format_a, 200.0)
        };
        let path = d
            .join("gdins-microstrain-gcp/raw")
            .join(format!("SensorConnectData_{exp}.csv"));
        let rec = load(&path, opts);
        let dur = rec.samples.last().map(|s| s.t_s).unwrap_or(0.0);
        assert!((25.5..=107.0).contains(&dur), "exp {exp}: {dur} s");
        let r = median_rate(&rec);
        // exp 40 has timestamp jitter (median dt 5.98 ms)
        let tol = if exp == 40 { 40.0 } else { 2.0 };
        assert!((r - rate).abs() < tol, "exp {exp}: {r} Hz");
        assert!((rest_gravity(&rec) - 9.85).abs() < 0.3, "exp {exp}");
        assert!(rec.samples.iter().all(|s| s.fsr_heel.is_none()));
    }
}

#[test]
fn gaitmap_mocap_walk_and_stairs_load_with_flags() {
    let Some(d) = datasets() else { return };
    for foot in ["left_sensor", "right_sensor"] {
        let opts = ImportOptions {
            gyro_unit: GyroUnit::Dps,
            rate_hz: Some(204.8),
            columns: Some(
                format!(
                    "t=,ax={foot}/acc_x,ay={foot}/acc_y,az={foot}/acc_z,gx={foot}/gyr_x,gy={foot}/gyr_y,gz={foot}/gyr_z"
                )
                .parse()
                .expect("spec"),
            ),
            ..ImportOptions::default()
        };
        let rec = load(&d.join("gaitmap-mocap-2x20m/imu_sample.csv"), &opts);
        assert_eq!(rec.report.header_rows, 2);
        assert_eq!(rec.samples.len(), 7_928);
        assert!((rest_gravity(&rec) - 9.87).abs() < 0.2, "{foot}");
        // gyro peaks about 610 deg/s = 10.6 rad/s
        let peak = rec
            .samples
            .iter()
            .map(|s| s.gyro_rad_s.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        assert!((8.0..14.0).contains(&peak), "{foot}: {peak}");
    }
    for file in [
        "imu_sample_healthy_stair_up.csv",
        "imu_sample_healthy_stair_down.csv",
    ] {
        let opts = ImportOptions {
            gyro_unit: GyroUnit::Dps,
            columns: Some(
                "t=#0,ax=left_sensor/acc_x,ay=left_sensor/acc_y,az=left_sensor/acc_z,\
                 gx=left_sensor/gyr_x,gy=left_sensor/gyr_y,gz=left_sensor/gyr_z"
                    .parse()
                    .expect("spec"),
            ),
            ..ImportOptions::default()
        };
        let rec = load(&d.join("gaitmap-mocap-2x20m").join(file), &opts);
        assert!((median_rate(&rec) - 204.8).abs() < 0.5, "{file}");
    }
}

/// Each import preset reads its dataset exactly as the spelled-out flags do.
#[test]
fn presets_equal_the_flags() {
    use plasys_core::recording::Preset;
    let Some(d) = datasets() else { return };
    let cases: [(&str, Preset, &str, ImportOptions); 4] = [
        (
            "xio-ngimu-loop-walks/short_walk.csv",
            Preset::Ngimu,
            "t=Time (s),ax=Accelerometer X (g),ay=Accelerometer Y (g),az=Accelerometer Z (g),\
             gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s)",
            ImportOptions {
                accel_unit: AccelUnit::G,
                gyro_unit: GyroUnit::Dps,
                ..ImportOptions::default()
            },
        ),
        (
            "gdins-microstrain-gcp/raw/SensorConnectData_34.csv",
            Preset::SensorconnectScaled,
            "t=Time,ax=scaledAccelX,ay=scaledAccelY,az=scaledAccelZ,gx=scaledGyroX,gy=scaledGyroY,gz=scaledGyroZ",
            ImportOptions {
                accel_unit: AccelUnit::G,
                ..ImportOptions::default()
            },
        ),
        (
            "gdins-microstrain-gcp/raw/SensorConnectData_45.csv",
            Preset::SensorconnectEstimated,
            "t=Time,ax=estCompensatedAccelX,ay=estCompensatedAccelY,az=estCompensatedAccelZ,\
             gx=estAngularRateX,gy=estAngularRateY,gz=estAngularRateZ",
            ImportOptions::default(),
        ),
        (
            "gaitmap-mocap-2x20m/imu_sample.csv",
            Preset::GaitmapRight,
            "t=,ax=right_sensor/acc_x,ay=right_sensor/acc_y,az=right_sensor/acc_z,\
             gx=right_sensor/gyr_x,gy=right_sensor/gyr_y,gz=right_sensor/gyr_z",
            ImportOptions {
                gyro_unit: GyroUnit::Dps,
                rate_hz: Some(204.8),
                ..ImportOptions::default()
            },
        ),
    ];
    for (file, preset, columns, base) in cases {
        let path = d.join(file);
        let flags = ImportOptions {
            columns: Some(columns.parse().expect("spec")),
            ..base
        };
        let a = load(&path, &preset.options());
        let b = load(&path, &flags);
        assert_eq!(a.samples.len(), b.samples.len(), "{file}");
        assert!(a.samples == b.samples, "{file}: preset and flags differ");
    }
}
