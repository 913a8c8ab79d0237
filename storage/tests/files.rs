//! Files: reading opens never create a database, everything created is private (0600 files,
//! 0700 directories), wider modes are tightened, and a read-only database refuses changes with
//! an error naming the file.

mod common;

use common::*;
use plasys_storage::{Database, StorageError, TripState};

#[test]
fn open_existing_refuses_a_missing_database_and_creates_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("missing-dir/a/b/typo.db");
    let err = Database::open_existing(&path).expect_err("missing");
    let StorageError::NoDatabase(msg) = &err else {
        panic!("expected NoDatabase, got {err:?}");
    };
    assert!(
        msg.contains("typo.db") && msg.contains("no trip database"),
        "{msg}"
    );
    assert!(
        !dir.path().join("missing-dir").exists(),
        "no directory was created"
    );
    // An empty file is not a database either, and stays empty.
    let empty = dir.path().join("empty.db");
    std::fs::write(&empty, b"").expect("touch");
    assert!(matches!(
        Database::open_existing(&empty),
        Err(StorageError::NoDatabase(_))
    ));
    assert!(matches!(
        Database::open_read_only(&empty),
        Err(StorageError::NoDatabase(_))
    ));
    assert_eq!(std::fs::metadata(&empty).expect("meta").len(), 0);
    // Once created, it opens.
    drop(Database::open(&path).expect("create"));
    Database::open_existing(&path).expect("exists now");
}

#[test]
fn read_only_database_reads_and_refuses_changes_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("trips.db");
    let id = {
        let mut db = Database::open(&path).expect("create");
        finished_trip(&mut db, 1.7e9, 20, 5)
    };
    let mut db = Database::open_read_only(&path).expect("read-only open");
    assert!(db.is_read_only());
    assert_eq!(db.list_trips(10, 0).expect("list").len(), 1);
    assert_eq!(db.trip(id).expect("show").frames, 20);
    let err = db.delete_trip(id).expect_err("read-only");
    let StorageError::ReadOnly(msg) = &err else {
        panic!("expected ReadOnly, got {err:?}");
    };
    assert!(
        msg.contains("trips.db") && msg.contains("read-only") && !msg.contains("i/o error"),
        "{msg}"
    );
    assert!(matches!(
        db.start_trip(&new_trip(1.8e9)),
        Err(StorageError::ReadOnly(_))
    ));
    drop(db);
    let db = Database::open(&path).expect("reopen");
    assert_eq!(db.trip_row(id).expect("kept").state, TripState::Finished);
}

#[cfg(unix)]
mod unix {
    use super::*;
    use plasys_storage::files::mode_of;
    use std::os::unix::fs::PermissionsExt;

    fn companion(db: &std::path::Path, suffix: &str) -> std::path::PathBuf {
        let mut s = db.as_os_str().to_owned();
        s.push(suffix);
        s.into()
    }

    #[test]
    fn a_new_database_its_wal_shm_lock_and_folders_are_private() {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755))
            .expect("chmod");
        let path = dir.path().join("data/plasys/trips.db");
        let mut db = Database::open(&path).expect("create");
        let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
        w.push_frame(0.0, &frame_bytes(0)).expect("frame");
        w.flush().expect("flush");
        // While recording: the database, its WAL and shared memory, the writer's lock file.
        assert_eq!(mode_of(&path).expect("db"), 0o600);
        assert_eq!(mode_of(&companion(&path, "-wal")).expect("wal"), 0o600);
        assert_eq!(mode_of(&companion(&path, "-shm")).expect("shm"), 0o600);
        let locks: Vec<_> = std::fs::read_dir(path.parent().expect("dir"))
            .expect("ls")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".lock"))
            .collect();
        assert_eq!(locks.len(), 1, "one writer lock");
        assert_eq!(mode_of(&locks[0].path()).expect("lock"), 0o600);
        for d in ["data", "data/plasys"] {
            assert_eq!(mode_of(&dir.path().join(d)).expect("dir"), 0o700, "{d}");
        }
        assert_eq!(
            mode_of(dir.path()).expect("parent"),
            0o755,
            "an existing folder is not ours to change"
        );
        w.finish(&summary(plasys_core::nav::Method::Ekf, 3), 1.7e9 + 5.0)
            .expect("finish");
    }

    #[test]
    fn an_existing_world_readable_database_is_tightened() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("old.db");
        {
            let mut db = Database::open(&path).expect("create");
            finished_trip(&mut db, 1.7e9, 3, 2);
        }
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).expect("chmod");
        let wal = companion(&path, "-wal");
        std::fs::write(&wal, b"").expect("stale empty wal");
        std::fs::set_permissions(&wal, std::fs::Permissions::from_mode(0o666)).expect("chmod");
        let db = Database::open_existing(&path).expect("open");
        assert_eq!(mode_of(&path).expect("db"), 0o600);
        assert_eq!(mode_of(&wal).expect("wal"), 0o600);
        assert_eq!(db.count_trips().expect("count"), 1, "the data is untouched");
        // A read-only file stays read-only (only group/other bits are removed).
        drop(db);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).expect("chmod");
        drop(Database::open_read_only(&path).expect("open ro"));
        assert_eq!(mode_of(&path).expect("db"), 0o400);
    }
}
