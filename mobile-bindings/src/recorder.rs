//! A blocking handle on a live trip with its own tokio runtime: what an app calls from its
//! own threads (the Kotlin app through [`crate::LiveTrip`], the `plasys record` CLI), without
//! knowing about tokio. Every method takes `&self` and may be called from any thread; only
//! [`Recorder::start_device`], [`Recorder::start_simulated`], [`Recorder::stop`] and
//! [`Recorder::wait_walk_finished`] block (documented on each).

use crate::devices::paired_transport;
use crate::error::PlasysError;
use crate::listener::TripListener;
use crate::session::{GpsFeeder, LiveSession, SessionConfig, TripResult};
use crate::simulated::{SimulatedSession, SimulatedTripOptions, WalkWaiter};
use plasys_core::link::ble::{BleTimeouts, BleTransport};
use plasys_core::link::ModuleInfo;
use plasys_core::GpsFix;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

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
    Live(Box<LiveSession>),
    Simulated(Box<SimulatedSession>),
}

impl Running {
    fn session(&self) -> &LiveSession {
        match self {
            Running::Live(s) => s,
            Running::Simulated(s) => &s.session,
        }
    }
}

/// A live trip being recorded. Never call its blocking methods from inside a tokio runtime.
pub struct Recorder {
    rt: tokio::runtime::Runtime,
    trip_id: i64,
    module: ModuleInfo,
    gps: GpsFeeder,
    waiter: Option<WalkWaiter>,
    clock: crate::session::SessionClock,
    running: Mutex<Option<Running>>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("trip_id", &self.trip_id)
            .finish_non_exhaustive()
    }
}

fn runtime() -> Result<tokio::runtime::Runtime, PlasysError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("plasys-live")
        .enable_all()
        .build()
        .map_err(|e| PlasysError::internal(format!("tokio runtime: {e}")))
}

impl Recorder {
    fn new(rt: tokio::runtime::Runtime, running: Running) -> Self {
        let session = running.session();
        let waiter = match &running {
            Running::Simulated(s) => Some(s.walk_waiter()),
            Running::Live(_) => None,
        };
        Self {
            trip_id: session.trip_id(),
            module: session.module().clone(),
            gps: session.gps_feeder(),
            clock: session.clock(),
            waiter,
            running: Mutex::new(Some(running)),
            rt,
        }
    }

    /// Connects to a real module and starts recording into `db_path`. Blocks while it scans
    /// and connects.
    ///
    /// # Errors
    /// Link errors (typed, for the UI), [`PlasysError::NotPaired`],
    /// [`PlasysError::PairedModuleNotFound`], storage errors.
    pub fn start_device(
        db_path: &Path,
        choice: ModuleChoice,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, PlasysError> {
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
        Ok(Self::new(rt, Running::Live(Box::new(session))))
    }

    /// Starts recording a trip from the simulated module (the app's demo mode). Blocks until
    /// the simulated module is connected (milliseconds).
    ///
    /// # Errors
    /// See [`SimulatedSession::start`].
    pub fn start_simulated(
        db_path: &Path,
        opts: &SimulatedTripOptions,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, PlasysError> {
        let rt = runtime()?;
        let s = rt.block_on(SimulatedSession::start(db_path, opts, listener))?;
        Ok(Self::new(rt, Running::Simulated(Box::new(s))))
    }

    fn running(&self) -> MutexGuard<'_, Option<Running>> {
        self.running
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The stored trip's id.
    pub fn trip_id(&self) -> i64 {
        self.trip_id
    }

    /// The module recorded from.
    pub fn module(&self) -> &ModuleInfo {
        &self.module
    }

    /// True until [`Self::stop`] was called.
    pub fn is_recording(&self) -> bool {
        self.running().is_some()
    }

    /// Trip seconds since the session started (the time base of GPS fixes).
    pub fn elapsed_s(&self) -> f64 {
        self.clock.elapsed_s()
    }

    /// Stores a GPS fix (time on the IMU samples' base, see [`LiveSession::push_gps`]; a fix
    /// with a non-finite number is ignored). False once the trip was stopped (not stored).
    pub fn push_gps(&self, fix: GpsFix) -> bool {
        self.gps.push(fix)
    }

    /// Stores a GPS fix measured now. False once the trip was stopped.
    pub fn push_gps_now(&self, lat_deg: f64, lon_deg: f64, alt_m: f64, h_acc_m: f64) -> bool {
        self.push_gps(GpsFix {
            t_s: self.elapsed_s(),
            lat_deg,
            lon_deg,
            alt_m,
            h_acc_m,
        })
    }

    /// For a simulated trip: blocks until the simulated walk has been delivered and processed
    /// or `timeout_s` passed; true when it was. A real module's walk never finishes: false
    /// at once.
    pub fn wait_walk_finished(&self, timeout_s: f64) -> bool {
        let Some(w) = self.waiter.clone() else {
            return false;
        };
        let limit = plasys_core::link::wait_duration(timeout_s);
        self.rt
            .block_on(async { tokio::time::timeout(limit, w.wait()).await.is_ok() })
    }

    /// Stops and finalises the trip (see [`LiveSession::stop`]); blocks until it is stored.
    ///
    /// # Errors
    /// [`PlasysError::Closed`] when it was already stopped; storage or navigation errors at
    /// the end (the trip is then `interrupted`, its data kept).
    pub fn stop(&self) -> Result<TripResult, PlasysError> {
        let running = self.running().take().ok_or_else(|| PlasysError::Closed {
            what: "live trip".to_owned(),
        })?;
        match running {
            Running::Live(s) => self.rt.block_on(s.stop()),
            Running::Simulated(s) => self.rt.block_on(s.stop()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocking_recorder_records_a_simulated_trip_and_refuses_a_second_stop() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(5.0, 2);
        opts.pace = 50.0;
        let r = Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start");
        let id = r.trip_id();
        assert!(r.push_gps_now(48.0, 11.0, 500.0, 5.0));
        assert!(r.wait_walk_finished(60.0));
        let result = r.stop().expect("stop");
        assert_eq!(result.trip_id, id);
        assert!(result.summary.distance_m > 3.0 && result.summary.distance_m < 7.0);
        assert!(result.link.notifications > 100);
        assert!(!r.is_recording());
        assert!(matches!(r.stop(), Err(PlasysError::Closed { .. })));
        assert!(!r.push_gps_now(48.0, 11.0, 500.0, 5.0));
    }
}
