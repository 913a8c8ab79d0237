//! Errors: an internal [`Error`] with the evidence, and the small public [`StorageError`] a UI
//! can act on. The conversion between them lives here, in one place, and it is also the one
//! place that decides what gets logged.
//!
//! Neither error ever carries a coordinate (latitude, longitude or a track position): they hold
//! ids, counts, versions, paths and SQLite's own messages only.

use std::path::PathBuf;

/// What went wrong inside storage, with the evidence. Converted to [`StorageError`] at the
/// public API.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// SQLite reported an error.
    #[error("sqlite: {0}")]
    Sql(#[from] rusqlite::Error),
    /// Reading or writing a file failed.
    #[error("cannot read or write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// SQLite could not use the database file: it is read-only, the disk is full, another
    /// process holds it locked, or the operating system reported an I/O failure.
    #[error("{}", file_problem(path, cause))]
    File {
        /// The database file.
        path: PathBuf,
        /// What SQLite reported.
        cause: rusqlite::Error,
    },
    /// There is no database at the path, and the caller asked not to create one.
    #[error("no trip database at {path} (nothing was created)")]
    NoDatabase {
        /// The path given.
        path: PathBuf,
    },
    /// The database was opened read-only (the file or its file system is not writable), and a
    /// change was asked for.
    #[error("{path} is read-only (file permissions or a read-only file system): {needed}")]
    ReadOnly {
        /// The database file.
        path: PathBuf,
        /// What the change was for.
        needed: &'static str,
    },
    /// The trip writer could not commit for so long that the data it holds in memory reached
    /// its bound: the recording has to stop.
    #[error(
        "recording stopped: {path} has refused writes for {failing_s:.0} s ({cause}); \
         {held_bytes} bytes of data held in memory reached the limit of {limit_bytes}"
    )]
    WriterFull {
        /// The database file.
        path: PathBuf,
        /// The first failure's message.
        cause: String,
        /// How long commits have been failing, s (wall time).
        failing_s: f64,
        /// Bytes of frames, events and fixes held in memory.
        held_bytes: usize,
        /// The bound.
        limit_bytes: usize,
    },
    /// The file exists but is not a SQLite database (wrong 16-byte header).
    #[error("{path} is not a SQLite database (header bytes {header:02x?})")]
    NotSqlite {
        /// The file.
        path: PathBuf,
        /// The first bytes found.
        header: Vec<u8>,
    },
    /// The file is a SQLite database of another application (its `application_id`).
    #[error("{path} is a SQLite database of another application (application_id {found:#010x}, expected {expected:#010x})")]
    ForeignDatabase {
        /// The file.
        path: PathBuf,
        /// `PRAGMA application_id` found.
        found: i32,
        /// The PLASYS application id.
        expected: i32,
    },
    /// The database was written by a newer PLASYS (schema version higher than this build knows).
    #[error("{path} has schema version {found}, newer than this build supports ({supported})")]
    NewerSchema {
        /// The file.
        path: PathBuf,
        /// `PRAGMA user_version` found.
        found: u32,
        /// The newest version this build knows.
        supported: u32,
    },
    /// SQLite's integrity check failed, or the file is damaged.
    #[error("{path} is damaged: {detail}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What SQLite said.
        detail: String,
    },
    /// A row that was asked for does not exist.
    #[error("{what} {id} not found")]
    NotFound {
        /// "trip", "track", "device", "user".
        what: &'static str,
        /// Its id.
        id: i64,
    },
    /// A value read back from the database could not be interpreted.
    #[error("bad stored value in {table}.{column} (row {row}): {detail}")]
    BadStoredValue {
        /// The table.
        table: &'static str,
        /// The column.
        column: &'static str,
        /// The row id.
        row: i64,
        /// Why.
        detail: String,
    },
    /// JSON (de)serialisation of a stored value failed.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// A caller-supplied value was not acceptable.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The trip is in a state that does not allow the operation.
    #[error("trip {id} is {state}, {needed}")]
    WrongState {
        /// The trip.
        id: i64,
        /// Its state.
        state: &'static str,
        /// What was needed.
        needed: &'static str,
    },
    /// Exporting failed (writer, serialiser).
    #[error("export: {0}")]
    Export(String),
    /// Drawing the plot failed.
    #[error("plot: {0}")]
    Plot(String),
    /// Decoding or navigating the stored frames failed.
    #[error("{0}")]
    Reprocess(String),
}

