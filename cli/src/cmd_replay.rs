//! `plasys replay`: navigate a recording file and print the result.

use std::path::PathBuf;

use plasys_core::nav::{Method, NavConfig, Navigator, StanceKind};
use serde_json::json;

use crate::import_args::{check_recording, fixed, ImportArgs, SampleStream};

/// Arguments of `plasys replay`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording (CSV read with the import flags).
    pub file: PathBuf,
    #[command(flatten)]
    pub import: ImportArgs,
    /// Navigation method (ekf, ekf-smoothed, ins-zupt, ..., steps-zhao, ...).
    #[arg(long, default_value = "ekf")]
    pub method: Method,
    /// Stance detector: accel, fsr, shoe or adaptive.
    #[arg(long, default_value = "adaptive")]
    pub stance: StanceKind,
    /// User height, m (step-length methods).
    #[arg(long, default_value_t = 1.75)]
    pub height_m: f64,
    /// Heuristic drift reduction (straight-corridor heading pull), see docs/navigation.md.
    #[arg(long)]
    pub hdr: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Navigate even when the units look wrong (rate outside 25-2000 Hz, gravity at rest far
    /// from 9.81 m/s^2, a gyroscope that only makes sense in another unit): warn instead of
    /// refusing.
    #[arg(long)]
    pub force: bool,
}

/// Runs `plasys replay`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Pass 1 (streaming): the unit checks, before any distance is printed.
    let checked = check_recording(&args.file, &args.import)?;
    if !checked.problems.is_empty() {
        let list: Vec<String> = checked
            .problems
            .iter()
            .map(|(p, advice)| format!("{p}; {advice}"))
            .collect();
        if !args.force {
            anyhow::bail!(
                "{}: the units look wrong, so no distance is computed:\n  {}\n(give --force to navigate anyway)",
                args.file.display(),
                list.join("\n  ")
            );
        }
        for l in &list {
            tracing::warn!("{}: {l} (navigating anyway: --force)", args.file.display());
        }
    }
    let import = &checked.end.report;
    let mut cfg = NavConfig {
        method: args.method,
        stance: args.stance,
        height_m: args.height_m,
        ..NavConfig::default()
    };
    cfg.filter.hdr = args.hdr;
    // Pass 2 (streaming): navigate.
    let mut stream = SampleStream::open(&args.file, &args.import)?;
    let mut nav = Navigator::new(cfg.clone())?;
    let mut events = Vec::with_capacity(64);
    let mut samples = 0usize;
    while let Some(sample) = stream.next_sample()? {
        samples += 1;
        nav.push(&sample, &mut events)?;
        events.clear();
    }
    let s = nav.finish()?;
    let strides_enu: Vec<[f64; 4]> = s
        .track
        .iter()
        .map(|r| [r.t_s, r.position_m[0], r.position_m[1], r.position_m[2]])
        .collect();
    if args.json {
        let v = json!({
            "file": args.file.display().to_string(),
            "method": s.method.name(),
            "stance": cfg.stance.name(),
            "hdr": cfg.filter.hdr,
            "samples": samples,
            "distance_m": s.distance_m,
            "strides": s.strides,
            "steps": s.steps,
            "duration_s": s.duration_s,
            "final_position_m": s.final_position_m,
            "gap_s": s.gap_s,
            "skipped_samples": s.skipped_samples,
            "import_dropped_timestamps": import.dropped_timestamps,
            "import_dropped_non_finite": import.dropped_non_finite,
            "import_dropped_impossible": import.dropped_impossible,
            "unit_problems": checked.problems.iter().map(|(p, a)| format!("{p}; {a}")).collect::<Vec<_>>(),
            "strides_enu_m": strides_enu,
            "track": s.track,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let f = s.final_position_m;
    println!("file            {}", args.file.display());
    println!("method          {} (stance {})", s.method, cfg.stance);
    println!("duration        {} s", fixed(s.duration_s, 2));
    println!("distance        {} m", fixed(s.distance_m, 2));
    println!("strides         {} ({} steps)", s.strides, s.steps);
    println!(
        "final position  [{}, {}, {}] m (E, N, U; first stride along +E)",
        fixed(f[0], 2),
        fixed(f[1], 2),
        fixed(f[2], 2)
    );
    println!(
        "closure         {} m horizontal from the start",
        fixed(f[0].hypot(f[1]), 2)
    );
    if s.gap_s > 0.0 || s.skipped_samples > 0 {
        println!(
            "gaps            {} s not integrated, {} samples skipped",
            fixed(s.gap_s, 2),
            s.skipped_samples
        );
    }
    let dropped = import.dropped_timestamps + import.dropped_non_finite + import.dropped_impossible;
    if dropped > 0 {
        println!(
            "import          {} rows dropped ({} repeated/backward timestamps, {} NaN/inf, {} physically impossible)",
            dropped, import.dropped_timestamps, import.dropped_non_finite, import.dropped_impossible
        );
    }
    Ok(())
}
