//! Import flags shared by every command that reads a recording, and the loader behind them.

use std::path::Path;

use anyhow::Context;
use std::io::Read;

use plasys_core::protocol::framelog::FRAMELOG_MAGIC;
use plasys_core::recording::{
    decode_frame_log, import_csv, AccelUnit, ColumnMap, DecodedLog, GyroUnit, ImportOptions,
    ImportReport, Preset, Recording, TimeUnit,
};

/// How to read a recording file (CSV of any IMU).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ImportArgs {
    /// A known CSV layout instead of the flags below: plasys, ngimu, sensorconnect-scaled,
    /// sensorconnect-estimated, gaitmap-left, gaitmap-right.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["accel_unit", "gyro_unit", "time_unit", "rate_hz", "columns"])]
    pub preset: Option<Preset>,
    /// Accelerometer unit of the file: g or mps2.
    #[arg(long, value_name = "g|mps2", default_value = "mps2")]
    pub accel_unit: AccelUnit,
    /// Gyroscope unit of the file: dps or rads.
    #[arg(long, value_name = "dps|rads", default_value = "rads")]
    pub gyro_unit: GyroUnit,
    /// Time unit of the time column: s, ms or us.
    #[arg(long, value_name = "s|ms|us", default_value = "s")]
    pub time_unit: TimeUnit,
    /// Sample rate for files with no time column (sample i at i / R seconds), Hz.
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// Column names for foreign headers: `t=NAME,ax=NAME,ay=..,az=..,gx=..,gy=..,gz=..,fsr_heel=..,fsr_toe=..`.
    /// Multi-row headers join their rows with `/` (e.g. `ax=right_sensor/acc_x`); `#N` is the
    /// 0-based column N; a name also matches a column that ends with `:NAME`; `t=` means no time column.
    #[arg(long, value_name = "KEY=NAME,...")]
    pub columns: Option<ColumnMap>,
}

impl ImportArgs {
    /// The importer options these flags mean.
    pub fn options(&self) -> ImportOptions {
        if let Some(p) = self.preset {
            return p.options();
        }
        ImportOptions {
            accel_unit: self.accel_unit,
            gyro_unit: self.gyro_unit,
            time_unit: self.time_unit,
            rate_hz: self.rate_hz,
            columns: self.columns.clone(),
        }
    }
}

/// A loaded recording; `log` is set when the file was a raw frame log (its samples moved
/// into `recording`).
pub struct Loaded {
    /// The samples and the CSV import report (default for a frame log).
    pub recording: Recording,
    /// What decoding the frame log found (gaps, corrupt frames, truncation, saturation).
    pub log: Option<DecodedLog>,
}

/// Loads a recording file: a raw frame log (recognised by its magic bytes, e.g. the
/// simulator's `frames.bin`), or else a CSV read with the import flags.
pub fn load_recording(path: &Path, args: &ImportArgs) -> anyhow::Result<Loaded> {
    let open = || {
        std::fs::File::open(path)
            .map(std::io::BufReader::new)
            .with_context(|| format!("cannot open recording {}", path.display()))
    };
    let mut magic = [0u8; FRAMELOG_MAGIC.len()];
    let is_log = {
        let mut f = open()?;
        f.read_exact(&mut magic).is_ok() && magic == FRAMELOG_MAGIC
    };
    let name = path.display().to_string();
    if is_log {
        let mut log = decode_frame_log(open()?)
            .with_context(|| format!("{name}: cannot read the frame log"))?;
        if let Some(t) = &log.truncated {
            tracing::warn!("{name}: {t}; decoded everything before it");
        }
        let samples = std::mem::take(&mut log.samples);
        let recording = Recording {
            report: ImportReport {
                rows: samples.len(),
                has_force_sensors: samples.iter().any(|s| s.fsr_heel.is_some()),
                ..ImportReport::default()
            },
            samples,
        };
        return Ok(Loaded {
            recording,
            log: Some(log),
        });
    }
    let recording = import_csv(open()?, &name, &args.options())?;
    Ok(Loaded {
        recording,
        log: None,
    })
}
