//! Reliability: a killed recorder loses at most its last second, foreign/damaged/newer files
//! are refused untouched, readers and a writer run concurrently, deletes leave nothing behind.

mod common;

use common::*;
use plasys_core::nav::Method;
use plasys_storage::{schema, Database, StorageError, TripState};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHILD_ENV: &str = "PLASYS_STORAGE_CRASH_CHILD_DB";

/// Not a test on its own: the recorder the crash test starts as a child process and kills.
/// It records frames forever (data time 10 ms per frame) and prints each commit.
#[test]
#[ignore = "child process of killed_recorder_loses_at_most_the_last_second"]
fn crash_child() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let mut db = Database::open(&path).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    // Leading newline: libtest has printed "test crash_child ... " without one.
    println!("\nTRIP {}", w.trip_id());
    let mut last = 0;
    let mut i = 0u64;
    loop {
        w.push_frame(i as f64 * 0.01, &frame_bytes(i))
            .expect("push");
        i += 1;
        if w.frames_committed() != last {
            last = w.frames_committed();
            println!("COMMITTED {last}");
        }
        if i % 64 == 0 {
            // Keep the data rate near 10x real time so the kill lands mid-batch.
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

fn file_bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).expect("read file")
}

#[test]
fn killed_recorder_loses_at_most_the_last_second() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("plasys.db");
    drop(Database::open(&path).expect("create"));
    let exe = std::env::current_exe().expect("current exe");
    let mut child = Command::new(exe)
        .args([
            "--exact",
            "crash_child",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn child");
    let stdout = child.stdout.take().expect("stdout");
    let mut lines = BufReader::new(stdout).lines();
    let mut trip = None;
    let mut committed = 0u64;
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut checked_live = false;
    while let Some(Ok(line)) = lines.next() {
        if let Some(t) = line.strip_prefix("TRIP ") {
            trip = t.trim().parse::<i64>().ok();
        }
        if let Some(c) = line.strip_prefix("COMMITTED ") {
            committed = c.trim().parse().expect("count");
            if !checked_live && committed >= 300 {
                // The child is alive and owns its trip: opening must not interrupt it.
                let mut db = Database::open(&path).expect("open while recording");
                let id = trip.expect("trip id printed");
                assert_eq!(db.trip_row(id).expect("row").state, TripState::Recording);
                assert!(db.frames(id).expect("frames").len() as u64 >= 300);
                checked_live = true;
            }
            if committed >= 1500 {
                break;
            }
        }
        assert!(Instant::now() < deadline, "child too slow");
    }
    child.kill().expect("SIGKILL the child"); // SIGKILL on Unix
    let _ = child.wait();
    assert!(checked_live);
    let trip = trip.expect("trip id printed");

    let mut db = Database::open(&path).expect("open after kill");
    db.integrity_check().expect("integrity_check after kill");
    let row = db.trip_row(trip).expect("trip row");
    assert_eq!(row.state, TripState::Interrupted);
    let frames = db.frames(trip).expect("frames");
    let n = frames.len() as u64;
    assert!(
        n >= committed,
        "stored {n} < reported committed {committed}"
    );
    // Exactly the frames pushed, in order, none torn.
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f.data, frame_bytes(i as u64), "frame {i}");
        assert!((f.arrival_s - i as f64 * 0.01).abs() < 1e-9);
    }
    // Each commit held at most one second of data: 100 frames at 10 ms, so nothing pushed
    // more than a second before the last commit is missing.
    let last = frames.last().expect("some frames");
    assert!(last.arrival_s >= (committed as f64 - 1.0) * 0.01);
    // Still reviewable and deletable.
    let detail = db.trip(trip).expect("detail");
    assert_eq!(detail.frames, n);
    assert!(detail.tracks.is_empty());
    // No stale lock files left once recovered.
    let locks: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".lock"))
        .collect();
    assert!(locks.is_empty(), "lock files left: {locks:?}");
}

#[test]
fn writer_commits_at_least_once_per_second_of_data() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.db");
    let mut db = Database::open(&path).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let reader = Database::open(&path).expect("reader");
    let mut reader = reader;
    // 100 frames per second of data time.
    for i in 0..1000u64 {
        w.push_frame(i as f64 * 0.01, &frame_bytes(i))
            .expect("push");
        let stored = reader.frames(w.trip_id()).expect("frames").len() as u64;
        let pushed = i + 1;
        // At most the frames of the last second (100) plus the current one are uncommitted.
        assert!(pushed - stored <= 101, "pushed {pushed}, stored {stored}");
        if i == 500 {
            w.flush().expect("flush");
            assert_eq!(reader.frames(w.trip_id()).expect("frames").len(), 501);
        }
    }
}

