//! Private files: a trip database is location history, so everything storage creates is
//! readable by its owner only (files `0600`, directories `0700`), and a database found with
//! wider modes is tightened (with a warning saying from what to what).
//!
//! The modes are set at creation (not left to the process umask) so that no other user can
//! open a file in the moment between its creation and a `chmod`. SQLite's unix VFS gives the
//! `-wal`, `-shm` and `-journal` files the mode of the database file, so a `0600` database gets
//! private companions; existing companions are tightened as well. On other platforms (Android
//! app storage, Windows) the functions do nothing: the platform's own per-app or per-user
//! protection applies.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Mode of every file storage creates (owner read/write).
pub const PRIVATE_FILE_MODE: u32 = 0o600;
/// Mode of every directory storage creates (owner only).
pub const PRIVATE_DIR_MODE: u32 = 0o700;

/// The SQLite companion files of the database at `db`: `-wal`, `-shm`, `-journal`.
pub(crate) fn companions(db: &Path) -> [PathBuf; 3] {
    ["-wal", "-shm", "-journal"].map(|suffix| {
        let mut s = db.as_os_str().to_owned();
        s.push(suffix);
        PathBuf::from(s)
    })
}

fn io_error(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_owned(),
        source,
    }
}

/// Creates `dir` and any missing parents with mode `0700`. Directories that already exist are
/// left as they are (they may be the user's own, such as `/tmp` or a home directory).
pub fn create_private_dir_all(dir: &Path) -> crate::StorageResult<()> {
    Ok(create_dir_all_inner(dir)?)
}

pub(crate) fn create_dir_all_inner(dir: &Path) -> Result<()> {
    let mut builder = std::fs::DirBuilder::new();
    builder.recursive(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::DirBuilderExt;
        builder.mode(PRIVATE_DIR_MODE);
    }
    builder.create(dir).map_err(|e| io_error(dir, e))
}

/// Makes the directory `dir` (which storage owns, e.g. the app's data directory) private:
/// created with `0700` if missing, tightened to `0700` if it exists with wider modes. Returns
/// true when it was tightened (and logs a warning saying so).
pub fn ensure_private_dir(dir: &Path) -> crate::StorageResult<bool> {
    let run = || -> Result<bool> {
        create_dir_all_inner(dir)?;
        tighten(dir, "directory")
    };
    Ok(run()?)
}

/// Creates the file at `path` empty with mode `0600` if it does not exist yet (an existing file
/// is left alone). Returns true if it was created.
pub(crate) fn create_private_file(path: &Path) -> Result<bool> {
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(PRIVATE_FILE_MODE);
    }
    match opts.open(path) {
        Ok(_) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(io_error(path, e)),
    }
}

/// Tightens the database file and its existing companions to owner-only. Each change is logged as
/// a warning naming the file and its old mode.
pub(crate) fn tighten_database_files(db: &Path) -> Result<()> {
    tighten(db, "database file")?;
    for c in companions(db) {
        match tighten(&c, "database file") {
            Ok(_) => {}
            // A companion may vanish while we look (another connection closing): fine.
            Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Removes group and other permissions from `path` if it has any (`0644` -> `0600`, `0755` ->
/// `0700`). Missing files are skipped (false). Returns true when the mode was changed.
#[cfg(unix)]
fn tighten(path: &Path, what: &str) -> Result<bool> {
    use std::os::unix::fs::PermissionsExt;
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(io_error(path, e)),
    };
    let old = meta.permissions().mode() & 0o7777;
    if old & 0o077 == 0 {
        return Ok(false);
    }
    // Only group and other bits go: a read-only file stays read-only.
    let new = old & !0o077;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(new))
        .map_err(|e| io_error(path, e))?;
    tracing::warn!(
        file = %path.display(),
        "{what} was readable by other users (mode {old:04o}); tightened to {new:04o}"
    );
    Ok(true)
}

#[cfg(not(unix))]
fn tighten(_path: &Path, _what: &str) -> Result<bool> {
    Ok(false)
}

/// The permission bits of `path` (unix), for reports and tests.
#[cfg(unix)]
pub fn mode_of(path: &Path) -> std::io::Result<u32> {
    use std::os::unix::fs::PermissionsExt;
    Ok(std::fs::metadata(path)?.permissions().mode() & 0o7777)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn new_dirs_are_0700_and_existing_parents_are_left_alone() {
        let tmp = tempfile::tempdir().expect("tempdir");
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o755))
            .expect("chmod");
        let deep = tmp.path().join("a/b/c");
        create_private_dir_all(&deep).expect("create");
        for d in ["a", "a/b", "a/b/c"] {
            assert_eq!(mode_of(&tmp.path().join(d)).expect("mode"), 0o700, "{d}");
        }
        assert_eq!(mode_of(tmp.path()).expect("mode"), 0o755);
    }

    #[test]
    fn ensure_private_dir_tightens_a_wide_directory() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let d = tmp.path().join("plasys");
        std::fs::create_dir(&d).expect("mkdir");
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755)).expect("chmod");
        assert!(ensure_private_dir(&d).expect("ensure"));
        assert_eq!(mode_of(&d).expect("mode"), 0o700);
        assert!(!ensure_private_dir(&d).expect("again"), "already private");
    }

    #[test]
    fn private_file_is_0600_whatever_the_umask_would_give() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let f = tmp.path().join("x.db");
        assert!(create_private_file(&f).expect("create"));
        assert_eq!(mode_of(&f).expect("mode"), 0o600);
        assert!(!create_private_file(&f).expect("exists"), "left alone");
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o644)).expect("chmod");
        let wal = tmp.path().join("x.db-wal");
        std::fs::write(&wal, b"").expect("wal");
        std::fs::set_permissions(&wal, std::fs::Permissions::from_mode(0o666)).expect("chmod");
        tighten_database_files(&f).expect("tighten");
        assert_eq!(mode_of(&f).expect("mode"), 0o600);
        assert_eq!(mode_of(&wal).expect("mode"), 0o600);
    }
}
