//! The live trip writer: raw frames, decoder events and GPS fixes in batched transactions, so
//! that a killed process loses at most the last second; finishing is one atomic transaction.
//!
//! Ownership of a `recording` trip is shown by an exclusive SQLite lock on a small lock file
//! beside the database (`<db>.writer-<pid>-<nanos>.lock`). The operating system drops the lock
//! when the writer's process dies, however it dies, so [`crate::Database::open`] can tell an
//! abandoned recording (lock free: mark it `interrupted`) from a live one (lock held: leave it).

use crate::db::{self, Database};
use crate::error::{Error, Result, StorageResult};
use crate::model::{DecoderEvent, NewTrip, TrackId, TripId};
use plasys_core::nav::NavSummary;
use plasys_core::GpsFix;
use rusqlite::{params, Connection, Transaction, TransactionBehavior};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest stretch of data time, or of wall time, kept in memory before a commit.
pub const FLUSH_INTERVAL: Duration = Duration::from_secs(1);

/// Flush early when this many frame bytes are buffered (bounds memory at any rate).
const MAX_BUFFERED_BYTES: usize = 4 << 20;

/// The lock file for `name` beside the database at `db_path`.
pub(crate) fn lock_path(db_path: &Path, name: &str) -> PathBuf {
    db_path.with_file_name(name)
}

/// An exclusive lock held as an open `BEGIN EXCLUSIVE` transaction on a lock file.
pub(crate) struct WriterLock {
    conn: Connection,
    path: PathBuf,
}

impl WriterLock {
    /// Takes the lock at `path` (creating the file) if nobody holds it; `None` if someone does.
    pub(crate) fn try_acquire(path: &Path) -> Result<Option<WriterLock>> {
        let conn = Connection::open(path)?;
        conn.busy_timeout(Duration::ZERO)?;
        // No journal: nothing is ever written to a lock file. Any step may find the file
        // locked by its owner (busy): then somebody holds it.
        let take = || -> rusqlite::Result<()> {
            conn.pragma_update(None, "journal_mode", "OFF")?;
            conn.execute_batch("PRAGMA locking_mode = EXCLUSIVE; BEGIN EXCLUSIVE;")
        };
        match take() {
            Ok(()) => Ok(Some(WriterLock {
                conn,
                path: path.to_owned(),
            })),
            Err(e)
                if matches!(
                    e.sqlite_error_code(),
                    Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked)
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Releases the lock and removes the lock file.
    pub(crate) fn release_and_remove(self) {
        let WriterLock { conn, path } = self;
        drop(conn);
        for p in [path.clone(), journal_of(&path)] {
            if let Err(e) = std::fs::remove_file(&p) {
                if e.kind() != std::io::ErrorKind::NotFound {
                    tracing::warn!(file = %p.display(), error = %e, "could not remove lock file");
                }
            }
        }
    }
}

fn journal_of(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push("-journal");
    PathBuf::from(s)
}

/// Records one trip. Push frames as they arrive (with their arrival times on the trip's time
/// base); the writer commits at least once per second of data time or of wall time, and on
/// [`flush`](Self::flush). [`finish`](Self::finish) stores summary, track and state atomically.
/// Dropping an unfinished writer commits what it has and marks the trip `interrupted`.
pub struct TripWriter {
    conn: Connection,
    trip: TripId,
    lock: Option<WriterLock>,
    /// Frame payloads back to back; `frame_index` holds (arrival_s, end offset).
    frame_bytes: Vec<u8>,
    frame_index: Vec<(f64, usize)>,
    events: Vec<DecoderEvent>,
    gps: Vec<GpsFix>,
    /// Arrival time of the oldest unflushed item.
    oldest_unflushed_s: Option<f64>,
    last_flush: Instant,
    last_arrival_s: f64,
    frames_committed: u64,
    done: bool,
}

impl TripWriter {
    pub(crate) fn start(db: &mut Database, new: &NewTrip) -> Result<TripWriter> {
        if !new.started_at_unix_s.is_finite() {
            return Err(Error::InvalidInput("start time is not finite".to_owned()));
        }
        let db_path = db.path().to_owned();
        let file = db_path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| "plasys.db".to_owned());
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let name = format!("{file}.writer-{}-{nanos}.lock", std::process::id());
        let lock_file = lock_path(&db_path, &name);
        // The lock first, then the row: an opener never sees our row without our lock.
        let lock = WriterLock::try_acquire(&lock_file)?.ok_or_else(|| {
            Error::InvalidInput(format!("lock file {} is held", lock_file.display()))
        })?;
        let conn = db::connect(&db_path)?;
        let device_json = new.device.as_ref().map(serde_json::to_string).transpose()?;
        let trip = db.write(|tx| -> Result<TripId> {
            let device_ref = match &new.device {
                Some(info) => Some(db::upsert_device_tx(
                    tx,
                    info,
                    &info.device_id_hex(),
                    new.started_at_unix_s,
                )?),
                None => None,
            };
            tx.execute(
                "INSERT INTO trips (started_at, device_ref, user_ref, state, method, device_info,
                                    writer_lock)
                 VALUES (?1, ?2, ?3, 'recording', ?4, ?5, ?6)",
                params![
                    new.started_at_unix_s,
                    device_ref,
                    new.user,
                    new.method.name(),
                    device_json,
                    name
                ],
            )?;
            Ok(tx.last_insert_rowid())
        });
        let trip = match trip {
            Ok(t) => t,
            Err(e) => {
                lock.release_and_remove();
                return Err(e);
            }
        };
        tracing::info!(trip, method = %new.method, "recording started");
        Ok(TripWriter {
            conn,
            trip,
            lock: Some(lock),
            frame_bytes: Vec::with_capacity(64 << 10),
            frame_index: Vec::with_capacity(4096),
            events: Vec::new(),
            gps: Vec::new(),
            oldest_unflushed_s: None,
            last_flush: Instant::now(),
            last_arrival_s: f64::NEG_INFINITY,
            frames_committed: 0,
            done: false,
        })
    }

