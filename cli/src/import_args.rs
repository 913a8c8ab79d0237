//! Import flags shared by every command that reads a recording, and the loader behind them.

use std::path::Path;

use anyhow::Context;
use plasys_core::recording::{
    import_csv, AccelUnit, ColumnMap, GyroUnit, ImportOptions, Recording, TimeUnit,
};

/// How to read a recording file (CSV of any IMU).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ImportArgs {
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
        ImportOptions {
            accel_unit: self.accel_unit,
            gyro_unit: self.gyro_unit,
            time_unit: self.time_unit,
            rate_hz: self.rate_hz,
            columns: self.columns.clone(),
        }
    }
}

/// Loads a recording file: a CSV read with the import flags.
pub fn load_recording(path: &Path, args: &ImportArgs) -> anyhow::Result<Recording> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open recording {}", path.display()))?;
    let reader = std::io::BufReader::new(file);
    let name = path.display().to_string();
    let rec = import_csv(reader, &name, &args.options())?;
    Ok(rec)
}
