//! [`Plasys`]: the one object an app holds for its lifetime, opened on its data directory.
//! From it: devices, the live trip, trip history ([`crate::history`]), calibration walks and
//! profiles ([`crate::calibration`]).
//!
//! Threading: every method takes `&self` and may be called from any thread at the same time.
//! History calls hold the database connection for one query; the calls that take longer are
//! documented as blocking (scan, pair, starting and stopping a live trip, reprocess, plot).
//! After [`Plasys::shutdown`] every call fails with [`PlasysError::Closed`].

use crate::error::PlasysError;
use crate::listener::TripListener;
use crate::live::{lock_slot, ListenerBridge, LiveSlot, LiveTrip, LiveTripListener, SharedSlot};
use crate::recorder::{ModuleChoice, Recorder};
use crate::records::{FoundModuleRecord, ModuleSource, SimulatedWalk};
use crate::simulated::SimulatedTripOptions;
use crate::PairedModule;
use plasys_core::link::simulated::{Faults, Outage};
use plasys_storage::Database;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

/// The database file's name inside the data directory.
pub const DATABASE_FILE: &str = "plasys.db";

/// The app's handle on PLASYS (an `Arc` object: share it, call it from any thread).
#[derive(uniffi::Object)]
pub struct Plasys {
    data_dir: PathBuf,
    db_path: PathBuf,
    db: Mutex<Option<Database>>,
    live: SharedSlot,
}

impl std::fmt::Debug for Plasys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plasys")
            .field("data_dir", &self.data_dir)
            .finish_non_exhaustive()
    }
}

fn closed() -> PlasysError {
    PlasysError::Closed {
        what: "PLASYS".to_owned(),
    }
}

impl Plasys {
    /// Runs `f` on the open database (one query's time under the lock).
    pub(crate) fn with_db<T>(
        &self,
        f: impl FnOnce(&mut Database) -> Result<T, PlasysError>,
    ) -> Result<T, PlasysError> {
        let mut g = self.db_guard();
        let db = g.as_mut().ok_or_else(closed)?;
        f(db)
    }

    fn db_guard(&self) -> MutexGuard<'_, Option<Database>> {
        self.db
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The database file (for the CLI and tests).
    pub fn db_path(&self) -> &Path {
        &self.db_path
    }

    /// Starts a live trip (one at a time) with any [`TripListener`]; `connecting` runs once the
    /// slot is taken, before connecting.
    pub(crate) fn start_trip_with(
        &self,
        source: ModuleSource,
        listener: Arc<dyn TripListener>,
        connecting: impl FnOnce(),
    ) -> Result<Arc<LiveTrip>, PlasysError> {
        self.ensure_open()?;
        {
            let mut g = lock_slot(&self.live);
            match &*g {
                LiveSlot::Live(t) if t.is_recording() => {
                    return Err(PlasysError::AlreadyRecording {
                        trip_id: Some(t.trip_id()),
                    })
                }
                LiveSlot::Starting => return Err(PlasysError::AlreadyRecording { trip_id: None }),
                _ => *g = LiveSlot::Starting,
            }
        }
        connecting();
        let started = match &source {
            ModuleSource::Simulated { walk } => simulated_options(walk)
                .and_then(|o| Recorder::start_simulated(&self.db_path, &o, listener))
                .map(|r| (r, true)),
            ModuleSource::Device { id } => {
                Recorder::start_device(&self.db_path, ModuleChoice::Device(id.clone()), listener)
                    .map(|r| (r, false))
            }
            ModuleSource::Paired { scan_timeout_s } => Recorder::start_device(
                &self.db_path,
                ModuleChoice::Paired {
                    scan_timeout_s: *scan_timeout_s,
                },
                listener,
            )
            .map(|r| (r, false)),
        };
        let mut g = lock_slot(&self.live);
        match started {
            Ok((recorder, simulated)) => {
                let trip = Arc::new(LiveTrip::new(recorder, simulated, &self.live));
                *g = LiveSlot::Live(Arc::clone(&trip));
                Ok(trip)
            }
            Err(e) => {
                *g = LiveSlot::Idle;
                Err(e)
            }
        }
    }

    pub(crate) fn ensure_open(&self) -> Result<(), PlasysError> {
        if self.db_guard().is_some() {
            Ok(())
        } else {
            Err(closed())
        }
    }
}

fn simulated_options(walk: &SimulatedWalk) -> Result<SimulatedTripOptions, PlasysError> {
    let f = &walk.faults;
    if f.disconnect_at_s.len() != f.disconnect_for_s.len() {
        return Err(PlasysError::invalid(format!(
            "simulated faults: {} disconnect start(s) but {} duration(s)",
            f.disconnect_at_s.len(),
            f.disconnect_for_s.len()
        )));
    }
    if !(f.loss_pct.is_finite() && (0.0..=100.0).contains(&f.loss_pct)) {
        return Err(PlasysError::invalid(format!(
            "simulated loss must be in [0, 100] %, got {}",
            f.loss_pct
        )));
    }
    let mut opts = SimulatedTripOptions::new(walk.distance_m, walk.seed);
    opts.pace = walk.pace;
    opts.feed_gps = walk.feed_gps;
    opts.module_seed = Some(walk.module_seed);
    if let Some(t) = walk.gps_until_s {
        if !t.is_finite() {
            return Err(PlasysError::invalid(format!(
                "simulated gps_until_s must be a finite time, got {t}"
            )));
        }
        opts.gps_until_s = Some(t);
    }
    opts.faults = Faults {
        loss_pct: f.loss_pct,
        outages: f
            .disconnect_at_s
            .iter()
            .zip(&f.disconnect_for_s)
            .map(|(&at_s, &for_s)| Outage { at_s, for_s })
            .collect(),
        seed: walk.seed,
        ..Faults::default()
    };
    Ok(opts)
}

