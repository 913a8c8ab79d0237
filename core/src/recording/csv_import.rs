//! CSV import of IMU recordings, ours and other IMUs'.
//!
//! The default layout is PLASYS's own: a header row `t_s,ax,ay,az,gx,gy,gz[,fsr_heel,fsr_toe]`
//! in s, m/s^2, rad/s and ADC counts. Other IMUs' files load with options only:
//!
//! - units: [`AccelUnit`] (`g` or `mps2`), [`GyroUnit`] (`dps` or `rads`), [`TimeUnit`]
//!   (`s`, `ms`, `us`), converted once, here;
//! - no time column: a fixed `rate_hz`, sample `i` at `i / rate_hz`;
//! - foreign headers: a [`ColumnMap`] (`t=NAME,ax=NAME,...`). Multi-row headers (e.g. a
//!   sensor row above an axis row) are detected (every leading row that is not all numbers is a
//!   header row) and their cells joined with `/`, so `ax=right_sensor/acc_x` names the column
//!   whose first header row says `right_sensor` and second says `acc_x`. A name may also be a
//!   0-based column index `#N`, and it matches, in this order: the exact name, the name ignoring
//!   ASCII case, or the one column whose name ends with `<separator>NAME` (separators `:`, `/`,
//!   `.`, space), so `ax=scaledAccelX` finds `inertial-6253.76535:scaledAccelX`.
//!
//! Rows whose timestamp repeats or goes backwards are dropped and counted, not fatal; so are
//! rows with a non-finite (NaN, inf) value. Anything else that is not a number is an error that
//! names the file, the line and the column.

use std::fmt;
use std::io::Read;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::types::{ImuSample, STANDARD_GRAVITY_MPS2};

/// Unit of the accelerometer columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum AccelUnit {
    /// Standard gravities (multiplied by 9.80665).
    G,
    /// m/s^2 (the default).
    #[default]
    Mps2,
}

/// Unit of the gyroscope columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum GyroUnit {
    /// Degrees per second.
    Dps,
    /// Radians per second (the default).
    #[default]
    Rads,
}

/// Unit of the time column.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TimeUnit {
    /// Seconds (the default).
    #[default]
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
}

/// A unit name that is not one of the accepted ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} unit {got:?}; expected one of: {expected}")]
pub struct UnknownUnit {
    /// Which unit (accelerometer, gyroscope, time).
    pub what: &'static str,
    /// What was given.
    pub got: String,
    /// The accepted names.
    pub expected: &'static str,
}

impl FromStr for AccelUnit {
    type Err = UnknownUnit;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "g" => Ok(AccelUnit::G),
            "mps2" | "m/s2" | "m/s^2" => Ok(AccelUnit::Mps2),
            _ => Err(UnknownUnit {
                what: "accelerometer",
                got: s.to_owned(),
                expected: "g, mps2",
            }),
        }
    }
}

impl FromStr for GyroUnit {
    type Err = UnknownUnit;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "dps" | "deg/s" => Ok(GyroUnit::Dps),
            "rads" | "rad/s" => Ok(GyroUnit::Rads),
            _ => Err(UnknownUnit {
                what: "gyroscope",
                got: s.to_owned(),
                expected: "dps, rads",
            }),
        }
    }
}

impl FromStr for TimeUnit {
    type Err = UnknownUnit;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "s" => Ok(TimeUnit::S),
            "ms" => Ok(TimeUnit::Ms),
            "us" => Ok(TimeUnit::Us),
            _ => Err(UnknownUnit {
                what: "time",
                got: s.to_owned(),
                expected: "s, ms, us",
            }),
        }
    }
}

impl AccelUnit {
    fn to_mps2(self) -> f64 {
        match self {
            AccelUnit::G => STANDARD_GRAVITY_MPS2,
            AccelUnit::Mps2 => 1.0,
        }
    }
}

impl GyroUnit {
    fn to_rad_s(self) -> f64 {
        match self {
            GyroUnit::Dps => std::f64::consts::PI / 180.0,
            GyroUnit::Rads => 1.0,
        }
    }
}

impl TimeUnit {
    fn to_s(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
        }
    }
}

/// Which column holds which quantity. `None` for `t` means "no time column" (then a rate is
/// needed); `None` for a force sensor means the recording has none.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ColumnMap {
    /// Time column.
    pub t: Option<String>,
    /// Accelerometer x, y, z columns.
    pub accel: [String; 3],
    /// Gyroscope x, y, z columns.
    pub gyro: [String; 3],
    /// Heel force sensor column.
    pub fsr_heel: Option<String>,
    /// Toe force sensor column.
    pub fsr_toe: Option<String>,
}

impl Default for ColumnMap {
    fn default() -> Self {
        Self {
            t: Some("t_s".to_owned()),
            accel: ["ax", "ay", "az"].map(str::to_owned),
            gyro: ["gx", "gy", "gz"].map(str::to_owned),
            fsr_heel: Some("fsr_heel".to_owned()),
            fsr_toe: Some("fsr_toe".to_owned()),
        }
    }
}

