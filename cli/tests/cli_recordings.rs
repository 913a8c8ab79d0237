//! The `plasys` binary as a user runs it: simulate, decode, inspect, and clear errors.

use std::path::Path;
use std::process::{Command, Output};

fn plasys(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plasys"))
        .args(args)
        .output()
        .expect("plasys runs")
}

fn ok(args: &[&str]) -> String {
    let out = plasys(args);
    assert!(
        out.status.success(),
        "plasys {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("stdout is JSON")
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

#[test]
fn simulate_writes_recording_frames_gps_and_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("walk");
    ok(&[
        "simulate",
        "--scenario",
        "straight",
        "--distance-m",
        "10",
        "--gait",
        "normal",
        "--seed",
        "7",
        "--out",
        path_str(&out),
    ]);
    for f in ["imu.csv", "gps.csv", "frames.bin", "truth.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("truth.json")).expect("truth"))
            .expect("json");
    let d = truth["distance_m"].as_f64().expect("distance_m");
    assert!((d - 10.0).abs() < 1.0, "{d}");
    assert!(truth["strides"].as_u64().expect("strides") > 3);
    assert_eq!(
        truth["steps"].as_u64().expect("steps"),
        2 * truth["strides"].as_u64().expect("strides")
    );
    assert_eq!(truth["displacement_m"].as_array().expect("e,n,u").len(), 3);
    let gps = std::fs::read_to_string(out.join("gps.csv")).expect("gps");
    // With the default receiver's Doppler speed and course (`--gps-doppler good`).
    assert!(gps.starts_with(
        "t_s,lat_deg,lon_deg,alt_m,h_acc_m,speed_mps,bearing_deg,speed_acc_mps,bearing_acc_deg\n"
    ));
    assert!(gps.lines().count() > 5);
}

#[test]
fn decoded_frames_equal_the_csv_and_inspect_agrees() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("walk");
    ok(&[
        "simulate",
        "--scenario",
        "turns",
        "--distance-m",
        "12",
        "--gait",
        "fast",
        "--seed",
        "3",
        "--out",
        path_str(&out),
    ]);
    let decoded = dir.path().join("decoded.csv");
    ok(&[
        "decode",
        path_str(&out.join("frames.bin")),
        "--out",
        path_str(&decoded),
    ]);
    let a = std::fs::read_to_string(out.join("imu.csv")).expect("imu");
    let b = std::fs::read_to_string(&decoded).expect("decoded");
    assert_eq!(a, b, "frames.bin decodes to exactly the samples of imu.csv");

    let from_csv = json(&["inspect", path_str(&out.join("imu.csv")), "--json"]);
    let from_log = json(&["inspect", path_str(&out.join("frames.bin")), "--json"]);
    for key in ["samples", "duration_s", "rate_hz", "dropped_timestamps"] {
        assert_eq!(from_csv[key], from_log[key], "{key}");
    }
    assert!((from_csv["rate_hz"].as_f64().expect("rate") - 100.0).abs() < 0.01);
    assert_eq!(from_log["frame_log"]["decoder"]["crc_errors"], 0);
    assert!(!from_csv["still_periods"]
        .as_array()
        .expect("still")
        .is_empty());
}

#[test]
fn a_truncated_frame_log_still_decodes_what_came_before() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("walk");
    ok(&[
        "simulate",
        "--distance-m",
        "5",
        "--seed",
        "2",
        "--out",
        path_str(&out),
    ]);
    let bytes = std::fs::read(out.join("frames.bin")).expect("frames");
    let cut = dir.path().join("cut.bin");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3 + 5]).expect("write");
    let r = json(&["inspect", path_str(&cut), "--json"]);
    assert!(r["frame_log"]["truncated"].is_string(), "{r}");
    assert!(r["samples"].as_u64().expect("samples") > 100);
}

#[test]
fn bad_rows_are_reported_with_file_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = dir.path().join("bad.csv");
    std::fs::write(
        &f,
        "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,oops,0\n",
    )
    .expect("write");
    let out = plasys(&["inspect", path_str(&f)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv"), "{err}");
    assert!(err.contains("line 3"), "{err}");
    assert!(err.contains("column 6 (gy)"), "{err}");
}

#[test]
fn foreign_units_and_repeated_timestamps_via_flags() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = dir.path().join("foreign.csv");
    let mut text = String::from(
        "Time (ms),AccX (g),AccY (g),AccZ (g),GyrX (deg/s),GyrY (deg/s),GyrZ (deg/s)\n",
    );
    for i in 0..300 {
        let t = if i == 10 { 9 * 5 } else { i * 5 };
        text.push_str(&format!("{t},0,0,1,0.5,0,0\n"));
    }
    std::fs::write(&f, text).expect("write");
    let r = json(&[
        "inspect", path_str(&f), "--accel-unit", "g", "--gyro-unit", "dps", "--time-unit", "ms",
        "--columns", "t=Time (ms),ax=AccX (g),ay=AccY (g),az=AccZ (g),gx=GyrX (deg/s),gy=GyrY (deg/s),gz=GyrZ (deg/s)",
        "--json",
    ]);
    assert_eq!(r["dropped_timestamps"], 1);
    assert_eq!(r["samples"], 299);
    assert!((r["rate_hz"].as_f64().expect("rate") - 200.0).abs() < 0.1);
    let g = r["accel_range_mps2"][2]["max"].as_f64().expect("az");
    assert!((g - 9.80665).abs() < 1e-6, "{g}");
}
