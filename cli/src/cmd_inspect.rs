//! `plasys inspect`: what a user checks before trusting a recording.

use std::path::PathBuf;

use plasys_core::recording::inspect;

use crate::import_args::{load_recording, ImportArgs};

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
    let loaded = load_recording(&args.file, &args.import)?;
    let rec = &loaded.recording;
    let report = inspect(
        &rec.samples,
        rec.report.dropped_timestamps,
        rec.report.dropped_non_finite,
    );
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        if let Some(obj) = value.as_object_mut() {
            obj.insert("file".into(), args.file.display().to_string().into());
            obj.insert(
                "columns".into(),
                serde_json::to_value(&rec.report.resolved_columns)?,
            );
            obj.insert("header_rows".into(), rec.report.header_rows.into());
            if let Some(log) = &loaded.log {
                obj.insert(
                    "frame_log".into(),
                    serde_json::json!({
                        "device_id": log.device_info.device_id_hex(),
                        "device_info": log.device_info,
                        "decoder": log.stats,
                        "events": log.events,
                        "saturated_samples": log.saturation.any,
                        "truncated": log.truncated,
                    }),
                );
            }
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!("file          {}", args.file.display());
    println!("samples       {}", report.samples);
    println!("duration      {:.3} s", report.duration_s);
    println!(
        "rate          {:.2} Hz (median interval {:.3} ms, largest {:.3} ms)",
        report.rate_hz,
        report.median_dt_s * 1e3,
        report.max_dt_s * 1e3
    );
    println!(
        "dropped rows  {} repeated/non-increasing timestamps, {} NaN/inf",
        report.dropped_timestamps, report.dropped_non_finite
    );
    println!("gaps          {} (> 3 sample periods)", report.gap_count);
    for g in report.gaps.iter().take(10) {
        println!(
            "                after {:.3} s: {:.3} s",
            g.after_t_s, g.length_s
        );
    }
    let axes = ["x", "y", "z"];
    for (i, axis) in axes.iter().enumerate() {
        let a = report.accel_range_mps2[i];
        let g = report.gyro_range_rad_s[i];
        println!(
            "range {axis}       accel [{:8.2}, {:8.2}] m/s^2   gyro [{:7.2}, {:7.2}] rad/s",
            a.min, a.max, g.min, g.max
        );
    }
    println!(
        "peaks         |accel| {:.2} m/s^2, |gyro| {:.2} rad/s",
        report.accel_norm_max_mps2, report.gyro_norm_max_rad_s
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
    println!("still periods {}", report.still_periods.len());
    for p in report.still_periods.iter().take(10) {
        println!(
            "                {:.2} s - {:.2} s (|accel| {:.3} m/s^2)",
            p.from_s, p.to_s, p.accel_norm_mps2
        );
    }
    if let Some(log) = &loaded.log {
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
        if let Some(t) = &log.truncated {
            println!("warning: {t}");
        }
    }
    for w in &report.warnings {
        println!("warning: {w}");
    }
    Ok(())
}