impl ColumnMap {
    /// The layout of PLASYS's sample export (`plasys trips export --format csv-samples`, the
    /// phone API's `CSV_SAMPLES`): `t_s, accel_{x,y,z}_mps2, gyro_{x,y,z}_rad_s, fsr_heel,
    /// fsr_toe`, SI units. Read without options when the default layout's names are absent,
    /// so an export replays as it is.
    pub fn sample_export() -> Self {
        Self {
            t: Some("t_s".to_owned()),
            accel: ["accel_x_mps2", "accel_y_mps2", "accel_z_mps2"].map(str::to_owned),
            gyro: ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"].map(str::to_owned),
            fsr_heel: Some("fsr_heel".to_owned()),
            fsr_toe: Some("fsr_toe".to_owned()),
        }
    }
}

/// A `--columns` specification that could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ColumnSpecError {
    /// An item is not `key=NAME`.
    #[error(
        "column item {item:?} is not KEY=NAME (keys: t, ax, ay, az, gx, gy, gz, fsr_heel, fsr_toe)"
    )]
    NotKeyValue {
        /// The item.
        item: String,
    },
    /// An unknown key.
    #[error(
        "unknown column key {key:?}; expected one of: t, ax, ay, az, gx, gy, gz, fsr_heel, fsr_toe"
    )]
    UnknownKey {
        /// The key.
        key: String,
    },
}

impl FromStr for ColumnMap {
    type Err = ColumnSpecError;

    /// Parses `t=NAME,ax=NAME,...`. Keys not given keep their default names; `t=` (empty)
    /// means no time column, `fsr_heel=`/`fsr_toe=` no force sensor.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut map = ColumnMap::default();
        for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (key, name) = item
                .split_once('=')
                .ok_or_else(|| ColumnSpecError::NotKeyValue {
                    item: item.to_owned(),
                })?;
            let name = name.trim().to_owned();
            let opt = || (!name.is_empty()).then(|| name.clone());
            match key.trim() {
                "t" => map.t = opt(),
                "ax" => map.accel[0] = name,
                "ay" => map.accel[1] = name,
                "az" => map.accel[2] = name,
                "gx" => map.gyro[0] = name,
                "gy" => map.gyro[1] = name,
                "gz" => map.gyro[2] = name,
                "fsr_heel" => map.fsr_heel = opt(),
                "fsr_toe" => map.fsr_toe = opt(),
                other => {
                    return Err(ColumnSpecError::UnknownKey {
                        key: other.to_owned(),
                    })
                }
            }
        }
        Ok(map)
    }
}

/// How to read a CSV recording.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImportOptions {
    /// Accelerometer unit.
    pub accel_unit: AccelUnit,
    /// Gyroscope unit.
    pub gyro_unit: GyroUnit,
    /// Time unit.
    pub time_unit: TimeUnit,
    /// Fixed sample rate, Hz: used when there is no time column (and then required).
    pub rate_hz: Option<f64>,
    /// Column names; `None` = the default PLASYS layout.
    pub columns: Option<ColumnMap>,
}

/// What the import noticed, beside the samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImportReport {
    /// Data rows read (header rows excluded).
    pub rows: usize,
    /// Header rows found at the top of the file.
    pub header_rows: usize,
    /// Rows dropped because their timestamp repeated or went backwards.
    pub dropped_timestamps: usize,
    /// File line (1-based) of the first such row.
    pub first_dropped_timestamp_line: Option<u64>,
    /// Rows dropped because a value was NaN or infinite.
    pub dropped_non_finite: usize,
    /// File line (1-based) of the first such row.
    pub first_non_finite_line: Option<u64>,
    /// Rows dropped because a value is beyond any sensor's range (see [`MAX_ABS_ACCEL_MPS2`]
    /// and its siblings), e.g. 1e308.
    pub dropped_impossible: usize,
    /// File line (1-based) of the first such row.
    pub first_impossible_line: Option<u64>,
    /// What was impossible in that row (line, quantity, value).
    pub first_impossible: Option<String>,
    /// The column name each quantity was read from (`t`, `ax`, ...), as found in the file.
    pub resolved_columns: Vec<(String, String)>,
    /// True when the recording has force sensor columns.
    pub has_force_sensors: bool,
}

/// A recording loaded into memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Samples in SI units, time from the first kept sample (t_s = 0), strictly increasing.
    pub samples: Vec<ImuSample>,
    /// What the import noticed.
    pub report: ImportReport,
}

