//! Backfill through the btleplug transport against the mock BlueZ (`docs/protocol.md`,
//! section 12): the first connection asks for live frames, a reconnection asks to resume after
//! the last frame the link forwarded, and the module's replay (its ring buffer, played here by
//! the test with the reference `FrameRing`) fills the gap in order before live frames continue:
//! the decoded stream has every frame and no gap.
//!
//! Skips with a message when dbus-daemon or python3-dbusmock is absent
//! (`apt-get install -y dbus python3-dbusmock bluez`).

#[path = "../support/mock_bluez.rs"]
mod mock_bluez;

use mock_bluez::{hex, MockBluez};
use plasys_core::link::ble::{BleTimeouts, BleTransport};
use plasys_core::link::{Link, LinkEvent, ReconnectPolicy};
use plasys_core::protocol::backfill::{ControlRequest, FrameRing};
use plasys_core::protocol::{Decoder, Encoder};
use plasys_core::sim;
use std::time::Duration;

const MODULE: &str = "AA:BB:CC:DD:EE:11";

async fn next_event(link: &mut Link) -> LinkEvent {
    match tokio::time::timeout(Duration::from_secs(10), link.next_event()).await {
        Ok(Some(ev)) => ev,
        Ok(None) => panic!("link ended unexpectedly"),
        Err(_) => panic!("no link event within 10 s"),
    }
}

async fn chunks(link: &mut Link, n: usize) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    while out.len() < n {
        match next_event(link).await {
            LinkEvent::Chunk(c) => out.push(c.bytes),
            other => panic!("expected a chunk, got {other:?}"),
        }
    }
    out
}

#[test]
fn a_reconnection_backfills_the_frames_sent_while_the_link_was_down() {
    let Some(mut mock) = MockBluez::start_plasys() else {
        return;
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime");
    rt.block_on(async move {
        // 40 frames of 10 samples of a simulated walk (4 s at 100 Hz), one notification each.
        let walk = sim::simulate(&sim::WalkSpec::new(
            sim::Scenario::Straight,
            5.0,
            sim::Gait::Normal,
            11,
        ))
        .expect("simulate");
        let info = walk.device_info.clone();
        let mut enc = Encoder::new(info.sample_rate_hz).with_samples_per_frame(10);
        let frames: Vec<Vec<u8>> = walk
            .raw
            .chunks(10)
            .take(40)
            .enumerate()
            .map(|(k, c)| enc.encode(walk.timestamp_us(k * 10), c))
            .collect();
        let mut ring = FrameRing::new(FrameRing::capacity_for(8.0, 100.0, 10));

        mock.cmd("adapter hci0").expect("adapter");
        mock.cmd(&format!(
            "device {MODULE} PLASYS-Foot plasys-backfill {}",
            hex(&info.encode())
        ))
        .expect("module");
        let policy = ReconnectPolicy {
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
        let mut link = Link::start(Box::new(BleTransport::new(MODULE, timeouts)), policy)
            .await
            .expect("connect");
        assert!(matches!(
            next_event(&mut link).await,
            LinkEvent::Connected {
                reconnect: false,
                ..
            }
        ));
        mock.cmd(&format!("wait-notifying {MODULE} 5"))
            .expect("subscribed");
        // The first connection asked for live frames.
        assert_eq!(
            mock.cmd(&format!("writes {MODULE}")).expect("writes"),
            hex(&ControlRequest::Live.encode())
        );

        // Frames 0..=19 arrive.
        let mut received = Vec::new();
        for (k, f) in frames.iter().enumerate().take(20) {
            ring.push(k as u16, f.clone());
        }
        let sent: Vec<String> = frames[..20].iter().map(|f| hex(f)).collect();
        mock.cmd(&format!("notify {MODULE} {}", sent.join(" ")))
            .expect("notify");
        received.extend(chunks(&mut link, 20).await);

        // The link drops and the module refuses for a while; it produces 20..=31 meanwhile.
        mock.cmd(&format!("refuse {MODULE} on")).expect("refuse");
        mock.cmd(&format!("drop {MODULE}")).expect("drop");
        assert!(matches!(
            next_event(&mut link).await,
            LinkEvent::Disconnected { .. }
        ));
        for (k, f) in frames.iter().enumerate().take(32).skip(20) {
            ring.push(k as u16, f.clone());
        }
        mock.cmd(&format!("refuse {MODULE} off")).expect("accept");
        loop {
            match next_event(&mut link).await {
                LinkEvent::Reconnecting { .. } => continue,
                LinkEvent::Connected {
                    reconnect: true, ..
                } => break,
                other => panic!("expected reconnection, got {other:?}"),
            }
        }
        mock.cmd(&format!("wait-notifying {MODULE} 5"))
            .expect("resubscribed");
        // The reconnection asked to resume after frame 19, the last one forwarded.
        let writes = mock.cmd(&format!("writes {MODULE}")).expect("writes");
        let last = writes.split_whitespace().last().expect("a write");
        assert_eq!(last, hex(&ControlRequest::ResumeAfter { seq: 19 }.encode()));
        let req = ControlRequest::decode(&hex_bytes(last)).expect("a request");

        // The module answers from its ring, then goes on live with 32..=39.
        let (replay, lost) = ring.answer(req);
        assert_eq!((replay.len(), lost), (12, 0));
        let mut next: Vec<String> = replay.iter().map(|f| hex(f)).collect();
        next.extend(frames[32..].iter().map(|f| hex(f)));
        mock.cmd(&format!("notify {MODULE} {}", next.join(" ")))
            .expect("notify");
        received.extend(chunks(&mut link, next.len()).await);
        link.stop().await;

        // Decoded: every frame, in order, no gap.
        let mut dec = Decoder::for_device(&info);
        let mut seqs = Vec::new();
        for c in &received {
            dec.push(c);
            while let Some(r) = dec.poll() {
                seqs.push(r.expect("no frame error").seq);
            }
        }
        assert_eq!(seqs, (0..40).collect::<Vec<u16>>());
        assert_eq!(dec.stats().gaps, 0);
        assert_eq!(dec.stats().lost_samples, 0);
    });
}

fn hex_bytes(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}
