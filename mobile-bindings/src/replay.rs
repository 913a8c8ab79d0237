//! Replay of a recording file through a navigation method (research use): a raw frame log
//! (recognised by its magic bytes, e.g. the simulator's `frames.bin`) or a CSV of any IMU, read
//! with the same options as the CLI's import flags (a preset, or units, rate and columns; the
//! parsing and checks are core's `recording::ImportChoice`, shared with the CLI). Like
//! `plasys replay`, a recording whose units look wrong is refused with the option to fix,
//! unless `force` is set.

use crate::error::PlasysError;
use crate::records::{NavMethod, NavResult, ReplayResult, TrackPoint};
use plasys_core::nav::{NavConfig, Navigator};
use plasys_core::protocol::DeviceInfo;
use plasys_core::recording::{
    check_stream, ImportChoice, ImportChoiceText, ImportOptions, Preset, RecordingStream,
    SourceError,
};
use plasys_core::ImuSample;
use std::path::Path;

/// How to read a recording for [`replay_recording_with`]: the CLI's import flags by the same
/// names (`--preset` is `preset`, `--time-unit` is `time_unit`, ...). All optional: none reads
/// PLASYS's own CSV layout (m/s^2, rad/s, s). Frame logs ignore them.
#[derive(Clone, Debug, Default, PartialEq, uniffi::Record)]
pub struct ReplayOptions {
    /// A known CSV layout (see [`recording_presets`]); excludes the settings below.
    #[uniffi(default = None)]
    pub preset: Option<String>,
    /// Accelerometer unit of the file: `g` or `mps2`.
    #[uniffi(default = None)]
    pub accel_unit: Option<String>,
    /// Gyroscope unit of the file: `dps` or `rads`.
    #[uniffi(default = None)]
    pub gyro_unit: Option<String>,
    /// Unit of the time column: `s`, `ms` or `us`.
    #[uniffi(default = None)]
    pub time_unit: Option<String>,
    /// Sample rate for files without a time column, Hz.
    #[uniffi(default = None)]
    pub rate_hz: Option<f64>,
    /// Column names for foreign headers: `t=NAME,ax=NAME,...,gz=NAME[,fsr_heel=..,fsr_toe=..]`
    /// (`#N` is the 0-based column N; `t=` means no time column).
    #[uniffi(default = None)]
    pub columns: Option<String>,
    /// Navigate even when the units look wrong (the problems are then logged as warnings).
    #[uniffi(default = false)]
    pub force: bool,
}

impl ReplayOptions {
    /// The importer options these mean.
    ///
    /// # Errors
    /// [`PlasysError::InvalidInput`] naming the option (unknown preset or unit, bad columns or
    /// rate, a preset with explicit settings).
    pub fn import_options(&self) -> Result<ImportOptions, PlasysError> {
        let choice = ImportChoice::parse(&ImportChoiceText {
            preset: self.preset.as_deref(),
            accel_unit: self.accel_unit.as_deref(),
            gyro_unit: self.gyro_unit.as_deref(),
            time_unit: self.time_unit.as_deref(),
            rate_hz: self.rate_hz,
            columns: self.columns.as_deref(),
        })
        .map_err(|e| PlasysError::invalid(e.to_string()))?;
        Ok(choice.options())
    }
}

fn source_error(path: &Path, e: SourceError) -> PlasysError {
    match e {
        SourceError::Io { source, .. } => PlasysError::io(path, &source),
        other => PlasysError::invalid(other.to_string()),
    }
}

fn open(
    path: &Path,
    opts: &ImportOptions,
) -> Result<RecordingStream<std::io::BufReader<std::fs::File>>, PlasysError> {
    let file = std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|e| PlasysError::io(path, &e))?;
    RecordingStream::new(file, &path.display().to_string(), opts).map_err(|e| source_error(path, e))
}

