//! Import flags shared by every command that reads a recording, and the loader behind them.
//! The flags mean what `plasys_core::recording::ImportChoice` says (the phone API's replay
//! options use the same code); this file only opens the file.

use std::path::Path;

use anyhow::Context;

use plasys_core::protocol::DeviceInfo;
use plasys_core::recording::{
    check_stream, AccelUnit, ColumnMap, GyroUnit, ImportChoice, ImportOptions, Preset,
    RecordingStream, TimeUnit,
};
use plasys_core::types::ImuSample;

pub use plasys_core::recording::Checked;

/// How to read a recording file (CSV of any IMU).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ImportArgs {
    /// A known CSV layout instead of the flags below: plasys, ngimu, sensorconnect-scaled,
    /// sensorconnect-estimated, gaitmap-left, gaitmap-right.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["accel_unit", "gyro_unit", "time_unit", "rate_hz", "columns"])]
    pub preset: Option<Preset>,
    /// Accelerometer unit of the file: g or mps2 (default mps2).
    #[arg(long, value_name = "g|mps2")]
    pub accel_unit: Option<AccelUnit>,
    /// Gyroscope unit of the file: dps or rads (default rads).
    #[arg(long, value_name = "dps|rads")]
    pub gyro_unit: Option<GyroUnit>,
    /// Time unit of the time column: s, ms or us (default s).
    #[arg(long, value_name = "s|ms|us")]
    pub time_unit: Option<TimeUnit>,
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
    /// The import choice these flags make (checked: a bad rate, a preset with explicit flags).
    ///
    /// # Errors
    /// The choice's error, naming the flag.
    pub fn choice(&self) -> anyhow::Result<ImportChoice> {
        let c = ImportChoice {
            preset: self.preset,
            accel_unit: self.accel_unit,
            gyro_unit: self.gyro_unit,
            time_unit: self.time_unit,
            rate_hz: self.rate_hz,
            columns: self.columns.clone(),
        };
        c.check()?;
        Ok(c)
    }

    /// The importer options these flags mean.
    ///
    /// # Errors
    /// See [`Self::choice`].
    pub fn options(&self) -> anyhow::Result<ImportOptions> {
        Ok(self.choice()?.options())
    }
}

/// A recording file read one sample at a time (memory bounded whatever its size).
pub type SampleStream = RecordingStream<std::io::BufReader<std::fs::File>>;

/// Opens `path` for streaming: a frame log (recognised by its magic bytes) or a CSV read with
/// the import flags.
pub fn open_stream(path: &Path, args: &ImportArgs) -> anyhow::Result<SampleStream> {
    let opts = args.options()?;
    let file = std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .with_context(|| format!("cannot open recording {}", path.display()))?;
    Ok(RecordingStream::new(
        file,
        &path.display().to_string(),
        &opts,
    )?)
}

/// Reads `path` once, streaming, and inspects it.
pub fn check_recording(path: &Path, args: &ImportArgs) -> anyhow::Result<Checked> {
    let checked = check_stream(open_stream(path, args)?)?;
    if let Some(t) = checked.end.log.as_ref().and_then(|l| l.truncated.as_ref()) {
        tracing::warn!("{}: {t}; decoded everything before it", path.display());
    }
    Ok(checked)
}

/// `v` with `decimals` decimals, or in scientific notation when that would print more than 7
/// digits before the point (no 309-digit numbers).
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() < 1e7 {
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The shoe module a recording came from: its device id (16 hex digits, the profile key) when
/// the file is a frame log (its header carries the module's device info); `None` for CSV.
pub fn recording_module(checked: &Checked) -> Option<String> {
    recording_device(checked).map(DeviceInfo::device_id_hex)
}

/// The device info of the module a frame log was recorded from (`None` for CSV).
pub fn recording_device(checked: &Checked) -> Option<&DeviceInfo> {
    checked.end.log.as_ref().map(|l| &l.device_info)
}

/// Every sample of a recording in memory, after the same unit checks as `replay` (refused when
/// the units look wrong), with the recording's module ([`recording_module`]): for commands
/// that need the whole walk at once (`calibrate`), and the module's device info for a frame
/// log. A recording is a walk of minutes to hours (an hour at 400 Hz: about 100 MB).
pub fn load_recording(
    path: &Path,
    args: &ImportArgs,
) -> anyhow::Result<(Vec<ImuSample>, Option<DeviceInfo>)> {
    let checked = check_recording(path, args)?;
    let module = recording_device(&checked).cloned();
    if let Some((problem, advice)) = checked.problems.first() {
        anyhow::bail!(
            "{}: the units look wrong: {problem}; {advice}",
            path.display()
        );
    }
    let mut stream = open_stream(path, args)?;
    let mut samples = Vec::new();
    while let Some(s) = stream.next_sample()? {
        samples.push(s);
    }
    Ok((samples, module))
}
