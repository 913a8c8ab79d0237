//! `plasys trips`: review stored trips (list, show, export, plot, delete, reprocess).

use anyhow::{bail, Context};
use plasys_storage::export::{self, ExportFormat, ExportOptions, GeoOrigin};
use plasys_storage::{plot, Database, TripDetail, TripRow};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `plasys trips`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The trip database (default: the platform's data directory, e.g.
    /// `$XDG_DATA_HOME/plasys/plasys.db`).
    #[arg(long, global = true, env = "PLASYS_DB")]
    db: Option<PathBuf>,
    #[command(subcommand)]
    command: TripsCommand,
}

#[derive(clap::Subcommand, Debug)]
enum TripsCommand {
    /// List trips, newest first.
    List {
        /// Print JSON (an array of trips) instead of a table.
        #[arg(long)]
        json: bool,
        /// Trips per page.
        #[arg(long, default_value_t = 50)]
        limit: u32,
        /// Trips to skip (paging).
        #[arg(long, default_value_t = 0)]
        offset: u64,
    },
    /// Show one trip: summary, frames, decoder events, GPS fixes, tracks.
    Show {
        /// Trip id.
        id: i64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Export a trip's track as GPX, GeoJSON or CSV (stdout without --out).
    Export {
        /// Trip id.
        id: i64,
        /// gpx, geojson, csv (per stride) or csv-samples (per IMU sample).
        #[arg(long)]
        format: ExportFormat,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Track (run) id; default: the trip's newest.
        #[arg(long)]
        track: Option<i64>,
        /// Where the trip started, `LAT,LON[,ALT_M]` in degrees, used when the trip has no good
        /// GPS fix to anchor it.
        #[arg(long, value_parser = parse_origin, allow_hyphen_values = true)]
        origin: Option<GeoOrigin>,
        /// Compass bearing of the initial walking direction, degrees clockwise from north
        /// (default: aligned to the GPS fixes if any, else east).
        #[arg(long, value_parser = parse_bearing, allow_hyphen_values = true)]
        bearing: Option<f64>,
    },
    /// Draw a trip's track (path, strides, 1-sigma ellipses, start/end, scale bar).
    Plot {
        /// Trip id.
        id: i64,
        /// Output file, `.svg` or `.png`.
        #[arg(long)]
        out: PathBuf,
        /// Track (run) id; default: the trip's newest.
        #[arg(long)]
        track: Option<i64>,
    },
    /// Delete a trip and everything stored with it.
    Delete {
        /// Trip id.
        id: i64,
    },
    /// Run a stored trip's raw frames through the decoder and a navigation method again; the
    /// result is stored as a new track (earlier tracks are kept).
    Reprocess {
        /// Trip id.
        id: i64,
        /// Navigation method (e.g. ekf, ekf-smoothed, ins-zupt, steps-thesis).
        #[arg(long)]
        method: plasys_core::nav::Method,
        /// Apply this user's learned profile (`plasys calibrate`) through the fusion.
        #[arg(long)]
        user: Option<String>,
    },
}

/// A compass bearing in degrees: a finite number (NaN and infinities refused; any finite
/// angle is taken modulo 360).
fn parse_bearing(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number of degrees"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "{s:?} is not a bearing: give degrees clockwise from north, e.g. 90"
        ))
    }
}

fn parse_origin(s: &str) -> Result<GeoOrigin, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if !(2..=3).contains(&parts.len()) {
        return Err("expected LAT,LON or LAT,LON,ALT_M".to_owned());
    }
    let num = |p: &str, what: &str| -> Result<f64, String> {
        p.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{what} is not a number"))
    };
    let lat_deg = num(parts[0], "latitude")?;
    let lon_deg = num(parts[1], "longitude")?;
    let alt_m = match parts.get(2) {
        Some(p) => num(p, "altitude")?,
        None => 0.0,
    };
    if lat_deg.abs() > 89.0 || lon_deg.abs() > 180.0 {
        return Err("latitude must be within +-89, longitude within +-180 degrees".to_owned());
    }
    Ok(GeoOrigin {
        lat_deg,
        lon_deg,
        alt_m,
    })
}

