//! Opening the database (with the checks that keep a foreign or newer file untouched), the
//! `write(|tx| ..)` helper, and the queries for review.

use crate::error::{Error, Result, StorageError, StorageResult};
use crate::files;
use crate::lock::{self, WriterLock};
use crate::model::*;
use crate::schema;
use crate::sql::{self, upsert_device_tx, BUSY_TIMEOUT};
use crate::writer::TripWriter;
use plasys_core::nav::{Activity, NavSummary, StrideRecord};
use plasys_core::protocol::DeviceInfo;
use plasys_core::{GpsFix, GpsVelocity};
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, Row, Transaction};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The 16-byte header every SQLite 3 database file starts with.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// A PLASYS database. One value per connection; open several (threads, processes) to read while
/// a [`TripWriter`] records: the file is in WAL mode, readers see every committed batch.
pub struct Database {
    conn: Connection,
    path: PathBuf,
    /// Opened read-only (asked for, or the file is not writable): every change is refused.
    read_only: bool,
}

impl std::fmt::Debug for Database {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Database")
            .field("path", &self.path)
            .field("read_only", &self.read_only)
            .finish_non_exhaustive()
    }
}

/// How [`Database::open_with`] treats the path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OpenMode {
    /// Create the database (and its directories) if missing: for recording.
    Create,
    /// Refuse a missing or empty file: for reviewing, exporting, deleting.
    Existing,
    /// Like `Existing`, and never write (no migration, no recovery of abandoned trips).
    ReadOnly,
}

/// What a file's first bytes say.
enum FileKind {
    /// No file.
    Missing,
    /// An empty file.
    Empty,
    /// A SQLite database (header fields as found; the WAL may hold newer values).
    Sqlite { application_id: i32 },
}

fn inspect_file(path: &Path) -> Result<FileKind> {
    let mut f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(FileKind::Missing),
        Err(source) => {
            return Err(Error::Io {
                path: path.to_owned(),
                source,
            })
        }
    };
    let mut header = Vec::with_capacity(100);
    f.by_ref()
        .take(100)
        .read_to_end(&mut header)
        .map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
    if header.is_empty() {
        return Ok(FileKind::Empty);
    }
    if header.len() < 100 || &header[..16] != SQLITE_MAGIC {
        header.truncate(16);
        return Err(Error::NotSqlite {
            path: path.to_owned(),
            header,
        });
    }
    let application_id = i32::from_be_bytes([header[68], header[69], header[70], header[71]]);
    Ok(FileKind::Sqlite { application_id })
}

/// True when the database has no write-ahead log with content (no `-wal`, or an empty one).
fn wal_is_empty(path: &Path) -> bool {
    let [wal, _, _] = files::companions(path);
    std::fs::metadata(wal).map_or(true, |m| m.len() == 0)
}

/// Opens `path` read-only as an immutable file (no locking, no `-shm`): for a database on a
/// read-only file system, which nobody can change meanwhile.
fn open_immutable(path: &Path) -> rusqlite::Result<Connection> {
    let mut uri = String::from("file:");
    for b in path.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                uri.push(char::from(b))
            }
            _ => uri.push_str(&format!("%{b:02X}")),
        }
    }
    uri.push_str("?immutable=1");
    Connection::open_with_flags(
        uri,
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
}

fn sql_to_open_error(path: &Path, e: rusqlite::Error) -> Error {
    match e.sqlite_error_code() {
        Some(rusqlite::ErrorCode::NotADatabase) | Some(rusqlite::ErrorCode::DatabaseCorrupt) => {
            Error::Corrupt {
                path: path.to_owned(),
                detail: e.to_string(),
            }
        }
        _ => Error::Sql(e),
    }
}

impl Database {
    /// Opens (or creates) the PLASYS database at `path`.
    ///
    /// Refused, and left byte-for-byte untouched: a file that is not SQLite, a SQLite file of
    /// another application (`application_id`, or no id but tables of its own), a database of a
    /// newer schema version. An older schema is migrated forward. Trips left `recording` by a
    /// writer that is no longer alive are marked `interrupted` (their frames stay readable).
    ///
    /// A new database and the directories created for it are private (`0600` / `0700`); an
    /// existing database file (and its `-wal`/`-shm`) readable by others is tightened to
    /// owner-only, with a warning. A file that cannot be written (permissions, read-only file
    /// system) is opened read-only: reading works, changes fail with
    /// [`StorageError::ReadOnly`] naming the file.
    pub fn open(path: impl AsRef<Path>) -> StorageResult<Self> {
        Self::open_with(path.as_ref(), OpenMode::Create)
    }

