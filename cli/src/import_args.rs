//! Import flags shared by every command that reads a recording, and the loader behind them.

use std::path::Path;

use anyhow::Context;
use std::io::Read;

use plasys_core::protocol::framelog::FRAMELOG_MAGIC;
use plasys_core::recording::{
    unit_problems, AccelUnit, ColumnMap, CsvSamples, DecodedLog, FrameLogSamples, GyroUnit,
    ImportOptions, ImportReport, InspectReport, Inspector, Preset, TimeUnit, UnitProblem,
    UnitSource,
};
use plasys_core::types::ImuSample;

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

/// A recording file read one sample at a time (memory bounded whatever its size): a frame log
/// or a CSV, chosen as [`load_recording`] does.
pub enum SampleStream {
    /// A CSV read with the import flags.
    Csv {
        /// The reader.
        rows: Box<CsvSamples<std::io::BufReader<std::fs::File>>>,
        /// The options it was read with.
        opts: ImportOptions,
    },
    /// A raw frame log.
    Log(Box<FrameLogSamples<std::io::BufReader<std::fs::File>>>),
}

/// What a [`SampleStream`] found, once read to its end.
pub struct StreamEnd {
    /// The CSV import report (rows counted for a frame log).
    pub report: ImportReport,
    /// What decoding the frame log found (`samples` empty).
    pub log: Option<DecodedLog>,
}

impl SampleStream {
    /// Opens `path` (a frame log is recognised by its magic bytes).
    pub fn open(path: &Path, args: &ImportArgs) -> anyhow::Result<Self> {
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
            let log = FrameLogSamples::new(open()?)
                .with_context(|| format!("{name}: cannot read the frame log"))?;
            return Ok(SampleStream::Log(Box::new(log)));
        }
        let opts = args.options();
        let rows = CsvSamples::new(open()?, &name, &opts)?;
        Ok(SampleStream::Csv {
            rows: Box::new(rows),
            opts,
        })
    }

    /// The next sample, `None` at the end.
    pub fn next_sample(&mut self) -> anyhow::Result<Option<ImuSample>> {
        Ok(match self {
            SampleStream::Csv { rows, .. } => rows.next_sample()?,
            SampleStream::Log(log) => log.next_sample()?,
        })
    }

    /// Where its units came from, for [`unit_problems`].
    pub fn unit_source(&self) -> UnitSource<'_> {
        match self {
            SampleStream::Csv { rows, opts } => UnitSource::Csv {
                opts,
                time_column: rows.has_time_column(),
            },
            SampleStream::Log(_) => UnitSource::FrameLog,
        }
    }

    /// What the reading found (call after the last sample).
    pub fn finish(self, samples: usize, has_force_sensors: bool) -> StreamEnd {
        match self {
            SampleStream::Csv { rows, .. } => StreamEnd {
                report: rows.report().clone(),
                log: None,
            },
            SampleStream::Log(log) => {
                let log = log.finish();
                StreamEnd {
                    report: ImportReport {
                        rows: samples,
                        has_force_sensors,
                        ..ImportReport::default()
                    },
                    log: Some(log),
                }
            }
        }
    }
}

/// One streaming pass over a recording: its inspection and the unit problems found.
pub struct Checked {
    /// The inspection.
    pub report: InspectReport,
    /// Units that are probably wrong, with the advice for each.
    pub problems: Vec<(UnitProblem, String)>,
    /// What the reading found.
    pub end: StreamEnd,
}

/// Reads `path` once, streaming, and inspects it.
pub fn check_recording(path: &Path, args: &ImportArgs) -> anyhow::Result<Checked> {
    let mut stream = SampleStream::open(path, args)?;
    let mut ins = Inspector::new();
    let mut n = 0usize;
    let mut fsr = false;
    while let Some(s) = stream.next_sample()? {
        n += 1;
        fsr |= s.fsr_heel.is_some() || s.fsr_toe.is_some();
        ins.push(&s);
    }
    let (dropped_t, dropped_nan, dropped_imp) = match &stream {
        SampleStream::Csv { rows, .. } => {
            let r = rows.report();
            (
                r.dropped_timestamps,
                r.dropped_non_finite,
                r.dropped_impossible,
            )
        }
        SampleStream::Log(_) => (0, 0, 0),
    };
    let report = ins.finish(dropped_t, dropped_nan, dropped_imp);
    let problems = unit_problems(&report, stream.unit_source())
        .into_iter()
        .map(|p| {
            let advice = p.advice(stream.unit_source());
            (p, advice)
        })
        .collect();
    let end = stream.finish(n, fsr);
    if let Some(t) = end.log.as_ref().and_then(|l| l.truncated.as_ref()) {
        tracing::warn!("{}: {t}; decoded everything before it", path.display());
    }
    Ok(Checked {
        report,
        problems,
        end,
    })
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
