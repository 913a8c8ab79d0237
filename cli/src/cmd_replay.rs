//! `plasys replay`: navigate a recording file and print the result.

use std::path::PathBuf;

use anyhow::Context;

use plasys_core::nav::{Method, NavConfig, Navigator, StanceKind};
use serde_json::json;

use crate::import_args::{check_recording, fixed, open_stream, ImportArgs};
use crate::learn_args::{fused_json, load_gps, ProfileArgs};
use plasys_core::learn::{fuse_trip, FusionConfig, FusionResult, Priors};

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
    /// Delay the accelerometer by this much before navigating, ms (`filter.accel_delay_s`):
    /// the gyroscope's low-pass lag behind the accelerometer on modules whose parts filter
    /// differently. Default: from a frame log's device info, the PLASYS module's gyroscope
    /// restored to 25 Hz and the 4.5 ms left (13.5 ms without the restoration,
    /// `filter.gyro_restore_hz` 0); else the configuration's (0: CSV recordings of unknown
    /// sensors). Given, it replaces that alignment: nothing is restored.
    #[arg(long)]
    pub accel_delay_ms: Option<f64>,
    /// Navigation configuration: a JSON `NavConfig` (fields left out keep their defaults; the
    /// flags above override method, stance, height, HDR and a non-zero accelerometer delay),
    /// e.g. `{"filter": {"zupt_gyro_bias": "horizontal"}}`.
    #[arg(long, value_name = "FILE")]
    pub nav_config: Option<PathBuf>,
    /// GPS fixes of the walk (`t_s,lat_deg,lon_deg,alt_m,h_acc_m[,speed_mps,bearing_deg]`, on
    /// the recording's clock): fuse them with the track (`fused` in the JSON).
    #[arg(long)]
    pub gps: Option<PathBuf>,
    /// With `--gps`: the smoother over the whole trip instead of the live filter.
    #[arg(long, requires = "gps")]
    pub smooth: bool,
    /// The stored profile to apply (with `--db`/`--user`; without, none): the fusion's prior
    /// with `--gps`; without GPS, the track corrected by it (`profile_track` in the JSON).
    #[command(flatten)]
    pub profile: ProfileArgs,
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
    let base = match &args.nav_config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading the configuration {}", p.display()))?;
            serde_json::from_str::<NavConfig>(&text)
                .with_context(|| format!("parsing the configuration {}", p.display()))?
        }
        None => NavConfig::default(),
    };
    let mut cfg = NavConfig {
        method: args.method,
        stance: args.stance,
        height_m: args.height_m,
        ..base
    };
    cfg.filter.hdr |= args.hdr;
    match args.accel_delay_ms {
        Some(ms) => cfg.filter.accel_delay_s = 1e-3 * ms,
        None => {
            if let Some(log) = &checked.end.log {
                cfg = cfg.aligned_to(&log.device_info);
            }
        }
    }
    // Pass 2 (streaming): navigate.
    let mut stream = open_stream(&args.file, &args.import)?;
    let mut nav = Navigator::new(cfg.clone())?;
    let mut events = Vec::with_capacity(64);
    let mut samples = 0usize;
    let mut span_s: Option<(f64, f64)> = None;
    while let Some(sample) = stream.next_sample()? {
        samples += 1;
        span_s = Some(span_s.map_or((sample.t_s, sample.t_s), |(a, _)| (a, sample.t_s)));
        nav.push(&sample, &mut events)?;
        events.clear();
    }
    let s = nav.finish()?;
    let priors = if args.profile.given() {
        // A frame log names its module: its profile, unless --module says otherwise.
        let p = args
            .profile
            .open_for(false, crate::import_args::recording_module(&checked))?
            .profile();
        if p.is_empty() {
            Priors::default()
        } else {
            p.priors()
        }
    } else {
        Priors::default()
    };
    let from_profile = priors.from_profile;
    let fused = match &args.gps {
        Some(path) => {
            let (t0, t1) = span_s.unwrap_or((0.0, 0.0));
            let fixes = load_gps(path, t0, t1)?;
            Some(fuse_trip(
                &FusionConfig::default(),
                priors.clone(),
                &s.track,
                &fixes,
                args.smooth,
            )?)
        }
        None => None,
    };
    // No GPS but a learned profile: the track corrected by it (distance scale per cadence band,
    // turn gain, heading drift), in the navigator's frame, with the learned sigmas in its
    // covariance.
    let profile_track = match (&fused, from_profile) {
        (None, true) => Some(fuse_trip(
            &FusionConfig::default(),
            priors,
            &s.track,
            &[],
            false,
        )?),
        _ => None,
    };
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
            "activity": s.activity,
            "stairs_height_m": s.stairs_height_m,
            "floor": s.floor,
            "track": s.track,
        });
        let mut v = v;
        if let (Some(f), Some(obj)) = (&fused, v.as_object_mut()) {
            obj.insert("fused".into(), fused_json(f));
        }
        if let (Some(r), Some(obj)) = (&profile_track, v.as_object_mut()) {
            obj.insert("profile_track".into(), profile_track_json(r));
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let f = s.final_position_m;
    println!("file            {}", args.file.display());
    println!("method          {} (stance {})", s.method, cfg.stance);
    println!("duration        {} s", fixed(s.duration_s, 2));
    println!("distance        {} m", fixed(s.distance_m, 2));
    println!("strides         {} ({} steps)", s.strides, s.steps);
    if !s.track.is_empty() {
        println!("activity        {}", activity_line(&s.activity));
        println!(
            "floors          {:+} ({:+.2} m on stairs)",
            s.floor, s.stairs_height_m
        );
    }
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
    if let Some((r, last)) = profile_track
        .as_ref()
        .and_then(|r| r.points.last().map(|p| (r, p)))
    {
        println!(
            "with profile    final [{}, {}] m, closure {} m (+- {:.1} m), distance {} m (scale {:+.2} %, turn gain {:+.4})",
            fixed(last.position_m[0], 2),
            fixed(last.position_m[1], 2),
            fixed(last.position_m[0].hypot(last.position_m[1]), 2),
            last.sigma_m,
            fixed(r.distance_m, 2),
            100.0 * r.estimate.scale.value,
            r.estimate.turn_gain.value
        );
    }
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

/// The replay JSON's `profile_track`: a trip without GPS corrected by the learned profile.
fn profile_track_json(r: &FusionResult) -> serde_json::Value {
    let pts: Vec<serde_json::Value> = r
        .points
        .iter()
        .map(|p| json!([p.t_s, p.position_m[0], p.position_m[1], p.sigma_m]))
        .collect();
    let last = r.points.last();
    json!({
        "profile_applied": r.profile_applied,
        "final_position_m": last.map(|p| p.position_m),
        "final_sigma_m": last.map(|p| p.sigma_m),
        "distance_m": r.distance_m,
        "strides_enu_m": pts,
        "estimate": r.estimate,
    })
}
