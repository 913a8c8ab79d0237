//! The `plasys` binary under storage faults and with bad arguments, as a user meets them:
//! missing databases, private files, messages, a lock held by another process, a full disk.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn plasys() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plasys"));
    c.env_remove("PLASYS_DB").env_remove("PLASYS_LOG");
    c
}

fn run(args: &[&str]) -> Output {
    plasys()
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run plasys")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

/// Records a short simulated trip (trip 1) into `db`.
fn record_short_trip(db: &Path) {
    let out = run(&[
        "record",
        "--simulate",
        "--db",
        p(db),
        "--distance-m",
        "5",
        "--pace",
        "50",
    ]);
    assert!(out.status.success(), "record: {}", text(&out.stderr));
}

#[test]
fn trips_commands_refuse_a_missing_database_and_create_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("missing-dir/a/b/typo.db");
    for args in [
        vec!["trips", "list"],
        vec!["trips", "show", "1"],
        vec!["trips", "export", "1", "--format", "csv"],
        vec!["trips", "delete", "1"],
    ] {
        let mut argv = args.clone();
        argv.extend(["--db", p(&db)]);
        let out = run(&argv);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = text(&out.stderr);
        assert!(
            err.contains("no trip database at") && err.contains("typo.db"),
            "{args:?}: {err}"
        );
    }
    assert!(!dir.path().join("missing-dir").exists(), "nothing created");
}

