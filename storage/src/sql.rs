//! The SQL shared by the database handle and the trip writer: connection settings and the
//! insert helpers. Depends on nothing else in the crate but the model and the errors, so that
//! [`crate::db`] and [`crate::writer`] both build on it without importing each other.

use crate::error::{Error, Result};
use crate::model::{TrackId, TripId};
use plasys_core::nav::NavSummary;
use plasys_core::protocol::DeviceInfo;
use plasys_core::GpsFix;
use rusqlite::{params, Connection, OpenFlags, Transaction};
use std::path::Path;
use std::time::Duration;

/// How long a statement waits for another connection's write lock before SQLite reports the
/// database busy (the trip writer then keeps its data in memory and retries, see
/// [`crate::writer`]).
pub(crate) const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// Opens a connection with the settings every PLASYS connection uses.
pub(crate) fn connect(path: &Path) -> Result<Connection> {
    let conn = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )?;
    configure(&conn)?;
    Ok(conn)
}

pub(crate) fn configure(conn: &Connection) -> Result<()> {
    conn.busy_timeout(BUSY_TIMEOUT)?;
    conn.pragma_update(None, "foreign_keys", true)?;
    // WAL + NORMAL: a commit is in the WAL (the OS has it) when it returns, so it survives the
    // process being killed at any moment; the WAL is fsynced at checkpoints, so a power cut
    // may lose the last commits but never corrupts the file. FULL would fsync every commit,
    // ~3 ms here, which caps bulk ingest (a commit per second of data) far below target.
    conn.pragma_update(None, "synchronous", "NORMAL")?;
    Ok(())
}

pub(crate) fn upsert_device_tx(
    tx: &Transaction<'_>,
    info: &DeviceInfo,
    name: &str,
    last_seen_unix_s: f64,
) -> Result<i64> {
    let json = serde_json::to_string(info)?;
    let hex = info.device_id_hex();
    tx.execute(
        "INSERT INTO devices (device_id, name, info_json, last_seen_at) VALUES (?1, ?2, ?3, ?4)
         ON CONFLICT(device_id) DO UPDATE SET
            name = excluded.name, info_json = excluded.info_json,
            last_seen_at = max(devices.last_seen_at, excluded.last_seen_at)",
        params![hex, name, json, last_seen_unix_s],
    )?;
    Ok(
        tx.query_row("SELECT id FROM devices WHERE device_id = ?1", [hex], |r| {
            r.get(0)
        })?,
    )
}

pub(crate) fn validate_summary(s: &NavSummary) -> Result<()> {
    let scalars = [s.distance_m, s.duration_s, s.gap_s];
    let ok = scalars.iter().all(|v| v.is_finite())
        && s.final_position_m.iter().all(|v| v.is_finite())
        && s.track.iter().all(|r| {
            r.t_s.is_finite()
                && r.heading_rad.is_finite()
                && r.position_m.iter().all(|v| v.is_finite())
                && r.sigma_m.iter().all(|v| v.is_finite() && *v >= 0.0)
        });
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidInput(
            "navigation summary has non-finite values".to_owned(),
        ))
    }
}

pub(crate) fn insert_gps(tx: &Transaction<'_>, trip: TripId, fixes: &[GpsFix]) -> Result<()> {
    if fixes.is_empty() {
        return Ok(());
    }
    let mut stmt = tx.prepare_cached(
        "INSERT INTO gps_fixes (trip_id, t_s, lat_deg, lon_deg, alt_m, h_acc_m,
                                speed_mps, speed_acc_mps, bearing_deg, bearing_acc_deg)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
    )?;
    for f in fixes {
        let v = f.velocity.as_ref();
        stmt.execute(params![
            trip,
            f.t_s,
            f.lat_deg,
            f.lon_deg,
            f.alt_m,
            f.h_acc_m,
            v.map(|v| v.speed_mps),
            v.and_then(|v| v.speed_acc_mps),
            v.and_then(|v| v.bearing_deg),
            v.and_then(|v| v.bearing_acc_deg),
        ])?;
    }
    Ok(())
}

pub(crate) fn insert_track(
    tx: &Transaction<'_>,
    trip: TripId,
    summary: &NavSummary,
    source: &str,
    created_at_unix_s: f64,
) -> Result<TrackId> {
    validate_summary(summary)?;
    tx.execute(
        "INSERT INTO tracks (trip_id, method, source, created_at, distance_m, strides, steps,
                             duration_s, final_e_m, final_n_m, final_u_m, gap_s, skipped_samples)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
        params![
            trip,
            summary.method.name(),
            source,
            created_at_unix_s,
            summary.distance_m,
            summary.strides,
            summary.steps,
            summary.duration_s,
            summary.final_position_m[0],
            summary.final_position_m[1],
            summary.final_position_m[2],
            summary.gap_s,
            summary.skipped_samples
        ],
    )?;
    let track = tx.last_insert_rowid();
    let mut stmt = tx.prepare_cached(
        "INSERT INTO track_points (track_id, idx, t_s, e_m, n_m, u_m, heading_rad,
                                   sigma_e_m, sigma_n_m, sigma_u_m, activity, floor)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
    )?;
    for (i, r) in summary.track.iter().enumerate() {
        stmt.execute(params![
            track,
            i as i64,
            r.t_s,
            r.position_m[0],
            r.position_m[1],
            r.position_m[2],
            r.heading_rad,
            r.sigma_m[0],
            r.sigma_m[1],
            r.sigma_m[2],
            r.activity.name(),
            r.floor
        ])?;
    }
    Ok(track)
}
