//! A live session whose database's disk is full (a 2 MB tmpfs; needs root and `mount`, skipped
//! with a message otherwise): the writer holds the data up to its bound, then the recording
//! stops clearly, the session ends itself, `stop` returns the reason, and the trip is left
//! consistent (`interrupted` with what was committed).

use plasys_core::link::simulated::{SimOptions, SimulatedTransport};
use plasys_mobile::simulated::{
    simulated_module, simulated_reconnect_policy, SimulatedTripOptions,
};
use plasys_mobile::{LiveSession, NoListener, SessionConfig};
use plasys_storage::{Database, TripState};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

struct Tmpfs(tempfile::TempDir);

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.0.path()).status();
    }
}

fn mount_small_tmpfs() -> Option<Tmpfs> {
    let dir = tempfile::tempdir().ok()?;
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
        .arg(dir.path())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(Tmpfs(dir))
}

fn fill_leaving(dir: &Path, free_kb: u64) {
    let out = Command::new("df")
        .args(["-k", "--output=avail"])
        .arg(dir)
        .output()
        .expect("df");
    let avail: u64 = String::from_utf8_lossy(&out.stdout)
        .lines()
        .nth(1)
        .and_then(|l| l.trim().parse().ok())
        .expect("df avail");
    let bytes = avail.saturating_sub(free_kb) * 1024;
    std::fs::write(dir.join("fill"), vec![0u8; bytes as usize]).expect("fill");
}

#[test]
fn a_full_disk_stops_the_recording_at_the_memory_bound_and_keeps_the_trip_consistent() {
    let Some(fs) = mount_small_tmpfs() else {
        eprintln!("SKIPPED: cannot mount a tmpfs here (needs root); the writer's bound is covered by plasys-storage's writer tests");
        return;
    };
    let db = fs.0.path().join("f.db");
    drop(Database::open(&db).expect("create"));
    fill_leaving(fs.0.path(), 150);

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let pace = 20.0;
    let (reason, result) = rt.block_on(async {
        let (module, _walk) =
            simulated_module(&SimulatedTripOptions::new(300.0, 5)).expect("module");
        let transport = SimulatedTransport::new(
            module,
            SimOptions {
                pace,
                ..SimOptions::default()
            },
        );
        let mut config = SessionConfig::new(&db);
        config.reconnect = simulated_reconnect_policy(pace);
        config.time_scale = pace;
        // 64 kB: about 18 s of the module's data.
        config.storage_memory_limit_bytes = 64 << 10;
        let session = LiveSession::start(Box::new(transport), config, Arc::new(NoListener))
            .await
            .expect("start");
        // The walk lasts about 12 s at this pace; the bound is reached long before.
        let reason = tokio::time::timeout(Duration::from_secs(10), session.storage_failed())
            .await
            .expect("the recording stops at the bound");
        (reason, session.stop().await)
    });
    assert!(
        reason.contains("recording stopped") && reason.contains("disk full"),
        "{reason}"
    );
    match result {
        Err(e) => {
            let r = e.to_string();
            assert!(r.contains("recording stopped") && r.contains("f.db"), "{r}")
        }
        Ok(r) => panic!(
            "expected the storage stop, got a finished trip {}",
            r.trip_id
        ),
    }
    std::fs::remove_file(fs.0.path().join("fill")).expect("free space");
    let mut d = Database::open(&db).expect("reopen");
    d.integrity_check().expect("consistent");
    let trips = d.list_trips(10, 0).expect("list");
    assert_eq!(trips.len(), 1);
    assert_eq!(trips[0].state, TripState::Interrupted);
    let _ = d
        .frames(trips[0].id)
        .expect("what was committed is readable");
}
