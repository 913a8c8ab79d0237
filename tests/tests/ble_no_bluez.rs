//! A system bus without BlueZ on it: the typed "Bluetooth unavailable" error with the D-Bus
//! reason. Skips with a message when dbus-daemon is absent (`apt-get install -y dbus`).

#[path = "../support/mock_bluez.rs"]
mod mock_bluez;

use plasys_core::link::ble::{self, BleTimeouts, BleTransport};
use plasys_core::link::{LinkError, Transport};
use std::time::Duration;

#[test]
fn bus_without_bluez_is_bluetooth_unavailable() {
    if !mock_bluez::have_dbus_daemon() {
        assert!(
            std::env::var_os("CI").is_none(),
            "dbus-daemon not found, but CI must run this test (.ci/run installs dbus)"
        );
        eprintln!("SKIP: dbus-daemon not found (apt-get install -y dbus)");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut daemon, address) = mock_bluez::start_private_bus(dir.path()).expect("private bus");
    // Safe in edition 2021: this binary runs this one test only, before any bus use.
    std::env::set_var("DBUS_SYSTEM_BUS_ADDRESS", &address);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("tokio runtime");
    let results = rt.block_on(async {
        vec![
            ble::scan(Duration::from_millis(10)).await.map(|_| ()),
            BleTransport::new("AA:BB:CC:DD:EE:01", BleTimeouts::default())
                .connect()
                .await
                .map(|_| ()),
        ]
    });
    let _ = daemon.kill();
    let _ = daemon.wait();
    for result in results {
        match result {
            Err(LinkError::Unavailable { reason }) => assert!(
                reason.contains("org.freedesktop.DBus.Error"),
                "reason lacks the D-Bus error name: {reason}"
            ),
            other => panic!("expected Unavailable, got {other:?}"),
        }
    }
}
