//! A blocking handle on a live trip with its own tokio runtime: what an app calls from its
//! own threads (the Kotlin app through [`crate::LiveTrip`], the `plasys record` CLI), without
//! knowing about tokio. Every method takes `&self` and may be called from any thread; only
//! [`Recorder::start_device`], [`Recorder::start_simulated`], [`Recorder::stop`],
//! [`Recorder::wait_walk_finished`] and [`Recorder::wait_for_end`] block (documented on each).
//!
//! Besides start and stop it carries what a recording front end needs:
//! - the storage-failure signal ([`Recorder::storage_failure`], [`Recorder::storage_failed`],
//!   [`Recorder::wait_for_end`]): the database refused writes until the data held in memory
//!   reached its bound, and the recording ended itself (the trip writer's backoff and memory
//!   bound are unchanged: they are the session's);
//! - [`Recorder::abort`]: give up finishing (a second Ctrl-C, an app being killed): returns at
//!   once, a [`Recorder::stop`] waiting in another thread returns [`PlasysError::Aborted`];
//! - [`Recorder::feed_gps`]: GPS fixes from a file pushed at the trip's pace, as a phone would.

use crate::devices::paired_transport;
use crate::error::PlasysError;
use crate::listener::TripListener;
use crate::session::{GpsFeeder, LiveSession, SessionConfig, TripResult};
use crate::simulated::{SimulatedSession, SimulatedTripOptions, WalkWaiter};
use plasys_core::link::ble::{BleTimeouts, BleTransport};
use plasys_core::link::ModuleInfo;
use plasys_core::GpsFix;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::watch;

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

/// Why a recording ended on its own (see [`Recorder::wait_for_end`]).
#[derive(Clone, Debug, PartialEq)]
pub enum RecordingEnd {
    /// The simulated module delivered its whole walk and the session processed it.
    WalkFinished,
    /// The database refused writes until the data held in memory reached its bound: the
    /// recording stopped itself. [`Recorder::stop`] returns the storage error.
    StorageFailed {
        /// The storage layer's sentence (names the file, e.g. "no space left on the disk
        /// holding ...").
        reason: String,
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
    /// Always `Some` until dropped (taken by `Drop` to shut it down without waiting long).
    rt: Option<tokio::runtime::Runtime>,
    trip_id: i64,
    module: ModuleInfo,
    gps: GpsFeeder,
    waiter: Option<WalkWaiter>,
    clock: crate::session::SessionClock,
    fused_track: crate::session::FusedTrack,
    /// Trip seconds per wall second (the simulated module's pace; 1 for a real one).
    time_scale: f64,
    /// The storage failure's reason once the recording stopped for it.
    failure: watch::Receiver<Option<String>>,
    /// True once [`Recorder::abort`] was called.
    aborted: watch::Sender<bool>,
    gps_tasks: Mutex<Vec<tokio::task::JoinHandle<()>>>,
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

/// Locks `m`, taking the data of a poisoned lock as it is (a panicked holder left it whole).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Recorder {
    fn new(rt: tokio::runtime::Runtime, running: Running, time_scale: f64) -> Self {
        let session = running.session();
        let waiter = match &running {
            Running::Simulated(s) => Some(s.walk_waiter()),
            Running::Live(_) => None,
        };
        let (failure_tx, failure) = watch::channel(None);
        let failed = session.storage_failed();
        rt.spawn(async move {
            let reason = failed.await;
            let _ = failure_tx.send(Some(reason));
        });
        Self {
            trip_id: session.trip_id(),
            module: session.module().clone(),
            gps: session.gps_feeder(),
            clock: session.clock(),
            fused_track: session.fused_track_handle(),
            time_scale,
            waiter,
            failure,
            aborted: watch::channel(false).0,
            gps_tasks: Mutex::new(Vec::new()),
            running: Mutex::new(Some(running)),
            rt: Some(rt),
        }
    }

    fn rt(&self) -> &tokio::runtime::Runtime {
        // Only `Drop` takes it.
        self.rt
            .as_ref()
            .unwrap_or_else(|| unreachable!("the runtime lives as long as the recorder"))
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
        Ok(Self::new(rt, Running::Live(Box::new(session)), 1.0))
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
        Ok(Self::new(rt, Running::Simulated(Box::new(s)), opts.pace))
    }

    fn running(&self) -> MutexGuard<'_, Option<Running>> {
        lock(&self.running)
    }