    /// The trip being recorded.
    pub fn trip_id(&self) -> TripId {
        self.trip
    }

    /// Frames committed so far.
    pub fn frames_committed(&self) -> u64 {
        self.frames_committed
    }

    /// Frames buffered and not yet committed.
    pub fn frames_pending(&self) -> usize {
        self.frame_index.len()
    }

    fn note_arrival(&mut self, arrival_s: f64) -> Result<()> {
        if !arrival_s.is_finite() {
            return Err(Error::InvalidInput("arrival time is not finite".to_owned()));
        }
        if arrival_s > self.last_arrival_s {
            self.last_arrival_s = arrival_s;
        }
        if self.oldest_unflushed_s.is_none() {
            self.oldest_unflushed_s = Some(arrival_s);
        }
        Ok(())
    }

    fn maybe_flush(&mut self) -> Result<()> {
        let data_due = self
            .oldest_unflushed_s
            .is_some_and(|t0| self.last_arrival_s - t0 >= FLUSH_INTERVAL.as_secs_f64());
        if data_due
            || self.frame_bytes.len() >= MAX_BUFFERED_BYTES
            || self.last_flush.elapsed() >= FLUSH_INTERVAL
        {
            self.flush_inner()?;
        }
        Ok(())
    }

    /// Stores one BLE notification exactly as received, with its arrival time on the trip's
    /// time base (s). Commits when a second of data or wall time has gathered.
    pub fn push_frame(&mut self, arrival_s: f64, data: &[u8]) -> StorageResult<()> {
        self.note_arrival(arrival_s)?;
        self.frame_bytes.extend_from_slice(data);
        self.frame_index.push((arrival_s, self.frame_bytes.len()));
        Ok(self.maybe_flush()?)
    }

    /// Stores a decoder event (gap, CRC error, disconnect...).
    pub fn push_event(&mut self, event: DecoderEvent) -> StorageResult<()> {
        self.note_arrival(event.t_s)?;
        self.events.push(event);
        Ok(self.maybe_flush()?)
    }

