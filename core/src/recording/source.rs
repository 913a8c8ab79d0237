//! How a recording is read, in one place for every front end (the CLI's import flags, the phone
//! API's replay options): [`ImportChoice`] (a preset or explicit units, axes-to-columns and
//! rate, given as text and checked here), [`RecordingStream`] (a frame log recognised by its
//! magic bytes, else a CSV read with the choice, one sample at a time) and [`check_stream`]
//! (one streaming pass: the inspection and the unit problems, before any distance is trusted).
//!
//! Like the rest of [`crate::recording`], it opens no files: the caller hands in a reader.

use super::csv_import::{
    AccelUnit, ColumnMap, ColumnSpecError, CsvSamples, GyroUnit, ImportError, ImportOptions,
    ImportReport, TimeUnit, UnknownUnit,
};
use super::framelog_import::{DecodedLog, FrameLogSamples};
use super::inspect::{InspectReport, Inspector};
use super::presets::{Preset, UnknownPreset};
use super::sanity::{unit_problems, UnitProblem, UnitSource};
use crate::protocol::framelog::{FrameLogError, FRAMELOG_MAGIC};
use crate::types::ImuSample;
use std::io::BufRead;

/// Why an [`ImportChoice`] was refused (each names the option, what it expects and what it got).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChoiceError {
    /// An unknown preset name.
    #[error(transparent)]
    Preset(#[from] UnknownPreset),
    /// An unknown unit name.
    #[error(transparent)]
    Unit(#[from] UnknownUnit),
    /// A column map that does not parse.
    #[error("columns: {0}")]
    Columns(#[from] ColumnSpecError),
    /// A sample rate that is not a positive finite number.
    #[error("rate_hz must be a positive number of Hz, got {got}")]
    Rate {
        /// What was given.
        got: f64,
    },
    /// A preset given together with an explicit setting it already fixes.
    #[error("preset {preset} fixes the units, rate and columns itself; leave out {option}")]
    PresetConflict {
        /// The preset.
        preset: &'static str,
        /// The option given beside it.
        option: &'static str,
    },
}

/// How to read a CSV recording, as a user chose it: a [`Preset`] (a known IMU's layout), or
/// explicit units, rate and columns (each defaulting to PLASYS's own layout: m/s^2, rad/s, s,
/// the default column names). A preset excludes the explicit settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportChoice {
    /// A known layout.
    pub preset: Option<Preset>,
    /// Accelerometer unit (default m/s^2).
    pub accel_unit: Option<AccelUnit>,
    /// Gyroscope unit (default rad/s).
    pub gyro_unit: Option<GyroUnit>,
    /// Unit of the time column (default s).
    pub time_unit: Option<TimeUnit>,
    /// Sample rate for files without a time column, Hz.
    pub rate_hz: Option<f64>,
    /// Which column holds which quantity (foreign headers).
    pub columns: Option<ColumnMap>,
}

/// The text form of an [`ImportChoice`] (what a user types; the CLI's flags and the phone
/// API's replay options have these names). `None` or an empty string: not given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImportChoiceText<'a> {
    /// Preset name: plasys, ngimu, sensorconnect-scaled, ... ([`Preset::ALL`]).
    pub preset: Option<&'a str>,
    /// `g` or `mps2`.
    pub accel_unit: Option<&'a str>,
    /// `dps` or `rads`.
    pub gyro_unit: Option<&'a str>,
    /// `s`, `ms` or `us`.
    pub time_unit: Option<&'a str>,
    /// Hz.
    pub rate_hz: Option<f64>,
    /// `t=NAME,ax=NAME,...` (see [`ColumnMap`]).
    pub columns: Option<&'a str>,
}

fn given(s: Option<&str>) -> Option<&str> {
    s.map(str::trim).filter(|s| !s.is_empty())
}

impl ImportChoice {
    /// Parses and checks the text form.
    ///
    /// # Errors
    /// [`ChoiceError`] naming the option: unknown preset or unit, bad columns or rate, or a
    /// preset given with an explicit setting.
    pub fn parse(text: &ImportChoiceText<'_>) -> Result<Self, ChoiceError> {
        let choice = Self {
            preset: given(text.preset).map(str::parse).transpose()?,
            accel_unit: given(text.accel_unit).map(str::parse).transpose()?,
            gyro_unit: given(text.gyro_unit).map(str::parse).transpose()?,
            time_unit: given(text.time_unit).map(str::parse).transpose()?,
            rate_hz: text.rate_hz,
            columns: given(text.columns).map(str::parse).transpose()?,
        };
        choice.check()?;
        Ok(choice)
    }

