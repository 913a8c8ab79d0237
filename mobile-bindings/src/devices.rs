//! Which module to connect to: scanning, pairing, the paired module.
//!
//! Only PLASYS modules are listed and accepted (the link checks the service and the protocol
//! version). A paired module is remembered by its device id in the trip database; without an
//! explicit choice the app connects to a paired module only, never to another one in range.
//! Choosing a module explicitly pairs it.

use crate::error::PlasysError as ApiError;
use crate::records::FoundModuleRecord;
use crate::Plasys;
use plasys_core::link::ble::{self, BleTimeouts, BleTransport, Scan, ScanOutcome};
use plasys_core::link::{FoundModule, Transport};
use plasys_storage::Database;
use std::future::Future;
use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};

/// A module the user has paired.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, uniffi::Record)]
pub struct PairedModule {
    /// Device id, 16 hex digits (from its device info).
    pub device_id: String,
    /// Its name.
    pub name: String,
    /// Last seen, Unix time, s.
    pub last_seen_unix_s: f64,
}

/// Lists the PLASYS modules in range, strongest first.
///
/// # Errors
/// link errors: Bluetooth unavailable, no adapter, Bluetooth off, permission.
pub async fn scan_modules(timeout_s: f64) -> Result<Vec<FoundModule>, ApiError> {
    Ok(ble::scan(check_scan_timeout(timeout_s)?).await?)
}

fn check_scan_timeout(timeout_s: f64) -> Result<std::time::Duration, ApiError> {
    if timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 600.0 {
        Ok(plasys_core::link::wait_duration(timeout_s))
    } else {
        Err(ApiError::invalid(format!(
            "scan timeout must be in (0, 600] s, got {timeout_s}"
        )))
    }
}

/// Scans for PLASYS modules and calls `on_found` with each one as soon as it is seen (once per
/// module), until `timeout_s` or until `stop` resolves. Returns every module found, strongest
/// first, with how the scan ended.
///
/// # Errors
/// Raised before anything is reported: [`ApiError::BluetoothOff`],
/// [`ApiError::PermissionDenied`], [`ApiError::BluetoothUnavailable`] (no adapter, no Bluetooth
/// service), [`ApiError::InvalidInput`] for a timeout outside (0, 600] s.
pub async fn scan_modules_each(
    timeout_s: f64,
    stop: impl Future<Output = ()>,
    on_found: impl FnMut(&ble::ModuleSeen),
) -> Result<ScanOutcome, ApiError> {
    let timeout = check_scan_timeout(timeout_s)?;
    let scan = Scan::start().await?;
    Ok(scan.run(timeout, stop, on_found).await)
}

/// A PLASYS module a streaming scan found, as soon as it was seen.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct ModuleSeen {
    /// The id to connect to (BLE address on Android and Linux).
    pub id: String,
    /// The advertised name, if any.
    pub name: Option<String>,
    /// Signal strength when first seen, dBm, if the platform reports it.
    pub rssi_dbm: Option<i16>,
    /// Time from the scan's start, s.
    pub seen_after_s: f64,
}

impl From<&ble::ModuleSeen> for ModuleSeen {
    fn from(m: &ble::ModuleSeen) -> Self {
        Self {
            id: m.module.id.clone(),
            name: m.module.name.clone(),
            rssi_dbm: m.module.rssi_dbm,
            seen_after_s: m.after_s,
        }
    }
}

/// How a streaming scan ended.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct ScanEnd {
    /// Every module found, latest name and signal strength, strongest first.
    pub modules: Vec<FoundModuleRecord>,
    /// True when [`ScanHandle::stop`] ended it before its timeout.
    pub stopped_early: bool,
    /// Set when the platform failed during the scan (the modules found so far are listed);
    /// for people.
    pub failure: Option<String>,
}

impl From<ScanOutcome> for ScanEnd {
    fn from(o: ScanOutcome) -> Self {
        Self {
            modules: o.modules.into_iter().map(FoundModuleRecord::from).collect(),
            stopped_early: o.stopped_early,
            failure: o.failure,
        }
    }
}

/// Receives a streaming scan's results (implemented by the app). Called from one Rust thread
/// (`plasys-scan`), in order: `on_module_found` once per module as it is seen, then
/// `on_scan_finished` exactly once. Return quickly, do not throw.
#[uniffi::export(callback_interface)]
pub trait ScanListener: Send + Sync {
    /// A PLASYS module was seen for the first time in this scan.
    fn on_module_found(&self, module: ModuleSeen);
    /// The scan ended (timeout, [`ScanHandle::stop`] or a platform failure).
    fn on_scan_finished(&self, end: ScanEnd);
}