    /// Opens the PLASYS database at `path` only if it exists: a missing (or empty) file is
    /// refused with [`StorageError::NoDatabase`] and nothing is created, neither the file nor
    /// its directories. For commands that review, export or change stored trips. Otherwise as
    /// [`Database::open`].
    pub fn open_existing(path: impl AsRef<Path>) -> StorageResult<Self> {
        Self::open_with(path.as_ref(), OpenMode::Existing)
    }

    /// Opens an existing PLASYS database for reading only: nothing is written (no migration, no
    /// recovery of abandoned recordings); every change is refused with
    /// [`StorageError::ReadOnly`]. A database of an older schema is refused (it would need
    /// migrating). Missing files as in [`Database::open_existing`].
    pub fn open_read_only(path: impl AsRef<Path>) -> StorageResult<Self> {
        Self::open_with(path.as_ref(), OpenMode::ReadOnly)
    }

    fn open_with(path: &Path, mode: OpenMode) -> StorageResult<Self> {
        Self::open_inner(path, mode).map_err(|e| StorageError::from(e.at(path)))
    }

    /// True when this database was opened read-only (asked for, or the file is not writable).
    pub fn is_read_only(&self) -> bool {
        self.read_only
    }

    fn open_inner(path: &Path, mode: OpenMode) -> Result<Self> {
        let kind = inspect_file(path)?;
        match kind {
            FileKind::Missing | FileKind::Empty if mode != OpenMode::Create => {
                return Err(Error::NoDatabase {
                    path: path.to_owned(),
                })
            }
            FileKind::Missing => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    files::create_dir_all_inner(dir)?;
                }
                files::create_private_file(path)?;
            }
            FileKind::Empty | FileKind::Sqlite { .. } => {
                if let Err(e) = files::tighten_database_files(path) {
                    // Not ours to change (another owner, a read-only file system): say so and go
                    // on, the data is readable either way.
                    tracing::warn!(error = %e, "could not make the database private");
                }
            }
        }
        if let FileKind::Sqlite { application_id } = kind {
            if application_id != 0 && application_id != schema::APPLICATION_ID {
                return Err(Error::ForeignDatabase {
                    path: path.to_owned(),
                    found: application_id,
                    expected: schema::APPLICATION_ID,
                });
            }
        }
        let flags = match mode {
            // The file exists now (created private above if it was missing): never let SQLite
            // create it with its own default mode.
            OpenMode::Create | OpenMode::Existing => OpenFlags::SQLITE_OPEN_READ_WRITE,
            OpenMode::ReadOnly => OpenFlags::SQLITE_OPEN_READ_ONLY,
        } | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let mut conn =
            Connection::open_with_flags(path, flags).map_err(|e| sql_to_open_error(path, e))?;
        conn.busy_timeout(BUSY_TIMEOUT)?;
        // Authoritative values (the WAL, if any, is read now).
        let read_ids = |c: &Connection| -> rusqlite::Result<(i32, u32, i64)> {
            let app: i32 = c.pragma_query_value(None, "application_id", |r| r.get(0))?;
            let ver: u32 = c.pragma_query_value(None, "user_version", |r| r.get(0))?;
            let objects: i64 =
                c.query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))?;
            Ok((app, ver, objects))
        };
        let (app, version, objects) = match read_ids(&conn) {
            Ok(ids) => ids,
            // A WAL database on a read-only file system: SQLite cannot create its -shm. With no
            // WAL content to miss, it can be read as an immutable file.
            Err(e)
                if e.sqlite_error_code() == Some(rusqlite::ErrorCode::CannotOpen)
                    && wal_is_empty(path) =>
            {
                conn = open_immutable(path).map_err(|e| sql_to_open_error(path, e))?;
                tracing::info!(file = %path.display(), "read-only file system: opened immutable");
                read_ids(&conn).map_err(|e| sql_to_open_error(path, e))?
            }
            Err(e) => return Err(sql_to_open_error(path, e)),
        };
        // SQLite falls back to read-only when the file is not writable.
        let read_only = conn.is_readonly(rusqlite::MAIN_DB)?;
        let fresh = app == 0 && version == 0 && objects == 0;
        if !fresh && app != schema::APPLICATION_ID {
            return Err(Error::ForeignDatabase {
                path: path.to_owned(),
                found: app,
                expected: schema::APPLICATION_ID,
            });
        }
        if version > schema::VERSION {
            return Err(Error::NewerSchema {
                path: path.to_owned(),
                found: version,
                supported: schema::VERSION,
            });
        }
        if !fresh && version == 0 {
            return Err(Error::Corrupt {
                path: path.to_owned(),
                detail: "PLASYS application id but no schema version".to_owned(),
            });
        }
        sql::configure(&conn)?;
        if read_only && (fresh || version < schema::VERSION) {
            return Err(Error::ReadOnly {
                path: path.to_owned(),
                needed: if fresh {
                    "a new database cannot be created in it"
                } else {
                    "its schema needs upgrading before this build can use it"
                },
            });
        }
        if fresh {
            // Stamp id and version in rollback-journal mode, so that the file header carries them
            // before WAL mode starts.
            let tx = conn.transaction()?;
            schema::init(&tx)?;
            tx.commit()?;
            tracing::info!(version = schema::VERSION, "created new database");
        } else if version < schema::VERSION {
            let tx = conn.transaction()?;
            schema::upgrade_from(&tx, version)?;
            tx.commit()?;
            tracing::info!(from = version, to = schema::VERSION, "upgraded database");
        }
        if read_only {
            tracing::info!(file = %path.display(), "database opened read-only");
        } else {
            let mode: String =
                conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get(0))?;
            if !mode.eq_ignore_ascii_case("wal") {
                tracing::warn!(mode = %mode, "database not in WAL mode");
            }
        }
        let mut db = Database {
            conn,
            path: path.to_owned(),
            read_only,
        };
        if read_only {
            return Ok(db);
        }
        let n = db.recover_abandoned_inner()?;
        if n > 0 {
            tracing::info!(trips = n, "marked abandoned recordings as interrupted");
        }
        Ok(db)
    }

    /// The file this database lives in.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Runs `f` in a transaction that is committed only if `f` returns `Ok` (rolled back
    /// otherwise, also on panic). On a read-only database it fails at once with SQLite's
    /// `SQLITE_READONLY`.
    pub fn write<T, E>(&mut self, f: impl FnOnce(&Transaction<'_>) -> Result<T, E>) -> Result<T, E>
    where
        E: From<rusqlite::Error>,
    {
        if self.read_only {
            return Err(rusqlite::Error::SqliteFailure(
                rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_READONLY),
                Some("the database was opened read-only".to_owned()),
            )
            .into());
        }
        let tx = self
            .conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
        let value = f(&tx)?;
        tx.commit()?;
        Ok(value)
    }

    /// Runs `f` in a read transaction: one consistent snapshot, even while a writer commits.
    fn read<T>(&mut self, f: impl FnOnce(&Transaction<'_>) -> Result<T>) -> Result<T> {
        let tx = self.conn.transaction()?;
        let value = f(&tx)?;
        tx.commit()?;
        Ok(value)
    }

    /// `PRAGMA integrity_check` (and `foreign_key_check`): `Ok` when SQLite finds nothing wrong.
    pub fn integrity_check(&self) -> StorageResult<()> {
        let check = || -> Result<()> {
            let mut stmt = self.conn.prepare("PRAGMA integrity_check")?;
            let msgs: Vec<String> = stmt
                .query_map([], |r| r.get(0))?
                .collect::<rusqlite::Result<_>>()?;
            if msgs != ["ok"] {
                return Err(Error::Corrupt {
                    path: self.path.clone(),
                    detail: msgs.join("; "),
                });
            }
            let mut stmt = self.conn.prepare("PRAGMA foreign_key_check")?;
            let bad = stmt.query_map([], |r| r.get::<_, String>(0))?.count();
            if bad > 0 {
                return Err(Error::Corrupt {
                    path: self.path.clone(),
                    detail: format!("{bad} rows violate foreign keys"),
                });
            }
            Ok(())
        };
        check().map_err(|e| self.fail(e))
    }

    /// Marks trips left `recording` by a writer that is no longer alive as `interrupted`.
    /// Returns how many. Runs on every open; safe while live writers record (theirs are kept).
    pub fn recover_abandoned(&mut self) -> StorageResult<usize> {
        self.recover_abandoned_inner().map_err(|e| self.fail(e))
    }

    fn recover_abandoned_inner(&mut self) -> Result<usize> {
        let candidates: Vec<(i64, Option<String>)> = {
            let mut stmt = self
                .conn
                .prepare("SELECT id, writer_lock FROM trips WHERE state = 'recording'")?;
            let rows = stmt
                .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?
                .collect::<rusqlite::Result<_>>()?;
            rows
        };
        let mut n = 0;
        for (id, lock) in candidates {
            // Holding the probe keeps a new writer from claiming the same lock meanwhile
            // (lock names are unique anyway).
            let probe = match &lock {
                Some(name) => {
                    match WriterLock::try_acquire(&lock::lock_path(&self.path, name))? {
                        Some(p) => Some(p),
                        None => continue, // a live writer holds it
                    }
                }
                None => None,
            };
            let changed = self.write(|tx| -> Result<usize> {
                Ok(tx.execute(
                    "UPDATE trips SET state = 'interrupted', writer_lock = NULL
                     WHERE id = ?1 AND state = 'recording'",
                    [id],
                )?)
            })?;
            if let Some(p) = probe {
                p.release_and_remove();
            }
            n += changed;
            tracing::info!(trip = id, "recording abandoned by its writer: interrupted");
        }
        self.remove_orphan_locks();
        Ok(n)
    }

    /// Removes lock files of writers that died between taking their lock and inserting their
    /// trip (no trip refers to them and nobody holds them).
    fn remove_orphan_locks(&self) {
        let (Some(dir), Some(file)) = (self.path.parent(), self.path.file_name()) else {
            return;
        };
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        let file = file.to_string_lossy();
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if !lock::is_lock_name(&file, &name) {
                continue;
            }
            let referenced: rusqlite::Result<Option<i64>> = self
                .conn
                .query_row(
                    "SELECT id FROM trips WHERE writer_lock = ?1",
                    [&name],
                    |r| r.get(0),
                )
                .optional();
            if !matches!(referenced, Ok(None)) {
                continue;
            }
            if let Ok(Some(lock)) = WriterLock::try_acquire(&entry.path()) {
                lock.release_and_remove();
            }
        }
    }

    /// Starts recording a trip: inserts the trip (state `recording`) and returns its writer,
    /// which has its own connection and may move to another thread.
    pub fn start_trip(&mut self, new: &NewTrip) -> StorageResult<TripWriter> {
        TripWriter::start(&mut self.conn, &self.path, new).map_err(|e| self.fail(e))
    }

    /// Inserts or updates a paired shoe module (keyed by its device id). Returns its row id.
    pub fn upsert_device(
        &mut self,
        info: &DeviceInfo,
        name: &str,
        last_seen_unix_s: f64,
    ) -> StorageResult<i64> {
        self.write(|tx| upsert_device_tx(tx, info, name, last_seen_unix_s))
            .map_err(|e| self.fail(e))
    }

    /// Every paired module, most recently seen first.
    pub fn devices(&self) -> StorageResult<Vec<Device>> {
        let run = || -> Result<Vec<Device>> {
            let mut stmt = self.conn.prepare(
                "SELECT id, device_id, name, info_json, last_seen_at FROM devices
                 ORDER BY last_seen_at DESC, id DESC",
            )?;
            let rows: Vec<(i64, String, String, String, f64)> = stmt
                .query_map([], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
                })?
                .collect::<rusqlite::Result<_>>()?;
            rows.into_iter()
                .map(|(id, device_id, name, json, last_seen_at)| {
                    Ok(Device {
                        id,
                        device_id,
                        name,
                        info: parse_json("devices", "info_json", id, &json)?,
                        last_seen_at,
                    })
                })
                .collect()
        };
        run().map_err(|e| self.fail(e))
    }

    /// Adds a user profile. Returns its id.
    pub fn add_user(
        &mut self,
        name: &str,
        height_m: Option<f64>,
        created_at_unix_s: f64,
    ) -> StorageResult<i64> {
        if name.trim().is_empty() {
            return Err(Error::InvalidInput("user name is empty".to_owned()).into());
        }
        if let Some(h) = height_m {
            if !(0.3..=3.0).contains(&h) {
                return Err(Error::InvalidInput(format!("height {h} m outside 0.3..3.0 m")).into());
            }
        }
        self.write(|tx| -> Result<i64> {
            let taken: Option<i64> = tx
                .query_row("SELECT id FROM users WHERE name = ?1", [name], |r| r.get(0))
                .optional()?;
            if taken.is_some() {
                return Err(Error::InvalidInput(
                    "a user with this name exists".to_owned(),
                ));
            }
            tx.execute(
                "INSERT INTO users (name, height_m, created_at) VALUES (?1, ?2, ?3)",
                params![name, height_m, created_at_unix_s],
            )?;
            Ok(tx.last_insert_rowid())
        })
        .map_err(|e| self.fail(e))
    }

    /// Stores the user's calibrated step-length model and learned corrections (JSON).
    pub fn set_user_model(&mut self, user: i64, model: &serde_json::Value) -> StorageResult<()> {
        let json = serde_json::to_string(model).map_err(Error::from)?;
        self.write(|tx| -> Result<()> {
            let n = tx.execute(
                "UPDATE users SET model_json = ?2 WHERE id = ?1",
                params![user, json],
            )?;
            if n == 0 {
                return Err(Error::NotFound {
                    what: "user",
                    id: user,
                });
            }
            Ok(())
        })
        .map_err(|e| self.fail(e))
    }

    /// Every user, by name.
    pub fn users(&self) -> StorageResult<Vec<User>> {
        let run = || -> Result<Vec<User>> {
            let mut stmt = self.conn.prepare(
                "SELECT id, name, height_m, model_json, created_at FROM users ORDER BY name",
            )?;
            let rows: Vec<UserRow> = stmt
                .query_map([], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
                })?
                .collect::<rusqlite::Result<_>>()?;
            rows.into_iter()
                .map(|(id, name, height_m, model, created_at)| {
                    Ok(User {
                        id,
                        name,
                        height_m,
                        model: model
                            .map(|m| parse_json("users", "model_json", id, &m))
                            .transpose()?,
                        created_at,
                    })
                })
                .collect()
        };
        run().map_err(|e| self.fail(e))
    }

    /// Records a calibration walk. Returns its id.
    pub fn add_calibration_walk(
        &mut self,
        user: i64,
        trip: Option<TripId>,
        walked_at_unix_s: f64,
        true_distance_m: f64,
        measured_distance_m: Option<f64>,
        result: Option<&serde_json::Value>,
    ) -> StorageResult<i64> {
        if !(true_distance_m.is_finite() && true_distance_m > 0.0) {
            return Err(Error::InvalidInput("true distance must be > 0 m".to_owned()).into());
        }
        let result = result
            .map(serde_json::to_string)
            .transpose()
            .map_err(Error::from)?;
        self.write(|tx| -> Result<i64> {
            tx.execute(
                "INSERT INTO calibration_walks
                 (user_ref, trip_ref, walked_at, true_distance_m, measured_distance_m, result_json)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![
                    user,
                    trip,
                    walked_at_unix_s,
                    true_distance_m,
                    measured_distance_m,
                    result
                ],
            )?;
            Ok(tx.last_insert_rowid())
        })
        .map_err(|e| self.fail(e))
    }

    /// The user's calibration walks, oldest first.
    pub fn calibration_walks(&self, user: i64) -> StorageResult<Vec<CalibrationWalk>> {
        let run = || -> Result<Vec<CalibrationWalk>> {
            let mut stmt = self.conn.prepare(
                "SELECT id, user_ref, trip_ref, walked_at, true_distance_m, measured_distance_m,
                        result_json
                 FROM calibration_walks WHERE user_ref = ?1 ORDER BY walked_at, id",
            )?;
            let rows: Vec<_> = stmt
                .query_map([user], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get(1)?,
                        r.get(2)?,
                        r.get(3)?,
                        r.get(4)?,
                        r.get(5)?,
                        r.get::<_, Option<String>>(6)?,
                    ))
                })?
                .collect::<rusqlite::Result<_>>()?;
            rows.into_iter()
                .map(|(id, user, trip, walked_at, t, m, res)| {
                    Ok(CalibrationWalk {
                        id,
                        user,
                        trip,
                        walked_at,
                        true_distance_m: t,
                        measured_distance_m: m,
                        result: res
                            .map(|s| parse_json("calibration_walks", "result_json", id, &s))
                            .transpose()?,
                    })
                })
                .collect()
        };
        run().map_err(|e| self.fail(e))
    }

    /// Trips, newest first: `limit` rows after skipping `offset`.
    pub fn list_trips(&self, limit: u32, offset: u64) -> StorageResult<Vec<TripRow>> {
        let run = || -> Result<Vec<TripRow>> {
            let mut stmt = self.conn.prepare_cached(&format!(
                "{TRIP_SELECT} ORDER BY t.started_at DESC, t.id DESC LIMIT ?1 OFFSET ?2"
            ))?;
            let offset = i64::try_from(offset).unwrap_or(i64::MAX);
            let rows = stmt
                .query_map(params![limit, offset], trip_row)?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            rows.into_iter().collect()
        };
        run().map_err(|e| self.fail(e))
    }

    /// Number of trips stored.
    pub fn count_trips(&self) -> StorageResult<u64> {
        let n: i64 = self
            .conn
            .query_row("SELECT count(*) FROM trips", [], |r| r.get(0))
            .map_err(Error::from)?;
        Ok(u64::try_from(n).unwrap_or(0))
    }

    /// One trip's row.
    pub fn trip_row(&self, id: TripId) -> StorageResult<TripRow> {
        trip_row_conn(&self.conn, id).map_err(|e| self.fail(e))
    }

    /// One trip with its counts and tracks.
    pub fn trip(&mut self, id: TripId) -> StorageResult<TripDetail> {
        self.read(|tx| {
            let trip = trip_row_conn(tx, id)?;
            let info: Option<String> =
                tx.query_row("SELECT device_info FROM trips WHERE id = ?1", [id], |r| {
                    r.get(0)
                })?;
            let device_info = info
                .map(|s| parse_json("trips", "device_info", id, &s))
                .transpose()?;
            let (frames, frame_bytes, last_frame_s): (i64, i64, Option<f64>) = tx.query_row(
                "SELECT count(*), coalesce(sum(length(data)), 0), max(arrival_s)
                 FROM frames WHERE trip_id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )?;
            let mut stmt = tx.prepare(
                "SELECT kind, count(*) FROM decoder_events WHERE trip_id = ?1
                 GROUP BY kind ORDER BY kind",
            )?;
            let events = stmt
                .query_map([id], |r| {
                    Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?.max(0) as u64))
                })?
                .collect::<rusqlite::Result<_>>()?;
            let gps_fixes: i64 = tx.query_row(
                "SELECT count(*) FROM gps_fixes WHERE trip_id = ?1",
                [id],
                |r| r.get(0),
            )?;
            let tracks = tracks_tx(tx, id)?;
            Ok(TripDetail {
                trip,
                device_info,
                frames: frames.max(0) as u64,
                frame_bytes: frame_bytes.max(0) as u64,
                last_frame_s,
                events,
                gps_fixes: gps_fixes.max(0) as u64,
                tracks,
            })
        })
        .map_err(|e| self.fail(e))
    }

    /// Deletes a trip and everything that belongs to it (frames, events, GPS fixes, tracks and
    /// their points; calibration walks keep their numbers but lose the link).
    pub fn delete_trip(&mut self, id: TripId) -> StorageResult<()> {
        self.write(|tx| -> Result<()> {
            let state: Option<String> = tx
                .query_row("SELECT state FROM trips WHERE id = ?1", [id], |r| r.get(0))
                .optional()?;
            match state.as_deref() {
                None => Err(Error::NotFound { what: "trip", id }),
                Some("recording") => Err(Error::WrongState {
                    id,
                    state: "recording",
                    needed: "stop the recording before deleting it",
                }),
                Some(_) => {
                    tx.execute("DELETE FROM trips WHERE id = ?1", [id])?;
                    Ok(())
                }
            }
        })
        .map_err(|e| self.fail(e))
    }

    /// The trip's raw frames in arrival order.
    pub fn frames(&mut self, id: TripId) -> StorageResult<Vec<StoredFrame>> {
        let mut out = Vec::new();
        self.for_each_frame(id, |f| {
            out.push(f);
            Ok(())
        })?;
        Ok(out)
    }

    /// Calls `f` with each raw frame in arrival order (without loading them all).
    pub fn for_each_frame(
        &mut self,
        id: TripId,
        mut f: impl FnMut(StoredFrame) -> StorageResult<()>,
    ) -> StorageResult<()> {
        let tx = self.conn.transaction().map_err(Error::from)?;
        exists_tx(&tx, id)?;
        {
            let mut stmt = tx
                .prepare("SELECT arrival_s, data FROM frames WHERE trip_id = ?1 ORDER BY id")
                .map_err(Error::from)?;
            let mut rows = stmt.query([id]).map_err(Error::from)?;
            while let Some(r) = rows.next().map_err(Error::from)? {
                f(StoredFrame {
                    arrival_s: r.get(0).map_err(Error::from)?,
                    data: r.get(1).map_err(Error::from)?,
                })?;
            }
        }
        tx.commit().map_err(Error::from)?;
        Ok(())
    }

    /// The trip's decoder events in time order.
    pub fn decoder_events(&self, id: TripId) -> StorageResult<Vec<DecoderEvent>> {
        let run = || -> Result<Vec<DecoderEvent>> {
            exists_tx(&self.conn, id)?;
            let mut stmt = self.conn.prepare(
                "SELECT id, t_s, kind, value, detail FROM decoder_events WHERE trip_id = ?1
                 ORDER BY t_s, id",
            )?;
            let rows: Vec<(i64, f64, String, Option<f64>, String)> = stmt
                .query_map([id], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
                })?
                .collect::<rusqlite::Result<_>>()?;
            rows.into_iter()
                .map(|(row, t_s, kind, value, detail)| {
                    Ok(DecoderEvent {
                        t_s,
                        kind: DecoderEventKind::from_name(&kind).ok_or_else(|| {
                            Error::BadStoredValue {
                                table: "decoder_events",
                                column: "kind",
                                row,
                                detail: format!("unknown kind {kind:?}"),
                            }
                        })?,
                        value,
                        detail,
                    })
                })
                .collect()
        };
        run().map_err(|e| self.fail(e))
    }

    /// The trip's GPS fixes in time order.
    pub fn gps_fixes(&self, id: TripId) -> StorageResult<Vec<GpsFix>> {
        gps_fixes_conn(&self.conn, id).map_err(|e| self.fail(e))
    }

    /// Adds GPS fixes to a trip after the fact (e.g. from an imported recording).
    pub fn add_gps_fixes(&mut self, id: TripId, fixes: &[GpsFix]) -> StorageResult<()> {
        self.write(|tx| -> Result<()> {
            exists_tx(tx, id)?;
            sql::insert_gps(tx, id, fixes)
        })
        .map_err(|e| self.fail(e))
    }

    /// The trip's tracks (navigation runs), oldest first, without points.
    pub fn tracks(&self, id: TripId) -> StorageResult<Vec<TrackInfo>> {
        let run = || -> Result<Vec<TrackInfo>> {
            exists_tx(&self.conn, id)?;
            tracks_tx(&self.conn, id)
        };
        run().map_err(|e| self.fail(e))
    }

    /// One track with its points.
    pub fn track(&mut self, track: TrackId) -> StorageResult<Track> {
        self.read(|tx| load_track(tx, track))
            .map_err(|e| self.fail(e))
    }

    /// The trip's newest track (the latest reprocessing, else the live one), if any.
    pub fn latest_track(&mut self, id: TripId) -> StorageResult<Option<Track>> {
        self.read(|tx| {
            exists_tx(tx, id)?;
            let t: Option<i64> = tx
                .query_row(
                    "SELECT id FROM tracks WHERE trip_id = ?1 ORDER BY id DESC LIMIT 1",
                    [id],
                    |r| r.get(0),
                )
                .optional()?;
            t.map(|t| load_track(tx, t)).transpose()
        })
        .map_err(|e| self.fail(e))
    }

    /// Stores a navigation result over a stored trip as a new track (earlier tracks are kept).
    /// Returns the new track's id.
    pub fn add_track(
        &mut self,
        id: TripId,
        summary: &NavSummary,
        created_at_unix_s: f64,
    ) -> StorageResult<TrackId> {
        self.write(|tx| {
            exists_tx(tx, id)?;
            sql::insert_track(tx, id, summary, "reprocess", created_at_unix_s)
        })
        .map_err(|e| self.fail(e))
    }

    /// The public error for `e`, with the file named when SQLite's failure concerns it.
    fn fail(&self, e: Error) -> StorageError {
        e.at(&self.path).into()
    }

    /// The connection, for crate-internal modules.
    pub(crate) fn conn(&self) -> &Connection {
        &self.conn
    }
}