/// Why a CSV recording could not be read. Every variant names the source.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The CSV layer failed (bad UTF-8, I/O) at a position.
    #[error("{source_name}: line {line}, byte {byte}: {message}")]
    Csv {
        /// File (or stream) name.
        source_name: String,
        /// 1-based line.
        line: u64,
        /// Byte offset from the start of the file.
        byte: u64,
        /// What the CSV reader said.
        message: String,
    },
    /// The file has no header row or no data rows.
    #[error("{source_name}: {what}")]
    Empty {
        /// File name.
        source_name: String,
        /// What is missing.
        what: &'static str,
    },
    /// A named column is not in the header.
    #[error("{source_name}: no column {wanted:?} for {quantity} in the header (columns: {available}); use --columns {quantity}=NAME")]
    MissingColumn {
        /// File name.
        source_name: String,
        /// Which quantity (t, ax, ...).
        quantity: String,
        /// The name looked for.
        wanted: String,
        /// The header's names, comma separated (cut if long).
        available: String,
    },
    /// A column name matches several columns.
    #[error(
        "{source_name}: column name {wanted:?} for {quantity} is ambiguous: it matches {matches}"
    )]
    AmbiguousColumn {
        /// File name.
        source_name: String,
        /// Which quantity.
        quantity: String,
        /// The name looked for.
        wanted: String,
        /// The matching names.
        matches: String,
    },
    /// No time column and no rate.
    #[error("{source_name}: no time column (looked for {wanted:?}); give --rate-hz R, or --columns t=NAME")]
    NoTime {
        /// File name.
        source_name: String,
        /// The name looked for.
        wanted: String,
    },
    /// A rate that is not a positive finite number.
    #[error("rate {got} Hz is not a positive number")]
    BadRate {
        /// The rate given.
        got: f64,
    },
    /// Every data row was dropped (repeated timestamps, NaN, impossible values).
    #[error(
        "{source_name}: no usable data rows: all {rows} were dropped ({dropped_timestamps} repeated or backward timestamps, {dropped_non_finite} NaN/inf, {dropped_impossible} physically impossible{}{first_impossible})",
        if first_impossible.is_empty() { "" } else { "; first: " }
    )]
    NoUsableRows {
        /// File name.
        source_name: String,
        /// Data rows read.
        rows: usize,
        /// Dropped for their timestamps.
        dropped_timestamps: usize,
        /// Dropped for NaN/inf.
        dropped_non_finite: usize,
        /// Dropped as physically impossible.
        dropped_impossible: usize,
        /// The first impossible value (line and what), empty if none.
        first_impossible: String,
    },
    /// A cell that is not a number.
    #[error(
        "{source_name}: line {line}, column {column} ({column_name}): {value:?} is not a number{}",
        if *time_column { TIME_COLUMN_HINT } else { "" }
    )]
    NotANumber {
        /// File name.
        source_name: String,
        /// 1-based line.
        line: u64,
        /// 1-based column.
        column: usize,
        /// The column's header name.
        column_name: String,
        /// The cell as found (cut if long).
        value: String,
        /// True when the cell is in the time column (the message then says what to do).
        time_column: bool,
    },
    /// A row shorter than the columns needed.
    #[error(
        "{source_name}: line {line}: {got} fields, but column {column} ({column_name}) is needed"
    )]
    ShortRow {
        /// File name.
        source_name: String,
        /// 1-based line.
        line: u64,
        /// Fields found.
        got: usize,
        /// 1-based column needed.
        column: usize,
        /// Its header name.
        column_name: String,
    },
}

/// Advice appended to [`ImportError::NotANumber`] in the time column.
const TIME_COLUMN_HINT: &str = "; the time column must hold numbers (give its unit with \
     --time-unit), or use --columns t= --rate-hz R to ignore it";

/// Columns resolved to indices.
struct Resolved {
    t: Option<usize>,
    accel: [usize; 3],
    gyro: [usize; 3],
    fsr_heel: Option<usize>,
    fsr_toe: Option<usize>,
}

fn is_number(cell: &str) -> bool {
    let c = cell.trim();
    !c.is_empty() && c.parse::<f64>().is_ok()
}

/// A header row is a leading row that is not entirely numbers (empty cells allowed in
/// headers; an all-empty row also counts as a header row).
fn looks_like_header(record: &csv::StringRecord) -> bool {
    !record.iter().all(is_number)
}

fn cut(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_owned()
    } else {
        let mut out: String = s.chars().take(max).collect();
        out.push('…');
        out
    }
}

