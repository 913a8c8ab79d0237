//! `plasys record`: record a live trip from a shoe module (or the simulated one) until Ctrl-C.

use std::path::PathBuf;

/// Arguments of `plasys record`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The module to record from (an id from `plasys scan`); it becomes the paired module.
    /// Without it (and without --simulate) the paired module is used, and only that one.
    #[arg(long, conflicts_with = "simulate")]
    device: Option<String>,
    /// Record from the simulated shoe module instead of a real one.
    #[arg(long)]
    simulate: bool,
    /// With --simulate: module seconds per real second (1 = real time, 10 = ten times faster).
    #[arg(long, default_value_t = 1.0, requires = "simulate")]
    pace: f64,
    /// GPS fixes to feed in as the phone would, CSV with a header
    /// `t_s,lat_deg,lon_deg,alt_m,h_acc_m` (t_s: s from the start of the trip). With
    /// --simulate and no file, the simulated walk's own GPS is used.
    #[arg(long)]
    gps: Option<PathBuf>,
    /// The trip database (default: the platform's data directory).
    #[arg(long, env = "PLASYS_DB")]
    db: Option<PathBuf>,
    /// With --simulate: length of the simulated walk, m.
    #[arg(long, default_value_t = 30.0, requires = "simulate")]
    distance_m: f64,
    /// With --simulate: seed of the walk and of the faults.
    #[arg(long, default_value_t = 1, requires = "simulate")]
    seed: u64,
    /// With --simulate: notifications lost, %.
    #[arg(long, default_value_t = 0.0, requires = "simulate")]
    loss_pct: f64,
    /// With --simulate: a disconnect, `AT:FOR` in module seconds (e.g. `8:1.5`); repeatable.
    #[arg(long, requires = "simulate", value_parser = parse_outage)]
    disconnect: Vec<(f64, f64)>,
    /// Scan time when looking for the paired module, s.
    #[arg(long, default_value_t = 5.0)]
    scan_timeout_s: f64,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_outage(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("expected AT:FOR in seconds, got {s:?}"))?;
    let at: f64 = a.trim().parse().map_err(|e| format!("AT {a:?}: {e}"))?;
    let dur: f64 = b.trim().parse().map_err(|e| format!("FOR {b:?}: {e}"))?;
    if !(at.is_finite() && dur.is_finite() && at >= 0.0 && dur > 0.0) {
        return Err(format!("AT must be >= 0 and FOR > 0, got {s:?}"));
    }
    Ok((at, dur))
}

