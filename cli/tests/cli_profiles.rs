//! Profiles belong to the shoe module (issue 8): `plasys calibrate` stores a walk under the
//! module's device id (the simulated module's own for `--simulate`, `--module ID` when named),
//! the profile learned before profiles were kept per module ("default") is kept and is what a
//! module without its own profile starts from, and `plasys profile` shows a module's profile.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn plasys(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plasys"))
        .args(args)
        .output()
        .expect("plasys runs")
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON output")
}

fn db_arg(dir: &Path) -> String {
    dir.join("p.db").display().to_string()
}

/// `plasys simulate ARGS --out DIR/walk`; returns the walk's folder.
fn simulated_walk(dir: &Path, args: &[&str]) -> PathBuf {
    let walk = dir.join("walk");
    let out = walk.display().to_string();
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", &out]);
    let sim = plasys(&all);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    walk
}

#[test]
fn calibration_walks_teach_the_profile_of_their_module_and_the_default_profile_is_kept() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = db_arg(dir.path());
    // A profile under the old key, as the CLI stored them before.
    let v = json(&plasys(&[
        "calibrate",
        "--simulate",
        "--distance-m",
        "500",
        "--db",
        &db,
        "--module",
        "default",
        "--json",
    ]));
    assert_eq!(v["accepted"], true, "{v}");
    assert_eq!(v["module"], "default");
    // A walk on the simulated module (module seed 7) goes under its device id and starts from
    // the default profile (one walk behind it already).
    let v = json(&plasys(&[
        "calibrate",
        "--simulate",
        "--distance-m",
        "500",
        "--seed",
        "2",
        "--db",
        &db,
        "--json",
    ]));
    assert_eq!(v["accepted"], true, "{v}");
    let module = v["module"].as_str().expect("module").to_owned();
    assert_eq!(module.len(), 16, "{module}");
    assert!(module.chars().all(|c| c.is_ascii_hexdigit()));
    assert_eq!(v["profile_walks"], 2);
    let own = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", &module, "--json",
    ]));
    assert_eq!(own["module"], module.as_str());
    assert_eq!(own["source"], "module");
    assert_eq!(own["profile"]["walks"], 2);
    let old = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", "default", "--json",
    ]));
    assert_eq!(old["profile"]["walks"], 1, "the default profile is kept");
    // A module never calibrated starts from the default profile.
    let other = json(&plasys(&[
        "profile",
        "show",
        "--db",
        &db,
        "--module",
        "00112233AABBCCDD",
        "--json",
    ]));
    assert_eq!(other["module"], "00112233aabbccdd");
    assert_eq!(other["source"], "default");
    // Resetting one module's profile leaves the others.
    json(&plasys(&[
        "profile", "reset", "--db", &db, "--module", &module, "--json",
    ]));
    let own = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", &module, "--json",
    ]));
    assert_eq!(own["profile"]["walks"], 0);
    let old = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", "default", "--json",
    ]));
    assert_eq!(old["profile"]["walks"], 1);
    // A module id that is not one is refused with what was expected.
    let bad = plasys(&["profile", "show", "--db", &db, "--module", "shoe", "--json"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("16 hex digits"));
}

#[test]
fn a_recorded_frame_log_teaches_the_profile_of_the_module_that_recorded_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = db_arg(dir.path());
    let walk = simulated_walk(
        dir.path(),
        &[
            "--scenario",
            "outdoor",
            "--distance-m",
            "800",
            "--gps-outages",
            "false",
        ],
    );
    let frames = walk.join("frames.bin").display().to_string();
    let csv = walk.join("imu.csv").display().to_string();
    let gps = walk.join("gps.csv").display().to_string();
    // The module is the one in the frame log's header (as `plasys inspect` reads it).
    let inspected = json(&plasys(&["inspect", &frames, "--json"]));
    let device = inspected["frame_log"]["device_id"]
        .as_str()
        .expect("device id")
        .to_owned();
    assert_eq!(device.len(), 16, "{inspected}");
    let v = json(&plasys(&[
        "calibrate",
        &frames,
        "--gps",
        &gps,
        "--db",
        &db,
        "--json",
    ]));
    assert_eq!(v["accepted"], true, "{v}");
    assert_eq!(v["module"], device.as_str(), "{v}");
    let own = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", &device, "--json",
    ]));
    assert_eq!(own["source"], "module", "{own}");
    assert_eq!(own["profile"]["walks"], 1);
    // The known-distance walk of the same log goes to the same module.
    let v = json(&plasys(&[
        "calibrate",
        &frames,
        "--known-distance-m",
        "800",
        "--db",
        &db,
        "--json",
    ]));
    assert_eq!(v["module"], device.as_str(), "{v}");
    // A CSV names no module: its walk teaches the default profile, the module's is untouched.
    let v = json(&plasys(&[
        "calibrate",
        &csv,
        "--gps",
        &gps,
        "--db",
        &db,
        "--json",
    ]));
    assert_eq!(v["accepted"], true, "{v}");
    assert_eq!(v["module"], "default", "{v}");
    let own = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", &device, "--json",
    ]));
    assert_eq!(own["profile"]["walks"], 2, "{own}");
}

#[test]
fn a_trip_without_gps_is_corrected_by_the_stored_profile() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = db_arg(dir.path());
    let walk = simulated_walk(
        dir.path(),
        &[
            "--scenario",
            "straight",
            "--distance-m",
            "150",
            "--module-seed",
            "7",
        ],
    );
    let frames = walk.join("frames.bin").display().to_string();
    // Without a profile there is nothing to apply.
    let plain = json(&plasys(&["replay", &frames, "--json"]));
    assert!(plain.get("profile_track").is_none(), "{plain}");
    // The walker says the track was 4 % longer than the foot measured: the profile learns a
    // distance scale for the module.
    let ins_m = plain["distance_m"].as_f64().expect("distance");
    let told = format!("{:.2}", 1.04 * ins_m);
    let v = json(&plasys(&[
        "calibrate",
        &frames,
        "--known-distance-m",
        &told,
        "--db",
        &db,
        "--json",
    ]));
    let module = v["module"].as_str().expect("module").to_owned();
    let shown = json(&plasys(&[
        "profile", "show", "--db", &db, "--module", &module, "--json",
    ]));
    let scale = shown["profile"]["scale_by_band"]["normal"]["value"]
        .as_f64()
        .expect("normal band scale");
    assert!(scale > 0.01, "the profile learned {scale}: {shown}");
    // The same trip, no GPS, with the stored profile: corrected by it.
    let r = json(&plasys(&["replay", &frames, "--db", &db, "--json"]));
    let t = &r["profile_track"];
    assert_eq!(t["profile_applied"], true, "{r}");
    let corrected = t["distance_m"].as_f64().expect("corrected distance");
    assert!(
        (corrected / ins_m - (1.0 + scale)).abs() < 2e-3,
        "corrected {corrected} m vs foot {ins_m} m with scale {scale}"
    );
    let strides = t["strides_enu_m"].as_array().expect("strides");
    assert_eq!(strides.len(), r["track"].as_array().expect("track").len());
    assert!(t["final_sigma_m"].as_f64().expect("sigma") > 0.0);
    // With GPS the profile is the fusion's prior instead (`fused`), not a second track.
    let gps = walk.join("gps.csv").display().to_string();
    let r = json(&plasys(&[
        "replay", &frames, "--gps", &gps, "--db", &db, "--json",
    ]));
    assert_eq!(r["fused"]["profile_applied"], true, "{r}");
    assert!(r.get("profile_track").is_none());
}
