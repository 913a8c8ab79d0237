//! Replay of a recording file through a navigation method (research use): a raw frame log
//! (recognised by its magic bytes, e.g. the simulator's `frames.bin`) or a CSV in one of the
//! importer's presets.

use crate::error::PlasysError;
use crate::records::{NavMethod, NavResult, ReplayResult, TrackPoint};
use plasys_core::nav::{navigate, NavConfig};
use plasys_core::protocol::framelog::FRAMELOG_MAGIC;
use plasys_core::recording::{decode_frame_log, import_csv, Preset};
use plasys_core::ImuSample;
use std::io::Read;
use std::path::Path;

fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, PlasysError> {
    std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|e| PlasysError::io(path, &e))
}

/// Reads the samples of a recording file: a frame log, else a CSV read with `preset`
/// (default: PLASYS's own CSV layout).
///
/// # Errors
/// [`PlasysError::Io`]; [`PlasysError::InvalidInput`] for an unknown preset or a file that
/// does not parse (with the row and column in the message).
pub fn load_samples(path: &Path, preset: Option<&str>) -> Result<Vec<ImuSample>, PlasysError> {
    let mut magic = [0u8; FRAMELOG_MAGIC.len()];
    let is_log = open(path)?.read_exact(&mut magic).is_ok() && magic == FRAMELOG_MAGIC;
    let name = path.display().to_string();
    if is_log {
        let log = decode_frame_log(open(path)?)
            .map_err(|e| PlasysError::invalid(format!("{name}: not a readable frame log: {e}")))?;
        if let Some(t) = &log.truncated {
            tracing::warn!("{name}: {t}; decoded everything before it");
        }
        return Ok(log.samples);
    }
    let preset = match preset {
        Some(p) => p
            .parse::<Preset>()
            .map_err(|e| PlasysError::invalid(e.to_string()))?,
        None => Preset::Plasys,
    };
    let rec = import_csv(open(path)?, &name, &preset.options())
        .map_err(|e| PlasysError::invalid(e.to_string()))?;
    Ok(rec.samples)
}

/// Blocking (reads and navigates the whole file): replays a recording file with `method`
/// and returns the summary and one point per stride. `preset` names the CSV layout
/// (`plasys`, `ngimu`, `sensorconnect-scaled`, `gaitmap-left`, ...; none: `plasys`); frame logs
/// are recognised by their content.
///
/// # Errors
/// [`PlasysError::Io`] with the path; [`PlasysError::InvalidInput`] for a file that does not
/// parse; [`PlasysError::Unprocessable`] when navigation cannot run on it (no still period at
/// the start, too few samples).
#[uniffi::export]
pub fn replay_recording(
    path: String,
    method: NavMethod,
    preset: Option<String>,
) -> Result<ReplayResult, PlasysError> {
    let samples = load_samples(Path::new(&path), preset.as_deref())?;
    if samples.is_empty() {
        return Err(PlasysError::Unprocessable {
            reason: format!("{path} holds no samples"),
        });
    }
    let cfg = NavConfig {
        method: method.into(),
        ..NavConfig::default()
    };
    let s = navigate(&cfg, &samples).map_err(PlasysError::nav)?;
    Ok(ReplayResult {
        samples: samples.len() as u64,
        nav: NavResult::from(&s),
        strides: s.track.iter().map(TrackPoint::from).collect(),
    })
}

/// The CSV presets [`replay_recording`] knows.
#[uniffi::export]
pub fn recording_presets() -> Vec<String> {
    Preset::ALL.iter().map(|p| p.name().to_owned()).collect()
}
