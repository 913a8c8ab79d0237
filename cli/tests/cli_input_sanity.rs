//! Input sanity as a user meets it (issue 12, items 5-7 and 9): unit mistakes refused by
//! `replay` with the probably wrong flag named, impossible values dropped and counted, sane
//! number printing, clear messages for text in the time column and `--bearing nan`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn plasys(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plasys"))
        .args(args)
        .output()
        .expect("plasys runs")
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A simulated 10 m walk (PLASYS layout) and its rows, header first.
fn walk(dir: &Path) -> (PathBuf, Vec<Vec<String>>) {
    let out = dir.join("walk");
    let o = plasys(&[
        "simulate",
        "--distance-m",
        "10",
        "--seed",
        "3",
        "--out",
        path_str(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path = out.join("imu.csv");
    let text = std::fs::read_to_string(&path).expect("imu.csv");
    let rows = text
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (path, rows)
}

/// Writes `rows` with column `cols` multiplied by `factor`.
fn rescaled(dir: &Path, name: &str, rows: &[Vec<String>], cols: &[usize], factor: f64) -> PathBuf {
    let mut text = rows[0].join(",") + "\n";
    for r in &rows[1..] {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if cols.contains(&i) {
                    let v: f64 = c.parse().expect("number");
                    format!("{}", v * factor)
                } else {
                    c.clone()
                }
            })
            .collect();
        text.push_str(&(cells.join(",") + "\n"));
    }
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn replay_refuses_unit_mistakes_and_names_the_flag() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (good, rows) = walk(dir.path());
    let ok = plasys(&["replay", path_str(&good)]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    assert!(stdout(&ok).contains("distance"));

    let cases = [
        ("ms.csv", vec![0], 1e3, "use --time-unit ms"),
        ("us.csv", vec![0], 1e6, "use --time-unit us"),
        ("g.csv", vec![1, 2, 3], 1.0 / 9.80665, "use --accel-unit g"),
        (
            "dps.csv",
            vec![4, 5, 6],
            180.0 / std::f64::consts::PI,
            "use --gyro-unit dps",
        ),
    ];
    for (name, cols, factor, advice) in cases {
        let f = rescaled(dir.path(), name, &rows, &cols, factor);
        let o = plasys(&["replay", path_str(&f)]);
        assert!(!o.status.success(), "{name}: accepted: {}", stdout(&o));
        assert!(!stdout(&o).contains("distance"), "{name}: {}", stdout(&o));
        let err = stderr(&o);
        assert!(err.contains(advice), "{name}: {err}");
        assert!(err.contains("--force"), "{name}: {err}");
        // Forced: the warning, then navigation. (Navigating times 1000x too long or a
        // gyroscope 57x too large may itself fail, with the navigator's error; accelerations
        // in g navigate to a wrong distance, printed after the warning.)
        let o = plasys(&["replay", "--force", path_str(&f)]);
        assert!(stderr(&o).contains(advice), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("navigating anyway"),
            "{name}: {}",
            stderr(&o)
        );
        if name == "g.csv" {
            assert!(o.status.success(), "{name}: {}", stderr(&o));
            assert!(stdout(&o).contains("distance"), "{name}");
        }
    }
    // With the right flag the same file navigates.
    let ms = dir.path().join("ms.csv");
    let o = plasys(&["replay", path_str(&ms), "--time-unit", "ms"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn impossible_values_are_dropped_counted_and_printed_sanely() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, rows) = walk(dir.path());
    // Every sample at 1e308: nothing usable, and the error says why.
    let huge = rescaled(dir.path(), "huge.csv", &rows, &[1, 2, 3, 4, 5, 6], 1e308);
    let o = plasys(&["replay", path_str(&huge)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("physically impossible"), "{err}");
    assert!(!stdout(&o).contains("distance"));
    // A first timestamp of -1e308: that row is dropped; the duration is the walk's.
    let mut neg = rows.clone();
    neg[1][0] = "-1e308".to_owned();
    let p = dir.path().join("neg.csv");
    let text: String = neg.iter().map(|r| r.join(",") + "\n").collect();
    std::fs::write(&p, text).expect("write");
    let o = plasys(&["replay", path_str(&p)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let line = out
        .lines()
        .find(|l| l.starts_with("duration"))
        .expect("duration line");
    assert!(line.len() < 40, "{line}");
    assert!(out.contains("1 physically impossible"), "{out}");
    let o = plasys(&["inspect", path_str(&p), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["dropped_impossible"], 1);
    assert!(v["duration_s"].as_f64().expect("duration") < 100.0);
}

#[test]
fn text_in_the_time_column_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("clock.csv");
    let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
    for i in 0..50 {
        text.push_str(&format!(
            "10:00:{:05.2},0,0,9.8,0,0,0\n",
            f64::from(i) * 0.01
        ));
    }
    std::fs::write(&p, text).expect("write");
    let o = plasys(&["inspect", path_str(&p)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(!err.contains("no time column"), "{err}");
    assert!(err.contains("line 2, column 1 (t_s)"), "{err}");
    assert!(err.contains("--rate-hz"), "{err}");
}

#[test]
fn bearing_nan_is_refused() {
    for bad in ["nan", "inf", "-inf"] {
        let o = plasys(&["trips", "export", "1", "--format", "gpx", "--bearing", bad]);
        assert!(!o.status.success(), "--bearing {bad} accepted");
        assert!(stderr(&o).contains("not a bearing"), "{}", stderr(&o));
    }
}

#[test]
fn inspect_of_a_frame_log_with_a_damaged_record_resyncs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let _ = walk(dir.path());
    let log = dir.path().join("walk").join("frames.bin");
    let mut bytes = std::fs::read(&log).expect("frames.bin");
    let clean = plasys(&["inspect", path_str(&log), "--json"]);
    let clean: serde_json::Value = serde_json::from_slice(&clean.stdout).expect("json");
    // Flip the high byte of a length field in the middle: v1 logs lost everything after it.
    let header = 12 + usize::from(u16::from_le_bytes([bytes[10], bytes[11]])) + 4;
    let mut at = header;
    let mut k = 0;
    while k < 50 {
        let len = usize::from(u16::from_le_bytes([bytes[at + 10], bytes[at + 11]]));
        at += 12 + len + 4;
        k += 1;
    }
    bytes[at + 11] ^= 0x80;
    let bad = dir.path().join("bad.bin");
    std::fs::write(&bad, &bytes).expect("write");
    let o = plasys(&["inspect", path_str(&bad), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["frame_log"]["truncated"].is_null(), "{v}");
    assert_eq!(v["frame_log"]["log_reader"]["resyncs"], 1);
    let n = v["samples"].as_u64().expect("samples");
    let all = clean["samples"].as_u64().expect("samples");
    assert!(n + 10 >= all && n < all, "{n} of {all}");
}
