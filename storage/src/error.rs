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
    #[error("i/o on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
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
    /// The database is locked by another writer for longer than the timeout. Action: retry.
    #[error("database is busy, try again")]
    Busy,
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
    /// Files could not be read or written (disk full, permissions).
    #[error("i/o error: {0}")]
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
            Error::NotFound { .. } | Error::InvalidInput(_) | Error::WrongState { .. } => {
                tracing::debug!(error = %e, "storage request refused")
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
            Error::Sql(ref s) => match s.sqlite_error_code() {
                Some(ErrorCode::DatabaseBusy | ErrorCode::DatabaseLocked) => StorageError::Busy,
                Some(ErrorCode::NotADatabase) => StorageError::NotAPlasysDatabase(e.to_string()),
                Some(ErrorCode::DatabaseCorrupt) => StorageError::Corrupt(e.to_string()),
                Some(ErrorCode::DiskFull | ErrorCode::CannotOpen | ErrorCode::ReadOnly) => {
                    StorageError::Io(e.to_string())
                }
                _ => StorageError::Internal(e.to_string()),
            },
            Error::Reprocess(m) => StorageError::Unprocessable(m),
            Error::Json(_) | Error::Export(_) | Error::Plot(_) => {
                StorageError::Internal(e.to_string())
            }
        }
    }
}

/// Result with the public [`StorageError`].
pub type StorageResult<T> = std::result::Result<T, StorageError>;