/// The sentence for an SQLite failure on the database file `path`.
fn file_problem(path: &std::path::Path, cause: &rusqlite::Error) -> String {
    use rusqlite::ErrorCode;
    let p = path.display();
    match cause.sqlite_error_code() {
        Some(ErrorCode::ReadOnly) => {
            format!("{p} is read-only (file permissions or a read-only file system)")
        }
        Some(ErrorCode::DiskFull) => format!("no space left on the disk holding {p} (disk full)"),
        Some(ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked) => {
            format!("{p} is locked by another process")
        }
        Some(ErrorCode::CannotOpen) => {
            format!("cannot open {p} or its -wal/-shm files ({cause})")
        }
        Some(ErrorCode::PermissionDenied) => format!("no permission to use {p} ({cause})"),
        _ => format!("cannot read or write {p}: {cause}"),
    }
}

impl Error {
    /// Ties an SQLite failure that concerns the file (read-only, disk full, locked, I/O) to the
    /// database file, so that its message names it. Other errors are returned unchanged.
    pub(crate) fn at(self, path: &std::path::Path) -> Error {
        use rusqlite::ErrorCode;
        match self {
            Error::Sql(cause)
                if matches!(
                    cause.sqlite_error_code(),
                    Some(
                        ErrorCode::ReadOnly
                            | ErrorCode::DiskFull
                            | ErrorCode::DatabaseBusy
                            | ErrorCode::DatabaseLocked
                            | ErrorCode::CannotOpen
                            | ErrorCode::PermissionDenied
                            | ErrorCode::SystemIoFailure
                    )
                ) =>
            {
                Error::File {
                    path: path.to_owned(),
                    cause,
                }
            }
            other => other,
        }
    }

    /// True for a failure that may pass by itself (another process holding the lock).
    pub(crate) fn is_busy(&self) -> bool {
        let code = match self {
            Error::Sql(e) | Error::File { cause: e, .. } => e.sqlite_error_code(),
            _ => None,
        };
        matches!(
            code,
            Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked)
        )
    }
}

/// Result with the internal [`Error`].
pub(crate) type Result<T, E = Error> = std::result::Result<T, E>;

/// The public error: a handful of cases a UI can act on. Each carries a message meant for a
/// person (no coordinates, no personal data).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StorageError {
    /// The file given is not a PLASYS database (not SQLite, or another application's). It was
    /// not modified. Action: choose another file.
    #[error("not a PLASYS database: {0}")]
    NotAPlasysDatabase(String),
    /// The database was made by a newer PLASYS. It was not modified. Action: update the app.
    #[error("database is from a newer version of PLASYS (schema {found}, this build knows up to {supported})")]
    NewerSchema {
        /// Schema version found in the file.
        found: u32,
        /// Newest schema version this build knows.
        supported: u32,
    },
    /// The database file is damaged. Action: restore a backup.
    #[error("database is damaged: {0}")]
    Corrupt(String),
    /// The database is locked by another process for longer than the timeout. Action: retry
    /// (or end the other process).
    #[error("{0}; try again")]
    Busy(String),
    /// There is no database at the path given; nothing was created. Action: check the path.
    #[error("{0}")]
    NoDatabase(String),
    /// The database cannot be changed (file permissions, read-only file system). Reading works.
    /// Action: make it writable, or copy it somewhere writable.
    #[error("{0}")]
    ReadOnly(String),
    /// The disk holding the database is full. Action: free space.
    #[error("{0}")]
    DiskFull(String),
    /// A recording stopped: its commits failed (disk full, a lock that was never released)
    /// until the data held in memory reached its bound. The trip keeps what was committed
    /// (`interrupted`). Action: free space or end the other process, then record again.
    #[error("{0}")]
    WriterStopped(String),
    /// The trip, track, device or user does not exist (deleted, or wrong id).
    #[error("{what} {id} not found")]
    NotFound {
        /// "trip", "track", "device", "user".
        what: &'static str,
        /// The id asked for.
        id: i64,
    },
    /// The request was not valid (bad argument, wrong trip state). Action: fix the request.
    #[error("invalid request: {0}")]
    InvalidRequest(String),
    /// The trip's stored data could not be decoded or navigated (e.g. no still period at the
    /// start, no decodable frames). Action: try another method, or keep the raw frames only.
    #[error("the trip's data could not be processed: {0}")]
    Unprocessable(String),
    /// Files could not be read or written (permissions, I/O failure); the message names the
    /// file.
    #[error("{0}")]
    Io(String),
    /// Something unexpected; details are in the log.
    #[error("internal storage error: {0}")]
    Internal(String),
}

