//! A blocking handle on a live trip with its own tokio runtime: what an app calls from its
//! own threads (the Kotlin app through the bindings), without knowing about tokio.

use crate::devices::paired_transport;
use crate::error::ApiError;
use crate::listener::TripListener;
use crate::session::{LiveSession, SessionConfig, TripResult};
use crate::simulated::{SimulatedSession, SimulatedTripOptions};
use plasys_core::link::ble::{BleTimeouts, BleTransport};
use plasys_core::GpsFix;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Which module to record from.
#[derive(Clone, Debug, PartialEq)]
pub enum ModuleChoice {
    /// This module (an id from a scan); it becomes the paired module.
    Device(String),
    /// The paired module, and only that one (scanning for `scan_timeout_s`).
    Paired {
        /// How long to scan for it, s.
        scan_timeout_s: f64,
    },
}

enum Running {
    Live(LiveSession),
    Simulated(Box<SimulatedSession>),
}

/// A live trip being recorded; every method blocks the calling thread (never call them from
/// inside a tokio runtime).
pub struct Recorder {
    rt: tokio::runtime::Runtime,
    running: Running,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("trip_id", &self.trip_id())
            .finish_non_exhaustive()
    }
}

fn runtime() -> Result<tokio::runtime::Runtime, ApiError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("plasys-live")
        .enable_all()
        .build()
        .map_err(|e| ApiError::Internal {
            reason: format!("tokio runtime: {e}"),
        })
}

impl Recorder {
    /// Connects to a real module and starts recording into `db_path`.
    ///
    /// # Errors
    /// Link errors (typed, for the UI), [`ApiError::NoPairedModule`],
    /// [`ApiError::PairedModuleNotFound`], storage errors.
    pub fn start_device(
        db_path: &Path,
        choice: ModuleChoice,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, ApiError> {
        let rt = runtime()?;
        let db: PathBuf = db_path.to_owned();
        let session = rt.block_on(async {
            let timeouts = BleTimeouts::default();
            let (transport, pair) = match choice {
                ModuleChoice::Device(id) => (BleTransport::new(id, timeouts), true),
                ModuleChoice::Paired { scan_timeout_s } => (
                    paired_transport(&db, scan_timeout_s, timeouts).await?,
                    false,
                ),
            };
            let mut config = SessionConfig::new(&db);
            config.pair_module = pair;
            LiveSession::start(Box::new(transport), config, listener).await
        })?;
        Ok(Self {
            rt,
            running: Running::Live(session),
        })
    }

    /// Starts recording a trip from the simulated module (the app's demo mode).
    ///
    /// # Errors
    /// See [`SimulatedSession::start`].
    pub fn start_simulated(
        db_path: &Path,
        opts: &SimulatedTripOptions,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, ApiError> {
        let rt = runtime()?;
        let s = rt.block_on(SimulatedSession::start(db_path, opts, listener))?;
        Ok(Self {
            rt,
            running: Running::Simulated(Box::new(s)),
        })
    }

    fn session(&self) -> &LiveSession {
        match &self.running {
            Running::Live(s) => s,
            Running::Simulated(s) => &s.session,
        }
    }

    /// The stored trip's id.
    pub fn trip_id(&self) -> i64 {
        self.session().trip_id()
    }

    /// Stores a GPS fix (time on the IMU samples' base, see [`LiveSession::push_gps`]).
    pub fn push_gps(&self, fix: GpsFix) {
        self.session().push_gps(fix);
    }

    /// Stores a GPS fix measured now.
    pub fn push_gps_now(&self, lat_deg: f64, lon_deg: f64, alt_m: f64, h_acc_m: f64) {
        self.session()
            .push_gps_now(lat_deg, lon_deg, alt_m, h_acc_m);
    }

    /// For a simulated trip: blocks until the simulated walk has been delivered (at once for a
    /// real module).
    pub fn wait_walk_finished(&mut self) {
        if let Running::Simulated(s) = &mut self.running {
            self.rt.block_on(s.walk_finished());
        }
    }

    /// Stops and finalises the trip (see [`LiveSession::stop`]).
    ///
    /// # Errors
    /// Storage or navigation errors at the end.
    pub fn stop(self) -> Result<TripResult, ApiError> {
        let Recorder { rt, running } = self;
        match running {
            Running::Live(s) => rt.block_on(s.stop()),
            Running::Simulated(s) => rt.block_on(s.stop()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocking_recorder_records_a_simulated_trip() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(5.0, 2);
        opts.pace = 50.0;
        let mut r =
            Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start");
        let id = r.trip_id();
        r.push_gps_now(48.0, 11.0, 500.0, 5.0);
        r.wait_walk_finished();
        let result = r.stop().expect("stop");
        assert_eq!(result.trip_id, id);
        assert!(result.summary.distance_m > 3.0 && result.summary.distance_m < 7.0);
        assert!(result.link.notifications > 100);
    }
}