/// id, name, height_m, model_json, created_at.
type UserRow = (i64, String, Option<f64>, Option<String>, f64);

const TRIP_SELECT: &str = "SELECT t.id, t.state, t.started_at, t.ended_at, t.method, t.distance_m,
        t.strides, t.steps, t.duration_s, t.final_e_m, t.final_n_m, t.final_u_m, t.gap_s,
        d.device_id, t.user_ref, t.skipped_samples
    FROM trips t LEFT JOIN devices d ON d.id = t.device_ref";

/// Maps a row of [`TRIP_SELECT`]; the outer `Result` is SQLite's, the inner ours.
fn trip_row(r: &Row<'_>) -> rusqlite::Result<Result<TripRow>> {
    let id: i64 = r.get(0)?;
    let state: String = r.get(1)?;
    let state = match state.parse::<TripState>() {
        Ok(s) => s,
        Err(detail) => {
            return Ok(Err(Error::BadStoredValue {
                table: "trips",
                column: "state",
                row: id,
                detail,
            }))
        }
    };
    let fe: Option<f64> = r.get(9)?;
    let fnn: Option<f64> = r.get(10)?;
    let fu: Option<f64> = r.get(11)?;
    let count = |v: Option<i64>| v.map(|n| u32::try_from(n.max(0)).unwrap_or(u32::MAX));
    Ok(Ok(TripRow {
        id,
        state,
        started_at: r.get(2)?,
        ended_at: r.get(3)?,
        method: r.get(4)?,
        distance_m: r.get(5)?,
        strides: count(r.get(6)?),
        steps: count(r.get(7)?),
        duration_s: r.get(8)?,
        final_position_m: match (fe, fnn, fu) {
            (Some(e), Some(n), Some(u)) => Some([e, n, u]),
            _ => None,
        },
        gap_s: r.get(12)?,
        device_id: r.get(13)?,
        user: r.get(14)?,
        skipped_samples: count(r.get(15)?),
    }))
}