fn find_column(
    names: &[String],
    wanted: &str,
    quantity: &str,
    source_name: &str,
) -> Result<Option<usize>, ImportError> {
    if let Some(index) = wanted.strip_prefix('#') {
        if let Ok(i) = index.parse::<usize>() {
            return Ok((i < names.len()).then_some(i));
        }
    }
    if let Some(i) = names.iter().position(|n| n == wanted) {
        return Ok(Some(i));
    }
    let ci: Vec<usize> = (0..names.len())
        .filter(|&i| names[i].eq_ignore_ascii_case(wanted))
        .collect();
    if ci.len() == 1 {
        return Ok(Some(ci[0]));
    }
    let lw = wanted.to_ascii_lowercase();
    let suffix: Vec<usize> = (0..names.len())
        .filter(|&i| {
            let n = names[i].to_ascii_lowercase();
            n.len() > lw.len()
                && n.ends_with(&lw)
                && n[..n.len() - lw.len()].ends_with([':', '/', '.', ' '])
        })
        .collect();
    match suffix.len() {
        0 => Ok(None),
        1 => Ok(Some(suffix[0])),
        _ => Err(ImportError::AmbiguousColumn {
            source_name: source_name.to_owned(),
            quantity: quantity.to_owned(),
            wanted: wanted.to_owned(),
            matches: cut(
                &suffix
                    .iter()
                    .map(|&i| names[i].as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                300,
            ),
        }),
    }
}

fn resolve(
    names: &[String],
    map: &ColumnMap,
    source_name: &str,
    rate_given: bool,
) -> Result<Resolved, ImportError> {
    let available = || cut(&names.join(", "), 400);
    let required = |wanted: &str, quantity: &str| -> Result<usize, ImportError> {
        find_column(names, wanted, quantity, source_name)?.ok_or_else(|| {
            ImportError::MissingColumn {
                source_name: source_name.to_owned(),
                quantity: quantity.to_owned(),
                wanted: wanted.to_owned(),
                available: available(),
            }
        })
    };
    let t = match (&map.t, rate_given) {
        // A fixed rate wins over a time column only when the user asked for no time column.
        (Some(name), _) => match find_column(names, name, "t", source_name)? {
            Some(i) => Some(i),
            None if rate_given => None,
            None => {
                return Err(ImportError::NoTime {
                    source_name: source_name.to_owned(),
                    wanted: name.clone(),
                })
            }
        },
        (None, true) => None,
        (None, false) => {
            return Err(ImportError::NoTime {
                source_name: source_name.to_owned(),
                wanted: String::new(),
            })
        }
    };
    let accel = [
        required(&map.accel[0], "ax")?,
        required(&map.accel[1], "ay")?,
        required(&map.accel[2], "az")?,
    ];
    let gyro = [
        required(&map.gyro[0], "gx")?,
        required(&map.gyro[1], "gy")?,
        required(&map.gyro[2], "gz")?,
    ];
    let optional = |name: &Option<String>, quantity: &str| -> Result<Option<usize>, ImportError> {
        match name {
            Some(n) => find_column(names, n, quantity, source_name),
            None => Ok(None),
        }
    };
    Ok(Resolved {
        t,
        accel,
        gyro,
        fsr_heel: optional(&map.fsr_heel, "fsr_heel")?,
        fsr_toe: optional(&map.fsr_toe, "fsr_toe")?,
    })
}

/// Largest accelerometer reading accepted, per axis, m/s^2 (about 10,000 g). Foot IMUs
/// measure up to ±16 g and shock sensors up to a few hundred g: anything beyond this is no
/// sensor's reading. Wide enough that a unit mistake (g read as m/s^2 or the reverse) still
/// loads and is then named by the unit checks ([`super::sanity`]).
pub const MAX_ABS_ACCEL_MPS2: f64 = 1e5;
/// Largest gyroscope reading accepted, per axis, rad/s (the widest MEMS gyros reach about
/// 350 rad/s; deg/s read as rad/s still loads and is named by the unit checks).
pub const MAX_ABS_GYRO_RAD_S: f64 = 1e4;
/// Largest force sensor value accepted (raw counts; real ADCs give at most 2^24).
pub const MAX_ABS_FSR: f64 = 1e9;
/// Largest timestamp accepted, s (about 30 million years: epoch times in ms read as s still
/// load and are named by the rate check).
pub const MAX_ABS_TIME_S: f64 = 1e15;

/// Why a sample is physically impossible, if it is.
fn impossible(
    t_s: f64,
    accel: &[f64; 3],
    gyro: &[f64; 3],
    fsr: [Option<f64>; 2],
) -> Option<String> {
    if t_s.abs() > MAX_ABS_TIME_S {
        return Some(format!(
            "time {t_s:.3e} s is beyond ±{MAX_ABS_TIME_S:.0e} s"
        ));
    }
    if let Some(v) = accel.iter().find(|v| v.abs() > MAX_ABS_ACCEL_MPS2) {
        return Some(format!(
            "acceleration {v:.3e} m/s^2 is beyond ±{MAX_ABS_ACCEL_MPS2:.0e} m/s^2"
        ));
    }
    if let Some(v) = gyro.iter().find(|v| v.abs() > MAX_ABS_GYRO_RAD_S) {
        return Some(format!(
            "angular rate {v:.3e} rad/s is beyond ±{MAX_ABS_GYRO_RAD_S:.0e} rad/s"
        ));
    }
    if let Some(v) = fsr.iter().flatten().find(|v| v.abs() > MAX_ABS_FSR) {
        return Some(format!(
            "force sensor value {v:.3e} is beyond ±{MAX_ABS_FSR:.0e}"
        ));
    }
    None
}

/// A CSV recording read one sample at a time: memory stays bounded whatever the file size
/// (one row at a time; nothing is kept but the counters of [`ImportReport`]).
///
/// [`CsvSamples::new`] reads the header rows and resolves the columns; each
/// [`CsvSamples::next_sample`] returns the next kept sample (in SI units, `t_s` from the first
/// kept row), skipping and counting rows with repeated or backward timestamps, non-finite
/// values and physically impossible values. It is also an [`Iterator`].
pub struct CsvSamples<R: Read> {
    rdr: csv::Reader<R>,
    source_name: String,
    names: Vec<String>,
    cols: Resolved,
    rate_hz: Option<f64>,
    scales: [f64; 3],
    report: ImportReport,
    record: csv::StringRecord,
    /// `record` holds the first data row, not yet returned.
    pending: bool,
    done: bool,
    t_first: Option<f64>,
    t_last: f64,
    row_index: usize,
    kept: usize,
}

impl<R: Read> fmt::Debug for CsvSamples<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CsvSamples")
            .field("source_name", &self.source_name)
            .field("report", &self.report)
            .finish_non_exhaustive()
    }
}

fn csv_error(source_name: &str, e: &csv::Error) -> ImportError {
    let (line, byte) = e.position().map(|p| (p.line(), p.byte())).unwrap_or((0, 0));
    ImportError::Csv {
        source_name: source_name.to_owned(),
        line,
        byte,
        message: e.to_string(),
    }
}

/// True when a row after the first is another header row: most of its non-empty cells are
/// not numbers (a data row with a text cell is a data row, and its text cell an error that
/// names it).
fn is_further_header_row(record: &csv::StringRecord) -> bool {
    let cells: Vec<&str> = record.iter().filter(|c| !c.is_empty()).collect();
    let numbers = cells.iter().filter(|c| is_number(c)).count();
    numbers * 2 < cells.len()
}