#[test]
fn an_invalid_log_filter_is_refused() {
    let out = run(&[
        "--log",
        "plasys=loud",
        "trips",
        "list",
        "--db",
        "/nonexistent.db",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("invalid --log filter \"plasys=loud\""),
        "{err}"
    );
}

#[cfg(unix)]
mod unix {
    use super::*;
    use plasys_storage::files::mode_of;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn record_creates_private_files_and_folders() {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755))
            .expect("chmod");
        let db = dir.path().join("new/sub/trips.db");
        record_short_trip(&db);
        assert_eq!(mode_of(&db).expect("db"), 0o600);
        for d in ["new", "new/sub"] {
            assert_eq!(mode_of(&dir.path().join(d)).expect("dir"), 0o700, "{d}");
        }
        for entry in std::fs::read_dir(dir.path().join("new/sub"))
            .expect("ls")
            .flatten()
        {
            assert_eq!(
                mode_of(&entry.path()).expect("mode") & 0o077,
                0,
                "{:?} is private",
                entry.path()
            );
        }
    }

    #[test]
    fn a_world_readable_database_is_tightened_and_the_warning_has_no_colour_codes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("trips.db");
        record_short_trip(&db);
        std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o644)).expect("chmod");
        let out = run(&["trips", "list", "--db", p(&db)]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let err = text(&out.stderr);
        assert!(
            err.contains("readable by other users") && err.contains("0644") && err.contains("0600"),
            "{err}"
        );
        assert!(
            !err.contains('\u{1b}'),
            "no ANSI escape codes in a pipe: {err:?}"
        );
        assert_eq!(mode_of(&db).expect("mode"), 0o600);
        assert!(text(&out.stdout).contains("finished"));
    }

    #[test]
    fn plot_into_a_directory_or_a_missing_folder_says_so() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("trips.db");
        record_short_trip(&db);
        let as_dir = dir.path().join("plots.png");
        std::fs::create_dir(&as_dir).expect("mkdir");
        for (out_path, expect) in [
            (as_dir.clone(), "is a directory"),
            (dir.path().join("nope/x.png"), "No such file or directory"),
            (dir.path().join("nope/x.svg"), "No such file or directory"),
        ] {
            let out = run(&["trips", "plot", "1", "--db", p(&db), "--out", p(&out_path)]);
            assert_eq!(out.status.code(), Some(1));
            let err = text(&out.stderr);
            assert!(
                err.contains(expect) && err.contains(p(&out_path)) && !err.contains("Error("),
                "{err}"
            );
            assert_eq!(err.lines().count(), 1, "one line, no debug dump: {err}");
        }
    }

    fn wait_for_recording(db: &Path, deadline: Instant) {
        loop {
            assert!(Instant::now() < deadline, "the recording never started");
            std::thread::sleep(Duration::from_millis(100));
            if let Ok(mut d) = plasys_storage::Database::open_existing(db) {
                if d.list_trips(1, 0).is_ok_and(|t| !t.is_empty())
                    && d.frames(1).is_ok_and(|f| !f.is_empty())
                {
                    return;
                }
            }
        }
    }

    /// Another process holds the database's write lock for 8 s in the middle of a recording:
    /// the recording waits it out and the trip is finished with every frame.
    #[test]
    fn a_lock_held_by_another_process_for_8_s_is_waited_out() {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("trips.db");
        let child = plasys()
            .args([
                "record",
                "--simulate",
                "--db",
                p(&db),
                "--distance-m",
                "40",
                "--pace",
                "2",
                "--json",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        wait_for_recording(&db, Instant::now() + Duration::from_secs(30));
        let other = rusqlite::Connection::open(&db).expect("other process");
        other
            .execute_batch("BEGIN EXCLUSIVE")
            .expect("take the lock");
        std::thread::sleep(Duration::from_secs(8));
        other.execute_batch("COMMIT").expect("release");
        drop(other);
        let out = child.wait_with_output().expect("wait");
        let err = text(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert_eq!(
            err.matches("locked by another process").count(),
            1,
            "reported once: {err}"
        );
        assert!(err.contains("works again"), "{err}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let notifications = v["link"]["notifications"].as_u64().expect("notifications");
        let mut d = plasys_storage::Database::open_existing(&db).expect("open");
        let row = d.trip_row(1).expect("trip");
        assert_eq!(row.state, plasys_storage::TripState::Finished);
        assert_eq!(
            d.frames(1).expect("frames").len() as u64,
            notifications,
            "every notification stored"
        );
    }

    /// A 2 MB tmpfs (needs root and `mount`; skipped with a message otherwise).
    struct Tmpfs {
        dir: tempfile::TempDir,
    }

    impl Tmpfs {
        fn mount() -> Option<Tmpfs> {
            let dir = tempfile::tempdir().ok()?;
            let ok = Command::new("mount")
                .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs", p(dir.path())])
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
            if ok {
                Some(Tmpfs { dir })
            } else {
                eprintln!("SKIPPED: cannot mount a tmpfs here (needs root); the disk-full writer behaviour is covered by plasys-storage's writer tests (SQLite max_page_count)");
                None
            }
        }
        fn path(&self) -> PathBuf {
            self.dir.path().to_owned()
        }
        /// Fills the file system, leaving about `free_kb`.
        fn fill(&self, free_kb: u64) {
            let out = Command::new("df")
                .args(["-k", "--output=avail", p(self.dir.path())])
                .output()
                .expect("df");
            let avail: u64 = text(&out.stdout)
                .lines()
                .nth(1)
                .and_then(|l| l.trim().parse().ok())
                .expect("df avail");
            let size = avail.saturating_sub(free_kb) * 1024;
            std::fs::write(self.dir.path().join("fill"), vec![0u8; size as usize]).expect("fill");
        }
    }

    impl Drop for Tmpfs {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(self.dir.path()).status();
        }
    }

    /// The reproduction: the disk fills up while recording a 1000 m walk at pace 50.
    #[test]
    fn a_full_disk_is_reported_once_and_the_trip_is_left_consistent() {
        let Some(fs) = Tmpfs::mount() else {
            return;
        };
        let db = fs.path().join("f.db");
        drop(plasys_storage::Database::open(&db).expect("create"));
        // Room for the trip to start (its first commits and the WAL index), not for the walk:
        // the disk fills during the recording (with 150 KB the trip sometimes could not start).
        fs.fill(250);
        let t0 = Instant::now();
        let out = plasys()
            .args([
                "record",
                "--simulate",
                "--db",
                p(&db),
                "--distance-m",
                "1000",
                "--pace",
                "50",
            ])
            .stdin(Stdio::null())
            .output()
            .expect("run");
        let took = t0.elapsed();
        let err = text(&out.stderr);
        let warnings = err.lines().filter(|l| l.contains("WARN")).count();
        assert!(warnings <= 2, "{warnings} warnings: {err}");
        assert!(err.contains("disk full"), "{err}");
        assert!(!err.contains('\u{1b}'), "no colour codes: {err:?}");
        // The walk lasts about 70 s at pace 50; finishing adds at most a few seconds.
        assert!(took < Duration::from_secs(120), "took {took:?}");
        let mut d = plasys_storage::Database::open_read_only(&db).expect("open");
        let row = d.trip_row(1).expect("trip");
        assert_ne!(row.state, plasys_storage::TripState::Finished);
        d.integrity_check().expect("consistent");
        let _ = d.frames(1).expect("what was stored is readable");
        // Space back: the next open marks the trip interrupted.
        std::fs::remove_file(fs.path().join("fill")).expect("free");
        drop(d);
        let d = plasys_storage::Database::open(&db).expect("reopen");
        assert_eq!(
            d.trip_row(1).expect("trip").state,
            plasys_storage::TripState::Interrupted
        );
    }

    /// A database on a read-only file system (a read-only bind mount; needs root): reading
    /// commands work, changes are refused naming the file and saying why.
    #[test]
    fn a_database_on_a_read_only_file_system_reads_and_refuses_changes_by_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let src = dir.path().join("src");
        let ro = dir.path().join("ro");
        std::fs::create_dir_all(&ro).expect("mkdir");
        record_short_trip(&src.join("f.db"));
        let mounted = Command::new("mount")
            .args(["--bind", p(&src), p(&ro)])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            eprintln!("SKIPPED: cannot bind-mount here (needs root); read-only opens are covered by plasys-storage's files tests");
            return;
        }
        struct Unmount(PathBuf);
        impl Drop for Unmount {
            fn drop(&mut self) {
                let _ = Command::new("umount").arg(&self.0).status();
            }
        }
        let _guard = Unmount(ro.clone());
        assert!(Command::new("mount")
            .args(["-o", "remount,ro,bind", p(&ro)])
            .status()
            .expect("remount")
            .success());
        let db = ro.join("f.db");
        let list = run(&["trips", "list", "--db", p(&db)]);
        assert!(list.status.success(), "{}", text(&list.stderr));
        assert!(text(&list.stdout).contains("finished"));
        for args in [
            vec!["delete", "1"],
            vec!["reprocess", "1", "--method", "ekf"],
        ] {
            let mut argv = vec!["trips"];
            argv.extend(args.iter());
            argv.extend(["--db", p(&db)]);
            let out = run(&argv);
            assert_eq!(out.status.code(), Some(1), "{args:?}");
            let err = text(&out.stderr);
            assert!(
                err.contains(p(&db)) && err.contains("read-only") && !err.contains("i/o error"),
                "{args:?}: {err}"
            );
        }
    }

    /// Ctrl-C on a recording whose disk is full ends it at once: the stop itself does not wait
    /// on the storage (release build: about 0.2 s), and if finishing still runs after a second
    /// (a debug build's navigation finish), a second Ctrl-C ends the process within a second.
    /// Either way the trip is left consistent.
    #[test]
    fn ctrl_c_ends_a_recording_on_a_full_disk_at_once() {
        let Some(fs) = Tmpfs::mount() else {
            return;
        };
        let db = fs.path().join("f.db");
        drop(plasys_storage::Database::open(&db).expect("create"));
        // Room for the trip to start (its first commits and the WAL index), not for the walk:
        // the disk fills during the recording (with 150 KB the trip sometimes could not start).
        fs.fill(250);
        let mut child = plasys()
            .args([
                "record",
                "--simulate",
                "--db",
                p(&db),
                "--distance-m",
                "1000",
                "--pace",
                "50",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        // Ctrl-C once the trip records (the simulated module builds its whole walk first, which
        // takes seconds in a debug build) and the disk has had time to fill.
        let stderr = child.stderr.take().expect("stderr");
        let (started_tx, started_rx) = std::sync::mpsc::channel();
        let reader = std::thread::spawn(move || {
            use std::io::BufRead;
            let mut all = String::new();
            for line in std::io::BufReader::new(stderr)
                .lines()
                .map_while(Result::ok)
            {
                if line.contains("recording trip") {
                    let _ = started_tx.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        started_rx
            .recv_timeout(Duration::from_secs(120))
            .expect("the recording starts");
        std::thread::sleep(Duration::from_secs(3));
        let sigint = |pid: u32| {
            assert!(Command::new("kill")
                .args(["-INT", &pid.to_string()])
                .status()
                .expect("kill")
                .success());
        };
        let wait_up_to = |child: &mut std::process::Child, d: Duration| {
            let t0 = Instant::now();
            while t0.elapsed() < d {
                if let Some(status) = child.try_wait().expect("try_wait") {
                    return Some(status);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            None
        };
        sigint(child.id());
        let status = match wait_up_to(&mut child, Duration::from_secs(1)) {
            Some(s) => s,
            None => {
                sigint(child.id());
                wait_up_to(&mut child, Duration::from_secs(1))
                    .expect("a second Ctrl-C ends it within a second")
            }
        };
        assert!(
            matches!(status.code(), Some(1 | 130)),
            "stopped with an error saying why: {status:?}"
        );
        let err = reader.join().expect("stderr reader");
        assert!(!err.contains("panicked"), "{err}");
        std::fs::remove_file(fs.path().join("fill")).expect("free");
        let d = plasys_storage::Database::open(&db).expect("reopen");
        d.integrity_check().expect("consistent");
        assert_eq!(
            d.trip_row(1).expect("trip").state,
            plasys_storage::TripState::Interrupted
        );
    }
}