fn trip_row_conn(conn: &Connection, id: TripId) -> Result<TripRow> {
    conn.query_row(&format!("{TRIP_SELECT} WHERE t.id = ?1"), [id], trip_row)
        .optional()?
        .ok_or(Error::NotFound { what: "trip", id })?
}

pub(crate) fn exists_tx(conn: &Connection, id: TripId) -> Result<()> {
    let found: Option<i64> = conn
        .query_row("SELECT id FROM trips WHERE id = ?1", [id], |r| r.get(0))
        .optional()?;
    found
        .map(|_| ())
        .ok_or(Error::NotFound { what: "trip", id })
}

pub(crate) fn gps_fixes_conn(conn: &Connection, id: TripId) -> Result<Vec<GpsFix>> {
    exists_tx(conn, id)?;
    let mut stmt = conn.prepare(
        "SELECT t_s, lat_deg, lon_deg, alt_m, h_acc_m,
                speed_mps, speed_acc_mps, bearing_deg, bearing_acc_deg
         FROM gps_fixes WHERE trip_id = ?1 ORDER BY t_s, id",
    )?;
    let rows = stmt
        .query_map([id], |r| {
            let speed: Option<f64> = r.get(5)?;
            Ok(GpsFix {
                t_s: r.get(0)?,
                lat_deg: r.get(1)?,
                lon_deg: r.get(2)?,
                alt_m: r.get(3)?,
                h_acc_m: r.get(4)?,
                velocity: match speed {
                    Some(speed_mps) => Some(GpsVelocity {
                        speed_mps,
                        speed_acc_mps: r.get(6)?,
                        bearing_deg: r.get(7)?,
                        bearing_acc_deg: r.get(8)?,
                    }),
                    None => None,
                },
            })
        })?
        .collect::<rusqlite::Result<_>>()?;
    Ok(rows)
}

