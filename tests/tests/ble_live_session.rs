//! A whole live trip over the btleplug transport against the mock BlueZ (python3-dbusmock):
//! the facade's session connects to the module, the simulator's 10 m walk arrives as
//! notifications of the data characteristic, the module drops out mid-walk and comes back,
//! and the trip is stored finished with its gap. Skips with a message when dbus-daemon or
//! python3-dbusmock is absent (`apt-get install -y dbus python3-dbusmock bluez`).

#[path = "../support/mock_bluez.rs"]
mod mock_bluez;

use mock_bluez::{hex, MockBluez};
use plasys_core::link::ble::{BleTimeouts, BleTransport};
use plasys_core::link::ReconnectPolicy;
use plasys_core::protocol::{notify_chunks_per_frame, DEFAULT_MTU_PAYLOAD};
use plasys_mobile::simulated::SimulatedTripOptions;
use plasys_mobile::{LiveSession, NoListener, SessionConfig};
use plasys_storage::{Database, TripState};
use std::sync::Arc;
use std::time::Duration;

const MODULE: &str = "AA:BB:CC:DD:EE:10";
const OTHER: &str = "AA:BB:CC:DD:EE:11";

#[test]
fn live_trip_over_btleplug_and_mock_bluez() {
    let Some(mut mock) = MockBluez::start_plasys() else {
        return;
    };
    let (_, walk) =
        plasys_mobile::simulated::simulated_module(&SimulatedTripOptions::new(10.0, 11))
            .expect("simulate");
    let frames = walk.frames(4);
    // Frame k is sent when its last sample is measured: 4 samples, 10 ms each.
    let per_frame: Vec<Vec<Vec<u8>>> = frames
        .iter()
        .map(|f| notify_chunks_per_frame([f], DEFAULT_MTU_PAYLOAD))
        .collect();
    mock.cmd("adapter hci0").expect("adapter");
    mock.cmd(&format!(
        "device {MODULE} PLASYS-Foot plasys {}",
        hex(&walk.device_info.encode())
    ))
    .expect("device");

    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let result = rt.block_on(async {
        let mut config = SessionConfig::new(&db_path);
        config.reconnect = ReconnectPolicy {
            initial_delay_s: 0.05,
            factor: 2.0,
            max_delay_s: 0.2,
            give_up_after_s: None,
        };
        let timeouts = BleTimeouts {
            find_s: 1.0,
            connect_s: 5.0,
            discover_s: 5.0,
            gatt_s: 5.0,
        };
        let session = LiveSession::start(
            Box::new(BleTransport::new(MODULE, timeouts.clone())),
            config,
            Arc::new(NoListener),
        )
        .await
        .expect("session");
        assert_eq!(session.module().id, MODULE);
        assert_eq!(session.device_info(), &walk.device_info);
        mock.cmd(&format!("wait-notifying {MODULE} 5"))
            .expect("subscribed");

        // 7.0 s into the walk the module drops out for 1.0 s (what it sends then is lost).
        let drop_at = 700 / 4; // frame index at 7.0 s
        let back_at = 800 / 4;
        let mut sent = 0usize;
        let send = |mock: &mut MockBluez, range: std::ops::Range<usize>| {
            let mut n = 0;
            for batch in per_frame[range].chunks(25) {
                let args: Vec<String> = batch.iter().flatten().map(|c| hex(c)).collect();
                n += args.len();
                mock.cmd(&format!("notify {MODULE} {}", args.join(" ")))
                    .expect("notify");
            }
            n
        };
        sent += send(&mut mock, 0..drop_at);
        mock.cmd(&format!("drop {MODULE}")).expect("drop");
        // Wait for the session to notice and reconnect.
        mock.cmd(&format!("wait-notifying {MODULE} 10"))
            .expect("resubscribed");
        sent += send(&mut mock, back_at..per_frame.len());
        // Let the last notifications through the pipeline.
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while session.notifications_received() < sent as u64 {
            assert!(
                std::time::Instant::now() < deadline,
                "{} of {sent} notifications arrived",
                session.notifications_received()
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let result = session.stop().await.expect("stop");

        // Another PLASYS module comes into range, closer than ours: without an explicit
        // choice the app still connects to the paired one only.
        let mut other = walk.device_info.clone();
        other.device_id = [0xee; 8];
        mock.cmd(&format!(
            "device {OTHER} PLASYS-Other plasys {}",
            hex(&other.encode())
        ))
        .expect("other module");
        mock.cmd(&format!("rssi {OTHER} -30")).expect("closer");
        let found = plasys_mobile::scan_modules(0.3).await.expect("scan");
        assert_eq!(
            found.first().map(|m| m.id.as_str()),
            Some(OTHER),
            "{found:?}"
        );
        let t = plasys_mobile::paired_transport(&db_path, 0.3, timeouts.clone())
            .await
            .expect("paired module found");
        assert_eq!(t.device_id(), MODULE);
        // With a fresh database nothing is paired: no silent pick of whatever is near.
        let fresh = dir.path().join("fresh.db");
        assert_eq!(
            plasys_mobile::paired_transport(&fresh, 0.3, timeouts)
                .await
                .map(|t| t.device_id().to_owned()),
            Err(plasys_mobile::PlasysError::NotPaired)
        );
        result
    });

    assert_eq!(result.link.disconnects, 1, "{:?}", result.link);
    assert_eq!(result.link.reconnects, 1, "{:?}", result.link);
    assert_eq!(result.link.corrupt_frames, 0, "{:?}", result.link);
    // One second of frames lost: 100 samples at 100 Hz.
    assert_eq!(result.link.lost_samples, 100, "{:?}", result.link);
    let s = &result.summary;
    assert!(s.gap_s >= 0.9 && s.gap_s < 1.5, "gap_s {:.2}", s.gap_s);
    assert!(
        s.distance_m > 10.0 - 1.3 * s.gap_s - 2.0 && s.distance_m < 10.5,
        "distance {:.2} m",
        s.distance_m
    );
    let db = Database::open(&db_path).expect("open");
    assert_eq!(
        db.trip_row(result.trip_id).expect("row").state,
        TripState::Finished
    );
    let paired = plasys_mobile::paired_modules(&db_path).expect("paired");
    assert_eq!(paired.len(), 1);
    assert_eq!(paired[0].device_id, walk.device_info.device_id_hex());
}
