//! `plasys calibrate`: a calibration walk teaches the user's profile.
//!
//! - `plasys calibrate FILE --gps GPS.csv`: a recorded walk with its GPS fixes;
//! - `plasys calibrate --simulate [walk flags]`: a live guided walk on the simulated module
//!   (progress and messages as the phone shows them; stops when converged);
//! - `plasys calibrate --known-distance-m D FILE`: a measured track walked without GPS.
//!
//! With `--db`/`--user` an accepted walk goes into the profile and `calibration_walks`.

use std::path::PathBuf;

use anyhow::Context;
use plasys_core::learn::{
    known_distance_calibration, CalibrationConfig, CalibrationMessage, CalibrationOutcome,
    CalibrationPhase, CalibrationWalk, FusionResult, Profile,
};
use plasys_core::nav::{navigate, NavConfig, NavEvent, Navigator, StrideEvent, StrideRecord};
use plasys_core::sim;
use plasys_core::GpsFix;
use serde_json::json;

use crate::import_args::{load_recording, ImportArgs};
use crate::learn_args::{load_gps, now_unix_s, ProfileArgs};

/// Arguments of `plasys calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recorded walk (CSV read with the import flags, or a frame log).
    #[arg(required_unless_present = "simulate")]
    pub file: Option<PathBuf>,
    #[command(flatten)]
    pub import: ImportArgs,
    /// The walk's GPS fixes (`t_s,lat_deg,lon_deg,alt_m,h_acc_m[,speed_mps,bearing_deg]`).
    #[arg(long, conflicts_with = "known_distance_m")]
    pub gps: Option<PathBuf>,
    /// A walk of known length without GPS: the length, m.
    #[arg(long)]
    pub known_distance_m: Option<f64>,
    /// 1-sigma of the known length, m.
    #[arg(long, default_value_t = 0.1, requires = "known_distance_m")]
    pub track_sigma_m: f64,
    /// A live guided walk on the simulated module (the walk flags below; GPS simulated).
    #[arg(long, conflicts_with_all = ["file", "gps", "known_distance_m"])]
    pub simulate: bool,
    /// `--simulate`: scenario (straight, loop, turns, outdoor).
    #[arg(long, default_value = "outdoor")]
    pub scenario: sim::Scenario,
    /// `--simulate`: walk length, m (the walk stops early once calibrated).
    #[arg(long, default_value_t = 1000.0)]
    pub distance_m: f64,
    /// `--simulate`: slow, normal, fast or run.
    #[arg(long, default_value = "normal")]
    pub gait: sim::Gait,
    /// `--simulate`: walk seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `--simulate`: module seed (the same module on other walks).
    #[arg(long, default_value_t = 7)]
    pub module_seed: u64,
    /// `--simulate`: GPS correlated error, 1 sigma per axis, m (default: drawn from the seed).
    #[arg(long)]
    pub gps_sigma_m: Option<f64>,
    /// `--simulate`: fraction of GPS outliers (0-0.5).
    #[arg(long, default_value_t = 0.01)]
    pub gps_outlier_rate: f64,
    /// Where the profile is stored (nothing is stored without `--db`/`--user`).
    #[command(flatten)]
    pub profile: ProfileArgs,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn describe(m: &CalibrationMessage) -> String {
    match m {
        CalibrationMessage::GpsPoor { median_h_acc_m } => {
            format!("GPS poor ({median_h_acc_m:.1} m): wait in the open")
        }
        CalibrationMessage::GpsRateLow { rate_hz } => {
            format!("GPS fixes too rare ({rate_hz:.2} Hz)")
        }
        CalibrationMessage::StartWalking => "GPS good: start walking".into(),
        CalibrationMessage::KeepWalking { remaining_m } => {
            format!("keep walking ({remaining_m:.0} m to go at least)")
        }
        CalibrationMessage::Refining {
            scale_sigma,
            target,
        } => format!(
            "keep walking: distance scale known to {:.2} % (target {:.2} %)",
            100.0 * scale_sigma,
            100.0 * target
        ),
        CalibrationMessage::WalkStraight { needed_m } => {
            format!("walk a straight stretch of {needed_m:.0} m")
        }
        CalibrationMessage::TurnBothWays {
            left_deg,
            right_deg,
            needed_deg,
        } => format!(
            "turn both ways: a loop to the left and one to the right ({left_deg:.0} deg left, {right_deg:.0} deg right of {needed_deg:.0} each)"
        ),
        CalibrationMessage::ManyRejected { fraction } => {
            format!("many GPS fixes rejected ({:.0} %)", 100.0 * fraction)
        }
        CalibrationMessage::Converged => "calibrated: you can stop".into(),
    }
}