impl<R: Read> CsvSamples<R> {
    /// Reads the header rows of `reader` and resolves the columns. `source_name` (usually the
    /// file path) is only used in messages.
    ///
    /// # Errors
    /// No header or no data row, a column not found or ambiguous, no time column and no rate,
    /// a bad rate, or the CSV layer failing.
    pub fn new(reader: R, source_name: &str, opts: &ImportOptions) -> Result<Self, ImportError> {
        if let Some(rate) = opts.rate_hz {
            if !(rate.is_finite() && rate > 0.0) {
                return Err(ImportError::BadRate { got: rate });
            }
        }
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(reader);

        // Header rows: the first row, and after it every leading row that is mostly text (at
        // most 8 in all).
        let mut header_rows: Vec<csv::StringRecord> = Vec::new();
        let mut record = csv::StringRecord::new();
        let mut pending_first_data = false;
        while rdr
            .read_record(&mut record)
            .map_err(|e| csv_error(source_name, &e))?
        {
            let header = if header_rows.is_empty() {
                looks_like_header(&record)
            } else {
                header_rows.len() < 8 && is_further_header_row(&record)
            };
            if header {
                header_rows.push(record.clone());
            } else {
                pending_first_data = true;
                break;
            }
        }
        if header_rows.is_empty() {
            return Err(ImportError::Empty {
                source_name: source_name.to_owned(),
                what: "no header row (the first line must name the columns)",
            });
        }
        if !pending_first_data {
            return Err(ImportError::Empty {
                source_name: source_name.to_owned(),
                what: "no data rows after the header",
            });
        }
        let width = header_rows.iter().map(|r| r.len()).max().unwrap_or(0);
        let names: Vec<String> = (0..width)
            .map(|c| {
                header_rows
                    .iter()
                    .filter_map(|r| r.get(c))
                    .filter(|s| !s.is_empty())
                    .collect::<Vec<_>>()
                    .join("/")
            })
            .collect();
        let has_rate = opts.rate_hz.is_some();
        let cols = match &opts.columns {
            Some(map) => resolve(&names, map, source_name, has_rate)?,
            // PLASYS's own layouts: the import's (`t_s,ax,...`), else the sample export's (in
            // SI units too); the error names the import's.
            None => match resolve(&names, &ColumnMap::default(), source_name, has_rate) {
                Ok(c) => c,
                Err(e) => resolve(&names, &ColumnMap::sample_export(), source_name, has_rate)
                    .map_err(|_| e)?,
            },
        };

        let mut report = ImportReport {
            header_rows: header_rows.len(),
            has_force_sensors: cols.fsr_heel.is_some() || cols.fsr_toe.is_some(),
            ..ImportReport::default()
        };
        let label = |key: &str, idx: Option<usize>| idx.map(|i| (key.to_owned(), names[i].clone()));
        report.resolved_columns = [
            label("t", cols.t),
            label("ax", Some(cols.accel[0])),
            label("ay", Some(cols.accel[1])),
            label("az", Some(cols.accel[2])),
            label("gx", Some(cols.gyro[0])),
            label("gy", Some(cols.gyro[1])),
            label("gz", Some(cols.gyro[2])),
            label("fsr_heel", cols.fsr_heel),
            label("fsr_toe", cols.fsr_toe),
        ]
        .into_iter()
        .flatten()
        .collect();
        Ok(Self {
            rdr,
            source_name: source_name.to_owned(),
            names,
            cols,
            rate_hz: opts.rate_hz,
            scales: [
                opts.accel_unit.to_mps2(),
                opts.gyro_unit.to_rad_s(),
                opts.time_unit.to_s(),
            ],
            report,
            record,
            pending: true,
            done: false,
            t_first: None,
            t_last: f64::NEG_INFINITY,
            row_index: 0,
            kept: 0,
        })
    }

    /// What the import noticed so far (complete once [`Self::next_sample`] returned `None`).
    pub fn report(&self) -> &ImportReport {
        &self.report
    }

    /// True when the file has a time column (false: times come from the fixed rate).
    pub fn has_time_column(&self) -> bool {
        self.cols.t.is_some()
    }

    /// Samples returned so far.
    pub fn kept(&self) -> usize {
        self.kept
    }

    /// The next kept sample; `Ok(None)` at the end of the file.
    ///
    /// # Errors
    /// A cell that is not a number, a row too short, the CSV layer failing, or (at the end)
    /// a file in which no row was usable.
    pub fn next_sample(&mut self) -> Result<Option<ImuSample>, ImportError> {
        loop {
            if self.done {
                return Ok(None);
            }
            if !self.pending {
                let more = self
                    .rdr
                    .read_record(&mut self.record)
                    .map_err(|e| csv_error(&self.source_name, &e))?;
                if !more {
                    self.done = true;
                    return self.end().map(|()| None);
                }
            }
            self.pending = false;
            if let Some(s) = self.row()? {
                self.kept += 1;
                return Ok(Some(s));
            }
        }
    }

    fn end(&self) -> Result<(), ImportError> {
        let r = &self.report;
        if r.dropped_timestamps > 0 {
            tracing::info!(
                source = self.source_name.as_str(),
                dropped = r.dropped_timestamps,
                "dropped rows with repeated or non-increasing timestamps"
            );
        }
        if r.dropped_impossible > 0 {
            tracing::info!(
                source = self.source_name.as_str(),
                dropped = r.dropped_impossible,
                "dropped rows with physically impossible values"
            );
        }
        if self.kept == 0 {
            return Err(ImportError::NoUsableRows {
                source_name: self.source_name.clone(),
                rows: r.rows,
                dropped_timestamps: r.dropped_timestamps,
                dropped_non_finite: r.dropped_non_finite,
                dropped_impossible: r.dropped_impossible,
                first_impossible: r.first_impossible.clone().unwrap_or_default(),
            });
        }
        Ok(())
    }

