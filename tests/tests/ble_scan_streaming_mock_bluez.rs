//! The phone API's streaming scan (`Plasys.startScan`, `ScanListener`) against a simulated
//! BlueZ (python3-dbusmock's bluez5 template on a private dbus-daemon this test starts itself):
//! modules are reported as they appear, before the scan's timeout, each once; other devices
//! never; a scan stops early on request; Bluetooth off and a missing permission are typed
//! errors raised by the start.
//!
//! Skips with a message when dbus-daemon or python3-dbusmock is absent
//! (`apt-get install -y dbus python3-dbusmock bluez`).

#[path = "../support/mock_bluez.rs"]
mod mock_bluez;

use mock_bluez::{hex, MockBluez};
use plasys_core::protocol::DeviceInfo;
use plasys_mobile::{ModuleSeen, PlasysError, ScanEnd, ScanListener};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const FIRST: &str = "AA:BB:CC:DD:EE:11";
const LATER: &str = "AA:BB:CC:DD:EE:12";
const HEADPHONES: &str = "AA:BB:CC:DD:EE:13";

enum Heard {
    Found(ModuleSeen, Instant),
    Finished(ScanEnd, Instant),
}

struct Collect(mpsc::Sender<Heard>);

impl ScanListener for Collect {
    fn on_module_found(&self, module: ModuleSeen) {
        let _ = self.0.send(Heard::Found(module, Instant::now()));
    }
    fn on_scan_finished(&self, end: ScanEnd) {
        let _ = self.0.send(Heard::Finished(end, Instant::now()));
    }
}

fn next(rx: &mpsc::Receiver<Heard>, within: Duration) -> Heard {
    rx.recv_timeout(within)
        .unwrap_or_else(|_| panic!("nothing heard within {within:?}"))
}

#[test]
fn streaming_scan_reports_modules_as_they_appear_and_stops_early() {
    let Some(mut mock) = MockBluez::start_plasys() else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let app = plasys_mobile::Plasys::open(dir.path().display().to_string()).expect("open");

    // No adapter yet: typed, raised by the start.
    let (tx, _rx) = mpsc::channel();
    let err = app
        .start_scan(2.0, Box::new(Collect(tx)))
        .expect_err("no adapter");
    assert!(
        matches!(err, PlasysError::BluetoothUnavailable { .. }),
        "{err:?}"
    );

    mock.cmd("adapter hci0").expect("adapter");
    let info = DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8]);
    mock.cmd(&format!(
        "device {FIRST} PLASYS-Left plasys {}",
        hex(&info.encode())
    ))
    .expect("first module");
    mock.cmd(&format!("device {HEADPHONES} Headphones other"))
        .expect("headphones");

    // A bad timeout is refused with the evidence.
    let (tx, _rx) = mpsc::channel();
    let err = app.start_scan(0.0, Box::new(Collect(tx))).expect_err("0 s");
    assert!(err.to_string().contains("got 0"), "{err}");

    let (tx, rx) = mpsc::channel();
    let t0 = Instant::now();
    let scan = app
        .start_scan(20.0, Box::new(Collect(tx)))
        .expect("scan starts");
    assert!(scan.is_running());
    // The module already in range comes at once, long before the 20 s timeout.
    match next(&rx, Duration::from_secs(5)) {
        Heard::Found(m, at) => {
            assert_eq!(m.id, FIRST);
            assert_eq!(m.name.as_deref(), Some("PLASYS-Left"));
            assert_eq!(m.rssi_dbm, Some(-55));
            assert!(at.duration_since(t0) < Duration::from_secs(5));
            assert!(m.seen_after_s >= 0.0 && m.seen_after_s < 5.0, "{m:?}");
        }
        Heard::Finished(end, _) => panic!("finished before reporting: {end:?}"),
    }
    // A module switched on during the scan is reported when it appears.
    std::thread::sleep(Duration::from_millis(300));
    let added = Instant::now();
    mock.cmd(&format!(
        "device {LATER} PLASYS-Right plasys {}",
        hex(&DeviceInfo::thesis_module([8, 7, 6, 5, 4, 3, 2, 1]).encode())
    ))
    .expect("later module");
    match next(&rx, Duration::from_secs(5)) {
        Heard::Found(m, at) => {
            assert_eq!(m.id, LATER, "{m:?}");
            assert!(at >= added && at.duration_since(added) < Duration::from_secs(5));
        }
        Heard::Finished(end, _) => panic!("finished before the second module: {end:?}"),
    }
    // A signal-strength update is not a new module.
    mock.cmd(&format!("rssi {FIRST} -70")).expect("rssi");
    std::thread::sleep(Duration::from_millis(300));
    // Stopped early: finished at once, with both modules (latest RSSI), not the headphones.
    assert!(scan.stop());
    assert!(!scan.stop(), "a second stop does nothing");
    let end = match next(&rx, Duration::from_secs(5)) {
        Heard::Finished(end, at) => {
            assert!(at.duration_since(t0) < Duration::from_secs(15));
            end
        }
        Heard::Found(m, _) => panic!("a module reported twice or a stranger: {m:?}"),
    };
    assert!(end.stopped_early);
    assert_eq!(end.failure, None);
    let ids: Vec<&str> = end.modules.iter().map(|m| m.id.as_str()).collect();
    assert_eq!(
        ids,
        vec![LATER, FIRST],
        "strongest first: {:?}",
        end.modules
    );
    assert_eq!(end.modules[1].rssi_dbm, Some(-70));
    assert!(scan.wait(5.0));
    assert!(!scan.is_running());
    assert!(rx.try_recv().is_err(), "nothing after on_scan_finished");

    // A scan that runs to its timeout says it was not stopped.
    let (tx, rx) = mpsc::channel();
    let scan = app
        .start_scan(0.5, Box::new(Collect(tx)))
        .expect("short scan");
    assert!(scan.wait(10.0));
    let mut found = 0;
    let end = loop {
        match next(&rx, Duration::from_secs(1)) {
            Heard::Found(..) => found += 1,
            Heard::Finished(end, _) => break end,
        }
    };
    assert_eq!(found, 2);
    assert!(!end.stopped_early);

    // Permission missing: typed.
    mock.cmd("deny-scan hci0").expect("deny");
    let (tx, _rx) = mpsc::channel();
    let err = app
        .start_scan(1.0, Box::new(Collect(tx)))
        .expect_err("denied");
    assert_eq!(err, PlasysError::PermissionDenied);

    // Bluetooth switched off: typed.
    mock.cmd("power hci0 off").expect("power off");
    let (tx, _rx) = mpsc::channel();
    let err = app.start_scan(1.0, Box::new(Collect(tx))).expect_err("off");
    assert_eq!(err, PlasysError::BluetoothOff);
    app.shutdown().expect("shutdown");
}