/// The default database: `<data dir>/plasys.db` (Linux: `$XDG_DATA_HOME/plasys/plasys.db`,
/// i.e. `~/.local/share/plasys/plasys.db`).
pub fn default_db_path() -> anyhow::Result<PathBuf> {
    let dirs = directories::ProjectDirs::from("", "", "plasys")
        .context("no home directory to put the trip database in; pass --db PATH")?;
    Ok(dirs.data_dir().join("plasys.db"))
}

/// The default database for a command that records into it: its data directory is made
/// private (created `0700`, or tightened with a warning if it exists with wider modes; it is
/// PLASYS's own directory). A `--db` elsewhere keeps its existing folders as they are.
pub fn default_db_path_for_writing() -> anyhow::Result<PathBuf> {
    let path = default_db_path()?;
    if let Some(dir) = path.parent() {
        plasys_storage::files::ensure_private_dir(dir)
            .with_context(|| format!("preparing the data directory {}", dir.display()))?;
    }
    Ok(path)
}

/// Opens the trip database for `trips` commands: it must exist (nothing is created for a
/// mistyped path). The storage error names the file.
fn open(db: Option<PathBuf>) -> anyhow::Result<Database> {
    let path = match db {
        Some(p) => p,
        None => default_db_path()?,
    };
    match Database::open_existing(&path) {
        Ok(db) => Ok(db),
        Err(e @ plasys_storage::StorageError::NoDatabase(_)) => Err(anyhow::anyhow!(
            "{e}; record a trip first (`plasys record`, `plasys demo`) or pass --db with an \
             existing database"
        )),
        Err(e) => Err(e.into()),
    }
}

fn opt_num(v: Option<f64>, decimals: usize) -> String {
    v.map(|v| format!("{v:.decimals$}"))
        .unwrap_or_else(|| "-".to_owned())
}

fn row_json(r: &TripRow) -> serde_json::Value {
    serde_json::json!({
        "id": r.id,
        "state": r.state.name(),
        "started_at": export::utc_rfc3339(r.started_at),
        "started_at_unix_s": r.started_at,
        "ended_at": r.ended_at.map(export::utc_rfc3339),
        "method": r.method,
        "distance_m": r.distance_m,
        "strides": r.strides,
        "steps": r.steps,
        "duration_s": r.duration_s,
        "final_position_m": r.final_position_m,
        "gap_s": r.gap_s,
        "device_id": r.device_id,
        "user": r.user,
    })
}

fn detail_json(d: &TripDetail) -> serde_json::Value {
    let mut v = row_json(&d.trip);
    if let Some(obj) = v.as_object_mut() {
        obj.insert("frames".into(), d.frames.into());
        obj.insert("frame_bytes".into(), d.frame_bytes.into());
        obj.insert("last_frame_s".into(), serde_json::json!(d.last_frame_s));
        obj.insert(
            "decoder_events".into(),
            d.events
                .iter()
                .map(|(k, n)| (k.clone(), serde_json::Value::from(*n)))
                .collect::<serde_json::Map<_, _>>()
                .into(),
        );
        obj.insert("gps_fixes".into(), d.gps_fixes.into());
        obj.insert("device_info".into(), serde_json::json!(d.device_info));
        obj.insert("tracks".into(), serde_json::json!(d.tracks));
    }
    v
}

/// Runs `plasys trips`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    run_to(args, &mut out)?;
    out.flush()?;
    Ok(())
}