    /// The stored trip's id.
    pub fn trip_id(&self) -> i64 {
        self.trip_id
    }

    /// The module recorded from.
    pub fn module(&self) -> &ModuleInfo {
        &self.module
    }

    /// True until [`Self::stop`] or [`Self::abort`] was called.
    pub fn is_recording(&self) -> bool {
        self.running().is_some()
    }

    /// Trip seconds since the session started (the time base of GPS fixes).
    pub fn elapsed_s(&self) -> f64 {
        self.clock.elapsed_s()
    }

    /// The fused track so far, one position per fused stride (empty while the GPS fusion is
    /// not active), with every revision the fusion made applied (see
    /// [`crate::session::FusedTrack`]).
    pub fn fused_track(&self) -> Vec<crate::listener::PositionUpdate> {
        lock(&self.fused_track).clone()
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
            velocity: None,
        })
    }

    /// Pushes `fixes` (trip time in `t_s`, s from the start of the trip) as a phone would:
    /// each when the trip clock reaches its time (at the simulated module's pace; fixes whose
    /// time has passed go at once), in time order. Never blocks; the feeding ends with the
    /// trip. Returns how many fixes will be fed (non-finite ones are left out).
    pub fn feed_gps(&self, mut fixes: Vec<GpsFix>) -> usize {
        fixes.retain(|f| {
            [f.t_s, f.lat_deg, f.lon_deg, f.alt_m, f.h_acc_m]
                .iter()
                .all(|v| v.is_finite())
        });
        fixes.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let n = fixes.len();
        let feeder = self.gps.clone();
        let clock = self.clock;
        let scale = if self.time_scale.is_finite() && self.time_scale > 0.0 {
            self.time_scale
        } else {
            1.0
        };
        let task = self.rt().spawn(async move {
            for fix in fixes {
                let ahead_s = (fix.t_s - clock.elapsed_s()) / scale;
                if ahead_s > 0.0 {
                    tokio::time::sleep(plasys_core::link::wait_duration(ahead_s)).await;
                }
                if !feeder.push(fix) {
                    return;
                }
            }
        });
        lock(&self.gps_tasks).push(task);
        n
    }

    /// For a simulated trip: blocks until the simulated walk has been delivered and processed
    /// or `timeout_s` passed; true when it was. A real module's walk never finishes: false
    /// at once.
    pub fn wait_walk_finished(&self, timeout_s: f64) -> bool {
        let Some(w) = self.waiter.clone() else {
            return false;
        };
        let limit = plasys_core::link::wait_duration(timeout_s);
        self.rt()
            .block_on(async { tokio::time::timeout(limit, w.wait()).await.is_ok() })
    }

    /// The reason the recording stopped itself on a storage failure, if it did (never
    /// blocks).
    pub fn storage_failure(&self) -> Option<String> {
        self.failure.borrow().clone()
    }

    /// Resolves with the reason when the recording stopped itself on a storage failure (see
    /// [`RecordingEnd::StorageFailed`]); never while the storage works or recovers in time.
    /// Runs on any async runtime; it does not borrow the recorder.
    pub fn storage_failed(&self) -> impl Future<Output = String> + Send + 'static {
        let mut rx = self.failure.clone();
        async move {
            let reason = rx.wait_for(Option::is_some).await.map(|r| r.clone());
            match reason {
                Ok(r) => r.unwrap_or_default(),
                // The recorder is gone: nothing will come.
                Err(_) => std::future::pending().await,
            }
        }
    }

    /// Resolves when a simulated walk was delivered and processed; never for a real module.
    /// Needs a tokio runtime with its timer (e.g. the caller's own); does not borrow the
    /// recorder.
    pub fn walk_finished(&self) -> impl Future<Output = ()> + Send + 'static {
        let waiter = self.waiter.clone();
        async move {
            match waiter {
                Some(w) => w.wait().await,
                None => std::future::pending().await,
            }
        }
    }

    /// Blocks until the recording ends on its own (the simulated walk is over, or storage
    /// failed; storage failure wins when both hold) or `timeout_s` passed (`None`). A real
    /// module's recording ends on its own only on a storage failure.
    pub fn wait_for_end(&self, timeout_s: f64) -> Option<RecordingEnd> {
        if let Some(reason) = self.storage_failure() {
            return Some(RecordingEnd::StorageFailed { reason });
        }
        let limit = plasys_core::link::wait_duration(timeout_s);
        let failed = self.storage_failed();
        let walk = self.walk_finished();
        let end = self.rt().block_on(async {
            tokio::time::timeout(limit, async {
                tokio::select! {
                    biased;
                    reason = failed => RecordingEnd::StorageFailed { reason },
                    () = walk => RecordingEnd::WalkFinished,
                }
            })
            .await
            .ok()
        });
        match (end, self.storage_failure()) {
            (Some(_), Some(reason)) => Some(RecordingEnd::StorageFailed { reason }),
            (end, _) => end,
        }
    }

    fn stop_gps_feeding(&self) {
        for t in lock(&self.gps_tasks).drain(..) {
            t.abort();
        }
    }

    /// Stops and finalises the trip (see [`LiveSession::stop`]); blocks until it is stored.
    ///
    /// # Errors
    /// [`PlasysError::Closed`] when it was already stopped; [`PlasysError::Aborted`] when
    /// [`Self::abort`] was called before or while it waited; storage or navigation errors at
    /// the end (the trip is then `interrupted`, its data kept).
    pub fn stop(&self) -> Result<TripResult, PlasysError> {
        let aborted = || PlasysError::Aborted {
            trip_id: self.trip_id,
        };
        let Some(running) = self.running().take() else {
            return Err(if *self.aborted.borrow() {
                aborted()
            } else {
                PlasysError::Closed {
                    what: "live trip".to_owned(),
                }
            });
        };
        self.stop_gps_feeding();
        let mut abort = self.aborted.subscribe();
        self.rt().block_on(async move {
            let finish = async move {
                match running {
                    Running::Live(s) => s.stop().await,
                    Running::Simulated(s) => s.stop().await,
                }
            };
            tokio::select! {
                r = finish => r,
                _ = abort.wait_for(|a| *a) => Err(aborted()),
            }
        })
    }

    /// Gives up the trip's finish and returns at once (a second Ctrl-C; an app that must quit
    /// now). A [`Self::stop`] blocked in another thread returns [`PlasysError::Aborted`]
    /// within milliseconds; a recording not yet stopped ends without a finish. Nothing
    /// committed is lost: the trip shows as `interrupted` (at once when the database takes the
    /// mark, else at its next open), unless a finish already under way still completes in the
    /// background. Returns false when there was nothing to abort (already stopped or aborted).
    pub fn abort(&self) -> bool {
        let running = self.running().take();
        // Count the waiting stop before waking it: once woken it drops its receiver.
        let stop_waiting = self.aborted.receiver_count() > 0;
        let was_stopping = !self.aborted.send_replace(true) && stop_waiting;
        self.stop_gps_feeding();
        let had_running = running.is_some();
        // Dropping the session tells its pipeline nobody will call stop: it ends the link and
        // the trip writer marks the trip interrupted (in the background).
        drop(running);
        if had_running || was_stopping {
            tracing::warn!(
                trip = self.trip_id,
                "live trip aborted: kept as interrupted"
            );
        }
        had_running || was_stopping
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // A recording dropped without stop: its pipeline ends the link and the writer marks
        // the trip interrupted; give that a moment, never block the dropping thread for long.
        drop(self.running().take());
        if let Some(rt) = self.rt.take() {
            rt.shutdown_timeout(std::time::Duration::from_millis(250));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn blocking_recorder_records_a_simulated_trip_and_refuses_a_second_stop() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(5.0, 2);
        opts.pace = 50.0;
        let r = Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start");
        let id = r.trip_id();
        assert!(r.push_gps_now(48.0, 11.0, 500.0, 5.0));
        assert_eq!(r.wait_for_end(60.0), Some(RecordingEnd::WalkFinished));
        assert_eq!(r.storage_failure(), None);
        let result = r.stop().expect("stop");
        assert_eq!(result.trip_id, id);
        assert!(result.summary.distance_m > 3.0 && result.summary.distance_m < 7.0);
        assert!(result.link.notifications > 100);
        assert!(!r.is_recording());
        assert!(matches!(r.stop(), Err(PlasysError::Closed { .. })));
        assert!(!r.push_gps_now(48.0, 11.0, 500.0, 5.0));
        assert!(!r.abort(), "nothing left to abort");
    }

    #[test]
    fn gps_from_a_file_is_fed_at_the_trips_pace_and_stored() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(10.0, 3);
        opts.pace = 20.0;
        opts.feed_gps = false;
        let r = Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start");
        let fix = |t_s: f64| GpsFix {
            t_s,
            lat_deg: 48.0,
            lon_deg: 11.0 + t_s * 1e-5,
            alt_m: 500.0,
            h_acc_m: 4.0,
            velocity: None,
        };
        // Out of order, one unusable, one far beyond the walk (never reached).
        let fixes = vec![fix(4.0), fix(1.0), fix(f64::NAN), fix(2.0), fix(3600.0)];
        assert_eq!(r.feed_gps(fixes), 4);
        let t0 = Instant::now();
        assert_eq!(r.wait_for_end(60.0), Some(RecordingEnd::WalkFinished));
        // 4 trip seconds at pace 20 is 0.2 s of wall time: the walk (about 8 s) takes longer.
        assert!(t0.elapsed() < Duration::from_secs(30));
        r.stop().expect("stop");
        let d = plasys_storage::Database::open(&db).expect("open");
        let stored: Vec<f64> = d
            .gps_fixes(r.trip_id())
            .expect("fixes")
            .iter()
            .map(|f| f.t_s)
            .collect();
        assert_eq!(
            stored,
            vec![1.0, 2.0, 4.0],
            "in time order, the late one not fed"
        );
    }

    /// Polls the trip's stored state until it is no longer `recording` (the writer thread
    /// finishes in the background), at most 20 s.
    fn settled_state(db: &Path, id: i64) -> plasys_storage::TripState {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let state = plasys_storage::Database::open(db)
                .and_then(|d| d.trip_row(id))
                .map(|r| r.state);
            match state {
                Ok(s) if s != plasys_storage::TripState::Recording => return s,
                _ if Instant::now() > deadline => panic!("trip {id} still open: {state:?}"),
                _ => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }

    #[test]
    fn abort_while_stop_waits_on_a_locked_database_returns_at_once() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(100.0, 4);
        opts.pace = 100.0;
        let r = Arc::new(
            Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start"),
        );
        let id = r.trip_id();
        std::thread::sleep(Duration::from_millis(300));
        // Another connection holds the write lock, as another process would: the finish
        // cannot commit, so stop waits.
        let other = rusqlite::Connection::open(&db).expect("other connection");
        other.execute_batch("BEGIN EXCLUSIVE").expect("lock");
        let stopper = {
            let r = Arc::clone(&r);
            std::thread::spawn(move || r.stop())
        };
        std::thread::sleep(Duration::from_millis(500));
        assert!(!stopper.is_finished(), "stop waits for the locked database");
        let t0 = Instant::now();
        assert!(r.abort());
        let res = stopper.join().expect("stop thread");
        assert!(
            t0.elapsed() < Duration::from_millis(300),
            "{:?}",
            t0.elapsed()
        );
        assert_eq!(res.err(), Some(PlasysError::Aborted { trip_id: id }));
        assert!(!r.is_recording());
        assert!(matches!(r.stop(), Err(PlasysError::Aborted { .. })));
        assert!(!r.abort());
        other.execute_batch("ROLLBACK").expect("unlock");
        drop(other);
        drop(r);
        // Nothing is lost: the finish already under way completes or the trip is interrupted.
        let state = settled_state(&db, id);
        assert!(
            matches!(
                state,
                plasys_storage::TripState::Finished | plasys_storage::TripState::Interrupted
            ),
            "{state:?}"
        );
        let mut d = plasys_storage::Database::open(&db).expect("reopen");
        assert!(!d.frames(id).expect("frames").is_empty());
    }

    #[test]
    fn abort_before_stop_ends_the_recording_and_leaves_the_trip_interrupted() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("t.db");
        let mut opts = SimulatedTripOptions::new(100.0, 5);
        opts.pace = 10.0;
        let r = Recorder::start_simulated(&db, &opts, Arc::new(crate::NoListener)).expect("start");
        let id = r.trip_id();
        std::thread::sleep(Duration::from_millis(500));
        let t0 = Instant::now();
        assert!(r.abort());
        assert!(
            t0.elapsed() < Duration::from_millis(100),
            "{:?}",
            t0.elapsed()
        );
        assert!(!r.is_recording());
        assert_eq!(r.stop().err(), Some(PlasysError::Aborted { trip_id: id }));
        drop(r);
        assert_eq!(
            settled_state(&db, id),
            plasys_storage::TripState::Interrupted
        );
    }
}
