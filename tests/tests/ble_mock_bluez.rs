//! The btleplug transport on Linux against a simulated BlueZ (python3-dbusmock's bluez5
//! template on a private dbus-daemon this test starts itself): scan, connect, read device
//! info, receive frames, handle a disconnect, reconnect, Bluetooth switched off.
//!
//! Skips with a message when dbus-daemon or python3-dbusmock is absent
//! (`apt-get install -y dbus python3-dbusmock bluez`).

#[path = "../support/mock_bluez.rs"]
mod mock_bluez;

use mock_bluez::{hex, MockBluez};
use plasys_core::link::ble::{self, BleTimeouts, BleTransport};
use plasys_core::link::{Link, LinkError, LinkEvent, NotPlasysReason, ReconnectPolicy, Transport};
use plasys_core::protocol::{
    notify_chunks_per_frame, Decoder, DeviceInfo, Encoder, FrameError, DEFAULT_MTU_PAYLOAD,
};
use plasys_core::sim;
use std::time::Duration;

const MODULE: &str = "AA:BB:CC:DD:EE:01";
const HEADPHONES: &str = "AA:BB:CC:DD:EE:02";
const OLD_MODULE: &str = "AA:BB:CC:DD:EE:03";

fn timeouts() -> BleTimeouts {
    BleTimeouts {
        find_s: 1.0,
        connect_s: 5.0,
        discover_s: 5.0,
        gatt_s: 5.0,
    }
}

async fn next_event(link: &mut Link) -> LinkEvent {
    match tokio::time::timeout(Duration::from_secs(10), link.next_event()).await {
        Ok(Some(ev)) => ev,
        Ok(None) => panic!("link ended unexpectedly"),
        Err(_) => panic!("no link event within 10 s"),
    }
}

/// Chunks until `n` arrived (other events are returned too, in order).
async fn collect_chunks(link: &mut Link, n: usize) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    while out.len() < n {
        match next_event(link).await {
            LinkEvent::Chunk(c) => out.push(c.bytes),
            other => panic!("expected a chunk, got {other:?}"),
        }
    }
    out
}

/// The simulator's first seconds of a walk as the module sends them: 4-sample frames cut
/// into 20-byte notifications (the default ATT MTU), plus the frames.
fn simulated_notifications() -> (DeviceInfo, Vec<Vec<u8>>, usize) {
    let walk = sim::simulate(&sim::WalkSpec::new(
        sim::Scenario::Straight,
        3.0,
        sim::Gait::Normal,
        7,
    ))
    .expect("simulate");
    let mut enc = Encoder::new(walk.device_info.sample_rate_hz).with_samples_per_frame(4);
    let frames: Vec<Vec<u8>> = walk
        .raw
        .chunks(4)
        .take(30)
        .enumerate()
        .map(|(k, c)| enc.encode(walk.timestamp_us(k * 4), c))
        .collect();
    let chunks = notify_chunks_per_frame(&frames, DEFAULT_MTU_PAYLOAD);
    (walk.device_info, chunks, frames.len())
}