/// Runs `plasys trips`, printing to `out` (progress and notes go to stderr).
fn run_to(args: Args, out: &mut dyn Write) -> anyhow::Result<()> {
    match args.command {
        TripsCommand::List {
            json,
            limit,
            offset,
        } => {
            let db = open(args.db)?;
            let rows = db.list_trips(limit, offset)?;
            if json {
                let arr: Vec<_> = rows.iter().map(row_json).collect();
                serde_json::to_writer_pretty(&mut *out, &arr)?;
                writeln!(out)?;
            } else if rows.is_empty() {
                writeln!(out, "no trips")?;
            } else {
                writeln!(
                    out,
                    "{:>6}  {:<11}  {:<20}  {:>10}  {:>7}  {:>9}  method",
                    "id", "state", "started (UTC)", "distance_m", "strides", "duration"
                )?;
                for r in &rows {
                    writeln!(
                        out,
                        "{:>6}  {:<11}  {:<20}  {:>10}  {:>7}  {:>9}  {}",
                        r.id,
                        r.state.name(),
                        export::utc_rfc3339(r.started_at),
                        opt_num(r.distance_m, 1),
                        r.strides.map_or("-".to_owned(), |s| s.to_string()),
                        r.duration_s.map_or("-".to_owned(), |s| format!("{s:.0} s")),
                        r.method
                    )?;
                }
                let total = db.count_trips()?;
                if total > offset + rows.len() as u64 {
                    writeln!(
                        out,
                        "({} of {total}; next page: --offset {})",
                        rows.len(),
                        offset + rows.len() as u64
                    )?;
                }
            }
        }
        TripsCommand::Show { id, json } => {
            let mut db = open(args.db)?;
            let d = db.trip(id)?;
            if json {
                let mut v = detail_json(&d);
                if let (Some(obj), Some(sm)) = (
                    v.as_object_mut(),
                    db.latest_track(id)?.and_then(|t| t.to_summary()),
                ) {
                    obj.insert("activity".into(), serde_json::json!(sm.activity));
                    obj.insert("floor".into(), sm.floor.into());
                    obj.insert("stairs_height_m".into(), sm.stairs_height_m.into());
                }
                serde_json::to_writer_pretty(&mut *out, &v)?;
                writeln!(out)?;
            } else {
                let t = &d.trip;
                writeln!(out, "trip {}  ({})", t.id, t.state)?;
                writeln!(out, "  started     {}", export::utc_rfc3339(t.started_at))?;
                if let Some(e) = t.ended_at {
                    writeln!(out, "  ended       {}", export::utc_rfc3339(e))?;
                }
                writeln!(out, "  method      {}", t.method)?;
                writeln!(out, "  distance    {} m", opt_num(t.distance_m, 2))?;
                writeln!(
                    out,
                    "  strides     {}   steps {}",
                    t.strides.map_or("-".into(), |s| s.to_string()),
                    t.steps.map_or("-".into(), |s| s.to_string())
                )?;
                writeln!(out, "  duration    {} s", opt_num(t.duration_s, 1))?;
                if let Some(p) = t.final_position_m {
                    writeln!(
                        out,
                        "  final pos   x {:.2} m, y {:.2} m, z {:.2} m",
                        p[0], p[1], p[2]
                    )?;
                }
                writeln!(out, "  gaps        {} s", opt_num(t.gap_s, 2))?;
                if let Some(track) = db.latest_track(id)? {
                    if let Some(sm) = track.to_summary() {
                        writeln!(
                            out,
                            "  activity    {}",
                            crate::cmd_replay::activity_line(&sm.activity)
                        )?;
                        writeln!(
                            out,
                            "  floors      {:+} ({:+.2} m on stairs)",
                            sm.floor, sm.stairs_height_m
                        )?;
                    }
                }
                if let Some(dev) = &t.device_id {
                    writeln!(out, "  device      {dev}")?;
                }
                writeln!(
                    out,
                    "  frames      {} ({} bytes, last at {} s)",
                    d.frames,
                    d.frame_bytes,
                    opt_num(d.last_frame_s, 2)
                )?;
                let ev: Vec<String> = d.events.iter().map(|(k, n)| format!("{k} {n}")).collect();
                writeln!(
                    out,
                    "  events      {}",
                    if ev.is_empty() {
                        "none".to_owned()
                    } else {
                        ev.join(", ")
                    }
                )?;
                writeln!(out, "  gps fixes   {}", d.gps_fixes)?;
                writeln!(out, "  tracks      {}", d.tracks.len())?;
                for tr in &d.tracks {
                    writeln!(
                        out,
                        "    #{:<4} {:<9} {:<20} {:>9.2} m  {:>5} strides  {}",
                        tr.id,
                        tr.source,
                        tr.method,
                        tr.distance_m,
                        tr.strides,
                        export::utc_rfc3339(tr.created_at)
                    )?;
                }
            }
        }
        TripsCommand::Export {
            id,
            format,
            out: out_file,
            track,
            origin,
            bearing,
        } => {
            let mut db = open(args.db)?;
            let opts = ExportOptions {
                track,
                origin,
                initial_bearing_deg: bearing,
            };
            let mut buf = Vec::new();
            match format {
                ExportFormat::CsvSamples => {
                    let samples = plasys_storage::reprocess::decode_trip(&mut db, id)?;
                    export::write_csv_samples(&samples.samples, &mut buf)?;
                }
                _ => {
                    let input =
                        plasys_storage::reprocess::load_input_or_navigate(&mut db, id, &opts)?;
                    match format {
                        ExportFormat::Gpx => export::write_gpx(&input, &opts, &mut buf)?,
                        ExportFormat::GeoJson => export::write_geojson(&input, &opts, &mut buf)?,
                        _ => export::write_csv_strides(&input, &opts, &mut buf)?,
                    }
                }
            }
            match out_file {
                Some(path) => std::fs::write(&path, &buf)
                    .with_context(|| format!("writing {}", path.display()))?,
                None => out.write_all(&buf)?,
            }
        }
        TripsCommand::Plot {
            id,
            out: out_file,
            track,
        } => {
            if plot::PlotFormat::from_path(&out_file).is_none() {
                bail!("--out must end in .svg or .png");
            }
            let mut db = open(args.db)?;
            let opts = ExportOptions {
                track,
                ..Default::default()
            };
            let input = plasys_storage::reprocess::load_input_or_navigate(&mut db, id, &opts)?;
            plot::plot_to_file(&input.track, &out_file)?;
            writeln!(out, "wrote {}", out_file.display())?;
        }
        TripsCommand::Delete { id } => {
            let mut db = open(args.db)?;
            db.delete_trip(id)?;
            writeln!(out, "deleted trip {id}")?;
        }
        TripsCommand::Reprocess { id, method, user } => {
            let mut db = open(args.db)?;
            let cfg = plasys_storage::reprocess::config_for_trip(&mut db, id, method)?;
            let r = match user {
                None => plasys_storage::reprocess::reprocess(&mut db, id, &cfg, now_unix_s())?,
                Some(name) => {
                    let uid = db
                        .user_id(&name)?
                        .with_context(|| format!("no user {name:?} (calibrate first)"))?;
                    let loaded = db.load_user_model(uid, now_unix_s())?;
                    if let Some(w) = &loaded.warning {
                        eprintln!("warning: {w}");
                    }
                    // The trip's module's profile (or the user's earlier one).
                    let module = db.trip_row(id)?.device_id.unwrap_or_else(|| {
                        plasys_core::learn::UserModel::DEFAULT_MODULE.to_owned()
                    });
                    let profile = loaded.model.profile_for(&module).0;
                    writeln!(
                        out,
                        "applying the profile of {name} ({} walks)",
                        profile.walks
                    )?;
                    plasys_storage::profile::reprocess_with_profile(
                        &mut db,
                        id,
                        &cfg,
                        &profile,
                        &name,
                        now_unix_s(),
                    )?
                }
            };
            writeln!(
                out,
                "trip {id}: track #{} with {}: {:.2} m, {} strides, {} steps \
                 ({} samples from {} frames, {} refused)",
                r.track_id,
                method,
                r.summary.distance_m,
                r.summary.strides,
                r.summary.steps,
                r.samples,
                r.frames,
                r.frame_errors
            )?;
        }
    }
    Ok(())
}

fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use plasys_core::nav::{Activity, Method, NavSummary, StrideRecord};
    use plasys_storage::NewTrip;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn run_args(db: &std::path::Path, args: &[&str]) -> anyhow::Result<String> {
        let mut argv = vec!["trips", "--db", db.to_str().expect("utf8 path")];
        argv.extend_from_slice(args);
        let cli = Cli::try_parse_from(argv)?;
        let mut out = Vec::new();
        run_to(cli.args, &mut out)?;
        Ok(String::from_utf8(out)?)
    }

    fn summary(n: usize) -> NavSummary {
        let track: Vec<StrideRecord> = (0..n)
            .map(|i| StrideRecord {
                t_s: 1.0 + i as f64,
                position_m: [1.3 * (i + 1) as f64, 0.1 * i as f64, 0.0],
                heading_rad: 0.05,
                sigma_m: [0.1, 0.1, 0.05],
                activity: Activity::default(),
                floor: 0,
            })
            .collect();
        NavSummary {
            method: Method::Ekf,
            distance_m: 1.3 * n as f64,
            strides: n as u32,
            steps: 2 * n as u32,
            duration_s: n as f64 + 2.0,
            final_position_m: track.last().map_or([0.0; 3], |r| r.position_m),
            gap_s: 0.0,
            skipped_samples: 0,
            track,
            activity: Default::default(),
            stairs_height_m: 0.0,
            floor: 0,
        }
    }

    /// Three trips: 1 and 3 finished (3 newest), 2 interrupted.
    fn fixture() -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("trips.db");
        let mut db = Database::open(&path).expect("open");
        for (k, finish) in [(0, true), (1, false), (2, true)] {
            let mut w = db
                .start_trip(&NewTrip {
                    started_at_unix_s: 1.7e9 + 1000.0 * f64::from(k),
                    device: None,
                    user: None,
                    method: Method::Ekf,
                })
                .expect("start");
            w.push_frame(0.0, &[1, 2, 3]).expect("frame");
            if finish {
                w.finish(
                    &summary(10 + k as usize),
                    1.7e9 + 1000.0 * f64::from(k) + 30.0,
                )
                .expect("finish");
            }
        }
        (dir, path)
    }

    #[test]
    fn list_json_newest_first_with_the_documented_keys() {
        let (_d, db) = fixture();
        let out = run_args(&db, &["list", "--json"]).expect("list");
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        let arr = v.as_array().expect("array");
        assert_eq!(arr.len(), 3);
        let ids: Vec<i64> = arr.iter().map(|t| t["id"].as_i64().expect("id")).collect();
        assert_eq!(ids, [3, 2, 1]);
        assert_eq!(arr[0]["state"], "finished");
        assert_eq!(arr[1]["state"], "interrupted");
        assert_eq!(arr[0]["strides"], 12);
        assert!((arr[0]["distance_m"].as_f64().expect("d") - 15.6).abs() < 1e-9);
        assert_eq!(arr[0]["duration_s"], 14.0);
        assert_eq!(arr[2]["started_at"], "2023-11-14T22:13:20Z");
        assert!(arr[1]["distance_m"].is_null());
        // Paging.
        let page =
            run_args(&db, &["list", "--json", "--limit", "1", "--offset", "1"]).expect("page");
        let v: serde_json::Value = serde_json::from_str(&page).expect("json");
        assert_eq!(v[0]["id"], 2);
        let table = run_args(&db, &["list", "--limit", "2"]).expect("table");
        assert!(
            table.contains("interrupted") && table.contains("--offset 2"),
            "{table}"
        );
    }

    #[test]
    fn show_export_plot_delete() {
        let (dir, db) = fixture();
        let show = run_args(&db, &["show", "1", "--json"]).expect("show");
        let v: serde_json::Value = serde_json::from_str(&show).expect("json");
        assert_eq!(v["id"], 1);
        assert_eq!(v["frames"], 1);
        assert_eq!(v["tracks"].as_array().expect("tracks").len(), 1);
        let text = run_args(&db, &["show", "1"]).expect("show text");
        assert!(
            text.contains("finished") && text.contains("13.00 m"),
            "{text}"
        );

        // No GPS fix: GPX needs an origin, and says so.
        let err = run_args(&db, &["export", "1", "--format", "gpx"]).expect_err("no anchor");
        assert!(format!("{err:#}").contains("origin"), "{err:#}");
        let gpx = run_args(
            &db,
            &[
                "export",
                "1",
                "--format",
                "gpx",
                "--origin",
                "-33.9,18.4,10",
            ],
        )
        .expect("gpx");
        assert!(
            gpx.contains("<gpx") && gpx.matches("<trkpt").count() == 11,
            "{gpx}"
        );
        let geo = run_args(
            &db,
            &["export", "1", "--format", "geojson", "--origin", "10,20"],
        )
        .expect("geojson");
        let v: serde_json::Value = serde_json::from_str(&geo).expect("json");
        assert_eq!(v["type"], "FeatureCollection");
        let csv_file = dir.path().join("t.csv");
        let note = run_args(
            &db,
            &[
                "export",
                "1",
                "--format",
                "csv",
                "--out",
                csv_file.to_str().expect("p"),
            ],
        )
        .expect("csv");
        assert!(note.is_empty());
        let csv = std::fs::read_to_string(&csv_file).expect("csv file");
        assert_eq!(csv.lines().count(), 11, "header + 10 strides");

        let svg = dir.path().join("t.svg");
        run_args(&db, &["plot", "1", "--out", svg.to_str().expect("p")]).expect("plot");
        assert!(std::fs::read_to_string(&svg)
            .expect("svg")
            .starts_with("<svg"));
        assert!(run_args(&db, &["plot", "1", "--out", "x.gif"]).is_err());

        assert_eq!(
            run_args(&db, &["delete", "1"]).expect("delete"),
            "deleted trip 1\n"
        );
        let err = run_args(&db, &["show", "1"]).expect_err("gone");
        assert!(format!("{err:#}").contains("trip 1 not found"), "{err:#}");
    }

    #[test]
    fn foreign_file_is_refused_with_a_clear_error() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("photo.jpg");
        std::fs::write(&path, [0xFFu8; 4096]).expect("write");
        let err = run_args(&path, &["list"]).expect_err("refused");
        let msg = format!("{err:#}");
        assert!(msg.contains("not a PLASYS database"), "{msg}");
        assert_eq!(std::fs::read(&path).expect("read"), vec![0xFFu8; 4096]);
    }

    #[test]
    fn default_db_is_in_the_data_directory() {
        if let Ok(p) = default_db_path() {
            assert!(
                p.ends_with("plasys/plasys.db") || p.ends_with("plasys.db"),
                "{p:?}"
            );
        }
    }

    #[test]
    fn origin_parsing() {
        assert!(parse_origin("48.1,11.5").is_ok());
        assert_eq!(parse_origin("48.1, 11.5, 520").expect("o").alt_m, 520.0);
        assert!(parse_origin("95,0").is_err());
        assert!(parse_origin("a,b").is_err());
        assert!(parse_origin("1").is_err());
    }

    #[test]
    fn reprocess_and_export_an_interrupted_simulated_trip() {
        use plasys_core::sim::{simulate, Gait, Scenario, WalkSpec};
        let sim = simulate(&WalkSpec::new(Scenario::Straight, 30.0, Gait::Normal, 3)).expect("sim");
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("trips.db");
        let id = {
            let mut db = Database::open(&path).expect("open");
            let mut w = db
                .start_trip(&NewTrip {
                    started_at_unix_s: 1.7e9,
                    device: Some(sim.device_info.clone()),
                    user: None,
                    method: Method::Ekf,
                })
                .expect("start");
            for (k, f) in sim.frames(10).iter().enumerate() {
                w.push_frame(k as f64 * 0.1, f).expect("frame");
            }
            w.trip_id() // dropped unfinished: interrupted
        };
        // No stored track: plot and export navigate the frames on the fly.
        let svg = dir.path().join("i.svg");
        run_args(
            &path,
            &["plot", &id.to_string(), "--out", svg.to_str().expect("p")],
        )
        .expect("plot interrupted trip");
        let csv = run_args(
            &path,
            &["export", &id.to_string(), "--format", "csv-samples"],
        )
        .expect("samples");
        assert_eq!(csv.lines().count(), 1 + sim.raw.len());
        let out =
            run_args(&path, &["reprocess", &id.to_string(), "--method", "ekf"]).expect("reprocess");
        assert!(out.contains("track #1 with ekf"), "{out}");
        let show = run_args(&path, &["show", &id.to_string(), "--json"]).expect("show");
        let v: serde_json::Value = serde_json::from_str(&show).expect("json");
        assert_eq!(v["state"], "interrupted");
        assert_eq!(v["tracks"][0]["source"], "reprocess");
        let err = run_args(&path, &["reprocess", &id.to_string(), "--method", "bogus"])
            .expect_err("bad method");
        assert!(
            format!("{err:#}").contains("unknown navigation method"),
            "{err:#}"
        );
    }
}