/// A streaming scan under way (from `Plasys.startScan`). Dropping it does not stop the scan;
/// it ends at its timeout.
#[derive(uniffi::Object)]
pub struct ScanHandle {
    stop: Mutex<Option<tokio::sync::oneshot::Sender<()>>>,
    done: Arc<(Mutex<bool>, Condvar)>,
}

impl std::fmt::Debug for ScanHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScanHandle")
            .field("running", &self.is_running())
            .finish()
    }
}

#[uniffi::export]
impl ScanHandle {
    /// Ends the scan before its timeout (never blocks); `on_scan_finished` follows with
    /// `stopped_early`. False when it had already ended or was stopped.
    pub fn stop(&self) -> bool {
        let tx = self
            .stop
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take();
        tx.is_some_and(|tx| tx.send(()).is_ok())
    }

    /// True until `on_scan_finished` has returned.
    pub fn is_running(&self) -> bool {
        !*self
            .done
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Blocking: waits until the scan has ended and `on_scan_finished` returned, at most
    /// `timeout_s`; true when it had.
    pub fn wait(&self, timeout_s: f64) -> bool {
        let limit = plasys_core::link::wait_duration(timeout_s);
        let (m, cv) = &*self.done;
        let g = m.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let (g, _) = cv
            .wait_timeout_while(g, limit, |done| !*done)
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        *g
    }
}

/// Starts a streaming scan on its own thread. Blocks only until scanning has started (one
/// platform round trip), so that the errors a UI acts on are raised here; results then go to
/// `listener` from the `plasys-scan` thread.
///
/// # Errors
/// See [`scan_modules_each`].
pub fn start_scan(
    timeout_s: f64,
    listener: Box<dyn ScanListener>,
) -> Result<Arc<ScanHandle>, ApiError> {
    let timeout = check_scan_timeout(timeout_s)?;
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let done = Arc::new((Mutex::new(false), Condvar::new()));
    let (started_tx, started_rx) = std::sync::mpsc::channel::<Result<(), ApiError>>();
    let thread_done = Arc::clone(&done);
    std::thread::Builder::new()
        .name("plasys-scan".to_owned())
        .spawn(move || {
            let finished = || {
                let (m, cv) = &*thread_done;
                *m.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = true;
                cv.notify_all();
            };
            let rt = match tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
            {
                Ok(rt) => rt,
                Err(e) => {
                    let _ = started_tx.send(Err(ApiError::internal(format!("tokio runtime: {e}"))));
                    finished();
                    return;
                }
            };
            rt.block_on(async move {
                let scan = match Scan::start().await {
                    Ok(s) => s,
                    Err(e) => {
                        let _ = started_tx.send(Err(e.into()));
                        return;
                    }
                };
                let _ = started_tx.send(Ok(()));
                let stop = async move {
                    // A dropped sender (the handle gone) does not stop the scan.
                    if stop_rx.await.is_err() {
                        std::future::pending::<()>().await;
                    }
                };
                let outcome = scan
                    .run(timeout, stop, |m| listener.on_module_found(m.into()))
                    .await;
                listener.on_scan_finished(outcome.into());
            });
            finished();
        })
        .map_err(|e| ApiError::internal(format!("could not start the scan thread: {e}")))?;
    match started_rx.recv() {
        Ok(Ok(())) => Ok(Arc::new(ScanHandle {
            stop: Mutex::new(Some(stop_tx)),
            done,
        })),
        Ok(Err(e)) => Err(e),
        Err(_) => Err(ApiError::internal("the scan thread ended before starting")),
    }
}

#[uniffi::export]
impl Plasys {
    /// Starts a scan that reports PLASYS modules as they are found (`listener`, from a Rust
    /// thread) for at most `timeout_s`; stop it early with [`ScanHandle::stop`]. Blocks only
    /// until scanning has started.
    ///
    /// # Errors
    /// [`ApiError::BluetoothOff`], [`ApiError::PermissionDenied`],
    /// [`ApiError::BluetoothUnavailable`], [`ApiError::InvalidInput`] for a timeout outside
    /// (0, 600] s, [`ApiError::Closed`] after shutdown.
    pub fn start_scan(
        &self,
        timeout_s: f64,
        listener: Box<dyn ScanListener>,
    ) -> Result<Arc<ScanHandle>, ApiError> {
        self.ensure_open()?;
        start_scan(timeout_s, listener)
    }
}

/// [`scan_modules`] for callers without tokio (blocks; its own short-lived runtime).
///
/// # Errors
/// See [`scan_modules`].
pub fn scan_modules_blocking(timeout_s: f64) -> Result<Vec<FoundModule>, ApiError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| ApiError::internal(format!("tokio runtime: {e}")))?;
    rt.block_on(scan_modules(timeout_s))
}