/// Feeds strides and fixes in time order; `live`: print progress and stop once converged.
fn run_walk(
    strides: impl Iterator<Item = StrideRecord>,
    fixes: &[GpsFix],
    live: bool,
) -> anyhow::Result<CalibrationOutcome> {
    let mut cal = CalibrationWalk::new(CalibrationConfig::default())?;
    let mut j = 0;
    let mut last_print = f64::NEG_INFINITY;
    let mut last_msgs: Vec<String> = Vec::new();
    // The fusion's order (`learn::TimeMerge`): each fix right after the first stride at or
    // after its time.
    for s in strides {
        let mut p = cal.push_stride(&s);
        while j < fixes.len() && fixes[j].t_s <= s.t_s {
            p = cal.push_fix(&fixes[j]);
            j += 1;
        }
        if live {
            let msgs: Vec<String> = p.messages.iter().map(describe).collect();
            let first = |v: &[String]| v.first().cloned().unwrap_or_default();
            if p.elapsed_s - last_print >= 30.0 || first(&msgs) != first(&last_msgs) {
                eprintln!(
                    "{:>6.0} s  {:>6.0} m good GPS  scale +- {:.2} %  drift +- {:.1} deg/h  turn gain +- {:.2} %  GPS {} used / {} rejected  {}",
                    p.elapsed_s,
                    p.gps_distance_m,
                    100.0 * p.scale_sigma,
                    p.drift_sigma_rad_s.to_degrees() * 3600.0,
                    100.0 * p.turn_gain_sigma,
                    p.gps_used,
                    p.gps_rejected,
                    msgs.join("; ")
                );
                last_print = p.elapsed_s;
                last_msgs = msgs;
            }
            if p.phase == CalibrationPhase::Converged {
                break;
            }
        }
    }
    if !live {
        for f in &fixes[j..] {
            cal.push_fix(f);
        }
    }
    Ok(cal.finish())
}

fn learned_json(r: &FusionResult) -> serde_json::Value {
    let e = &r.estimate;
    json!({
        "scale": e.scale.value,
        "scale_sigma": e.scale.sigma,
        "cadence_band": e.band.as_str(),
        "drift_rad_s": e.drift_rad_s.value,
        "drift_sigma_rad_s": e.drift_rad_s.sigma,
        "turn_gain": e.turn_gain.value,
        "turn_gain_sigma": e.turn_gain.sigma,
    })
}