    /// Checks a choice built from typed values.
    ///
    /// # Errors
    /// [`ChoiceError::Rate`], [`ChoiceError::PresetConflict`].
    pub fn check(&self) -> Result<(), ChoiceError> {
        if let Some(r) = self.rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(ChoiceError::Rate { got: r });
            }
        }
        if let Some(p) = self.preset {
            let explicit = [
                (self.accel_unit.is_some(), "accel_unit"),
                (self.gyro_unit.is_some(), "gyro_unit"),
                (self.time_unit.is_some(), "time_unit"),
                (self.rate_hz.is_some(), "rate_hz"),
                (self.columns.is_some(), "columns"),
            ];
            if let Some((_, option)) = explicit.iter().find(|(set, _)| *set) {
                return Err(ChoiceError::PresetConflict {
                    preset: p.name(),
                    option,
                });
            }
        }
        Ok(())
    }

    /// The importer options it means.
    pub fn options(&self) -> ImportOptions {
        if let Some(p) = self.preset {
            return p.options();
        }
        ImportOptions {
            accel_unit: self.accel_unit.unwrap_or_default(),
            gyro_unit: self.gyro_unit.unwrap_or_default(),
            time_unit: self.time_unit.unwrap_or_default(),
            rate_hz: self.rate_hz,
            columns: self.columns.clone(),
        }
    }
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The CSV import failed (row and column in the message).
    #[error(transparent)]
    Csv(#[from] ImportError),
    /// The frame log could not be read.
    #[error("{name}: cannot read the frame log: {source}")]
    FrameLog {
        /// The recording's name.
        name: String,
        /// What the reader said.
        #[source]
        source: FrameLogError,
    },
    /// Reading the first bytes failed.
    #[error("{name}: cannot read: {source}")]
    Io {
        /// The recording's name.
        name: String,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
}

/// True when `reader` starts with the frame log's magic bytes (looked at, not consumed).
///
/// # Errors
/// The reader's error.
pub fn is_frame_log<R: BufRead>(reader: &mut R) -> std::io::Result<bool> {
    let head = reader.fill_buf()?;
    Ok(head.len() >= FRAMELOG_MAGIC.len() && head[..FRAMELOG_MAGIC.len()] == FRAMELOG_MAGIC)
}

/// A recording read one sample at a time (memory bounded whatever its size): a frame log when
/// it starts with the frame log's magic bytes, else a CSV read with the import options.
#[derive(Debug)]
pub enum RecordingStream<R: BufRead> {
    /// A CSV.
    Csv {
        /// The reader.
        rows: Box<CsvSamples<R>>,
        /// The options it is read with.
        opts: Box<ImportOptions>,
    },
    /// A raw frame log.
    Log(Box<FrameLogSamples<R>>),
}

/// What a [`RecordingStream`] found, once read to its end.
#[derive(Clone, Debug)]
pub struct StreamEnd {
    /// The CSV import report (rows counted for a frame log).
    pub report: ImportReport,
    /// What decoding the frame log found (`samples` empty).
    pub log: Option<DecodedLog>,
}

impl<R: BufRead> RecordingStream<R> {
    /// Starts reading `reader` (named `name` in messages).
    ///
    /// # Errors
    /// [`SourceError`] when the header cannot be read.
    pub fn new(mut reader: R, name: &str, opts: &ImportOptions) -> Result<Self, SourceError> {
        let log = is_frame_log(&mut reader).map_err(|source| SourceError::Io {
            name: name.to_owned(),
            source,
        })?;
        if log {
            let log = FrameLogSamples::new(reader).map_err(|source| SourceError::FrameLog {
                name: name.to_owned(),
                source,
            })?;
            return Ok(Self::Log(Box::new(log)));
        }
        Ok(Self::Csv {
            rows: Box::new(CsvSamples::new(reader, name, opts)?),
            opts: Box::new(opts.clone()),
        })
    }

    /// The next sample, `None` at the end.
    ///
    /// # Errors
    /// A CSV row that does not parse; a frame log that cannot be read on.
    pub fn next_sample(&mut self) -> Result<Option<ImuSample>, SourceError> {
        Ok(match self {
            Self::Csv { rows, .. } => rows.next_sample()?,
            Self::Log(log) => log.next_sample().map_err(|source| SourceError::FrameLog {
                name: "frame log".to_owned(),
                source,
            })?,
        })
    }

    /// Where its units came from, for [`unit_problems`].
    pub fn unit_source(&self) -> UnitSource<'_> {
        match self {
            Self::Csv { rows, opts } => UnitSource::Csv {
                opts,
                time_column: rows.has_time_column(),
            },
            Self::Log(_) => UnitSource::FrameLog,
        }
    }

    /// Samples dropped by the importer so far: (bad timestamps, non-finite, impossible).
    pub fn dropped(&self) -> (usize, usize, usize) {
        match self {
            Self::Csv { rows, .. } => {
                let r = rows.report();
                (
                    r.dropped_timestamps,
                    r.dropped_non_finite,
                    r.dropped_impossible,
                )
            }
            Self::Log(_) => (0, 0, 0),
        }
    }

    /// What the reading found (call after the last sample; `samples` and
    /// `has_force_sensors` as the caller counted them, for a frame log's report).
    pub fn finish(self, samples: usize, has_force_sensors: bool) -> StreamEnd {
        match self {
            Self::Csv { rows, .. } => StreamEnd {
                report: rows.report().clone(),
                log: None,
            },
            Self::Log(log) => StreamEnd {
                report: ImportReport {
                    rows: samples,
                    has_force_sensors,
                    ..ImportReport::default()
                },
                log: Some(log.finish()),
            },
        }
    }
}