    /// Parses the current record; `None` when it is skipped (blank, dropped).
    fn row(&mut self) -> Result<Option<ImuSample>, ImportError> {
        let record = &self.record;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        // Blank lines are skipped by the csv crate; a row of only empty cells is skipped here.
        if record.iter().all(str::is_empty) {
            return Ok(None);
        }
        let names = &self.names;
        let source_name = self.source_name.as_str();
        let time_col = self.cols.t;
        let cell = |c: usize| -> Result<f64, ImportError> {
            let raw = record.get(c).ok_or_else(|| ImportError::ShortRow {
                source_name: source_name.to_owned(),
                line,
                got: record.len(),
                column: c + 1,
                column_name: names[c].clone(),
            })?;
            raw.parse::<f64>().map_err(|_| ImportError::NotANumber {
                source_name: source_name.to_owned(),
                line,
                column: c + 1,
                column_name: names[c].clone(),
                value: cut(raw, 40),
                time_column: Some(c) == time_col,
            })
        };
        let [a_scale, g_scale, t_scale] = self.scales;
        let t_raw = match (self.cols.t, self.rate_hz) {
            (Some(c), _) => cell(c)? * t_scale,
            (None, Some(rate)) => self.row_index as f64 / rate,
            (None, None) => 0.0,
        };
        self.row_index += 1;
        self.report.rows += 1;
        let accel = [
            cell(self.cols.accel[0])? * a_scale,
            cell(self.cols.accel[1])? * a_scale,
            cell(self.cols.accel[2])? * a_scale,
        ];
        let gyro = [
            cell(self.cols.gyro[0])? * g_scale,
            cell(self.cols.gyro[1])? * g_scale,
            cell(self.cols.gyro[2])? * g_scale,
        ];
        // A force-sensor cell left empty (or a row cut short before it) is "no reading" (the
        // sample export writes sensors a module lacks that way); text is still an error.
        let optional = |c: usize| -> Result<Option<f64>, ImportError> {
            match record.get(c) {
                None => Ok(None),
                Some("") => Ok(None),
                Some(_) => cell(c).map(Some),
            }
        };
        let fsr_heel = self.cols.fsr_heel.map(optional).transpose()?.flatten();
        let fsr_toe = self.cols.fsr_toe.map(optional).transpose()?.flatten();
        let raw = ImuSample {
            t_s: t_raw,
            accel_mps2: accel,
            gyro_rad_s: gyro,
            fsr_heel,
            fsr_toe,
        };
        let report = &mut self.report;
        if !raw.is_finite() {
            report.dropped_non_finite += 1;
            report.first_non_finite_line.get_or_insert(line);
            return Ok(None);
        }
        if let Some(why) = impossible(t_raw, &accel, &gyro, [fsr_heel, fsr_toe]) {
            report.dropped_impossible += 1;
            if report.first_impossible_line.is_none() {
                report.first_impossible_line = Some(line);
                report.first_impossible = Some(format!("line {line}: {why}"));
            }
            return Ok(None);
        }
        if t_raw <= self.t_last {
            report.dropped_timestamps += 1;
            report.first_dropped_timestamp_line.get_or_insert(line);
            return Ok(None);
        }
        self.t_last = t_raw;
        let t0 = *self.t_first.get_or_insert(t_raw);
        Ok(Some(ImuSample {
            t_s: t_raw - t0,
            ..raw
        }))
    }
}

impl<R: Read> Iterator for CsvSamples<R> {
    type Item = Result<ImuSample, ImportError>;

    /// The next sample; after an error, `None`.
    fn next(&mut self) -> Option<Self::Item> {
        match self.next_sample() {
            Ok(Some(s)) => Some(Ok(s)),
            Ok(None) => None,
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

/// Reads a whole CSV recording from `reader` into memory (see [`CsvSamples`] to stream it
/// instead). `source_name` (usually the file path) is only used in error messages.
pub fn import_csv<R: Read>(
    reader: R,
    source_name: &str,
    opts: &ImportOptions,
) -> Result<Recording, ImportError> {
    let mut rows = CsvSamples::new(reader, source_name, opts)?;
    let mut samples = Vec::new();
    while let Some(s) = rows.next_sample()? {
        samples.push(s);
    }
    Ok(Recording {
        samples,
        report: rows.report,
    })
}

impl fmt::Display for AccelUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AccelUnit::G => "g",
            AccelUnit::Mps2 => "mps2",
        })
    }
}

impl fmt::Display for GyroUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GyroUnit::Dps => "dps",
            GyroUnit::Rads => "rads",
        })
    }
}