#[test]
fn btleplug_transport_against_mock_bluez() {
    let Some(mut mock) = MockBluez::start_plasys() else {
        return;
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime");
    rt.block_on(async move {
        // BlueZ is there but has no adapter.
        assert_eq!(
            ble::scan(Duration::from_millis(100)).await,
            Err(LinkError::NoAdapter)
        );

        mock.cmd("adapter hci0").expect("adapter");
        let (info, chunks, n_frames) = simulated_notifications();
        let mut old = DeviceInfo::thesis_module([9; 8]);
        old.protocol_version = 99;
        mock.cmd(&format!(
            "device {MODULE} PLASYS-Foot plasys {}",
            hex(&info.encode())
        ))
        .expect("module");
        mock.cmd(&format!("device {HEADPHONES} Headphones other"))
            .expect("headphones");
        mock.cmd(&format!(
            "device {OLD_MODULE} PLASYS-Old plasys {}",
            hex(&old.encode())
        ))
        .expect("old module");

        // Scan lists the modules with our service (name, RSSI), not the headphones.
        let found = ble::scan(Duration::from_millis(300)).await.expect("scan");
        let ids_found: Vec<&str> = found.iter().map(|f| f.id.as_str()).collect();
        assert_eq!(ids_found.len(), 2, "{found:?}");
        assert!(
            ids_found.contains(&MODULE) && ids_found.contains(&OLD_MODULE),
            "{found:?}"
        );
        let m = found.iter().find(|f| f.id == MODULE).expect("module found");
        assert_eq!(m.name.as_deref(), Some("PLASYS-Foot"));
        assert_eq!(m.rssi_dbm, Some(-55));

        // A device without our service is refused, and left disconnected.
        let err = BleTransport::new(HEADPHONES, timeouts())
            .connect()
            .await
            .expect_err("not ours");
        assert!(
            matches!(
                &err,
                LinkError::NotAPlasysModule {
                    reason: NotPlasysReason::MissingService { .. },
                    ..
                }
            ),
            "{err:?}"
        );
        assert_eq!(
            mock.cmd(&format!("connected {HEADPHONES}")).expect("q"),
            "false"
        );
        // A module with an unsupported protocol version is refused.
        let err = BleTransport::new(OLD_MODULE, timeouts())
            .connect()
            .await
            .expect_err("old");
        assert!(
            matches!(
                &err,
                LinkError::NotAPlasysModule {
                    reason: NotPlasysReason::UnsupportedProtocol { got: 99, .. },
                    ..
                }
            ),
            "{err:?}"
        );
        // An id nobody has.
        let err = BleTransport::new("AA:BB:CC:DD:EE:99", timeouts())
            .connect()
            .await
            .expect_err("absent");
        assert_eq!(
            err,
            LinkError::DeviceNotFound {
                id: "AA:BB:CC:DD:EE:99".into()
            }
        );

        // Connect (case-insensitive id), read device info, subscribe.
        let policy = ReconnectPolicy {
            initial_delay_s: 0.05,
            factor: 2.0,
            max_delay_s: 0.2,
            give_up_after_s: None,
        };
        let transport = BleTransport::new(MODULE.to_lowercase(), timeouts());
        let mut link = Link::start(Box::new(transport), policy)
            .await
            .expect("connect");
        assert_eq!(link.device_info(), &info);
        assert_eq!(link.module().id, MODULE);
        match next_event(&mut link).await {
            LinkEvent::Connected {
                device_info,
                reconnect: false,
                ..
            } => assert_eq!(device_info, info),
            other => panic!("expected Connected, got {other:?}"),
        }
        mock.cmd(&format!("wait-notifying {MODULE} 5"))
            .expect("subscribed");

        // The simulator's frames arrive complete and in order.
        let (first, rest) = chunks.split_at(chunks.len() / 2);
        // What the module sends while the link is down never arrives.
        let (lost, second) = rest.split_at(rest.len() / 3);
        let first = first.to_vec();
        let args: Vec<String> = first.iter().map(|c| hex(c)).collect();
        mock.cmd(&format!("notify {MODULE} {}", args.join(" ")))
            .expect("notify");
        assert_eq!(collect_chunks(&mut link, first.len()).await, first);

        // The module goes away and refuses to come back for a while: the link reports the
        // drop and keeps retrying with the platform's error.
        mock.cmd(&format!("refuse {MODULE} on")).expect("refuse");
        mock.cmd(&format!("drop {MODULE}")).expect("drop");
        match next_event(&mut link).await {
            LinkEvent::Disconnected { .. } => {}
            other => panic!("expected Disconnected, got {other:?}"),
        }
        let mut saw_failed_attempt = false;
        for _ in 0..20 {
            if let LinkEvent::Reconnecting {
                attempt,
                last_error: Some(e),
                ..
            } = next_event(&mut link).await
            {
                assert!(attempt >= 2);
                assert!(matches!(e, LinkError::Failed { .. }), "{e:?}");
                saw_failed_attempt = true;
                break;
            }
        }
        assert!(
            saw_failed_attempt,
            "no failed reconnection attempt reported"
        );
        mock.cmd(&format!("refuse {MODULE} off")).expect("accept");
        loop {
            match next_event(&mut link).await {
                LinkEvent::Reconnecting { .. } => continue,
                LinkEvent::Connected {
                    reconnect: true,
                    device_info,
                    ..
                } => {
                    assert_eq!(device_info, info);
                    break;
                }
                other => panic!("expected reconnection, got {other:?}"),
            }
        }
        mock.cmd(&format!("wait-notifying {MODULE} 5"))
            .expect("resubscribed");
        let second = second.to_vec();
        let args: Vec<String> = second.iter().map(|c| hex(c)).collect();
        mock.cmd(&format!("notify {MODULE} {}", args.join(" ")))
            .expect("notify");
        let got_second = collect_chunks(&mut link, second.len()).await;
        assert_eq!(got_second, second);

        // Decoded, the received stream is the module's frames with one gap where the link was
        // down, and nothing corrupt.
        let mut dec = Decoder::for_device(&info);
        let mut frames = 0usize;
        let mut gaps = Vec::new();
        for c in first.iter().chain(&got_second) {
            dec.push(c);
            while let Some(r) = dec.poll() {
                match r {
                    Ok(_) => frames += 1,
                    Err(FrameError::SequenceGap { lost_frames, .. }) => gaps.push(lost_frames),
                    Err(e) => panic!("unexpected frame error {e}"),
                }
            }
        }
        let lost_frames = n_frames - frames;
        assert!(lost_frames >= 1 && !lost.is_empty(), "lost {lost_frames}");
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        assert_eq!(usize::from(gaps[0]), lost_frames, "{gaps:?}");

        // Bluetooth switched off mid-trip: the link reports it, retries with the typed error,
        // and comes back when Bluetooth is on again.
        mock.cmd("power hci0 off").expect("power off");
        match next_event(&mut link).await {
            LinkEvent::Disconnected { reason, .. } => {
                assert!(reason.contains("switched off"), "{reason}")
            }
            other => panic!("expected Disconnected, got {other:?}"),
        }
        let mut saw_off = false;
        for _ in 0..20 {
            if let LinkEvent::Reconnecting {
                last_error: Some(e),
                ..
            } = next_event(&mut link).await
            {
                assert_eq!(e, LinkError::BluetoothOff);
                saw_off = true;
                break;
            }
        }
        assert!(saw_off, "no attempt reported Bluetooth off");
        mock.cmd("power hci0 on").expect("power on");
        loop {
            match next_event(&mut link).await {
                LinkEvent::Reconnecting { .. } => continue,
                LinkEvent::Connected {
                    reconnect: true, ..
                } => break,
                other => panic!("expected reconnection, got {other:?}"),
            }
        }

        // Stop disconnects the module.
        link.stop().await;
        assert_eq!(
            mock.cmd(&format!("connected {MODULE}")).expect("q"),
            "false"
        );

        // Bluetooth switched off: a typed error, not a generic failure.
        mock.cmd("power hci0 off").expect("power off");
        assert_eq!(
            ble::scan(Duration::from_millis(100)).await,
            Err(LinkError::BluetoothOff)
        );
        assert_eq!(
            BleTransport::new(MODULE, timeouts())
                .connect()
                .await
                .map(|_| ()),
            Err(LinkError::BluetoothOff)
        );
    });
}
