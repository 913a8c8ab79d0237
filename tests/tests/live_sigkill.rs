//! A live trip whose process is killed (SIGKILL) shows as `interrupted` at the next open,
//! with what was recorded up to then. The test re-runs its own binary as the recording child.

use plasys_storage::{Database, TripState};
use std::time::{Duration, Instant};

const CHILD_ENV: &str = "PLASYS_TEST_SIGKILL_CHILD_DB";

/// In the child: record a long simulated trip at real pace until killed.
#[test]
fn child_records_until_killed() {
    let Ok(db) = std::env::var(CHILD_ENV) else {
        return; // not the child: nothing to do
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async {
        let opts = plasys_mobile::SimulatedTripOptions::new(200.0, 3);
        let _s = plasys_mobile::SimulatedSession::start(
            std::path::Path::new(&db),
            &opts,
            std::sync::Arc::new(plasys_mobile::NoListener),
        )
        .await
        .expect("start");
        tokio::time::sleep(Duration::from_secs(600)).await;
    });
}

#[cfg(unix)]
#[test]
fn killed_recording_is_interrupted_at_next_open() {
    if std::env::var(CHILD_ENV).is_ok() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");
    let exe = std::env::current_exe().expect("test binary");
    let mut child = std::process::Command::new(exe)
        .args(["--exact", "child_records_until_killed", "--nocapture"])
        .env(CHILD_ENV, &db_path)
        .spawn()
        .expect("spawn child");
    // Wait until the child has committed frames of a recording trip.
    let deadline = Instant::now() + Duration::from_secs(60);
    let trip = loop {
        assert!(
            Instant::now() < deadline,
            "the child never committed frames"
        );
        std::thread::sleep(Duration::from_millis(300));
        if !db_path.exists() {
            continue;
        }
        let Ok(mut db) = Database::open(&db_path) else {
            continue;
        };
        let Ok(trips) = db.list_trips(10, 0) else {
            continue;
        };
        if let Some(t) = trips.first() {
            assert_eq!(
                t.state,
                TripState::Recording,
                "live trip seen as {:?}",
                t.state
            );
            if db.frames(t.id).map(|f| f.len()).unwrap_or(0) > 50 {
                break t.id;
            }
        }
    };
    // SIGKILL: no chance to clean up.
    child.kill().expect("kill");
    let _ = child.wait();
    let mut db = Database::open(&db_path).expect("reopen");
    let row = db.trip_row(trip).expect("row");
    assert_eq!(row.state, TripState::Interrupted);
    assert!(db.frames(trip).expect("frames").len() > 50);
}
