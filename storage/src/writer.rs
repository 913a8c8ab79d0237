//! The live trip writer: raw frames, decoder events and GPS fixes in batched transactions, so
//! that a killed process loses at most the last second; finishing is one atomic transaction.
//!
//! Ownership of the trip is shown by a [`crate::lock`] file held while recording.
//!
//! ## When the database refuses writes
//! A commit can fail while recording: the disk is full, another process holds the database
//! locked, the file became read-only. The writer then keeps everything in memory and carries on:
//!
//! - the first failure is logged once (a warning naming the file and the cause); retries follow
//!   with a growing pause ([`RETRY_MIN`] doubling to [`RETRY_MAX`], wall time) and are silent;
//!   when a retry succeeds, everything held is committed and the recovery is logged once;
//! - what is held is bounded ([`DEFAULT_MEMORY_LIMIT_BYTES`], see
//!   [`TripWriter::set_memory_limit_bytes`]): past it, pushes fail with
//!   [`StorageError::WriterStopped`](crate::StorageError::WriterStopped), a clear stop, and the
//!   trip keeps what was committed;
//! - [`TripWriter::finish`] waits out a lock held by another process for up to
//!   [`FINISH_BUSY_WAIT`] (saying so once), and fails at once on other errors; either way the
//!   trip is left consistent: `finished` with all its data, or `interrupted` (now, or at the
//!   next open) with what was committed.

use crate::error::{Error, Result, StorageResult};
use crate::lock::{self, WriterLock};
use crate::model::{DecoderEvent, NewTrip, TrackId, TripId};
use crate::sql::{self, insert_gps, insert_track, validate_summary};
use plasys_core::nav::NavSummary;
use plasys_core::GpsFix;
use rusqlite::{params, Connection, Transaction, TransactionBehavior};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest stretch of data time, or of wall time, kept in memory before a commit.
pub const FLUSH_INTERVAL: Duration = Duration::from_secs(1);

/// Flush early when this many frame bytes are buffered (bounds memory at any rate).
const MAX_BUFFERED_BYTES: usize = 4 << 20;

/// Data held in memory while commits fail, by default: 64 MiB, about 10 hours of a
/// 100 Hz module's notifications (the simulated module sends about 1.8 kB/s with the index).
pub const DEFAULT_MEMORY_LIMIT_BYTES: usize = 64 << 20;

/// First pause before retrying a failed commit (wall time).
pub const RETRY_MIN: Duration = Duration::from_secs(1);

/// Longest pause between retries of a failed commit (wall time).
pub const RETRY_MAX: Duration = Duration::from_secs(8);

/// How long [`TripWriter::finish`] waits for a lock held by another process.
pub const FINISH_BUSY_WAIT: Duration = Duration::from_secs(30);

/// Bytes of bookkeeping per held frame (its arrival time and end offset).
const FRAME_INDEX_BYTES: usize = std::mem::size_of::<(f64, usize)>();

/// How the writer's commits are going.
#[derive(Debug)]
enum Health {
    /// Commits succeed.
    Good,
    /// Commits fail; data is held in memory and retried.
    Failing {
        /// When the first failure happened.
        since: Instant,
        /// The first failure's message.
        cause: String,
        /// Failed attempts so far.
        attempts: u32,
        /// No retry before this.
        next_try: Instant,
    },
    /// The memory bound was reached: the recording has stopped.
    Stopped(Error),
}

/// Records one trip. Push frames as they arrive (with their arrival times on the trip's time
/// base); the writer commits at least once per second of data time or of wall time, and on
/// [`flush`](Self::flush). [`finish`](Self::finish) stores summary, track and state atomically.
/// Dropping an unfinished writer commits what it has and marks the trip `interrupted`.
pub struct TripWriter {
    conn: Connection,
    db_path: PathBuf,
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
    health: Health,
    memory_limit_bytes: usize,
    /// Bytes of events and fixes held (frames are counted from their buffers).
    other_bytes: usize,
    done: bool,
}