const TRACK_SELECT: &str = "SELECT id, trip_id, method, source, created_at, distance_m, strides,
        steps, duration_s, final_e_m, final_n_m, final_u_m, gap_s, skipped_samples FROM tracks";

fn track_info(r: &Row<'_>) -> rusqlite::Result<TrackInfo> {
    let count = |v: i64| u32::try_from(v.max(0)).unwrap_or(u32::MAX);
    Ok(TrackInfo {
        id: r.get(0)?,
        trip_id: r.get(1)?,
        method: r.get(2)?,
        source: r.get(3)?,
        created_at: r.get(4)?,
        distance_m: r.get(5)?,
        strides: count(r.get(6)?),
        steps: count(r.get(7)?),
        duration_s: r.get(8)?,
        final_position_m: [r.get(9)?, r.get(10)?, r.get(11)?],
        gap_s: r.get(12)?,
        skipped_samples: count(r.get(13)?),
    })
}

fn tracks_tx(conn: &Connection, id: TripId) -> Result<Vec<TrackInfo>> {
    let mut stmt = conn.prepare(&format!("{TRACK_SELECT} WHERE trip_id = ?1 ORDER BY id"))?;
    let rows = stmt
        .query_map([id], track_info)?
        .collect::<rusqlite::Result<_>>()?;
    Ok(rows)
}

