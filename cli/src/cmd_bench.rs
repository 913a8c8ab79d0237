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
    let (fusion_s, fixes) = bench_fusion(&summary.track)?;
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
                "fusion_seconds": fusion_s,
                "fusion_fixes": fixes,
                "fusion_pct_of_navigation": 100.0 * fusion_s / secs,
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
        println!(
            "GPS fusion over the same trip ({} strides, {fixes} fixes at 1 Hz): {:.4} s = {:.2} % of the navigation time",
            summary.track.len(),
            fusion_s,
            100.0 * fusion_s / secs
        );
    }
    Ok(())
}

/// Times the live fusion over the navigated track with 1 Hz GPS fixes laid along it (the
/// track rotated by 0.3 rad, placed at 41 N 8 W): what `replay --gps` adds. Returns the
/// seconds and the number of fixes.
fn bench_fusion(track: &[plasys_core::nav::StrideRecord]) -> anyhow::Result<(f64, usize)> {
    use plasys_core::geo::{GeoPoint, LocalFrame};
    use plasys_core::learn::{Fusion, FusionConfig, Priors};
    let frame = LocalFrame::new(GeoPoint::new(41.0, -8.0, 100.0)?);
    let (s, c) = 0.3f64.sin_cos();
    let mut fixes = Vec::new();
    let mut next_t = track.first().map_or(0.0, |p| p.t_s);
    for p in track {
        while next_t <= p.t_s {
            let [x, y, _] = p.position_m;
            let g = frame.to_geo([c * x - s * y, s * x + c * y, 0.0]);
            fixes.push(plasys_core::GpsFix {
                t_s: next_t,
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                alt_m: g.alt_m,
                h_acc_m: 3.0,
                velocity: None,
            });
            next_t += 1.0;
        }
    }
    let t0 = Instant::now();
    let mut f = Fusion::new(FusionConfig::default(), Priors::default())?;
    let mut j = 0;
    // The fusion's order (`learn::TimeMerge`): each fix right after the first stride at or
    // after its time.
    for p in track {
        f.push_stride(p);
        while j < fixes.len() && fixes[j].t_s <= p.t_s {
            f.push_fix(&fixes[j]);
            j += 1;
        }
    }
    let anchored = f.is_anchored();
    let counts = f.counts();
    let r = f.finish();
    let secs = t0.elapsed().as_secs_f64();
    // Time the path a user's trip takes (anchored on GPS, fixes accepted), not the fallback.
    anyhow::ensure!(
        anchored && counts.accepted == counts.seen,
        "the bench's GPS fixes were not all used (anchored {anchored}, {counts:?})"
    );
    anyhow::ensure!(r.points.len() == track.len(), "fusion lost strides");
    Ok((secs, fixes.len()))
}
