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
