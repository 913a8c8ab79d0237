//! The simulated foot moves like a real one: per-stride signal statistics of a normal-gait
//! walk are compared with a real foot-mounted recording (gaitmap's 2x20 m walk, 204.8 Hz, foot
//! frame). Skips with a message when the shared datasets are absent.

use std::path::PathBuf;

use plasys_core::sim::{simulate, Gait, Scenario, WalkSpec};
use plasys_core::ImuSample;

fn datasets() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ))
}

/// Median over strides of: peak |gyro| (dps), peak toe-down pitch rate (dps), peak toe-up
/// pitch rate (dps, negative), fraction of the stride below 20 dps, stride time (s).
#[derive(Debug)]
struct StrideStats {
    peak_gyro_dps: f64,
    toe_down_dps: f64,
    toe_up_dps: f64,
    still_fraction: f64,
    stride_s: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `strides`: `[start, end)` sample index ranges; gyro in dps, y = foot's left axis.
fn stats(gyro_dps: &[[f64; 3]], strides: &[(usize, usize)], rate_hz: f64) -> StrideStats {
    let mut cols: [Vec<f64>; 5] = Default::default();
    for &(a, b) in strides {
        let seg = &gyro_dps[a..b];
        let norm = |g: &[f64; 3]| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        cols[0].push(seg.iter().map(norm).fold(0.0, f64::max));
        cols[1].push(seg.iter().map(|g| g[1]).fold(f64::MIN, f64::max));
        cols[2].push(seg.iter().map(|g| g[1]).fold(f64::MAX, f64::min));
        cols[3].push(seg.iter().filter(|g| norm(g) < 20.0).count() as f64 / seg.len() as f64);
        cols[4].push((b - a) as f64 / rate_hz);
    }
    let [a, b, c, d, e] = cols.map(median);
    StrideStats {
        peak_gyro_dps: a,
        toe_down_dps: b,
        toe_up_dps: c,
        still_fraction: d,
        stride_s: e,
    }
}

fn real_stats() -> Option<StrideStats> {
    let dir = datasets().join("gaitmap-mocap-2x20m");
    if !dir.is_dir() {
        println!("SKIP: {} not found (shared datasets absent)", dir.display());
        return None;
    }
    const RATE_HZ: f64 = 204.8;
    let mut imu = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(dir.join("imu_sample.csv"))
        .expect("imu_sample.csv readable");
    // Two header rows; columns: index, then (left, right) pairs of acc_x, acc_y, acc_z,
    // gyr_x, gyr_y, gyr_z. Right foot: gyro at columns 8, 10, 12.
    let gyro: Vec<[f64; 3]> = imu
        .records()
        .skip(2)
        .map(|r| {
            let r = r.expect("csv row");
            let f = |i: usize| r[i].parse::<f64>().expect("number");
            [f(8), f(10), f(12)]
        })
        .collect();
    let mut events = csv::Reader::from_path(dir.join("stride_events_sample.csv"))
        .expect("stride_events_sample.csv readable");
    let headers = events.headers().expect("header").clone();
    let col = |name: &str| headers.iter().position(|h| h == name).expect("column");
    let (foot, start, end) = (col("foot"), col("start"), col("end"));
    let strides: Vec<(usize, usize)> = events
        .records()
        .map(|r| r.expect("csv row"))
        .filter(|r| &r[foot] == "right")
        .map(|r| {
            let i = |c: usize| r[c].parse::<f64>().expect("index") as usize;
            (i(start), i(end))
        })
        .collect();
    Some(stats(&gyro, &strides, RATE_HZ))
}

fn sim_stats() -> StrideStats {
    let mut spec = WalkSpec::new(Scenario::Straight, 30.0, Gait::Normal, 3);
    spec.rate_hz = 204.8;
    spec.mounting_rpy_deg = Some([0.0; 3]);
    spec.sensor_errors = false;
    spec.gps = false;
    let w = simulate(&spec).expect("valid spec");
    let gyro: Vec<[f64; 3]> = w
        .ideal
        .iter()
        .map(|s: &ImuSample| s.gyro_rad_s.map(f64::to_degrees))
        .collect();
    let index = |t: f64| w.ideal.partition_point(|s| s.t_s < t);
    // Strides from one foot-flat start to the next (the end still period excluded).
    let starts: Vec<usize> = w.truth.stance_s[1..].iter().map(|s| index(s[0])).collect();
    let strides: Vec<(usize, usize)> = starts.windows(2).map(|p| (p[0], p[1])).collect();
    stats(&gyro, &strides, spec.rate_hz)
}

#[test]
fn normal_gait_rotates_like_a_real_foot() {
    let Some(real) = real_stats() else { return };
    let sim = sim_stats();
    println!("real {real:?}\nsim  {sim:?}");
    let ratio = |s: f64, r: f64| s / r;
    assert!((0.75..1.35).contains(&ratio(sim.peak_gyro_dps, real.peak_gyro_dps)));
    assert!((0.75..1.35).contains(&ratio(sim.toe_down_dps, real.toe_down_dps)));
    assert!((0.75..1.35).contains(&ratio(sim.toe_up_dps, real.toe_up_dps)));
    assert!((sim.still_fraction - real.still_fraction).abs() < 0.10);
    assert!((0.85..1.15).contains(&ratio(sim.stride_s, real.stride_s)));
}
