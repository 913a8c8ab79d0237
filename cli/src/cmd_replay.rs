//! `plasys replay`: navigate a recording file and print the result.

use std::path::PathBuf;

use plasys_core::nav::{navigate, Method, NavConfig, StanceKind};
use serde_json::json;

use crate::import_args::{load_recording, ImportArgs};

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
}

/// Runs `plasys replay`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let rec = load_recording(&args.file, &args.import)?.recording;
    let mut cfg = NavConfig {
        method: args.method,
        stance: args.stance,
        height_m: args.height_m,
        ..NavConfig::default()
    };
    cfg.filter.hdr = args.hdr;
    let s = navigate(&cfg, &rec.samples)?;
    let strides_enu: Vec<serde_json::Value> = s
        .track
        .iter()
        .map(|r| {
            json!({
                "t_s": r.t_s,
                "enu_m": r.position_m,
                "activity": r.activity.name(),
                "floor": r.floor,
            })
        })
        .collect();
    if args.json {
        let v = json!({
            "file": args.file.display().to_string(),
            "method": s.method.name(),
            "stance": cfg.stance.name(),
            "hdr": cfg.filter.hdr,
            "samples": rec.samples.len(),
            "distance_m": s.distance_m,
            "strides": s.strides,
            "steps": s.steps,
            "duration_s": s.duration_s,
            "final_position_m": s.final_position_m,
            "gap_s": s.gap_s,
            "skipped_samples": s.skipped_samples,
            "import_dropped_timestamps": rec.report.dropped_timestamps,
            "import_dropped_non_finite": rec.report.dropped_non_finite,
            "strides_enu_m": strides_enu,
            "activity": s.activity,
            "stairs_height_m": s.stairs_height_m,
            "floor": s.floor,
            "track": s.track,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let f = s.final_position_m;
    println!("file            {}", args.file.display());
    println!("method          {} (stance {})", s.method, cfg.stance);
    println!("duration        {:.2} s", s.duration_s);
    println!("distance        {:.2} m", s.distance_m);
    println!("strides         {} ({} steps)", s.strides, s.steps);
    if !s.track.is_empty() {
        println!("activity        {}", activity_line(&s.activity));
        println!(
            "floors          {:+} ({:+.2} m on stairs)",
            s.floor, s.stairs_height_m
        );
    }
    println!(
        "final position  [{:.2}, {:.2}, {:.2}] m (E, N, U; first stride along +E)",
        f[0], f[1], f[2]
    );
    println!(
        "closure         {:.2} m horizontal from the start",
        f[0].hypot(f[1])
    );
    if s.gap_s > 0.0 || s.skipped_samples > 0 {
        println!(
            "gaps            {:.2} s not integrated, {} samples skipped",
            s.gap_s, s.skipped_samples
        );
    }
    Ok(())
}

/// `walk 40, run 3, stairs-up 10` (activities with no stride left out).
pub fn activity_line(c: &plasys_core::nav::ActivityCounts) -> String {
    let parts: Vec<String> = plasys_core::nav::Activity::ALL
        .into_iter()
        .filter(|a| c.get(*a) > 0)
        .map(|a| format!("{a} {}", c.get(a)))
        .collect();
    if parts.is_empty() {
        "none".to_owned()
    } else {
        parts.join(", ")
    }
}