/// Reads the samples of a recording file (a frame log, else a CSV read with `options`),
/// after the unit checks.
///
/// # Errors
/// [`PlasysError::Io`]; [`PlasysError::InvalidInput`] for bad options, a file that does not
/// parse (with the row and column in the message) or units that look wrong (unless `force`).
pub fn load_samples(path: &Path, options: &ReplayOptions) -> Result<Vec<ImuSample>, PlasysError> {
    let mut samples = Vec::new();
    read_checked(path, options, |_, s| {
        samples.push(*s);
        Ok(())
    })?;
    Ok(samples)
}

/// The unit check pass, then every sample to `each` with the module's device info when the
/// file is a frame log (streaming: memory stays bounded). Returns the number of samples.
fn read_checked(
    path: &Path,
    options: &ReplayOptions,
    mut each: impl FnMut(Option<&DeviceInfo>, &ImuSample) -> Result<(), PlasysError>,
) -> Result<u64, PlasysError> {
    let opts = options.import_options()?;
    let name = path.display().to_string();
    let checked = check_stream(open(path, &opts)?).map_err(|e| source_error(path, e))?;
    if let Some(t) = checked.end.log.as_ref().and_then(|l| l.truncated.as_ref()) {
        tracing::warn!("{name}: {t}; decoded everything before it");
    }
    let problems = checked.problem_lines();
    if !problems.is_empty() {
        if !options.force {
            return Err(PlasysError::invalid(format!(
                "{name}: the units look wrong, so no distance is computed: {} (set force to navigate anyway)",
                problems.join("; ")
            )));
        }
        for p in &problems {
            tracing::warn!("{name}: {p} (navigating anyway: force)");
        }
    }
    let device = checked.end.log.as_ref().map(|l| &l.device_info);
    let mut stream = open(path, &opts)?;
    let mut n = 0u64;
    while let Some(s) = stream.next_sample().map_err(|e| source_error(path, e))? {
        n += 1;
        each(device, &s)?;
    }
    Ok(n)
}

/// Blocking (reads and navigates the whole file, streaming): replays a recording file with
/// `method`, reading it with `options` (the CLI's import flags), and returns the summary and
/// one point per stride.
///
/// # Errors
/// [`PlasysError::Io`] with the path; [`PlasysError::InvalidInput`] for bad options, a file
/// that does not parse or units that look wrong (unless `force`; the message names the option
/// to set); [`PlasysError::Unprocessable`] when navigation cannot run on it (no samples, no
/// still period at the start).
#[uniffi::export]
pub fn replay_recording_with(
    path: String,
    method: NavMethod,
    options: ReplayOptions,
) -> Result<ReplayResult, PlasysError> {
    let cfg = NavConfig {
        method: method.into(),
        ..NavConfig::default()
    };
    // Checked now; made on the first sample, aligned to a frame log's module.
    cfg.validate().map_err(PlasysError::nav)?;
    let mut nav: Option<Navigator> = None;
    let mut events = Vec::with_capacity(64);
    let samples = read_checked(Path::new(&path), &options, |device, s| {
        events.clear();
        let n = match &mut nav {
            Some(n) => n,
            None => nav.insert(
                Navigator::new(match device {
                    Some(d) => cfg.clone().aligned_to(d),
                    None => cfg.clone(),
                })
                .map_err(PlasysError::nav)?,
            ),
        };
        n.push(s, &mut events).map_err(PlasysError::nav)
    })?;
    if samples == 0 {
        return Err(PlasysError::Unprocessable {
            reason: format!("{path} holds no samples"),
        });
    }
    let Some(nav) = nav else {
        return Err(PlasysError::Unprocessable {
            reason: format!("{path} holds no samples"),
        });
    };
    let s = nav.finish().map_err(PlasysError::nav)?;
    Ok(ReplayResult {
        samples,
        nav: NavResult::from(&s),
        strides: s.track.iter().map(TrackPoint::from).collect(),
    })
}

