//! `plasys simulate`: a simulated walk of the shoe module, written as a recording with its
//! ground truth.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use plasys_core::protocol::{notify_chunks_per_frame, FrameLogWriter, DEFAULT_MTU_PAYLOAD};
use plasys_core::sim::{self, Gait, Scenario, SimWalk, WalkSpec};

use crate::cmd_decode::write_samples_csv;

/// Samples per frame the simulated module sends (10 at 100 Hz: a frame every 100 ms).
pub const SAMPLES_PER_FRAME: usize = 10;

/// The walk to simulate (shared by `simulate`, `record --simulate` and `demo`).
#[derive(clap::Args, Debug, Clone)]
pub struct WalkArgs {
    /// straight, loop, turns, stairs, outdoor, stairs-down, side-steps or backwards.
    #[arg(long, default_value = "straight")]
    pub scenario: Scenario,
    /// Walked distance, m.
    #[arg(long, default_value_t = 10.0)]
    pub distance_m: f64,
    /// slow, normal, fast or run.
    #[arg(long, default_value = "normal")]
    pub gait: Gait,
    /// Seed of every random choice (same seed, same walk).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Walker height, m.
    #[arg(long, default_value_t = 1.75)]
    pub height_m: f64,
    /// Mounting of the module on the foot as roll,pitch,yaw in degrees (default: drawn from the seed).
    #[arg(long, value_name = "R,P,Y", value_parser = parse_rpy)]
    pub mounting_deg: Option<[f64; 3]>,
    /// Standing still at the start (set-up calibration), s.
    #[arg(long, default_value_t = 4.0)]
    pub still_s: f64,
    /// Sample rate, Hz (50-400).
    #[arg(long, default_value_t = 100.0)]
    pub rate_hz: f64,
    /// Ideal sensors: no bias, noise, scale or misalignment errors.
    #[arg(long)]
    pub ideal: bool,
    /// No force sensors under heel and toe.
    #[arg(long)]
    pub no_fsr: bool,
    /// Seed of the shoe module's persistent errors (scale factors, misalignment, part of the
    /// gyro bias, the way it sits on the shoe): the same module on walks of different seeds.
    /// Default: everything from the walk seed.
    #[arg(long)]
    pub module_seed: Option<u64>,
    /// GPS correlated error, 1 sigma per axis, m (default: drawn 1.2-3 m from the seed).
    #[arg(long)]
    pub gps_sigma_m: Option<f64>,
    /// Time constant of the GPS correlated (multipath) error, s.
    #[arg(long, default_value_t = 30.0)]
    pub gps_tau_s: f64,
    /// Fraction of GPS fixes that are outliers (0-0.5).
    #[arg(long, default_value_t = 0.01)]
    pub gps_outlier_rate: f64,
    /// Random GPS outages (default: on for the outdoor scenario only).
    #[arg(long)]
    pub gps_outages: Option<bool>,
    /// A GPS outage from S to E seconds (repeatable).
    #[arg(long, value_name = "S-E", value_parser = parse_window)]
    pub gps_outage: Vec<[f64; 2]>,
    /// GPS duty cycle: on for ON seconds, then off for OFF seconds, repeating.
    #[arg(long, value_name = "ON,OFF", value_parser = parse_pair)]
    pub gps_duty_s: Option<[f64; 2]>,
    /// Urban-canyon GPS bias, m (0: open sky).
    #[arg(long, default_value_t = 0.0)]
    pub gps_urban_canyon_m: f64,
    /// GPS re-acquisition jump after an outage, 1 sigma, m.
    #[arg(long, default_value_t = 3.0)]
    pub gps_reacquire_jump_m: f64,
    /// No wander of the GPS fixes while the walker stands.
    #[arg(long)]
    pub no_gps_wander: bool,
    /// The Doppler speed and course with each GPS fix: none, good or poor.
    #[arg(long, default_value_t = sim::gps::DopplerQuality::Good)]
    pub gps_doppler: sim::gps::DopplerQuality,
    /// The sensors' low-pass filter: thesis (L3G4200D LPF2 12.5 Hz, ADXL345 bandwidth half the
    /// rate; the PLASYS module), thesis-1st / thesis-4th (the same cut-offs with a first- or
    /// fourth-order gyroscope filter), none (the signals point-sampled, impacts aliased),
    /// lpf2-25 (the L3G4200D's 25 Hz setting), dlpf-42 (an MPU-6050-class 42/44 Hz digital
    /// low-pass).
    #[arg(long, default_value = "thesis")]
    pub low_pass: sim::LowPass,
}

fn parse_window(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s
        .split_once('-')
        .ok_or_else(|| format!("expected START-END seconds, got {s:?}"))?;
    let a: f64 = a.trim().parse().map_err(|e| format!("{a:?}: {e}"))?;
    let b: f64 = b.trim().parse().map_err(|e| format!("{b:?}: {e}"))?;
    Ok([a, b])
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    <[f64; 2]>::try_from(v).map_err(|v| format!("expected ON,OFF, got {} numbers", v.len()))
}

fn parse_rpy(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("expected 3 angles R,P,Y, got {}", v.len()))
}