    /// Stores a GPS fix (time on the trip's time base).
    pub fn push_gps(&mut self, fix: GpsFix) -> StorageResult<()> {
        let finite = [fix.lat_deg, fix.lon_deg, fix.alt_m, fix.h_acc_m]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return Err(Error::InvalidInput("GPS fix has a non-finite value".to_owned()).into());
        }
        self.note_arrival(fix.t_s)?;
        self.gps.push(fix);
        Ok(self.maybe_flush()?)
    }

    /// Commits everything buffered now.
    pub fn flush(&mut self) -> StorageResult<()> {
        Ok(self.flush_inner()?)
    }

    fn flush_inner(&mut self) -> Result<()> {
        let tx = Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)?;
        self.write_buffers(&tx)?;
        tx.commit()?;
        self.clear_buffers();
        Ok(())
    }

    fn write_buffers(&self, tx: &Transaction<'_>) -> Result<()> {
        if !self.frame_index.is_empty() {
            let mut stmt = tx.prepare_cached(
                "INSERT INTO frames (trip_id, arrival_s, data) VALUES (?1, ?2, ?3)",
            )?;
            let mut start = 0;
            for &(arrival_s, end) in &self.frame_index {
                stmt.execute(params![self.trip, arrival_s, &self.frame_bytes[start..end]])?;
                start = end;
            }
        }
        if !self.events.is_empty() {
            let mut stmt = tx.prepare_cached(
                "INSERT INTO decoder_events (trip_id, t_s, kind, value, detail)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
            )?;
            for e in &self.events {
                stmt.execute(params![self.trip, e.t_s, e.kind.name(), e.value, e.detail])?;
            }
        }
        insert_gps(tx, self.trip, &self.gps)?;
        Ok(())
    }

    fn clear_buffers(&mut self) {
        self.frames_committed += self.frame_index.len() as u64;
        self.frame_bytes.clear();
        self.frame_index.clear();
        self.events.clear();
        self.gps.clear();
        self.oldest_unflushed_s = None;
        self.last_flush = Instant::now();
    }

    /// Finishes the trip in one transaction: the remaining buffers, the summary on the trip, the
    /// track (as the trip's `live` track) and the state `finished`. Returns the track id.
    pub fn finish(mut self, summary: &NavSummary, ended_at_unix_s: f64) -> StorageResult<TrackId> {
        Ok(self.finish_inner(summary, ended_at_unix_s)?)
    }

    fn finish_inner(&mut self, summary: &NavSummary, ended_at_unix_s: f64) -> Result<TrackId> {
        validate_summary(summary)?;
        let tx = Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)?;
        self.write_buffers(&tx)?;
        let track = insert_track(&tx, self.trip, summary, "live", ended_at_unix_s)?;
        tx.execute(
            "UPDATE trips SET state = 'finished', ended_at = ?2, method = ?3, distance_m = ?4,
                strides = ?5, steps = ?6, duration_s = ?7, final_e_m = ?8, final_n_m = ?9,
                final_u_m = ?10, gap_s = ?11, skipped_samples = ?12, writer_lock = NULL
             WHERE id = ?1",
            params![
                self.trip,
                ended_at_unix_s,
                summary.method.name(),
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
        tx.commit()?;
        self.clear_buffers();
        self.done = true;
        if let Some(lock) = self.lock.take() {
            lock.release_and_remove();
        }
        tracing::info!(trip = self.trip, strides = summary.strides, "trip finished");
        Ok(track)
    }

    /// Stops without a summary: commits what is buffered and marks the trip `interrupted`.
    pub fn interrupt(mut self) -> StorageResult<()> {
        Ok(self.interrupt_inner()?)
    }

    fn interrupt_inner(&mut self) -> Result<()> {
        let tx = Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)?;
        self.write_buffers(&tx)?;
        tx.execute(
            "UPDATE trips SET state = 'interrupted', writer_lock = NULL WHERE id = ?1",
            [self.trip],
        )?;
        tx.commit()?;
        self.clear_buffers();
        self.done = true;
        if let Some(lock) = self.lock.take() {
            lock.release_and_remove();
        }
        tracing::info!(trip = self.trip, "recording interrupted");
        Ok(())
    }
}

impl Drop for TripWriter {
    fn drop(&mut self) {
        if !self.done {
            if let Err(e) = self.interrupt_inner() {
                // The lock is released below; the next open marks the trip interrupted.
                tracing::warn!(trip = self.trip, error = %e, "could not close recording");
            }
        }
        if let Some(lock) = self.lock.take() {
            lock.release_and_remove();
        }
    }
}

fn validate_summary(s: &NavSummary) -> Result<()> {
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
        "INSERT INTO gps_fixes (trip_id, t_s, lat_deg, lon_deg, alt_m, h_acc_m)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
    )?;
    for f in fixes {
        stmt.execute(params![
            trip, f.t_s, f.lat_deg, f.lon_deg, f.alt_m, f.h_acc_m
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