pub(crate) fn load_track(conn: &Connection, track: TrackId) -> Result<Track> {
    let info = conn
        .query_row(
            &format!("{TRACK_SELECT} WHERE id = ?1"),
            [track],
            track_info,
        )
        .optional()?
        .ok_or(Error::NotFound {
            what: "track",
            id: track,
        })?;
    let mut stmt = conn.prepare(
        "SELECT t_s, e_m, n_m, u_m, heading_rad, sigma_e_m, sigma_n_m, sigma_u_m, activity, floor,
                idx
         FROM track_points WHERE track_id = ?1 ORDER BY idx",
    )?;
    let rows = stmt
        .query_map([track], |r| {
            Ok((
                StrideRecord {
                    t_s: r.get(0)?,
                    position_m: [r.get(1)?, r.get(2)?, r.get(3)?],
                    heading_rad: r.get(4)?,
                    sigma_m: [r.get(5)?, r.get(6)?, r.get(7)?],
                    activity: Activity::default(),
                    floor: r.get(9)?,
                },
                r.get::<_, String>(8)?,
                r.get::<_, i64>(10)?,
            ))
        })?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    let mut points = Vec::with_capacity(rows.len());
    for (mut p, activity, idx) in rows {
        p.activity =
            activity
                .parse()
                .map_err(|e: plasys_core::nav::activity::UnknownActivity| {
                    Error::BadStoredValue {
                        table: "track_points",
                        column: "activity",
                        row: idx,
                        detail: e.to_string(),
                    }
                })?;
        points.push(p);
    }
    Ok(Track { info, points })
}

fn parse_json<T: serde::de::DeserializeOwned>(
    table: &'static str,
    column: &'static str,
    row: i64,
    s: &str,
) -> Result<T> {
    serde_json::from_str(s).map_err(|e| Error::BadStoredValue {
        table,
        column,
        row,
        detail: e.to_string(),
    })
}