impl From<Error> for StorageError {
    fn from(e: Error) -> Self {
        use rusqlite::ErrorCode;
        // The one place that logs storage errors. Messages never contain coordinates.
        match &e {
            Error::NotFound { .. }
            | Error::InvalidInput(_)
            | Error::WrongState { .. }
            | Error::NoDatabase { .. }
            | Error::ReadOnly { .. } => {
                tracing::debug!(error = %e, "storage request refused")
            }
            // The trip writer reports its own failures, once (see `writer`); file failures
            // (read-only, disk full, locked) name the file and go back to the caller, who
            // reports them.
            Error::WriterFull { .. } | Error::File { .. } | Error::Io { .. } => {
                tracing::debug!(error = %e, "storage refused")
            }
            // A file that is not ours (or is newer) is the caller's to report; it is refused
            // untouched, nothing went wrong in storage.
            Error::NotSqlite { .. } | Error::ForeignDatabase { .. } | Error::NewerSchema { .. } => {
                tracing::info!(error = %e, "database file refused")
            }
            _ => tracing::warn!(error = %e, "storage error"),
        }
        match e {
            Error::NotSqlite { .. } | Error::ForeignDatabase { .. } => {
                StorageError::NotAPlasysDatabase(e.to_string())
            }
            Error::NewerSchema {
                found, supported, ..
            } => StorageError::NewerSchema { found, supported },
            Error::Corrupt { .. } | Error::BadStoredValue { .. } => {
                StorageError::Corrupt(e.to_string())
            }
            Error::NotFound { what, id } => StorageError::NotFound { what, id },
            Error::InvalidInput(_) | Error::WrongState { .. } => {
                StorageError::InvalidRequest(e.to_string())
            }
            Error::Io { .. } => StorageError::Io(e.to_string()),
            Error::NoDatabase { .. } => StorageError::NoDatabase(e.to_string()),
            Error::ReadOnly { .. } => StorageError::ReadOnly(e.to_string()),
            Error::WriterFull { .. } => StorageError::WriterStopped(e.to_string()),
            Error::File { ref cause, .. } => match cause.sqlite_error_code() {
                Some(ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked) => {
                    StorageError::Busy(e.to_string())
                }
                Some(ErrorCode::ReadOnly) => StorageError::ReadOnly(e.to_string()),
                Some(ErrorCode::DiskFull) => StorageError::DiskFull(e.to_string()),
                _ => StorageError::Io(e.to_string()),
            },
            Error::Sql(ref s) => match s.sqlite_error_code() {
                Some(ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked) => {
                    StorageError::Busy(e.to_string())
                }
                Some(ErrorCode::NotADatabase) => StorageError::NotAPlasysDatabase(e.to_string()),
                Some(ErrorCode::DatabaseCorrupt) => StorageError::Corrupt(e.to_string()),
                Some(ErrorCode::DiskFull) => StorageError::DiskFull(e.to_string()),
                Some(ErrorCode::ReadOnly) => StorageError::ReadOnly(e.to_string()),
                Some(ErrorCode::CannotOpen) => StorageError::Io(e.to_string()),
                _ => StorageError::Internal(e.to_string()),
            },
            Error::Reprocess(m) => StorageError::Unprocessable(m),
            // Drawing itself does not fail on a good track: a plot error is writing the file.
            Error::Plot(_) => StorageError::Io(e.to_string()),
            Error::Json(_) | Error::Export(_) => StorageError::Internal(e.to_string()),
        }
    }
}

/// Result with the public [`StorageError`].
pub type StorageResult<T> = std::result::Result<T, StorageError>;