impl fmt::Display for TimeUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn import(text: &str, opts: &ImportOptions) -> Result<Recording, ImportError> {
        import_csv(text.as_bytes(), "mem.csv", opts)
    }

    #[test]
    fn the_sample_export_layout_reads_without_options() {
        let text = "t_s,accel_x_mps2,accel_y_mps2,accel_z_mps2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,fsr_heel,fsr_toe\n\
                    0.000000,0.1,0,9.8,0.5,0,0,512,\n\
                    0.010000,0.2,0,9.8,0.25,0,0,500,\n";
        let rec = import(text, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 2);
        assert_eq!(rec.samples[1].accel_mps2[0], 0.2);
        assert_eq!(rec.samples[0].gyro_rad_s[0], 0.5);
        assert_eq!(rec.samples[0].fsr_heel, Some(512.0));
        assert_eq!(rec.samples[0].fsr_toe, None, "an empty cell is no reading");
        // Neither layout: the error names the import's own column names.
        let e = import(
            "t_s,a,b,c,d,e,f\n0,0,0,9.8,0,0,0\n",
            &ImportOptions::default(),
        )
        .expect_err("unknown layout");
        assert!(e.to_string().contains("\"ax\""), "{e}");
    }

    #[test]
    fn default_layout_with_force_sensors() {
        let text = "t_s,ax,ay,az,gx,gy,gz,fsr_heel,fsr_toe\n\
                    10.0,0,0,9.8,0.1,0,0,512,3\n\
                    10.01,0,0,9.8,0.2,0,0,500,4\n";
        let rec = import(text, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 2);
        assert_eq!(rec.samples[0].t_s, 0.0);
        assert!((rec.samples[1].t_s - 0.01).abs() < 1e-12);
        assert_eq!(rec.samples[1].gyro_rad_s[0], 0.2);
        assert_eq!(rec.samples[0].fsr_heel, Some(512.0));
        assert!(rec.report.has_force_sensors);
    }

    #[test]
    fn units_are_converted_once() {
        let text = "time,ax,ay,az,gx,gy,gz\n0,0,0,1,180,0,0\n5,0,0,1,0,0,0\n";
        let opts = ImportOptions {
            accel_unit: AccelUnit::G,
            gyro_unit: GyroUnit::Dps,
            time_unit: TimeUnit::Ms,
            columns: Some("t=time".parse().expect("spec")),
            ..ImportOptions::default()
        };
        let rec = import(text, &opts).expect("imports");
        assert!((rec.samples[0].accel_mps2[2] - STANDARD_GRAVITY_MPS2).abs() < 1e-12);
        assert!((rec.samples[0].gyro_rad_s[0] - std::f64::consts::PI).abs() < 1e-12);
        assert!((rec.samples[1].t_s - 0.005).abs() < 1e-12);
        assert_eq!(rec.samples[0].fsr_heel, None);
    }

    #[test]
    fn two_row_header_and_rate() {
        let text = "sensor,left_sensor,right_sensor,left_sensor,right_sensor\n\
                    axis,acc_x,acc_x,gyr_x,gyr_x\n\
                    0,1,2,3,4\n1,5,6,7,8\n";
        let cols: ColumnMap =
            "t=,ax=right_sensor/acc_x,ay=#2,az=#2,gx=right_sensor/gyr_x,gy=#4,gz=#4"
                .parse()
                .expect("spec");
        let opts = ImportOptions {
            rate_hz: Some(200.0),
            columns: Some(cols),
            ..ImportOptions::default()
        };
        let rec = import(text, &opts).expect("imports");
        assert_eq!(rec.report.header_rows, 2);
        assert_eq!(rec.samples[1].accel_mps2[0], 6.0);
        assert_eq!(rec.samples[1].gyro_rad_s[0], 8.0);
        assert!((rec.samples[1].t_s - 0.005).abs() < 1e-12);
    }

    #[test]
    fn suffix_match_finds_prefixed_names_and_skips_valid_flags() {
        let text =
            "Time,dev:estAccX,dev:estAccX:valid,dev:estAccY,dev:estAccZ,dev:gX,dev:gY,dev:gZ\n\
                    0,1,1,2,3,4,5,6\n";
        let cols: ColumnMap = "t=Time,ax=estAccX,ay=estAccY,az=estAccZ,gx=gX,gy=gY,gz=gZ"
            .parse()
            .expect("spec");
        let opts = ImportOptions {
            columns: Some(cols),
            ..ImportOptions::default()
        };
        let rec = import(text, &opts).expect("imports");
        assert_eq!(rec.samples[0].accel_mps2, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn repeated_and_backward_timestamps_are_dropped_and_counted() {
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n0.005,0,0,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n";
        let rec = import(text, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 3);
        assert_eq!(rec.report.dropped_timestamps, 2);
        assert_eq!(rec.report.first_dropped_timestamp_line, Some(3));
    }

    #[test]
    fn nan_rows_are_dropped_and_counted() {
        let text =
            "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,NaN,0,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n";
        let rec = import(text, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 2);
        assert_eq!(rec.report.dropped_non_finite, 1);
        assert_eq!(rec.report.first_non_finite_line, Some(3));
    }

    #[test]
    fn garbage_cell_names_line_and_column() {
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,0,zz,9.8,0,0,0\n";
        let err = import(text, &ImportOptions::default()).expect_err("must fail");
        let msg = err.to_string();
        assert!(msg.contains("mem.csv"), "{msg}");
        assert!(msg.contains("line 3"), "{msg}");
        assert!(msg.contains("column 3 (ay)"), "{msg}");
        assert!(msg.contains("\"zz\""), "{msg}");
    }

    #[test]
    fn text_in_the_time_column_is_named_not_called_missing() {
        let text =
            "t_s,ax,ay,az,gx,gy,gz\n12:00:01.000,0,0,9.8,0,0,0\n12:00:01.010,0,0,9.8,0,0,0\n";
        let err = import(text, &ImportOptions::default()).expect_err("must fail");
        let msg = err.to_string();
        assert!(
            matches!(
                err,
                ImportError::NotANumber {
                    line: 2,
                    column: 1,
                    ..
                }
            ),
            "{msg}"
        );
        assert!(
            msg.contains("(t_s)") && msg.contains("12:00:01.000"),
            "{msg}"
        );
        assert!(msg.contains("--rate-hz"), "{msg}");
        assert!(!msg.contains("no time column"), "{msg}");
    }

    #[test]
    fn impossible_values_are_dropped_and_counted() {
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,1e308,0,9.8,0,0,0\n\
                    0.02,0,0,9.8,0,2e4,0\n0.03,0,0,9.8,0,0,0\n";
        let rec = import(text, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 2);
        assert_eq!(rec.report.dropped_impossible, 2);
        assert_eq!(rec.report.first_impossible_line, Some(3));
        let all_bad = "t_s,ax,ay,az,gx,gy,gz\n0,1e308,1e308,1e308,0,0,0\n0.01,1e308,0,9.8,0,0,0\n";
        let msg = import(all_bad, &ImportOptions::default())
            .expect_err("nothing usable")
            .to_string();
        assert!(msg.contains("2 physically impossible"), "{msg}");
        assert!(msg.contains("line 2: acceleration 1.000e308"), "{msg}");
        // A first timestamp of -1e308 is dropped, not turned into a 1e308 s duration.
        let far =
            "t_s,ax,ay,az,gx,gy,gz\n-1e308,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n";
        let rec = import(far, &ImportOptions::default()).expect("imports");
        assert_eq!(rec.samples.len(), 2);
        assert!((rec.samples[1].t_s - 0.01).abs() < 1e-12);
    }

    #[test]
    fn streaming_reader_matches_the_whole_file_import() {
        let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
        for i in 0..500 {
            text.push_str(&format!(
                "{},{},0,9.8,0,0,{}\n",
                i as f64 * 0.005,
                i % 7,
                i % 3
            ));
        }
        let whole = import(&text, &ImportOptions::default()).expect("imports");
        let mut stream =
            CsvSamples::new(text.as_bytes(), "mem.csv", &ImportOptions::default()).expect("header");
        let mut streamed = Vec::new();
        while let Some(s) = stream.next_sample().expect("row") {
            streamed.push(s);
        }
        assert_eq!(streamed, whole.samples);
        assert_eq!(stream.report(), &whole.report);
    }

    #[test]
    fn missing_column_lists_what_is_there() {
        let text = "t_s,ax,ay,az,gx,gy\n0,0,0,9.8,0,0\n";
        let err = import(text, &ImportOptions::default()).expect_err("must fail");
        let msg = err.to_string();
        assert!(msg.contains("\"gz\""), "{msg}");
        assert!(msg.contains("t_s, ax, ay, az, gx, gy"), "{msg}");
    }

    #[test]
    fn truncated_last_row_is_an_error_with_its_line() {
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.01,0,0,9";
        let err = import(text, &ImportOptions::default()).expect_err("must fail");
        let msg = err.to_string();
        assert!(msg.contains("line 3"), "{msg}");
    }

    #[test]
    fn no_time_and_no_rate_is_refused_with_advice() {
        let text = "ax,ay,az,gx,gy,gz\n0,0,9.8,0,0,0\n";
        let err = import(text, &ImportOptions::default()).expect_err("must fail");
        assert!(err.to_string().contains("--rate-hz"), "{err}");
        let opts = ImportOptions {
            rate_hz: Some(100.0),
            ..ImportOptions::default()
        };
        assert_eq!(import(text, &opts).expect("imports").samples.len(), 1);
    }

    #[test]
    fn header_only_and_empty_files_are_refused() {
        assert!(import("", &ImportOptions::default()).is_err());
        assert!(import("t_s,ax,ay,az,gx,gy,gz\n", &ImportOptions::default()).is_err());
    }

    #[test]
    fn column_spec_errors() {
        assert!("ax".parse::<ColumnMap>().is_err());
        assert!("qq=1".parse::<ColumnMap>().is_err());
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Arbitrary text never panics the importer.
            #[test]
            fn arbitrary_text_never_panics(text in ".{0,400}") {
                let _ = import(&text, &ImportOptions::default());
            }

            /// Written samples read back identically (to print precision).
            #[test]
            fn round_trip(rows in proptest::collection::vec(
                (0.001f64..0.1, proptest::array::uniform6(-100.0f64..100.0)), 1..50)) {
                let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
                let mut t = 0.0;
                let mut expect = Vec::new();
                for (dt, v) in &rows {
                    text.push_str(&format!("{t},{},{},{},{},{},{}\n", v[0], v[1], v[2], v[3], v[4], v[5]));
                    expect.push((t, *v));
                    t += dt;
                }
                let rec = import(&text, &ImportOptions::default()).expect("imports");
                prop_assert_eq!(rec.samples.len(), expect.len());
                for (s, (t, v)) in rec.samples.iter().zip(expect) {
                    prop_assert!((s.t_s - t).abs() < 1e-9);
                    prop_assert_eq!(s.accel_mps2, [v[0], v[1], v[2]]);
                    prop_assert_eq!(s.gyro_rad_s, [v[3], v[4], v[5]]);
                }
            }
        }
    }
}
