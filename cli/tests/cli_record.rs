//! `plasys record` as a user runs it, on the facade's `Recorder`: a simulated walk with the
//! phone's GPS fixes fed from a file at the walk's pace, and bad GPS files refused by line.

use std::path::Path;
use std::process::{Command, Output, Stdio};

fn plasys(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plasys"))
        .env_remove("PLASYS_DB")
        .env_remove("PLASYS_LOG")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run plasys")
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

#[test]
fn record_feeds_a_gps_file_at_the_walks_pace_and_stores_every_fix_reached() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("trips.db");
    let gps = dir.path().join("fixes.csv");
    // Out of order on purpose; the last one is long after the walk ends (never reached).
    std::fs::write(
        &gps,
        "t_s,lat_deg,lon_deg,alt_m,h_acc_m\n\
         3.0,48.1,11.5,520,4\n1.0,48.1,11.5,520,4\n2.0,48.1,11.5,520,4\n4000,48.1,11.5,520,4\n",
    )
    .expect("write gps");
    let out = plasys(&[
        "record",
        "--simulate",
        "--distance-m",
        "12",
        "--pace",
        "20",
        "--gps",
        p(&gps),
        "--db",
        p(&db),
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "record failed: {err}");
    assert!(err.contains("the simulated walk is over"), "{err}");
    let result: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json result");
    let trip = result["trip_id"].as_i64().expect("trip id");
    let distance = result["summary"]["distance_m"].as_f64().expect("distance");
    assert!((8.0..16.0).contains(&distance), "{distance}");
    let d = plasys_storage::Database::open_read_only(&db).expect("open");
    let times: Vec<f64> = d
        .gps_fixes(trip)
        .expect("fixes")
        .iter()
        .map(|f| f.t_s)
        .collect();
    // The file's fixes (not the simulated walk's own) in time order; 4000 s never came.
    assert_eq!(times, vec![1.0, 2.0, 3.0]);
    assert_eq!(
        d.trip_row(trip).expect("trip").state,
        plasys_storage::TripState::Finished
    );
}

#[test]
fn a_bad_gps_file_is_refused_naming_the_record_before_anything_is_recorded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("trips.db");
    let gps = dir.path().join("fixes.csv");
    std::fs::write(
        &gps,
        "t_s,lat_deg,lon_deg,alt_m,h_acc_m\n1.0,48.1,11.5,520,4\n2.0,north,11.5,520,4\n",
    )
    .expect("write gps");
    let out = plasys(&["record", "--simulate", "--gps", p(&gps), "--db", p(&db)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("fixes.csv") && err.contains("record 2"),
        "{err}"
    );
    assert!(!db.exists(), "nothing recorded");
}
