//! `plasys replay`: navigate a recording file and print the result.

use std::path::PathBuf;

use plasys_core::nav::{navigate, Method, NavConfig, StanceKind};
use serde_json::json;

use crate::import_args::{load_recording, ImportArgs};
use crate::learn_args::{fused_json, load_gps, ProfileArgs};
use plasys_core::learn::{fuse_trip, FusionConfig, Priors};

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
    /// GPS fixes of the walk (`t_s,lat_deg,lon_deg,alt_m,h_acc_m[,speed_mps,bearing_deg]`, on
    /// the recording's clock): fuse them with the track (`fused` in the JSON).
    #[arg(long)]
    pub gps: Option<PathBuf>,
    /// With `--gps`: the smoother over the whole trip instead of the live filter.
    #[arg(long, requires = "gps")]
    pub smooth: bool,
    /// The stored profile to apply (with `--db`/`--user`; without, none).
    #[command(flatten)]
    pub profile: ProfileArgs,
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
    let priors = if args.profile.given() {
        let p = args.profile.open(false)?.profile();
        if p.is_empty() {
            Priors::default()
        } else {
            p.priors()
        }
    } else {
        Priors::default()
    };
    let fused = match &args.gps {
        Some(path) => {
            let (t0, t1) = (
                rec.samples.first().map_or(0.0, |x| x.t_s),
                rec.samples.last().map_or(0.0, |x| x.t_s),
            );
            let fixes = load_gps(path, t0, t1)?;
            Some(fuse_trip(
                &FusionConfig::default(),
                priors,
                &s.track,
                &fixes,
                args.smooth,
            )?)
        }
        None => None,
    };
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
            "track": s.track,
        });
        let mut v = v;
        if let (Some(f), Some(obj)) = (&fused, v.as_object_mut()) {
            obj.insert("fused".into(), fused_json(f));
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let f = s.final_position_m;
    println!("file            {}", args.file.display());
    println!("method          {} (stance {})", s.method, cfg.stance);
    println!("duration        {:.2} s", s.duration_s);
    println!("distance        {:.2} m", s.distance_m);
    println!("strides         {} ({} steps)", s.strides, s.steps);
    println!(
        "final position  [{:.2}, {:.2}, {:.2}] m (E, N, U; first stride along +E)",
        f[0], f[1], f[2]
    );
    println!(
        "closure         {:.2} m horizontal from the start",
        f[0].hypot(f[1])
    );
    if let Some(r) = &fused {
        let c = &r.counts;
        println!(
            "GPS fusion      {} fixes used, {} rejected ({} speed, {} innovation, {} accuracy, {} invalid, {} out of order, {} alignment outliers), {} re-anchorings{}",
            c.accepted, c.rejected(), c.speed, c.innovation, c.poor_accuracy, c.invalid,
            c.out_of_order, c.alignment_outlier, c.reanchors,
            if r.profile_applied { ", profile applied" } else { "" }
        );
        match r
            .points
            .iter()
            .rev()
            .find_map(|p| p.geo.map(|g| (g, p.sigma_m)))
        {
            Some((g, sig)) => println!(
                "fused end       {:.7}, {:.7} (+- {:.1} m); scale {:+.2} %, drift {:+.1} deg/h",
                g.lat_deg,
                g.lon_deg,
                sig,
                100.0 * r.estimate.scale.value,
                r.estimate.drift_rad_s.value.to_degrees() * 3600.0
            ),
            None => println!(
                "fused           not anchored (not enough good GPS over a long enough track)"
            ),
        }
    }
    if s.gap_s > 0.0 || s.skipped_samples > 0 {
        println!(
            "gaps            {:.2} s not integrated, {} samples skipped",
            s.gap_s, s.skipped_samples
        );
    }
    Ok(())
}
