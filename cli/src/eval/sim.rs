//! The simulator part of `plasys eval` (waits for core::sim).

use plasys_core::nav::NavConfig;
use serde::Serialize;

/// Simulator results.
#[derive(Debug, Clone, Serialize, Default)]
pub struct SimResults {
    /// Why nothing was measured, if so.
    pub note: Option<String>,
}

/// Runs the simulated protocol.
pub fn evaluate(_cfg: &NavConfig, _quiet: bool) -> anyhow::Result<SimResults> {
    Ok(SimResults {
        note: Some("the simulator is not on this branch yet".into()),
    })
}

/// Prints the tables.
pub fn print(r: &SimResults) {
    if let Some(n) = &r.note {
        println!("simulator: {n}");
    }
}