#[test]
fn dropped_writer_marks_trip_interrupted_and_keeps_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.db");
    let mut db = Database::open(&path).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    for i in 0..10 {
        w.push_frame(i as f64 * 0.01, &frame_bytes(i))
            .expect("push");
    }
    drop(w);
    assert_eq!(db.trip_row(id).expect("row").state, TripState::Interrupted);
    assert_eq!(db.frames(id).expect("frames").len(), 10);
}

#[test]
fn finish_is_atomic_and_stores_summary_and_track() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let id = finished_trip(&mut db, 1.7e9, 50, 12);
    let row = db.trip_row(id).expect("row");
    assert_eq!(row.state, TripState::Finished);
    assert_eq!(row.strides, Some(12));
    assert_eq!(row.steps, Some(24));
    assert!((row.distance_m.expect("distance") - 16.8).abs() < 1e-9);
    let track = db.latest_track(id).expect("track").expect("some track");
    assert_eq!(track.points, summary(Method::Ekf, 12).track);
    assert_eq!(track.info.source, "live");

    // A summary with NaN is refused and nothing of the finish is stored.
    let mut w = db.start_trip(&new_trip(1.7e9 + 100.0)).expect("start");
    let id2 = w.trip_id();
    w.push_frame(0.0, &[1, 2, 3]).expect("push");
    let mut bad = summary(Method::Ekf, 3);
    bad.track[1].position_m[0] = f64::NAN;
    let err = w.finish(&bad, 1.7e9 + 200.0).expect_err("NaN refused");
    assert!(matches!(err, StorageError::InvalidRequest(_)));
    let row = db.trip_row(id2).expect("row");
    assert_eq!(
        row.state,
        TripState::Interrupted,
        "dropped writer after failed finish"
    );
    assert!(db.tracks(id2).expect("tracks").is_empty());
    assert_eq!(row.distance_m, None);
}

#[test]
fn concurrent_reader_and_writer() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.db");
    let mut db = Database::open(&path).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    let writer = std::thread::spawn(move || {
        for i in 0..20_000u64 {
            w.push_frame(i as f64 * 0.001, &frame_bytes(i))
                .expect("push");
        }
        w.finish(&summary(Method::Ekf, 5), 1.7e9 + 20.0)
            .expect("finish");
    });
    let mut reader = Database::open(&path).expect("reader");
    let mut seen = 0;
    let mut reads = 0;
    loop {
        let detail = reader.trip(id).expect("detail while recording");
        assert!(detail.frames >= seen, "frame count went backwards");
        seen = detail.frames;
        reads += 1;
        // A consistent snapshot: a finished trip always has its track and all its frames.
        if detail.trip.state == TripState::Finished {
            assert_eq!(detail.tracks.len(), 1);
            assert_eq!(detail.frames, 20_000);
            break;
        }
        assert_eq!(detail.trip.state, TripState::Recording);
        let listed = reader.list_trips(10, 0).expect("list while recording");
        assert_eq!(listed.len(), 1);
    }
    writer.join().expect("writer thread");
    assert!(reads > 1);
    reader.integrity_check().expect("integrity");
}

#[test]
fn delete_removes_every_row_of_the_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.db");
    let mut db = Database::open(&path).expect("open");
    let keep = finished_trip(&mut db, 1.7e9, 30, 4);
    let gone = finished_trip(&mut db, 1.7e9 + 100.0, 40, 6);
    db.add_track(gone, &summary(Method::InsZupt, 3), 1.7e9 + 500.0)
        .expect("second track");
    let user = db.add_user("walker", Some(1.8), 1.7e9).expect("user");
    db.add_calibration_walk(user, Some(gone), 1.7e9, 100.0, Some(98.0), None)
        .expect("walk");
    let count = |db: &Database, sql: &str| -> i64 {
        let c = rusqlite::Connection::open(db.path()).expect("raw");
        c.query_row(sql, [], |r| r.get(0)).expect("count")
    };
    assert!(
        count(
            &db,
            &format!("SELECT count(*) FROM frames WHERE trip_id = {gone}")
        ) > 0
    );
    db.delete_trip(gone).expect("delete");
    for table in ["frames", "decoder_events", "gps_fixes", "tracks"] {
        assert_eq!(
            count(
                &db,
                &format!("SELECT count(*) FROM {table} WHERE trip_id = {gone}")
            ),
            0,
            "{table}"
        );
    }
    assert_eq!(
        count(
            &db,
            "SELECT count(*) FROM track_points WHERE track_id NOT IN (SELECT id FROM tracks)"
        ),
        0
    );
    // The other trip is whole; the calibration walk stays, unlinked.
    assert_eq!(db.frames(keep).expect("frames").len(), 30);
    assert_eq!(
        db.latest_track(keep).expect("t").expect("t").points.len(),
        4
    );
    let walks = db.calibration_walks(user).expect("walks");
    assert_eq!(walks.len(), 1);
    assert_eq!(walks[0].trip, None);
    assert!(matches!(
        db.trip(gone),
        Err(StorageError::NotFound { what: "trip", .. })
    ));
    assert!(matches!(
        db.delete_trip(gone),
        Err(StorageError::NotFound { .. })
    ));
    db.integrity_check().expect("integrity");
}