/// Blocking: [`replay_recording_with`] with a preset only (`None`: PLASYS's own CSV layout);
/// frame logs are recognised by their content.
///
/// # Errors
/// See [`replay_recording_with`].
#[uniffi::export]
pub fn replay_recording(
    path: String,
    method: NavMethod,
    preset: Option<String>,
) -> Result<ReplayResult, PlasysError> {
    replay_recording_with(
        path,
        method,
        ReplayOptions {
            preset,
            ..ReplayOptions::default()
        },
    )
}

/// The CSV presets [`replay_recording`] knows.
#[uniffi::export]
pub fn recording_presets() -> Vec<String> {
    Preset::ALL.iter().map(|p| p.name().to_owned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A still second, then a made-up swing, at 100 Hz, with times in ms and acceleration in g.
    fn foreign_csv(dir: &Path) -> std::path::PathBuf {
        let mut s = String::from("time_ms,acc_x_g,acc_y_g,acc_z_g,gyr_x_dps,gyr_y_dps,gyr_z_dps\n");
        for i in 0..400 {
            let t_ms = i as f64 * 10.0;
            let swing = if i > 100 && i % 100 < 30 { 0.3 } else { 0.0 };
            s.push_str(&format!(
                "{t_ms},{swing},0,1.0,0,{},0\n",
                if swing > 0.0 { 120.0 } else { 0.0 }
            ));
        }
        let p = dir.join("foreign.csv");
        std::fs::write(&p, s).expect("write");
        p
    }

    fn foreign_options() -> ReplayOptions {
        ReplayOptions {
            accel_unit: Some("g".into()),
            gyro_unit: Some("dps".into()),
            time_unit: Some("ms".into()),
            columns: Some(
                "t=time_ms,ax=acc_x_g,ay=acc_y_g,az=acc_z_g,gx=gyr_x_dps,gy=gyr_y_dps,gz=gyr_z_dps"
                    .into(),
            ),
            ..ReplayOptions::default()
        }
    }

    #[test]
    fn a_foreign_csv_replays_with_the_clis_options_and_wrong_units_are_refused_by_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = foreign_csv(dir.path());
        let p = path.display().to_string();
        let samples = load_samples(&path, &foreign_options()).expect("reads");
        assert_eq!(samples.len(), 400);
        assert!((samples[1].t_s - samples[0].t_s - 0.01).abs() < 1e-9);
        assert!((samples[0].accel_mps2[2] - 9.80665).abs() < 1e-9);
        let r = replay_recording_with(p.clone(), NavMethod::Ekf, foreign_options()).expect("ok");
        assert_eq!(r.samples, 400);

        // Times left in s: refused, and the message names the option.
        let mut wrong = foreign_options();
        wrong.time_unit = None;
        let e =
            replay_recording_with(p.clone(), NavMethod::Ekf, wrong.clone()).expect_err("refused");
        assert!(matches!(e, PlasysError::InvalidInput { .. }), "{e:?}");
        assert!(
            e.to_string().contains("ms") && e.to_string().contains("force"),
            "{e}"
        );
        // force: navigated anyway.
        wrong.force = true;
        assert!(replay_recording_with(p.clone(), NavMethod::Ekf, wrong).is_ok());

        // Bad options name themselves.
        let mut bad = foreign_options();
        bad.gyro_unit = Some("rpm".into());
        let e = replay_recording_with(p.clone(), NavMethod::Ekf, bad).expect_err("refused");
        assert!(e.to_string().contains("\"rpm\""), "{e}");
        let e = replay_recording_with(
            p.clone(),
            NavMethod::Ekf,
            ReplayOptions {
                preset: Some("ngimu".into()),
                time_unit: Some("ms".into()),
                ..ReplayOptions::default()
            },
        )
        .expect_err("refused");
        assert!(e.to_string().contains("time_unit"), "{e}");
        let e = replay_recording(
            dir.path().join("missing.csv").display().to_string(),
            NavMethod::Ekf,
            None,
        )
        .expect_err("refused");
        assert!(
            matches!(&e, PlasysError::Io { path: Some(p), .. } if p.ends_with("missing.csv")),
            "{e:?}"
        );
    }
}
