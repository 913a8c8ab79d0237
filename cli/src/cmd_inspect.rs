//! `plasys inspect`: what a user checks before trusting a recording.

use std::path::PathBuf;

use plasys_core::recording::UnitProblem;

use crate::import_args::{check_recording, fixed, ImportArgs};

/// Arguments of `plasys inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording (CSV with import flags, or a frame log / frames.bin).
    pub file: PathBuf,
    #[command(flatten)]
    pub import: ImportArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `plasys inspect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let checked = check_recording(&args.file, &args.import)?;
    let report = checked.report;
    let import = &checked.end.report;
    let log = checked.end.log.as_ref();
    // The inspector's warnings already name the accelerometer and gyroscope units; the rate
    // check is the sanity module's alone.
    let rate_problems: Vec<String> = checked
        .problems
        .iter()
        .filter(|(p, _)| matches!(p, UnitProblem::Rate { .. }))
        .map(|(p, advice)| format!("{p}; {advice}"))
        .collect();
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        if let Some(obj) = value.as_object_mut() {
            obj.insert("file".into(), args.file.display().to_string().into());
            obj.insert(
                "columns".into(),
                serde_json::to_value(&import.resolved_columns)?,
            );
            obj.insert("header_rows".into(), import.header_rows.into());
            obj.insert(
                "first_impossible".into(),
                serde_json::to_value(&import.first_impossible)?,
            );
            obj.insert(
                "unit_problems".into(),
                serde_json::to_value(
                    checked
                        .problems
                        .iter()
                        .map(|(p, advice)| serde_json::json!({"problem": p, "message": p.to_string(), "advice": advice}))
                        .collect::<Vec<_>>(),
                )?,
            );
            if let Some(log) = log {
                obj.insert(
                    "frame_log".into(),
                    serde_json::json!({
                        "device_id": log.device_info.device_id_hex(),
                        "device_info": log.device_info,
                        "decoder": log.stats,
                        "events": log.events,
                        "saturated_samples": log.saturation.any,
                        "truncated": log.truncated,
                        "log_reader": log.log_stats,
                    }),
                );
            }
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!("file          {}", args.file.display());
    println!("samples       {}", report.samples);
    println!("duration      {} s", fixed(report.duration_s, 3));
    println!(
        "rate          {} Hz (median interval {} ms, largest {} ms)",
        fixed(report.rate_hz, 2),
        fixed(report.median_dt_s * 1e3, 3),
        fixed(report.max_dt_s * 1e3, 3)
    );
    println!(
        "dropped rows  {} repeated/non-increasing timestamps, {} NaN/inf, {} physically impossible",
        report.dropped_timestamps, report.dropped_non_finite, report.dropped_impossible
    );
    if let Some(first) = &import.first_impossible {
        println!("              first impossible value: {first}");
    }
    println!("gaps          {} (> 3 sample periods)", report.gap_count);
    for g in report.gaps.iter().take(10) {
        println!(
            "                after {} s: {} s",
            fixed(g.after_t_s, 3),
            fixed(g.length_s, 3)
        );
    }
    let axes = ["x", "y", "z"];
    for (i, axis) in axes.iter().enumerate() {
        let a = report.accel_range_mps2[i];
        let g = report.gyro_range_rad_s[i];
        println!(
            "range {axis}       accel [{:>8}, {:>8}] m/s^2   gyro [{:>7}, {:>7}] rad/s",
            fixed(a.min, 2),
            fixed(a.max, 2),
            fixed(g.min, 2),
            fixed(g.max, 2)
        );
    }
    println!(
        "peaks         |accel| {} m/s^2, |gyro| {} rad/s",
        fixed(report.accel_norm_max_mps2, 2),
        fixed(report.gyro_norm_max_rad_s, 2)
    );
    println!(
        "saturation    {} accel, {} gyro samples clipped",
        report.saturation.accel_samples, report.saturation.gyro_samples
    );
    println!(
        "force sensors {}",
        if report.has_force_sensors {
            "yes"
        } else {
            "no"
        }
    );
    println!("still periods {}", report.still_period_count);
    for p in report.still_periods.iter().take(10) {
        println!(
            "                {} s - {} s (|accel| {} m/s^2)",
            fixed(p.from_s, 2),
            fixed(p.to_s, 2),
            fixed(p.accel_norm_mps2, 3)
        );
    }
    if let Some(log) = log {
        let info = &log.device_info;
        println!(
            "frame log     module {} ({} / {}, {} Hz), {} frames, {} CRC errors, {} gaps ({} samples lost), {} duplicates",
            info.device_id_hex(),
            info.accel_model,
            info.gyro_model,
            info.sample_rate_hz,
            log.stats.frames,
            log.stats.crc_errors,
            log.stats.gaps,
            log.stats.lost_samples,
            log.stats.duplicates
        );
        println!(
            "              {} samples at the sensor's full scale",
            log.saturation.any
        );
        if log.log_stats.resyncs > 0 {
            println!(
                "              {} damaged places in the log skipped ({} bytes)",
                log.log_stats.resyncs, log.log_stats.bytes_skipped
            );
        }
        if let Some(t) = &log.truncated {
            println!("warning: {t}");
        }
    }
    for w in report.warnings.iter().chain(&rate_problems) {
        println!("warning: {w}");
    }
    Ok(())
}