#[uniffi::export]
impl Plasys {
    /// Opens PLASYS on the app's data directory (created when missing); the trip database is
    /// `plasys.db` in it. Trips a crashed recorder left open are marked interrupted.
    ///
    /// # Errors
    /// [`PlasysError::Io`] when the directory cannot be created; [`PlasysError::NewerSchema`],
    /// [`PlasysError::DatabaseDamaged`], [`PlasysError::NotAPlasysDatabase`] (the file is left
    /// untouched), [`PlasysError::DatabaseBusy`].
    #[uniffi::constructor]
    pub fn open(data_dir: String) -> Result<Arc<Self>, PlasysError> {
        if data_dir.trim().is_empty() {
            return Err(PlasysError::invalid("the data directory is empty"));
        }
        let dir = PathBuf::from(&data_dir);
        std::fs::create_dir_all(&dir).map_err(|e| PlasysError::io(&dir, &e))?;
        let db_path = dir.join(DATABASE_FILE);
        let mut db = Database::open(&db_path).map_err(PlasysError::storage)?;
        // The phone's user had its own name before it was shared with the CLI.
        if db.adopt_legacy_phone_user().map_err(PlasysError::storage)? {
            tracing::info!("the phone's user now has the CLI's default name");
        }
        tracing::info!("PLASYS opened");
        Ok(Arc::new(Self {
            data_dir: dir,
            db_path,
            db: Mutex::new(Some(db)),
            live: Arc::new(Mutex::new(LiveSlot::Idle)),
        }))
    }

    /// The data directory it was opened on.
    pub fn data_dir(&self) -> String {
        self.data_dir.display().to_string()
    }

    /// The trip database's path.
    pub fn database_path(&self) -> String {
        self.db_path.display().to_string()
    }

    /// False after [`Self::shutdown`].
    pub fn is_open(&self) -> bool {
        self.db_guard().is_some()
    }

    /// Blocking: stops a live trip if one is recording (it is stored as finished), closes
    /// the database. Every later call fails with [`PlasysError::Closed`]; a second shutdown
    /// does nothing.
    ///
    /// # Errors
    /// The live trip's stop error (the trip is then kept as `interrupted`).
    pub fn shutdown(&self) -> Result<(), PlasysError> {
        let db = self.db_guard().take();
        if db.is_none() {
            return Ok(());
        }
        drop(db);
        let live = std::mem::take(&mut *lock_slot(&self.live));
        if let LiveSlot::Live(trip) = live {
            if trip.is_recording() {
                trip.stop()?;
            }
        }
        tracing::info!("PLASYS closed");
        Ok(())
    }

    // ---- devices

    /// Blocking (`timeout_s`): scans for PLASYS modules, strongest first.
    ///
    /// # Errors
    /// [`PlasysError::BluetoothOff`], [`PlasysError::PermissionDenied`],
    /// [`PlasysError::BluetoothUnavailable`], [`PlasysError::InvalidInput`] for a timeout
    /// outside (0, 600] s.
    pub fn scan(&self, timeout_s: f64) -> Result<Vec<FoundModuleRecord>, PlasysError> {
        self.ensure_open()?;
        Ok(crate::devices::scan_modules_blocking(timeout_s)?
            .into_iter()
            .map(FoundModuleRecord::from)
            .collect())
    }

    /// The paired modules, most recently seen first.
    ///
    /// # Errors
    /// Storage errors.
    pub fn paired_modules(&self) -> Result<Vec<PairedModule>, PlasysError> {
        self.with_db(|db| crate::devices::paired_modules_in(db))
    }

    /// Blocking (connects): pairs the module with this id (from a scan): reads its device
    /// info, checks it is a PLASYS module and remembers it.
    ///
    /// # Errors
    /// [`PlasysError::ModuleNotFound`], [`PlasysError::WrongDevice`], link and storage errors.
    pub fn pair(&self, module_id: String) -> Result<PairedModule, PlasysError> {
        self.ensure_open()?;
        let (info, name) = crate::devices::read_module_blocking(&module_id)?;
        self.with_db(|db| crate::devices::remember(db, &info, &name))
    }

    /// Forgets a paired module (its trips are kept). False when it was not paired.
    ///
    /// # Errors
    /// Storage errors.
    pub fn forget(&self, device_id: String) -> Result<bool, PlasysError> {
        self.with_db(|db| Ok(db.forget_device(&device_id)?))
    }

    // ---- live trip

    /// Blocking (connects; milliseconds for the simulated module, up to the scan time plus
    /// the connection time for a real one): starts the live trip. Updates go to `listener`
    /// from a Rust thread, starting with the link's `Connecting` phase.
    ///
    /// # Errors
    /// [`PlasysError::AlreadyRecording`] when a live trip is being recorded (one at a time);
    /// [`PlasysError::NotPaired`], [`PlasysError::PairedModuleNotFound`], link errors
    /// ([`PlasysError::BluetoothOff`], ...), storage errors, [`PlasysError::InvalidInput`] for
    /// a simulated walk out of range.
    pub fn start_live_trip(
        &self,
        source: ModuleSource,
        listener: Box<dyn LiveTripListener>,
    ) -> Result<Arc<LiveTrip>, PlasysError> {
        let bridge = Arc::new(ListenerBridge::new(listener));
        let b = Arc::clone(&bridge);
        self.start_trip_with(source, bridge, move || b.connecting())
    }

    /// The live trip being recorded, if any (e.g. after the UI was recreated).
    pub fn live_trip(&self) -> Option<Arc<LiveTrip>> {
        match &*lock_slot(&self.live) {
            LiveSlot::Live(t) if t.is_recording() => Some(Arc::clone(t)),
            _ => None,
        }
    }
}
