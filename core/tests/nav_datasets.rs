//! The EKF on real recordings (skipped with a message when ../shared/datasets is absent).

use std::path::PathBuf;

use plasys_core::nav::{navigate, NavConfig};
use plasys_core::recording::{import_csv, AccelUnit, GyroUnit, ImportOptions};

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
    let o = ImportOptions {
        accel_unit: AccelUnit::G,
        columns: Some(
            "t=Time,ax=scaledAccelX,ay=scaledAccelY,az=scaledAccelZ,gx=scaledGyroX,gy=scaledGyroY,gz=scaledGyroZ"
                .parse()
                .expect("columns"),
        ),
        ..ImportOptions::default()
    };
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
    let o = ImportOptions {
        accel_unit: AccelUnit::G,
        gyro_unit: GyroUnit::Dps,
        columns: Some(
            "t=Time (s),ax=Accelerometer X (g),ay=Accelerometer Y (g),az=Accelerometer Z (g),gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s)"
                .parse()
                .expect("columns"),
        ),
        ..ImportOptions::default()
    };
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
    let distance_m = |preset: plasys_core::recording::Preset, cfg: &NavConfig| {
        navigate(cfg, &load(&path, &preset.options()))
            .expect("navigates")
            .distance_m
    };
    let mut whole_stance = NavConfig::default();
    whole_stance.stance_params.stand_after_s = f64::MAX;
    for (preset, truth_m) in [
        (plasys_core::recording::Preset::GaitmapLeft, 40.83),
        (plasys_core::recording::Preset::GaitmapRight, 40.85),
    ] {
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
