//! `plasys demo`: the main job on its embedded default. A simulated shoe module walks a route,
//! its frames go over the simulated BLE link (a few percent of notifications lost and one
//! short disconnect) through the decoder into navigation, the trip is stored in the local
//! SQLite database, and a plot of the path is written beside it.

use std::path::PathBuf;

use anyhow::Context;
use plasys_core::link::simulated::{Faults, Outage};
use plasys_core::sim::{self, Gait, Scenario, WalkSpec};
use plasys_mobile::simulated::{run_simulated_trip, SimulatedTripOptions};
use plasys_storage::{plot, Database};

use crate::cmd_trips::default_db_path_for_writing;

/// Arguments of `plasys demo` (every one has a default: `plasys demo` alone is the demo).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Trip database (default: the platform's data directory, as `plasys trips`).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Where to write the plot of the path (.svg or .png; default: beside the database).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// straight, loop, turns, stairs or outdoor.
    #[arg(long, default_value = "loop")]
    pub scenario: Scenario,
    /// Walked distance, m.
    #[arg(long, default_value_t = 60.0)]
    pub distance_m: f64,
    /// slow, normal, fast or run.
    #[arg(long, default_value = "normal")]
    pub gait: Gait,
    /// Seed of the walk and of the link faults.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Module seconds per real second (the walk is replayed this much faster than real time).
    #[arg(long, default_value_t = 50.0)]
    pub pace: f64,
    /// Notifications lost on the link, %.
    #[arg(long, default_value_t = 2.0)]
    pub loss_pct: f64,
    /// The link drops at this module time, s (the default falls on the first straight leg;
    /// a disconnect during a turn loses the heading change of that turn, nothing measures it).
    #[arg(long, default_value_t = 12.0)]
    pub disconnect_at_s: f64,
    /// For this long, s (0: no disconnect).
    #[arg(long, default_value_t = 1.0)]
    pub disconnect_s: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `plasys demo`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db_path = match args.db {
        Some(p) => p,
        None => default_db_path_for_writing()?,
    };
    if let Some(dir) = db_path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Missing folders are created private (0700): the database is location history.
        plasys_storage::files::create_private_dir_all(dir)
            .with_context(|| format!("cannot create the folder of {}", db_path.display()))?;
    }
    let mut opts = SimulatedTripOptions::new(args.distance_m, args.seed);
    opts.scenario = args.scenario;
    opts.gait = args.gait;
    opts.pace = args.pace;
    opts.faults = Faults {
        loss_pct: args.loss_pct,
        outages: if args.disconnect_s > 0.0 {
            vec![Outage {
                at_s: args.disconnect_at_s,
                for_s: args.disconnect_s,
            }]
        } else {
            Vec::new()
        },
        seed: args.seed,
        ..Faults::default()
    };
    // The same walk the simulated module sends (the simulator is deterministic): its truth.
    let truth = sim::simulate(&WalkSpec::new(
        args.scenario,
        args.distance_m,
        args.gait,
        args.seed,
    ))?
    .truth;
    if !args.json {
        eprintln!(
            "simulating a {} m {} walk ({} gait) on the simulated shoe module at {}x pace, {}% notifications lost{} ...",
            args.distance_m,
            args.scenario,
            args.gait,
            args.pace,
            args.loss_pct,
            if opts.faults.outages.is_empty() {
                String::new()
            } else {
                format!(", a {} s disconnect at {} s", args.disconnect_s, args.disconnect_at_s)
            }
        );
    }
    let result = run_simulated_trip(&db_path, &opts)
        .with_context(|| format!("recording the simulated trip into {}", db_path.display()))?;

    let plot_path = args
        .plot
        .unwrap_or_else(|| db_path.with_file_name(format!("trip-{}.svg", result.trip_id)));
    let mut db =
        Database::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    let track = db
        .latest_track(result.trip_id)?
        .context("the stored trip has no track")?;
    plot::plot_to_file(&track, &plot_path)
        .with_context(|| format!("writing the plot {}", plot_path.display()))?;

    let s = &result.summary;
    let dist_err_pct = 100.0 * (s.distance_m - truth.distance_m) / truth.distance_m;
    let [e, n, u] = s.final_position_m;
    let [te, tn, tu] = truth.displacement_m;
    let end_err_m = ((e - te).powi(2) + (n - tn).powi(2)).sqrt();
    if args.json {
        let v = serde_json::json!({
            "trip_id": result.trip_id,
            "db": db_path.display().to_string(),
            "plot": plot_path.display().to_string(),
            "method": s.method,
            "distance_m": s.distance_m,
            "true_distance_m": truth.distance_m,
            "distance_error_pct": dist_err_pct,
            "strides": s.strides,
            "true_strides": truth.strides,
            "steps": s.steps,
            "duration_s": s.duration_s,
            "gap_s": s.gap_s,
            "final_position_m": s.final_position_m,
            "true_final_position_m": truth.displacement_m,
            "link": result.link,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "trip #{} stored ({} with {})",
        result.trip_id, args.scenario, s.method
    );
    println!(
        "  distance      {:.2} m (true {:.2} m, error {:+.2}%)",
        s.distance_m, truth.distance_m, dist_err_pct
    );
    println!(
        "  strides       {} (true {}), {} body steps",
        s.strides, truth.strides, s.steps
    );
    println!("  duration      {:.1} s", s.duration_s);
    println!(
        "  end position  [{e:.2}, {n:.2}, {u:.2}] m from the start (true [{te:.2}, {tn:.2}, {tu:.2}]; {end_err_m:.2} m apart)"
    );
    let l = &result.link;
    println!(
        "  link          {} notifications, {} frames, {} samples lost in {} gaps, {} corrupt, {} disconnects ({:.1} s down)",
        l.notifications, l.frames, l.lost_samples, l.gaps, l.corrupt_frames, l.disconnects, l.downtime_s
    );
    println!(
        "  not navigated {:.2} s of gaps (no distance invented across them)",
        s.gap_s
    );
    println!("database   {}", db_path.display());
    println!("plot       {}", plot_path.display());
    println!(
        "next       plasys trips --db {} show {}",
        db_path.display(),
        result.trip_id
    );
    Ok(())
}
