//! `plasys decode`: a raw frame log (e.g. the simulator's `frames.bin`) to a CSV of SI samples.

use std::path::PathBuf;

use anyhow::Context;
use plasys_core::recording::decode_frame_log;

/// Arguments of `plasys decode`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The frame log (`frames.bin` or a recorded session's log).
    pub frames: PathBuf,
    /// Where to write the CSV (columns `t_s,ax,ay,az,gx,gy,gz,fsr_heel,fsr_toe`; s, m/s^2, rad/s, counts).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the decoder's counters as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Writes samples in PLASYS's default CSV layout (the importer's defaults read it back).
pub fn write_samples_csv(
    path: &std::path::Path,
    samples: &[plasys_core::ImuSample],
) -> anyhow::Result<()> {
    let with_force = samples
        .iter()
        .any(|s| s.fsr_heel.is_some() || s.fsr_toe.is_some());
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    let mut header = vec!["t_s", "ax", "ay", "az", "gx", "gy", "gz"];
    if with_force {
        header.extend(["fsr_heel", "fsr_toe"]);
    }
    w.write_record(&header)?;
    let mut row: Vec<String> = Vec::with_capacity(9);
    for s in samples {
        row.clear();
        row.push(format!("{:.6}", s.t_s));
        row.extend(s.accel_mps2.iter().map(|v| format!("{v:.6}")));
        row.extend(s.gyro_rad_s.iter().map(|v| format!("{v:.7}")));
        if with_force {
            row.push(s.fsr_heel.map(|v| v.to_string()).unwrap_or_default());
            row.push(s.fsr_toe.map(|v| v.to_string()).unwrap_or_default());
        }
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Runs `plasys decode`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let file = std::fs::File::open(&args.frames)
        .with_context(|| format!("cannot open {}", args.frames.display()))?;
    let log = decode_frame_log(std::io::BufReader::new(file))
        .with_context(|| format!("{}: cannot read the frame log", args.frames.display()))?;
    write_samples_csv(&args.out, &log.samples)?;
    if args.json {
        let v = serde_json::json!({
            "samples": log.samples.len(),
            "device_id": log.device_info.device_id_hex(),
            "sample_rate_hz": log.device_info.sample_rate_hz,
            "decoder": log.stats,
            "events": log.events,
            "truncated": log.truncated,
            "out": args.out.display().to_string(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        eprintln!(
            "{}: {} samples from {} frames ({} CRC errors, {} gaps with {} samples lost, {} duplicates) -> {}",
            args.frames.display(),
            log.samples.len(),
            log.stats.frames,
            log.stats.crc_errors,
            log.stats.gaps,
            log.stats.lost_samples,
            log.stats.duplicates,
            args.out.display()
        );
        if let Some(t) = &log.truncated {
            eprintln!("warning: {t}; everything before it was decoded");
        }
    }
    Ok(())
}
