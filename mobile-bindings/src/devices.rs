//! Which module to connect to: scanning, pairing, the paired module.
//!
//! Only PLASYS modules are listed and accepted (the link checks the service and the protocol
//! version). A paired module is remembered by its device id in the trip database; without an
//! explicit choice the app connects to a paired module only, never to another one in range.
//! Choosing a module explicitly pairs it.

use crate::error::PlasysError as ApiError;
use plasys_core::link::ble::{self, BleTimeouts, BleTransport};
use plasys_core::link::{FoundModule, Transport};
use plasys_storage::Database;
use std::path::Path;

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
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 600.0) {
        return Err(ApiError::invalid(format!(
            "scan timeout must be in (0, 600] s, got {timeout_s}"
        )));
    }
    Ok(ble::scan(plasys_core::link::wait_duration(timeout_s)).await?)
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