impl WalkArgs {
    /// The simulator's spec for these arguments.
    pub fn spec(&self) -> WalkSpec {
        let mut spec = WalkSpec::new(self.scenario, self.distance_m, self.gait, self.seed);
        spec.height_m = self.height_m;
        spec.mounting_rpy_deg = self.mounting_deg;
        spec.still_s = self.still_s;
        spec.rate_hz = self.rate_hz;
        spec.sensor_errors = !self.ideal;
        spec.force_sensors = !self.no_fsr;
        spec.module_seed = self.module_seed;
        spec.low_pass = self.low_pass;
        if let Some(o) = self.gps_outages {
            spec.gps_outages = o;
        }
        spec.gps_quality = sim::gps::GpsQuality {
            sigma_m: self.gps_sigma_m,
            tau_s: self.gps_tau_s,
            outlier_rate: self.gps_outlier_rate,
            reacquire_jump_m: self.gps_reacquire_jump_m,
            stationary_wander: !self.no_gps_wander,
            urban_canyon_m: self.gps_urban_canyon_m,
            outages_s: self.gps_outage.clone(),
            duty_s: self.gps_duty_s,
            doppler: self.gps_doppler,
        };
        spec
    }
}

/// Arguments of `plasys simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub walk: WalkArgs,
    /// Output folder (created): imu.csv, gps.csv, frames.bin, truth.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The simulated module's notifications as they would arrive: each frame cut into BLE
/// payloads of the default MTU, arriving 2 ms after the frame's last sample.
/// Returns `(arrival_us, payload)`, arrival on the receiver's clock from the first sample.
pub fn notifications(walk: &SimWalk) -> Vec<(u64, Vec<u8>)> {
    let rate = f64::from(walk.device_info.sample_rate_hz);
    let frames = walk.frames(SAMPLES_PER_FRAME);
    let mut out = Vec::with_capacity(frames.len() * 2);
    for (k, frame) in frames.iter().enumerate() {
        let last_sample = ((k + 1) * SAMPLES_PER_FRAME).min(walk.raw.len()) as f64;
        let arrival_us = (last_sample / rate * 1e6) as u64 + 2_000;
        for chunk in notify_chunks_per_frame([frame], DEFAULT_MTU_PAYLOAD) {
            out.push((arrival_us, chunk));
        }
    }
    out
}

/// Writes the walk's notifications as a raw frame log.
pub fn write_frame_log(path: &Path, walk: &SimWalk) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut log = FrameLogWriter::new(std::io::BufWriter::new(file), &walk.device_info)?;
    for (arrival_us, bytes) in notifications(walk) {
        log.write_record(arrival_us, &bytes)?;
    }
    log.into_inner()?
        .flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn write_gps_csv(path: &Path, walk: &SimWalk) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    let doppler = walk.gps.iter().any(|f| f.velocity.is_some());
    let mut header = plasys_core::learn::gps_csv::COLUMNS.to_vec();
    if doppler {
        header.extend(plasys_core::learn::gps_csv::OPTIONAL_COLUMNS);
    }
    w.write_record(&header)?;
    let opt = |v: Option<f64>, digits: usize| v.map_or(String::new(), |x| format!("{x:.digits$}"));
    for f in &walk.gps {
        let mut rec = vec![
            format!("{:.3}", f.t_s),
            format!("{:.8}", f.lat_deg),
            format!("{:.8}", f.lon_deg),
            format!("{:.2}", f.alt_m),
            format!("{:.2}", f.h_acc_m),
        ];
        if doppler {
            let v = f.velocity;
            rec.extend([
                opt(v.map(|v| v.speed_mps), 3),
                opt(v.and_then(|v| v.bearing_deg), 2),
                opt(v.and_then(|v| v.speed_acc_mps), 3),
                opt(v.and_then(|v| v.bearing_acc_deg), 2),
            ]);
        }
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

/// Runs `plasys simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let spec = args.walk.spec();
    let walk = sim::simulate(&spec)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    write_samples_csv(&args.out.join("imu.csv"), &walk.samples)?;
    write_gps_csv(&args.out.join("gps.csv"), &walk)?;
    write_frame_log(&args.out.join("frames.bin"), &walk)?;
    let mut truth = serde_json::to_value(&walk.truth)?;
    if let Some(obj) = truth.as_object_mut() {
        obj.insert("gps_origin".into(), serde_json::json!({
            "lat_deg": walk.gps_origin[0], "lon_deg": walk.gps_origin[1], "alt_m": walk.gps_origin[2]
        }));
        obj.insert("spec".into(), serde_json::to_value(&spec)?);
        obj.insert("device_id".into(), walk.device_info.device_id_hex().into());
    }
    let truth_path = args.out.join("truth.json");
    std::fs::write(&truth_path, serde_json::to_string_pretty(&truth)?)
        .with_context(|| format!("cannot write {}", truth_path.display()))?;
    let summary = serde_json::json!({
        "out": args.out.display().to_string(),
        "samples": walk.samples.len(),
        "duration_s": walk.truth.duration_s,
        "distance_m": walk.truth.distance_m,
        "strides": walk.truth.strides,
        "steps": walk.truth.steps,
        "displacement_m": walk.truth.displacement_m,
        "gps_fixes": walk.gps.len(),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "simulated {} {} walk: {:.2} m in {} strides ({} steps), {:.1} s, {} samples at {} Hz, {} GPS fixes",
            spec.gait,
            spec.scenario,
            walk.truth.distance_m,
            walk.truth.strides,
            walk.truth.steps,
            walk.truth.duration_s,
            walk.samples.len(),
            spec.rate_hz,
            walk.gps.len()
        );
        println!(
            "wrote {}/{{imu.csv, gps.csv, frames.bin, truth.json}}",
            args.out.display()
        );
    }
    Ok(())
}