#[cfg(feature = "ble")]
mod live {
    use super::Args;
    use anyhow::Context;
    use plasys_core::link::simulated::{Faults, Outage};
    use plasys_core::GpsFix;
    use plasys_mobile::{
        LinkState, LinkStatus, ModuleChoice, PlasysError, PositionUpdate, Recorder,
        SimulatedTripOptions, StepUpdate, TripListener, TripResult,
    };
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};

    /// Prints the link state as it changes and a progress line every 2 s, to stderr.
    struct Console {
        last_print: Mutex<Option<Instant>>,
        last_state: Mutex<Option<LinkState>>,
        steps: AtomicU32,
        lost_samples: AtomicU64,
    }

    impl TripListener for Console {
        fn on_position(&self, u: PositionUpdate) {
            let mut last = self
                .last_print
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if last.is_none_or(|t| t.elapsed() >= Duration::from_secs(2)) {
                *last = Some(Instant::now());
                eprintln!(
                    "t {:7.1} s   distance {:7.1} m   steps {:5}   +-{:.1} m   lost samples {}",
                    u.t_s,
                    u.distance_m,
                    self.steps.load(Ordering::Relaxed),
                    u.sigma_m[0].hypot(u.sigma_m[1]),
                    self.lost_samples.load(Ordering::Relaxed),
                );
            }
        }
        fn on_step(&self, s: StepUpdate) {
            self.steps.store(s.steps, Ordering::Relaxed);
        }
        fn on_link_status(&self, l: LinkStatus) {
            self.lost_samples.store(l.lost_samples, Ordering::Relaxed);
            let mut last = self
                .last_state
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if last.as_ref() == Some(&l.state) {
                return; // only the counters changed: shown in the progress line
            }
            *last = Some(l.state.clone());
            let state = match &l.state {
                LinkState::Connected { module_id, .. } => format!("connected to {module_id}"),
                LinkState::Reconnecting { attempt: 0, reason } => format!("down: {reason}"),
                LinkState::Reconnecting { attempt, reason } => {
                    format!("reconnecting (attempt {attempt}): {reason}")
                }
                LinkState::Lost { reason } => format!("LOST: {reason}"),
            };
            eprintln!(
                "link: {state}   lost samples {}   corrupt frames {}",
                l.lost_samples, l.corrupt_frames
            );
        }
    }

    fn read_gps(path: &Path) -> anyhow::Result<Vec<GpsFix>> {
        let mut r = csv::Reader::from_path(path)
            .with_context(|| format!("opening GPS file {}", path.display()))?;
        let mut out = Vec::new();
        for (i, rec) in r.deserialize::<GpsFix>().enumerate() {
            let fix = rec.with_context(|| format!("{}: record {}", path.display(), i + 1))?;
            out.push(fix);
        }
        Ok(out)
    }

    fn print_result(r: &TripResult, json: bool) -> anyhow::Result<()> {
        if json {
            println!("{}", serde_json::to_string_pretty(r)?);
            return Ok(());
        }
        let s = &r.summary;
        println!("trip {} finished ({})", r.trip_id, s.method);
        println!("  duration      {:.1} s", r.duration_s);
        println!("  distance      {:.2} m", s.distance_m);
        println!("  steps         {} ({} strides)", s.steps, s.strides);
        println!("  gap           {:.2} s without samples", s.gap_s);
        println!(
            "  link          {} notifications, {} disconnect(s), {:.2} s down, {} samples lost, {} corrupt frames",
            r.link.notifications,
            r.link.disconnects,
            r.link.downtime_s,
            r.link.lost_samples,
            r.link.corrupt_frames
        );
        println!(
            "  listener      {} positions, latency p50 {} us, p99 {} us",
            r.listener.positions_delivered, r.listener.latency_p50_us, r.listener.latency_p99_us
        );
        Ok(())
    }

    fn start(args: &Args, db: &Path, listener: Arc<Console>) -> anyhow::Result<Recorder> {
        if args.simulate {
            let mut opts = SimulatedTripOptions::new(args.distance_m, args.seed);
            opts.pace = args.pace;
            opts.feed_gps = args.gps.is_none();
            opts.faults = Faults {
                loss_pct: args.loss_pct,
                outages: args
                    .disconnect
                    .iter()
                    .map(|&(at_s, for_s)| Outage { at_s, for_s })
                    .collect(),
                seed: args.seed,
                ..Faults::default()
            };
            let r = Recorder::start_simulated(db, &opts, listener)?;
            eprintln!(
                "recording trip {} from the simulated module ({:.0} m walk, pace {}x) into {}; Ctrl-C to stop",
                r.trip_id(),
                args.distance_m,
                args.pace,
                db.display()
            );
            Ok(r)
        } else {
            let choice = match &args.device {
                Some(id) => ModuleChoice::Device(id.clone()),
                None => ModuleChoice::Paired {
                    scan_timeout_s: args.scan_timeout_s,
                },
            };
            let r = Recorder::start_device(db, choice, listener)?;
            eprintln!(
                "recording trip {} from {} into {}; Ctrl-C to stop",
                r.trip_id(),
                r.module().id,
                db.display()
            );
            Ok(r)
        }
    }

    pub(super) fn run(args: Args) -> anyhow::Result<()> {
        // Storage creates the database and any missing folders private (0600/0700).
        let db: PathBuf = match args.db.clone() {
            Some(p) => p,
            None => crate::cmd_trips::default_db_path_for_writing()?,
        };
        let gps = args.gps.as_deref().map(read_gps).transpose()?;
        let listener = Arc::new(Console {
            last_print: Mutex::new(None),
            last_state: Mutex::new(None),
            steps: AtomicU32::new(0),
            lost_samples: AtomicU64::new(0),
        });
        let recorder = Arc::new(start(&args, &db, listener)?);
        if let Some(fixes) = gps {
            recorder.feed_gps(fixes);
        }
        // The recorder runs on its own threads; this runtime only waits for Ctrl-C.
        let signals = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let result = signals.block_on(async {
            tokio::select! {
                r = tokio::signal::ctrl_c() => { r?; eprintln!("stopping..."); }
                () = recorder.walk_finished() => eprintln!("the simulated walk is over; finishing"),
                _ = recorder.storage_failed() => {}
            }
            let (tx, rx) = tokio::sync::oneshot::channel();
            let stopper = Arc::clone(&recorder);
            std::thread::Builder::new()
                .name("plasys-stop".to_owned())
                .spawn(move || {
                    let _ = tx.send(stopper.stop());
                })?;
            tokio::select! {
                r = rx => r.map_err(|_| anyhow::anyhow!("the stop thread ended without a result")),
                _ = tokio::signal::ctrl_c() => {
                    // A second Ctrl-C: do not wait for the finish.
                    recorder.abort();
                    Ok(Err(PlasysError::Aborted { trip_id: recorder.trip_id() }))
                }
            }
        })?;
        match result {
            Ok(r) => print_result(&r, args.json),
            Err(e @ PlasysError::Aborted { .. }) => {
                eprintln!("{e}");
                // Not waiting for the writer: every committed batch is in the database, and
                // the trip shows as interrupted at the next open (the lock dies with us).
                std::process::exit(130);
            }
            Err(e) => Err(e.into()),
        }
    }
}

/// Runs `plasys record`.
#[cfg(feature = "ble")]
pub fn run(args: Args) -> anyhow::Result<()> {
    live::run(args)
}

/// Runs `plasys record` (this build has no link support).
#[cfg(not(feature = "ble"))]
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("this plasys was built without the `ble` feature: no live recording")
}

#[cfg(test)]
mod tests {
    use super::parse_outage;

    #[test]
    fn outages_parse_and_nonsense_is_refused() {
        assert_eq!(parse_outage("8:1.5"), Ok((8.0, 1.5)));
        assert!(parse_outage("8").is_err());
        assert!(parse_outage("-1:2").is_err());
        assert!(parse_outage("1:0").is_err());
        assert!(parse_outage("a:b").is_err());
    }
}