/// Runs `plasys calibrate`.
/// The default navigation, aligned to a frame log's module (a CSV's sensors are unknown).
fn nav_config_for(device: Option<&plasys_core::protocol::DeviceInfo>) -> NavConfig {
    match device {
        Some(d) => NavConfig::default().aligned_to(d),
        None => NavConfig::default(),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    // Known distance, no GPS.
    if let Some(d) = args.known_distance_m {
        let path = args.file.as_ref().context("a recording FILE is needed")?;
        let (samples, device) = load_recording(path, &args.import)?;
        let s = navigate(&nav_config_for(device.as_ref()), &samples)?;
        let recorded_module = device.map(|d| d.device_id_hex());
        let walking_s = match (s.track.get(1), s.track.last()) {
            (Some(a), Some(b)) if b.t_s > a.t_s => b.t_s - a.t_s,
            _ => s.duration_s,
        };
        let r = known_distance_calibration(d, args.track_sigma_m, s.distance_m, s.steps, walking_s)
            .context("known-distance calibration")?;
        let mut stored = false;
        let mut module_used = None;
        if args.profile.given() {
            let mut op = args.profile.open_for(true, recorded_module)?;
            module_used = Some(op.module.clone());
            let mut p = op.profile();
            p.learn_known_distance(&r);
            let result = serde_json::to_value(&r)?;
            op.db.add_calibration_walk(
                op.loaded.user,
                None,
                now_unix_s(),
                d,
                Some(s.distance_m),
                Some(&result),
            )?;
            op.save(p)?;
            stored = true;
        }
        let v = json!({
            "accepted": true,
            "reason": serde_json::Value::Null,
            "kind": "known_distance",
            "learned": {
                "scale": r.scale.value,
                "scale_sigma": r.scale.sigma,
                "cadence_band": r.band.as_str(),
                "step_length_m": r.step.step_length_m,
                "cadence_steps_per_s": r.step.cadence_steps_per_s,
            },
            "measured_distance_m": r.measured_distance_m,
            "true_distance_m": d,
            "gps_used": 0,
            "gps_rejected": 0,
            "profile_stored": stored,
            "module": module_used,
        });
        return print(&v, args.json);
    }

    // GPS walks: recorded or simulated.
    let (outcome, measured_m, module) = if args.simulate {
        let mut spec = sim::WalkSpec::new(args.scenario, args.distance_m, args.gait, args.seed);
        spec.module_seed = Some(args.module_seed);
        spec.gps_outages = false;
        spec.gps_quality.sigma_m = args.gps_sigma_m;
        spec.gps_quality.outlier_rate = args.gps_outlier_rate;
        let w = sim::simulate(&spec)?;
        // Stream the samples through the navigator as the phone would.
        let mut nav = Navigator::new(NavConfig::default().aligned_to(&w.device_info))?;
        let mut strides = Vec::new();
        let mut ev = Vec::new();
        for smp in &w.samples {
            nav.push(smp, &mut ev)?;
            for e in ev.drain(..) {
                if let NavEvent::Stride(StrideEvent {
                    record: Some(r), ..
                }) = e
                {
                    strides.push(r);
                }
            }
        }
        let summary = nav.finish()?;
        if strides.is_empty() {
            strides = summary.track.clone();
        }
        (
            run_walk(strides.into_iter(), &w.gps, !args.json)?,
            summary.distance_m,
            Some(plasys_core::learn::module_key(&w.device_info.device_id)),
        )
    } else {
        let path = args.file.as_ref().context("a recording FILE is needed")?;
        let gps_path = args
            .gps
            .as_ref()
            .context("--gps GPS.csv is needed (or --known-distance-m D for a walk without GPS)")?;
        let (samples, device) = load_recording(path, &args.import)?;
        let (t0, t1) = (
            samples.first().map_or(0.0, |x| x.t_s),
            samples.last().map_or(0.0, |x| x.t_s),
        );
        let fixes = load_gps(gps_path, t0, t1)?;
        let s = navigate(&nav_config_for(device.as_ref()), &samples)?;
        (
            run_walk(s.track.iter().copied(), &fixes, false)?,
            s.distance_m,
            device.map(|d| d.device_id_hex()),
        )
    };
    let (accepted, reason, fusion, converged_after_s) = match &outcome {
        CalibrationOutcome::Accepted(r) => (true, None, r.fusion.clone(), r.converged_after_s),
        CalibrationOutcome::Refused { reason, fusion } => {
            (false, Some(reason.describe()), (**fusion).clone(), None)
        }
    };
    let mut stored = false;
    let mut profile_after: Option<Profile> = None;
    let mut module_used = None;
    if accepted && args.profile.given() {
        let mut op = args.profile.open_for(true, module)?;
        module_used = Some(op.module.clone());
        let mut p = op.profile();
        p.learn(&fusion);
        let result = json!({
            "learned": learned_json(&fusion),
            "gate": fusion.counts,
            "gps_distance_m": fusion.gps_distance_m,
            "converged_after_s": converged_after_s,
        });
        op.db.add_calibration_walk(
            op.loaded.user,
            None,
            now_unix_s(),
            fusion.gps_distance_m,
            Some(measured_m),
            Some(&result),
        )?;
        op.save(p.clone())?;
        profile_after = Some(p);
        stored = true;
    }
    let v = json!({
        "accepted": accepted,
        "reason": reason,
        "kind": "gps",
        "learned": learned_json(&fusion),
        "gps_used": fusion.counts.accepted,
        "gps_rejected": fusion.counts.rejected(),
        "gate": fusion.counts,
        "gps_distance_m": fusion.gps_distance_m,
        "longest_straight_m": fusion.longest_straight_gps_m,
        "turned_left_deg": fusion.turned_gps_rad[0].to_degrees(),
        "turned_right_deg": fusion.turned_gps_rad[1].to_degrees(),
        "converged_after_s": converged_after_s,
        "measured_distance_m": measured_m,
        "profile_stored": stored,
        "profile_walks": profile_after.map(|p| p.walks),
        "module": module_used,
    });
    print(&v, args.json)
}

fn print(v: &serde_json::Value, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(v)?);
        return Ok(());
    }
    let accepted = v["accepted"].as_bool().unwrap_or(false);
    println!(
        "calibration {}{}",
        if accepted { "accepted" } else { "refused: " },
        v["reason"].as_str().unwrap_or("")
    );
    let l = &v["learned"];
    if let (Some(s), Some(ss)) = (l["scale"].as_f64(), l["scale_sigma"].as_f64()) {
        println!(
            "  distance scale {:+.2} % +- {:.2} % ({} pace)",
            100.0 * s,
            100.0 * ss,
            l["cadence_band"].as_str().unwrap_or("?")
        );
    }
    if let (Some(d), Some(ds)) = (l["drift_rad_s"].as_f64(), l["drift_sigma_rad_s"].as_f64()) {
        println!(
            "  heading drift  {:+.1} +- {:.1} deg/h",
            d.to_degrees() * 3600.0,
            ds.to_degrees() * 3600.0
        );
    }
    if let (Some(t), Some(ts)) = (l["turn_gain"].as_f64(), l["turn_gain_sigma"].as_f64()) {
        println!("  turn gain      {:+.4} +- {:.4} rad/rad", t, ts);
    }
    println!(
        "  GPS            {} used, {} rejected",
        v["gps_used"], v["gps_rejected"]
    );
    if v["profile_stored"].as_bool() == Some(true) {
        println!(
            "  stored in the profile of module {}",
            v["module"].as_str().unwrap_or("?")
        );
    }
    Ok(())
}
