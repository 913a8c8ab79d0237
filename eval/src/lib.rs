//! PLASYS accuracy evaluation, shared by `plasys eval`, the tests and (through the facade) the
//! apps: the thesis's protocol and longer walks on the simulator ([`sim`]) and the real
//! recordings of a datasets folder scored against their truths ([`real`]).
//!
//! Deterministic and free of clocks and threads; the only I/O is reading the datasets folder
//! handed in. Progress is reported through a callback, printing is the caller's.

pub mod error;
pub mod heading;
pub mod learning;
pub mod real;
pub mod sim;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plasys_core::nav::{Method, NavConfig};
use serde::Serialize;

pub use error::EvalError;

/// Which parts of the evaluation to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parts {
    /// The simulator and the real recordings.
    All,
    /// Only the simulator.
    Sim,
    /// Only the real recordings.
    Real,
}

/// What to evaluate besides the navigation configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvalOptions {
    /// Which parts.
    pub parts: Parts,
    /// Only the EKF (no other methods, no smoother): quicker, for comparing configurations.
    pub ekf_only: bool,
    /// Also run the real recordings with heuristic drift reduction on.
    pub hdr: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            parts: Parts::All,
            ekf_only: false,
            hdr: false,
        }
    }
}

/// Where the evaluation is: the part and the item about to run.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// `simulator` or the label of the real-recordings configuration (`ekf`, ...).
    pub part: &'a str,
    /// The walk or recording about to run.
    pub item: &'a str,
    /// Items in this part (when all are present).
    pub total: u64,
}

/// The whole evaluation (the JSON that `plasys eval --json` prints).
#[derive(Clone, Debug, Serialize, Default)]
pub struct Report {
    /// The simulator part, when run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulator: Option<sim::SimResults>,
    /// The real recordings per configuration label (`ekf`, `ekf-smoothed`, `ekf+hdr`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub real: BTreeMap<String, real::RealResults>,
    /// The configuration labels in the order they ran.
    #[serde(skip)]
    pub real_order: Vec<String>,
    /// The datasets folder, when the real part ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub datasets: Option<String>,
}

/// The configurations the real part runs, with their labels.
pub fn real_configs(cfg: &NavConfig, opts: &EvalOptions) -> Vec<(&'static str, NavConfig)> {
    let mut configs = vec![("ekf", cfg.clone())];
    if !opts.ekf_only {
        configs.push((
            "ekf-smoothed",
            NavConfig {
                method: Method::EkfSmoothed,
                ..cfg.clone()
            },
        ));
    }
    if opts.hdr {
        let mut c = cfg.clone();
        c.filter.hdr = true;
        configs.push(("ekf+hdr", c));
    }
    configs
}

/// Runs the evaluation of `cfg` on the simulator and/or the recordings under `datasets`.
pub fn evaluate(
    datasets: &Path,
    cfg: &NavConfig,
    opts: &EvalOptions,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<Report, EvalError> {
    let mut report = Report::default();
    if matches!(opts.parts, Parts::All | Parts::Sim) {
        let r = sim::evaluate(cfg, opts.ekf_only, |item| {
            progress(Progress {
                part: "simulator",
                item,
                total: sim::ticks(),
            })
        })?;
        report.simulator = Some(r);
    }
    if matches!(opts.parts, Parts::All | Parts::Real) {
        for (label, c) in real_configs(cfg, opts) {
            let r = real::evaluate(datasets, &c, |item| {
                progress(Progress {
                    part: label,
                    item,
                    total: real::RECORDINGS,
                })
            })?;
            report.real.insert(label.to_owned(), r);
            report.real_order.push(label.to_owned());
        }
        report.datasets = Some(datasets.display().to_string());
    }
    Ok(report)
}

/// The datasets folder: `dir` when given, else `../shared/datasets` from the current
/// directory when it exists, else the one beside this source tree (`<workspace>/../shared`).
pub fn datasets_dir(dir: Option<PathBuf>) -> PathBuf {
    if let Some(d) = dir {
        return d;
    }
    let cwd = PathBuf::from("../shared/datasets");
    if cwd.exists() {
        return cwd;
    }
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ))
}
