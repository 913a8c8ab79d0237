//! The writer lock: ownership of a `recording` trip is shown by an exclusive SQLite lock on a
//! small lock file beside the database (`<db>.writer-<pid>-<nanos>.lock`, mode `0600`). The
//! operating system drops the lock when the writer's process dies, however it dies, so
//! [`crate::Database::open`] can tell an abandoned recording (lock free: mark it
//! `interrupted`) from a live one (lock held: leave it).

use crate::error::Result;
use crate::files;
use rusqlite::Connection;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The lock file for `name` beside the database at `db_path`.
pub(crate) fn lock_path(db_path: &Path, name: &str) -> PathBuf {
    db_path.with_file_name(name)
}

/// A fresh, unique lock file name for a writer of the database at `db_path`.
pub(crate) fn new_lock_name(db_path: &Path) -> String {
    let file = db_path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plasys.db".to_owned());
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("{file}.writer-{}-{nanos}.lock", std::process::id())
}

/// Is `name` the name of a writer lock file of the database file `db_file`?
pub(crate) fn is_lock_name(db_file: &str, name: &str) -> bool {
    name.starts_with(&format!("{db_file}.writer-")) && name.ends_with(".lock")
}

/// An exclusive lock held as an open `BEGIN EXCLUSIVE` transaction on a lock file.
pub(crate) struct WriterLock {
    conn: Connection,
    path: PathBuf,
}

impl WriterLock {
    /// Takes the lock at `path` (creating the file, `0600`) if nobody holds it; `None` if
    /// someone does.
    pub(crate) fn try_acquire(path: &Path) -> Result<Option<WriterLock>> {
        files::create_private_file(path)?;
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
        let [_, _, journal] = files::companions(&path);
        for p in [path, journal] {
            if let Err(e) = std::fs::remove_file(&p) {
                if e.kind() != std::io::ErrorKind::NotFound {
                    tracing::warn!(file = %p.display(), error = %e, "could not remove lock file");
                }
            }
        }
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn lock_file_is_private_and_exclusive() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let db = tmp.path().join("t.db");
        let name = new_lock_name(&db);
        assert!(is_lock_name("t.db", &name), "{name}");
        let p = lock_path(&db, &name);
        let lock = WriterLock::try_acquire(&p).expect("acquire").expect("free");
        assert_eq!(files::mode_of(&p).expect("mode"), 0o600);
        assert!(
            WriterLock::try_acquire(&p).expect("probe").is_none(),
            "held"
        );
        lock.release_and_remove();
        assert!(!p.exists());
    }
}
