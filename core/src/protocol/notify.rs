//! Splitting the frame stream into BLE notification payloads (for the simulated transport).
//!
//! A notification payload holds at most ATT_MTU - 3 bytes (20 with the default MTU of 23,
//! 244 with an MTU of 247). The stream of frames is cut into payloads without regard to frame
//! boundaries: a frame may span several notifications and one notification may hold the end
//! of one frame and the start of the next (`docs/protocol.md`, "Notifications").

/// Notification payload size with the default ATT MTU of 23, bytes.
pub const DEFAULT_MTU_PAYLOAD: usize = 20;

/// Cuts a stream of concatenated frames into notification payloads of `mtu_payload` bytes
/// (the last one shorter). Several frames share a notification when they fit; this is the
/// densest packing a module may use. `mtu_payload` 0 is treated as 1.
pub fn notify_chunks(stream: &[u8], mtu_payload: usize) -> Vec<Vec<u8>> {
    stream
        .chunks(mtu_payload.max(1))
        .map(<[u8]>::to_vec)
        .collect()
}

/// Cuts each frame separately into notification payloads of at most `mtu_payload` bytes, so
/// that every frame starts a new notification (what a module does when it sends each frame
/// as soon as it is complete). `mtu_payload` 0 is treated as 1.
pub fn notify_chunks_per_frame<I, F>(frames: I, mtu_payload: usize) -> Vec<Vec<u8>>
where
    I: IntoIterator<Item = F>,
    F: AsRef<[u8]>,
{
    let m = mtu_payload.max(1);
    let mut out = Vec::new();
    for f in frames {
        out.extend(f.as_ref().chunks(m).map(<[u8]>::to_vec));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing() {
        let stream: Vec<u8> = (0..50).collect();
        let c = notify_chunks(&stream, 20);
        assert_eq!(c.iter().map(Vec::len).collect::<Vec<_>>(), vec![20, 20, 10]);
        assert_eq!(c.concat(), stream);
        let p = notify_chunks_per_frame([&stream[..29], &stream[29..]], 20);
        assert_eq!(
            p.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![20, 9, 20, 1]
        );
        assert_eq!(notify_chunks(&[1, 2], 0).len(), 2);
    }
}
