//! With no system bus at all, the btleplug transport reports the typed "Bluetooth unavailable"
//! error and keeps the platform's reason (the D-Bus error name). Needs nothing installed.

use plasys_core::link::ble::{self, BleTimeouts, BleTransport};
use plasys_core::link::{LinkError, Transport};
use std::time::Duration;

#[test]
fn no_system_bus_is_bluetooth_unavailable() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("no_bus_here");
    // Safe in edition 2021: this binary runs this one test only, before any bus use.
    std::env::set_var(
        "DBUS_SYSTEM_BUS_ADDRESS",
        format!("unix:path={}", missing.display()),
    );
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("tokio runtime");
    // The facade's blocking scan says the same (the app's path).
    match plasys_mobile::scan_modules_blocking(0.01) {
        Err(plasys_mobile::PlasysError::BluetoothUnavailable { .. }) => {}
        other => panic!("expected Unavailable, got {other:?}"),
    }
    rt.block_on(async {
        for result in [
            ble::scan(Duration::from_millis(10)).await.map(|_| ()),
            BleTransport::new("AA:BB:CC:DD:EE:01", BleTimeouts::default())
                .connect()
                .await
                .map(|_| ()),
        ] {
            match result {
                Err(LinkError::Unavailable { reason }) => {
                    assert!(
                        reason.contains("org.freedesktop.DBus.Error"),
                        "reason lacks the D-Bus error name: {reason}"
                    );
                    // The UI string says what it is.
                    let shown = LinkError::Unavailable { reason }.to_string();
                    assert!(shown.starts_with("Bluetooth is unavailable"), "{shown}");
                }
                other => panic!("expected Unavailable, got {other:?}"),
            }
        }
    });
}