impl TripWriter {
    /// Inserts the trip (state `recording`) through `conn`, the opener's connection to the
    /// database at `db_path`, and returns its writer (with a connection of its own).
    pub(crate) fn start(conn: &mut Connection, db_path: &Path, new: &NewTrip) -> Result<Self> {
        if !new.started_at_unix_s.is_finite() {
            return Err(Error::InvalidInput("start time is not finite".to_owned()));
        }
        let name = lock::new_lock_name(db_path);
        let lock_file = lock::lock_path(db_path, &name);
        // The lock first, then the row: an opener never sees our row without our lock.
        let lock = WriterLock::try_acquire(&lock_file)?.ok_or_else(|| {
            Error::InvalidInput(format!("lock file {} is held", lock_file.display()))
        })?;
        let inserted = (|| -> Result<(Connection, TripId)> {
            let own = sql::connect(db_path)?;
            let device_json = new.device.as_ref().map(serde_json::to_string).transpose()?;
            let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
            let device_ref = match &new.device {
                Some(info) => Some(sql::upsert_device_tx(
                    &tx,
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
            let trip = tx.last_insert_rowid();
            tx.commit()?;
            Ok((own, trip))
        })();
        let (own, trip) = match inserted {
            Ok(x) => x,
            Err(e) => {
                lock.release_and_remove();
                return Err(e);
            }
        };
        tracing::info!(trip, method = %new.method, "recording started");
        Ok(TripWriter {
            conn: own,
            db_path: db_path.to_owned(),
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
            health: Health::Good,
            memory_limit_bytes: DEFAULT_MEMORY_LIMIT_BYTES,
            other_bytes: 0,
            done: false,
        })
    }

    /// Sets the bound on data held in memory while commits fail (default
    /// [`DEFAULT_MEMORY_LIMIT_BYTES`]; at least 64 kB).
    pub fn set_memory_limit_bytes(&mut self, limit_bytes: usize) {
        self.memory_limit_bytes = limit_bytes.max(64 << 10);
    }

    /// Bytes of data held in memory, not yet committed (frames with their index, events,
    /// fixes).
    pub fn held_bytes(&self) -> usize {
        self.frame_bytes.len() + self.frame_index.len() * FRAME_INDEX_BYTES + self.other_bytes
    }

    /// True while commits are failing (the data is held in memory and retried).
    pub fn is_failing(&self) -> bool {
        !matches!(self.health, Health::Good)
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

    /// Refuses new data once the recording has stopped.
    fn check_accepting(&self) -> Result<()> {
        match &self.health {
            Health::Stopped(e) => Err(clone_stop(e)),
            _ => Ok(()),
        }
    }

    fn maybe_flush(&mut self) -> Result<()> {
        let due = match &self.health {
            Health::Good => {
                let data_due = self
                    .oldest_unflushed_s
                    .is_some_and(|t0| self.last_arrival_s - t0 >= FLUSH_INTERVAL.as_secs_f64());
                data_due
                    || self.frame_bytes.len() >= MAX_BUFFERED_BYTES
                    || self.last_flush.elapsed() >= FLUSH_INTERVAL
            }
            Health::Failing { next_try, .. } => Instant::now() >= *next_try,
            Health::Stopped(_) => false,
        };
        if due {
            self.try_flush();
        }
        if let Health::Failing { since, cause, .. } = &self.health {
            let held = self.held_bytes();
            if held > self.memory_limit_bytes {
                let e = Error::WriterFull {
                    path: self.db_path.clone(),
                    cause: cause.clone(),
                    failing_s: since.elapsed().as_secs_f64(),
                    held_bytes: held,
                    limit_bytes: self.memory_limit_bytes,
                };
                // Returned to the caller, who reports it; logged here for the record only.
                tracing::info!(trip = self.trip, "{e}");
                self.health = Health::Stopped(clone_stop(&e));
                return Err(e);
            }
        }
        Ok(())
    }

    /// One commit attempt of everything held; failures change the health, they are not
    /// returned (the data stays held).
    fn try_flush(&mut self) {
        let frames = self.frame_index.len();
        match self.flush_inner() {
            Ok(()) => {
                if let Health::Failing {
                    since, attempts, ..
                } = &self.health
                {
                    tracing::warn!(
                        trip = self.trip,
                        file = %self.db_path.display(),
                        "storage works again after {:.1} s and {attempts} failed attempt(s): \
                         {frames} held frames committed, nothing lost",
                        since.elapsed().as_secs_f64()
                    );
                    self.health = Health::Good;
                }
            }
            Err(e) => {
                let e = e.at(&self.db_path);
                let now = Instant::now();
                match &mut self.health {
                    Health::Good => {
                        tracing::warn!(
                            trip = self.trip,
                            "could not store the recording: {e}; keeping it in memory (up to \
                             {} MiB) and retrying",
                            self.memory_limit_bytes >> 20
                        );
                        self.health = Health::Failing {
                            since: now,
                            cause: e.to_string(),
                            attempts: 1,
                            next_try: now + RETRY_MIN,
                        };
                    }
                    Health::Failing {
                        attempts, next_try, ..
                    } => {
                        *attempts += 1;
                        let pause = RETRY_MIN
                            .saturating_mul(1 << (*attempts - 1).min(8))
                            .min(RETRY_MAX);
                        *next_try = now + pause;
                        tracing::debug!(trip = self.trip, attempts = *attempts, error = %e, "commit retry failed");
                    }
                    Health::Stopped(_) => {}
                }
            }
        }
    }

    /// Stores one BLE notification exactly as received, with its arrival time on the trip's
    /// time base (s). Commits when a second of data or wall time has gathered.
    ///
    /// # Errors
    /// A non-finite time; [`StorageError::WriterStopped`](crate::StorageError::WriterStopped) once the
    /// data held while commits fail has reached its bound (the recording has to stop). A
    /// failing commit alone is not an error: the data is held and retried (see the module
    /// docs).
    pub fn push_frame(&mut self, arrival_s: f64, data: &[u8]) -> StorageResult<()> {
        self.check_accepting()?;
        self.note_arrival(arrival_s)?;
        self.frame_bytes.extend_from_slice(data);
        self.frame_index.push((arrival_s, self.frame_bytes.len()));
        Ok(self.maybe_flush()?)
    }

    /// Stores a decoder event (gap, CRC error, disconnect...).
    pub fn push_event(&mut self, event: DecoderEvent) -> StorageResult<()> {
        self.check_accepting()?;
        self.note_arrival(event.t_s)?;
        self.other_bytes += std::mem::size_of::<DecoderEvent>() + event.detail.len();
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
        self.check_accepting()?;
        self.note_arrival(fix.t_s)?;
        self.other_bytes += std::mem::size_of::<GpsFix>();
        self.gps.push(fix);
        Ok(self.maybe_flush()?)
    }

    /// Commits everything buffered now.
    ///
    /// # Errors
    /// The commit's failure (the data stays held, and later pushes retry it).
    pub fn flush(&mut self) -> StorageResult<()> {
        let frames = self.frame_index.len();
        match self.flush_inner() {
            Ok(()) => {
                if let Health::Failing { since, .. } = &self.health {
                    tracing::warn!(
                        trip = self.trip,
                        "storage works again after {:.1} s: {frames} held frames committed",
                        since.elapsed().as_secs_f64()
                    );
                    self.health = Health::Good;
                }
                Ok(())
            }
            Err(e) => Err(e.at(&self.db_path).into()),
        }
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
        self.other_bytes = 0;
        self.oldest_unflushed_s = None;
        self.last_flush = Instant::now();
    }

    /// Finishes the trip in one transaction: the remaining buffers, the summary on the trip, the
    /// track (as the trip's `live` track) and the state `finished`. Returns the track id.
    ///
    /// A lock held by another process is waited out for up to [`FINISH_BUSY_WAIT`] (logged
    /// once); other failures return at once.
    ///
    /// # Errors
    /// The final commit failed, or the recording had stopped: the trip is then `interrupted`
    /// (marked now if the database takes it, else at its next open) with what was committed.
    pub fn finish(mut self, summary: &NavSummary, ended_at_unix_s: f64) -> StorageResult<TrackId> {
        if let Health::Stopped(e) = &self.health {
            return Err(clone_stop(e).into());
        }
        validate_summary(summary)?;
        let deadline = Instant::now() + FINISH_BUSY_WAIT;
        let mut said = false;
        loop {
            match self.finish_inner(summary, ended_at_unix_s) {
                Ok(t) => return Ok(t),
                Err(e) if e.is_busy() && Instant::now() < deadline => {
                    if !said {
                        tracing::warn!(
                            trip = self.trip,
                            "{}; waiting up to {} s to store the trip",
                            e.at(&self.db_path),
                            FINISH_BUSY_WAIT.as_secs()
                        );
                        said = true;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(e) => {
                    let e = e.at(&self.db_path);
                    // One quick try to mark the trip interrupted; if the database refuses that
                    // too, the next open does (our lock is released with `self`). The caller
                    // reports `e`: nothing more is logged here.
                    let _ = self.conn.busy_timeout(Duration::from_millis(200));
                    if let Err(again) = self.interrupt_inner() {
                        tracing::debug!(trip = self.trip, error = %again, "interrupt after a failed finish");
                    }
                    self.done = true;
                    return Err(e.into());
                }
            }
        }
    }

    fn finish_inner(&mut self, summary: &NavSummary, ended_at_unix_s: f64) -> Result<TrackId> {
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
    ///
    /// # Errors
    /// The commit failed: the trip is then marked `interrupted` at the next open, with what was
    /// committed before.
    pub fn interrupt(mut self) -> StorageResult<()> {
        let r = self.interrupt_inner();
        self.done = true; // one attempt: `drop` does not try again
        r.map_err(|e| e.at(&self.db_path).into())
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
            // Not waiting for another process's lock here: the next open marks the trip
            // interrupted just as well.
            let _ = self.conn.busy_timeout(Duration::from_millis(200));
            if let Err(e) = self.interrupt_inner() {
                // The lock is released below; the next open marks the trip interrupted.
                tracing::warn!(
                    trip = self.trip,
                    "could not close the recording ({}); it will show as interrupted with what \
                     was stored",
                    e.at(&self.db_path)
                );
            }
        }
        if let Some(lock) = self.lock.take() {
            lock.release_and_remove();
        }
    }
}

/// A copy of the stop error (the internal error holds a non-clonable SQLite error in general;
/// the stop error is always [`Error::WriterFull`]).
fn clone_stop(e: &Error) -> Error {
    match e {
        Error::WriterFull {
            path,
            cause,
            failing_s,
            held_bytes,
            limit_bytes,
        } => Error::WriterFull {
            path: path.clone(),
            cause: cause.clone(),
            failing_s: *failing_s,
            held_bytes: *held_bytes,
            limit_bytes: *limit_bytes,
        },
        other => Error::InvalidInput(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Database, StorageError, TripState};
    use plasys_core::nav::Method;

    fn new_trip() -> NewTrip {
        NewTrip {
            started_at_unix_s: 1.7e9,
            device: None,
            user: None,
            method: Method::Ekf,
        }
    }

    fn summary() -> NavSummary {
        NavSummary {
            method: Method::Ekf,
            distance_m: 1.0,
            strides: 1,
            steps: 2,
            duration_s: 2.0,
            final_position_m: [1.0, 0.0, 0.0],
            gap_s: 0.0,
            skipped_samples: 0,
            track: Vec::new(),
        }
    }

    /// Emulates a full disk: the writer's connection may not grow the file beyond its size.
    fn fill_disk(w: &TripWriter) {
        let pages: i64 = w
            .conn
            .query_row("PRAGMA page_count", [], |r| r.get(0))
            .expect("page_count");
        w.conn
            .pragma_update(None, "max_page_count", pages)
            .expect("max_page_count");
    }

    fn free_disk(w: &TripWriter) {
        w.conn
            .pragma_update(None, "max_page_count", 1_000_000_000_i64)
            .expect("max_page_count");
    }

    fn attempts(w: &TripWriter) -> u32 {
        match &w.health {
            Health::Failing { attempts, .. } => *attempts,
            _ => 0,
        }
    }

    fn frames_stored(db: &mut Database, trip: TripId) -> usize {
        db.frames(trip).expect("frames").len()
    }

    #[test]
    fn disk_full_holds_the_data_tries_once_and_commits_all_when_space_returns() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.db");
        let mut db = Database::open(&path).expect("open");
        let mut w = db.start_trip(&new_trip()).expect("start");
        let trip = w.trip_id();
        fill_disk(&w);
        // 20 s of data at 100 frames/s, pushed within far less than RETRY_MIN of wall time.
        for i in 0..2000u32 {
            w.push_frame(f64::from(i) * 0.01, &[7u8; 120])
                .expect("held, not an error");
        }
        assert!(w.is_failing());
        assert_eq!(
            attempts(&w),
            1,
            "no retry storm: one attempt until the pause is over"
        );
        assert_eq!(w.frames_committed(), 0);
        assert_eq!(w.frames_pending(), 2000, "nothing dropped");
        assert!(w.held_bytes() >= 2000 * 120);
        free_disk(&w);
        w.flush().expect("space is back");
        assert!(!w.is_failing());
        assert_eq!(w.frames_committed(), 2000);
        w.finish(&summary(), 1.7e9 + 30.0).expect("finish");
        assert_eq!(frames_stored(&mut db, trip), 2000);
        assert_eq!(db.trip_row(trip).expect("row").state, TripState::Finished);
    }

    #[test]
    fn a_retry_after_the_pause_commits_what_was_held() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.db");
        let mut db = Database::open(&path).expect("open");
        let mut w = db.start_trip(&new_trip()).expect("start");
        let trip = w.trip_id();
        fill_disk(&w);
        for i in 0..300u32 {
            w.push_frame(f64::from(i) * 0.01, &[1u8; 40]).expect("held");
        }
        assert!(w.is_failing());
        free_disk(&w);
        std::thread::sleep(RETRY_MIN + Duration::from_millis(50));
        w.push_frame(3.0, &[1u8; 40]).expect("push");
        assert!(!w.is_failing(), "the retry after the pause succeeded");
        assert_eq!(w.frames_committed(), 301);
        drop(w);
        assert_eq!(frames_stored(&mut db, trip), 301);
    }

    #[test]
    fn memory_bound_stops_the_recording_clearly_and_leaves_the_trip_consistent() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.db");
        let mut db = Database::open(&path).expect("open");
        let mut w = db.start_trip(&new_trip()).expect("start");
        let trip = w.trip_id();
        for i in 0..150u32 {
            w.push_frame(f64::from(i) * 0.01, &[2u8; 100])
                .expect("push");
        }
        w.flush().expect("flush");
        fill_disk(&w);
        w.set_memory_limit_bytes(64 << 10);
        let mut stopped = None;
        for i in 150..10_000u32 {
            if let Err(e) = w.push_frame(f64::from(i) * 0.01, &[2u8; 100]) {
                stopped = Some((i, e));
                break;
            }
        }
        let (at, err) = stopped.expect("the bound stops the recording");
        assert!(at < 1000, "stopped near 64 kB of held data, at frame {at}");
        let StorageError::WriterStopped(msg) = &err else {
            panic!("expected WriterStopped, got {err:?}");
        };
        assert!(
            msg.contains("t.db") && msg.contains("disk full") && msg.contains("recording stopped"),
            "{msg}"
        );
        // Nothing more is taken, and finishing reports the stop.
        assert!(matches!(
            w.push_frame(99.0, &[0]),
            Err(StorageError::WriterStopped(_))
        ));
        assert!(matches!(
            w.finish(&summary(), 1.7e9 + 100.0),
            Err(StorageError::WriterStopped(_))
        ));
        // The trip is consistent: interrupted at the next open, with what was committed.
        drop(db);
        let mut db = Database::open(&path).expect("reopen");
        assert_eq!(
            db.trip_row(trip).expect("row").state,
            TripState::Interrupted
        );
        assert_eq!(frames_stored(&mut db, trip), 150);
        db.integrity_check().expect("intact");
    }

    #[test]
    fn a_lock_held_by_another_process_is_waited_out() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.db");
        let mut db = Database::open(&path).expect("open");
        let mut w = db.start_trip(&new_trip()).expect("start");
        let trip = w.trip_id();
        w.conn
            .busy_timeout(Duration::from_millis(50))
            .expect("short busy timeout");
        // Another connection takes the write lock while the writer records.
        let other = Connection::open(&path).expect("other");
        other.execute_batch("BEGIN EXCLUSIVE").expect("lock");
        for i in 0..300u32 {
            w.push_frame(f64::from(i) * 0.01, &[3u8; 50])
                .expect("held while locked");
        }
        assert!(w.is_failing());
        assert_eq!(w.frames_committed(), 0);
        // Finish while still locked; the lock goes away 0.5 s later.
        let release = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(500));
            other.execute_batch("COMMIT").expect("release");
        });
        let t0 = Instant::now();
        w.finish(&summary(), 1.7e9 + 10.0)
            .expect("finish waits the lock out");
        assert!(t0.elapsed() < FINISH_BUSY_WAIT);
        release.join().expect("thread");
        let row = db.trip_row(trip).expect("row");
        assert_eq!(row.state, TripState::Finished);
        assert_eq!(row.distance_m, Some(1.0), "the summary is stored");
        assert_eq!(frames_stored(&mut db, trip), 300, "every frame stored");
    }
}