#[test]
fn foreign_file_is_refused_and_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Not SQLite at all.
    let text = dir.path().join("notes.txt");
    std::fs::write(
        &text,
        b"shopping list: milk, bread, and a long enough line of text. ".repeat(4),
    )
    .expect("write");
    let before = file_bytes(&text);
    let err = Database::open(&text).expect_err("refused");
    assert!(
        matches!(err, StorageError::NotAPlasysDatabase(_)),
        "{err:?}"
    );
    assert!(err.to_string().contains("not a SQLite database"), "{err}");
    assert_eq!(file_bytes(&text), before);

    // A short file.
    let short = dir.path().join("short.db");
    std::fs::write(&short, b"SQLite").expect("write");
    assert!(matches!(
        Database::open(&short),
        Err(StorageError::NotAPlasysDatabase(_))
    ));
    assert_eq!(file_bytes(&short), b"SQLite");

    // Another application's SQLite database, without and with an application id.
    for app_id in [0, 0x1234_5678] {
        let other = dir.path().join(format!("other-{app_id}.db"));
        {
            let c = rusqlite::Connection::open(&other).expect("raw");
            c.execute_batch(
                "CREATE TABLE contacts (name TEXT); INSERT INTO contacts VALUES ('a');",
            )
            .expect("sql");
            c.pragma_update(None, "application_id", app_id).expect("id");
        }
        let before = file_bytes(&other);
        let err = Database::open(&other).expect_err("refused");
        assert!(
            matches!(err, StorageError::NotAPlasysDatabase(_)),
            "{err:?}"
        );
        assert!(err.to_string().contains("another application"), "{err}");
        assert_eq!(file_bytes(&other), before);
        assert!(!other.with_extension("db-wal").exists());
    }

    // A damaged PLASYS database: header intact, pages overwritten.
    let damaged = dir.path().join("damaged.db");
    {
        let mut db = Database::open(&damaged).expect("create");
        finished_trip(&mut db, 1.7e9, 200, 10);
    }
    // Fold the WAL in, then ruin everything after the first page.
    {
        let c = rusqlite::Connection::open(&damaged).expect("raw");
        c.pragma_update(None, "journal_mode", "DELETE")
            .expect("checkpoint");
    }
    let mut bytes = file_bytes(&damaged);
    for b in bytes.iter_mut().skip(4096) {
        *b = 0xA5;
    }
    std::fs::write(&damaged, &bytes).expect("write");
    let result = Database::open(&damaged).and_then(|db| db.integrity_check().map(|_| db));
    let err = result.expect_err("damage detected");
    assert!(
        matches!(
            err,
            StorageError::Corrupt(_) | StorageError::NotAPlasysDatabase(_)
        ),
        "{err:?}"
    );
}

#[test]
fn newer_schema_is_refused_and_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("future.db");
    drop(Database::open(&path).expect("create"));
    {
        let c = rusqlite::Connection::open(&path).expect("raw");
        c.pragma_update(None, "user_version", schema::VERSION + 1)
            .expect("bump");
        c.pragma_update(None, "journal_mode", "DELETE")
            .expect("checkpoint");
    }
    let before = file_bytes(&path);
    let err = Database::open(&path).expect_err("refused");
    assert_eq!(
        err,
        StorageError::NewerSchema {
            found: schema::VERSION + 1,
            supported: schema::VERSION
        }
    );
    assert!(err.to_string().contains("newer version"), "{err}");
    assert_eq!(file_bytes(&path), before, "file was modified");
}

#[test]
fn orphan_lock_files_are_removed_but_live_ones_kept() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("plasys.db");
    let mut db = Database::open(&path).expect("open");
    let w = db.start_trip(&new_trip(1.7e9)).expect("start");
    // A writer that died after taking its lock, before inserting its trip.
    let orphan = dir.path().join("plasys.db.writer-1-2.lock");
    std::fs::write(&orphan, b"").expect("orphan");
    let unrelated = dir.path().join("other.lock");
    std::fs::write(&unrelated, b"x").expect("unrelated");
    let mut db2 = Database::open(&path).expect("reopen");
    assert!(!orphan.exists(), "orphan lock removed");
    assert!(unrelated.exists(), "foreign files are never touched");
    assert_eq!(
        db2.trip_row(w.trip_id()).expect("row").state,
        TripState::Recording
    );
    let live: Vec<String> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("plasys.db.writer-"))
        .collect();
    assert_eq!(live.len(), 1, "the live writer's lock stays: {live:?}");
    drop(w);
    assert_eq!(db2.recover_abandoned().expect("recover"), 0);
}
