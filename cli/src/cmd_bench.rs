//! `plasys bench`: navigation throughput, replayed in memory.

use std::path::PathBuf;
use std::time::Instant;

use plasys_core::nav::{Method, NavConfig, Navigator};
use plasys_core::ImuSample;
use serde_json::json;

/// Arguments of `plasys bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Navigation method to measure.
    #[arg(long, default_value = "ekf")]
    pub method: Method,
    /// Minimum number of samples to push (the recording is repeated), in millions.
    #[arg(long, default_value_t = 5.0)]
    pub msamples: f64,
    /// The datasets folder (the x-io long walk is the workload; a synthetic walk otherwise).
    #[arg(long)]
    pub datasets: Option<PathBuf>,
}

/// A synthetic gait-like workload when no recording is available: 1 s cycles of rest and swing.
fn synthetic(n: usize, rate_hz: f64) -> Vec<ImuSample> {
    (0..n)
        .map(|i| {
            let t = i as f64 / rate_hz;
            let ph = t.fract();
            let swing = ph > 0.5;
            let w = if swing {
                5.0 * (std::f64::consts::TAU * ph).sin()
            } else {
                0.0
            };
            let a = if swing {
                3.0 * (std::f64::consts::TAU * 2.0 * ph).sin()
            } else {
                0.0
            };
            ImuSample::new(t, [a, 0.0, 9.81 + a], [0.0, w, 0.0])
        })
        .collect()
}

/// Runs `plasys bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = crate::cmd_eval::datasets_dir(args.datasets.clone());
    let p = dir.join("xio-ngimu-loop-walks/long_walk.csv");
    let (name, base) = if p.exists() {
        let f = std::fs::File::open(&p)?;
        let rec = plasys_core::recording::import_csv(
            std::io::BufReader::new(f),
            &p.display().to_string(),
            &plasys_core::recording::Preset::Ngimu.options(),
        )?;
        ("xio long_walk (400 Hz)", rec.samples)
    } else {
        ("synthetic 400 Hz", synthetic(28_000, 400.0))
    };
    anyhow::ensure!(!base.is_empty(), "empty workload");
    let span = base.last().map_or(0.0, |s| s.t_s) + 1.0 / 400.0;
    let cfg = NavConfig {
        method: args.method,
        ..NavConfig::default()
    };
    let target = (args.msamples * 1e6) as usize;
    let reps = target.div_ceil(base.len()).max(1);
    // Samples are prepared before the clock starts: only navigation is timed.
    let mut all = Vec::with_capacity(reps * base.len());
    for r in 0..reps {
        for s in &base {
            let mut s = *s;
            s.t_s += r as f64 * span;
            all.push(s);
        }
    }
    let mut nav = Navigator::new(cfg)?;
    let mut events = Vec::with_capacity(64);
    let t0 = Instant::now();
    for s in &all {
        nav.push(s, &mut events)?;
        events.clear();
    }
    let summary = nav.finish()?;
    let secs = t0.elapsed().as_secs_f64();
    let rate = all.len() as f64 / secs;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "method": args.method.name(),
                "workload": name,
                "samples": all.len(),
                "seconds": secs,
                "samples_per_s": rate,
                "distance_m": summary.distance_m,
            }))?
        );
    } else {
        println!(
            "{}: {} samples of {name} in {:.3} s = {:.0} samples/s ({:.1}x real time at 400 Hz)",
            args.method,
            all.len(),
            secs,
            rate,
            rate / 400.0
        );
    }
    Ok(())
}