/// One streaming pass over a recording: its inspection and the unit problems found.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The inspection.
    pub report: InspectReport,
    /// Units that are probably wrong, each with the advice (which option to set to what).
    pub problems: Vec<(UnitProblem, String)>,
    /// What the reading found.
    pub end: StreamEnd,
}

impl Checked {
    /// The problems as sentences (`problem; advice`), for a refusal or a warning.
    pub fn problem_lines(&self) -> Vec<String> {
        self.problems
            .iter()
            .map(|(p, advice)| format!("{p}; {advice}"))
            .collect()
    }
}

/// Reads the whole stream once and inspects it (nothing kept but the report).
///
/// # Errors
/// See [`RecordingStream::next_sample`].
pub fn check_stream<R: BufRead>(mut stream: RecordingStream<R>) -> Result<Checked, SourceError> {
    let mut ins = Inspector::new();
    let mut n = 0usize;
    let mut fsr = false;
    while let Some(s) = stream.next_sample()? {
        n += 1;
        fsr |= s.fsr_heel.is_some() || s.fsr_toe.is_some();
        ins.push(&s);
    }
    let (dropped_t, dropped_nan, dropped_imp) = stream.dropped();
    let report = ins.finish(dropped_t, dropped_nan, dropped_imp);
    let problems = unit_problems(&report, stream.unit_source())
        .into_iter()
        .map(|p| {
            let advice = p.advice(stream.unit_source());
            (p, advice)
        })
        .collect();
    let end = stream.finish(n, fsr);
    Ok(Checked {
        report,
        problems,
        end,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text<'a>(f: impl FnOnce(&mut ImportChoiceText<'a>)) -> ImportChoiceText<'a> {
        let mut t = ImportChoiceText::default();
        f(&mut t);
        t
    }

    #[test]
    fn choices_parse_with_defaults_and_refuse_nonsense_naming_the_option() {
        let plain = ImportChoice::parse(&ImportChoiceText::default()).expect("empty");
        assert_eq!(plain.options(), ImportOptions::default());
        let c = ImportChoice::parse(&text(|t| {
            t.accel_unit = Some("g");
            t.gyro_unit = Some("dps");
            t.time_unit = Some(" ms ");
            t.columns = Some("t=time,ax=a1,ay=a2,az=a3,gx=g1,gy=g2,gz=g3");
        }))
        .expect("explicit");
        let o = c.options();
        assert_eq!(
            (o.accel_unit, o.gyro_unit, o.time_unit),
            (AccelUnit::G, GyroUnit::Dps, TimeUnit::Ms)
        );
        assert!(o.columns.is_some());
        let p = ImportChoice::parse(&text(|t| t.preset = Some("ngimu"))).expect("preset");
        assert_eq!(p.options(), Preset::Ngimu.options());
        // Empty strings are "not given".
        assert_eq!(
            ImportChoice::parse(&text(|t| {
                t.preset = Some("ngimu");
                t.accel_unit = Some("");
            }))
            .expect("blank"),
            p
        );

        let e =
            ImportChoice::parse(&text(|t| t.accel_unit = Some("furlongs"))).expect_err("refused");
        assert!(e.to_string().contains("\"furlongs\"") && e.to_string().contains("g, mps2"));
        let e = ImportChoice::parse(&text(|t| t.preset = Some("nope"))).expect_err("refused");
        assert!(e.to_string().contains("ngimu"), "{e}");
        let e = ImportChoice::parse(&text(|t| {
            t.preset = Some("ngimu");
            t.time_unit = Some("ms");
        }))
        .expect_err("refused");
        assert_eq!(
            e,
            ChoiceError::PresetConflict {
                preset: "ngimu",
                option: "time_unit"
            }
        );
        for r in [0.0, -5.0, f64::NAN] {
            let e = ImportChoice::parse(&text(|t| t.rate_hz = Some(r))).expect_err("refused");
            assert!(matches!(e, ChoiceError::Rate { .. }), "{e}");
        }
        assert!(ImportChoice::parse(&text(|t| t.columns = Some("ax"))).is_err());
    }

    fn csv(rows: usize, dt: f64, accel_z: f64) -> String {
        let mut s = String::from("t_s,ax,ay,az,gx,gy,gz\n");
        for i in 0..rows {
            s.push_str(&format!("{},0,0,{accel_z},0,0,0\n", i as f64 * dt));
        }
        s
    }

    #[test]
    fn a_stream_reads_csv_and_the_check_names_the_wrong_unit() {
        let good = csv(800, 0.01, 9.81);
        let stream = RecordingStream::new(good.as_bytes(), "good.csv", &ImportOptions::default())
            .expect("opens");
        assert!(matches!(stream, RecordingStream::Csv { .. }));
        let checked = check_stream(stream).expect("reads");
        assert_eq!(checked.report.samples, 800);
        assert!(checked.problems.is_empty(), "{:?}", checked.problem_lines());

        // Times in ms read as s: the rate is implausible and the advice names time_unit ms.
        let ms = csv(800, 10.0, 9.81);
        let checked = check_stream(
            RecordingStream::new(ms.as_bytes(), "ms.csv", &ImportOptions::default())
                .expect("opens"),
        )
        .expect("reads");
        let lines = checked.problem_lines().join("\n");
        assert!(lines.contains("ms"), "{lines}");
        // With the right option it is clean.
        let opts = ImportChoice::parse(&text(|t| t.time_unit = Some("ms")))
            .expect("ms")
            .options();
        let checked =
            check_stream(RecordingStream::new(ms.as_bytes(), "ms.csv", &opts).expect("opens"))
                .expect("reads");
        assert!(checked.problems.is_empty(), "{:?}", checked.problem_lines());
    }

    #[test]
    fn a_frame_log_is_recognised_by_its_magic_whatever_the_options() {
        let walk = crate::sim::simulate(&crate::sim::WalkSpec::new(
            crate::sim::Scenario::Straight,
            3.0,
            crate::sim::Gait::Normal,
            1,
        ))
        .expect("walk");
        let mut w = crate::protocol::framelog::FrameLogWriter::new(Vec::new(), &walk.device_info)
            .expect("header");
        for (i, f) in walk.frames(4).iter().enumerate() {
            w.write_record(i as u64 * 10_000, f).expect("record");
        }
        let log = w.into_inner().expect("log");
        let opts = Preset::Ngimu.options();
        let mut stream = RecordingStream::new(&log[..], "walk.bin", &opts).expect("opens");
        assert!(matches!(stream, RecordingStream::Log(_)));
        let mut n = 0;
        while stream.next_sample().expect("sample").is_some() {
            n += 1;
        }
        assert_eq!(n, walk.raw.len());
        // Not a frame log, not a CSV either: the CSV error says where.
        let junk = b"PLASYS\x00nothing".to_vec();
        assert!(RecordingStream::new(&junk[..], "junk", &ImportOptions::default()).is_err());
    }
}