/// The paired modules, most recently seen first.
///
/// # Errors
/// storage errors.
pub fn paired_modules(db_path: &Path) -> Result<Vec<PairedModule>, ApiError> {
    // Reading only: a database that does not exist yet has no paired module (and is not
    // created here).
    let db = match Database::open_existing(db_path) {
        Ok(db) => db,
        Err(plasys_storage::StorageError::NoDatabase(_)) => return Ok(Vec::new()),
        Err(e) => return Err(ApiError::storage(e)),
    };
    paired_modules_in(&db)
}

/// The paired modules in an open database, most recently seen first.
///
/// # Errors
/// Storage errors.
pub fn paired_modules_in(db: &Database) -> Result<Vec<PairedModule>, ApiError> {
    let devices = db.devices().map_err(ApiError::storage)?;
    Ok(devices
        .into_iter()
        .map(|d| PairedModule {
            device_id: d.device_id,
            name: d.name,
            last_seen_unix_s: d.last_seen_at,
        })
        .collect())
}

/// Finds a paired module in range: scans, then asks each PLASYS module found (strongest
/// first) for its device id and keeps the first one that is paired. Returns a transport to it.
///
/// # Errors
/// [`ApiError::NoPairedModule`], [`ApiError::PairedModuleNotFound`], link errors of the scan.
pub async fn paired_transport(
    db_path: &Path,
    scan_timeout_s: f64,
    timeouts: BleTimeouts,
) -> Result<BleTransport, ApiError> {
    let paired = paired_modules(db_path)?;
    if paired.is_empty() {
        return Err(ApiError::NotPaired);
    }
    let found = scan_modules(scan_timeout_s).await?;
    let mut others = 0u32;
    for m in &found {
        let mut t = BleTransport::new(m.id.clone(), timeouts.clone());
        match t.connect().await {
            Ok(conn) => {
                let id = conn.device_info.device_id_hex();
                drop(conn);
                t.disconnect().await;
                if paired.iter().any(|p| p.device_id == id) {
                    return Ok(BleTransport::new(m.id.clone(), timeouts));
                }
                others += 1;
            }
            Err(e) => tracing::info!(module = %m.id, error = %e, "module skipped"),
        }
    }
    Err(ApiError::PairedModuleNotFound {
        device_id: paired
            .first()
            .map(|p| p.device_id.clone())
            .unwrap_or_default(),
        found: others,
    })
}

/// Connects to the module `module_id` (blocking, its own short-lived runtime), reads its
/// device info and disconnects: what pairing needs. Returns the info and its name.
///
/// # Errors
/// Link errors (not found, not a PLASYS module, Bluetooth off...).
pub fn read_module_blocking(
    module_id: &str,
) -> Result<(plasys_core::protocol::DeviceInfo, String), ApiError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| ApiError::internal(format!("tokio runtime: {e}")))?;
    rt.block_on(async {
        let mut t = BleTransport::new(module_id.to_owned(), BleTimeouts::default());
        let conn = t.connect().await?;
        let info = conn.device_info.clone();
        let name = conn
            .module
            .name
            .clone()
            .unwrap_or_else(|| module_id.to_owned());
        drop(conn);
        t.disconnect().await;
        Ok((info, name))
    })
}

/// Remembers a module as paired (now as its last-seen time).
///
/// # Errors
/// Storage errors.
pub fn remember(
    db: &mut Database,
    info: &plasys_core::protocol::DeviceInfo,
    name: &str,
) -> Result<PairedModule, ApiError> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    db.upsert_device(info, name, now)
        .map_err(ApiError::storage)?;
    Ok(PairedModule {
        device_id: info.device_id_hex(),
        name: name.to_owned(),
        last_seen_unix_s: now,
    })
}
