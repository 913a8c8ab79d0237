//! Backfill after a disconnect (normative: `docs/protocol.md`, section 12).
//!
//! The module keeps its most recent frames in a ring buffer ([`FrameRing`]). After every
//! connection the receiver writes one [`ControlRequest`] to the control characteristic:
//! [`ControlRequest::Live`] on the first connection of a trip, [`ControlRequest::ResumeAfter`]
//! with the sequence number of the last frame it accepted on a reconnection. The module then
//! sends, in order, every frame it still holds after that one, and continues with live frames
//! from there: the receiver's decoder sees one contiguous stream (no gap) when the disconnect
//! was shorter than the buffer, and a gap of exactly the frames the buffer could not hold
//! otherwise.
//!
//! Sans-IO: [`FrameRing`] is the module side (firmware reference), [`plan_resume`] the rule
//! that decides where sending restarts, [`ControlRequest`] the 3-byte message.

use std::collections::VecDeque;

/// Opcode of [`ControlRequest::Live`].
pub const OP_LIVE: u8 = 0x00;
/// Opcode of [`ControlRequest::ResumeAfter`].
pub const OP_RESUME_AFTER: u8 = 0x01;
/// Length of a control request on the wire, bytes (opcode and a u16, also for `Live`).
pub const CONTROL_REQUEST_LEN: usize = 3;
/// How long a module waits after notifications are enabled for a control request before it
/// streams live anyway (receivers that do not backfill), ms.
pub const CONTROL_WAIT_MS: u32 = 500;
/// Seconds of frames a module MUST hold at least.
pub const MIN_BUFFER_S: f64 = 5.0;
/// Seconds of frames the reference (simulated) module holds.
pub const REFERENCE_BUFFER_S: f64 = 8.0;

/// What the receiver asks of the module after a connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlRequest {
    /// Stream live frames from now on (the first connection of a trip). Wire: `00 00 00`.
    Live,
    /// Send every held frame after `seq`, in order, then continue live. Wire: `01` and `seq`
    /// as u16 little-endian.
    ResumeAfter {
        /// Sequence number of the last frame the receiver accepted.
        seq: u16,
    },
}

/// A control characteristic value that is not a request.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ControlError {
    /// Not [`CONTROL_REQUEST_LEN`] bytes.
    #[error("control request is {got} bytes, expected {CONTROL_REQUEST_LEN}")]
    Length {
        /// Bytes received.
        got: usize,
    },
    /// An opcode this version does not define.
    #[error("unknown control opcode {got:#04x}")]
    UnknownOpcode {
        /// Opcode received.
        got: u8,
    },
}

impl ControlRequest {
    /// The request's bytes.
    pub fn encode(self) -> [u8; CONTROL_REQUEST_LEN] {
        match self {
            ControlRequest::Live => [OP_LIVE, 0, 0],
            ControlRequest::ResumeAfter { seq } => {
                let s = seq.to_le_bytes();
                [OP_RESUME_AFTER, s[0], s[1]]
            }
        }
    }

    /// Parses a written value (module side).
    ///
    /// # Errors
    /// A wrong length or an unknown opcode (the module then streams live, section 12).
    pub fn decode(bytes: &[u8]) -> Result<Self, ControlError> {
        let [op, lo, hi] = *bytes else {
            return Err(ControlError::Length { got: bytes.len() });
        };
        match op {
            OP_LIVE => Ok(ControlRequest::Live),
            OP_RESUME_AFTER => Ok(ControlRequest::ResumeAfter {
                seq: u16::from_le_bytes([lo, hi]),
            }),
            got => Err(ControlError::UnknownOpcode { got }),
        }
    }
}

/// Where the module restarts sending after a request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResumePlan {
    /// Held frames to send again before live ones, oldest first (the newest `replay` frames
    /// of the buffer).
    pub replay: usize,
    /// Frames after the requested one that the buffer no longer holds (the receiver reports
    /// them as a sequence gap).
    pub lost: u32,
}

/// The resume rule (section 12.3): with `held` frames in the buffer, the newest of them with
/// sequence number `newest_seq`, a request to resume after `after_seq` replays the
/// `d = (newest_seq - after_seq) mod 65536` newest frames if `1 <= d <= held`; replays all
/// `held` and loses `d - held` if `held < d < 32768`; replays nothing otherwise (the receiver
/// is up to date, `d = 0`, or asks for a sequence number the module has not produced, e.g.
/// after a module reset).
pub fn plan_resume(newest_seq: Option<u16>, held: usize, after_seq: u16) -> ResumePlan {
    let Some(newest) = newest_seq else {
        return ResumePlan { replay: 0, lost: 0 };
    };
    let d = u32::from(newest.wrapping_sub(after_seq));
    if d == 0 || d >= 32_768 {
        return ResumePlan { replay: 0, lost: 0 };
    }
    let held = u32::try_from(held).unwrap_or(u32::MAX);
    if d <= held {
        ResumePlan {
            replay: d as usize,
            lost: 0,
        }
    } else {
        ResumePlan {
            replay: held as usize,
            lost: d - held,
        }
    }
}

/// The module's ring buffer of its most recent encoded frames (reference for firmware).
/// Capacity in bytes, as a module's RAM is: the oldest frames are dropped to make room.
#[derive(Clone, Debug)]
pub struct FrameRing {
    capacity_bytes: usize,
    used_bytes: usize,
    frames: VecDeque<(u16, Vec<u8>)>,
}

impl FrameRing {
    /// A ring of at most `capacity_bytes` of frames.
    pub fn new(capacity_bytes: usize) -> Self {
        Self {
            capacity_bytes,
            used_bytes: 0,
            frames: VecDeque::new(),
        }
    }

    /// The bytes needed to hold `seconds` of frames of `samples_per_frame` samples at
    /// `rate_hz`.
    pub fn capacity_for(seconds: f64, rate_hz: f64, samples_per_frame: usize) -> usize {
        let n = samples_per_frame.clamp(1, super::MAX_SAMPLES_PER_FRAME);
        let frames = (seconds * rate_hz / n as f64).ceil().max(1.0);
        frames as usize * super::frame_len(n)
    }

    /// Adds a frame the module produced (sent or not).
    pub fn push(&mut self, seq: u16, frame: Vec<u8>) {
        self.used_bytes += frame.len();
        self.frames.push_back((seq, frame));
        while self.used_bytes > self.capacity_bytes {
            match self.frames.pop_front() {
                Some((_, f)) => self.used_bytes -= f.len(),
                None => break,
            }
        }
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when no frame is held.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// What to send for `req`: the frames to replay, oldest first, and the frames lost.
    pub fn answer(&self, req: ControlRequest) -> (Vec<&[u8]>, u32) {
        match req {
            ControlRequest::Live => (Vec::new(), 0),
            ControlRequest::ResumeAfter { seq } => {
                let newest = self.frames.back().map(|(s, _)| *s);
                let plan = plan_resume(newest, self.frames.len(), seq);
                let skip = self.frames.len() - plan.replay;
                (
                    self.frames
                        .iter()
                        .skip(skip)
                        .map(|(_, f)| f.as_slice())
                        .collect(),
                    plan.lost,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Decoder, Encoder, RawSample};

    #[test]
    fn requests_on_the_wire() {
        assert_eq!(ControlRequest::Live.encode(), [0, 0, 0]);
        assert_eq!(
            ControlRequest::ResumeAfter { seq: 0x1234 }.encode(),
            [0x01, 0x34, 0x12]
        );
        for r in [
            ControlRequest::Live,
            ControlRequest::ResumeAfter { seq: 65_535 },
        ] {
            assert_eq!(ControlRequest::decode(&r.encode()), Ok(r));
        }
        assert_eq!(
            ControlRequest::decode(&[1, 2]),
            Err(ControlError::Length { got: 2 })
        );
        assert_eq!(
            ControlRequest::decode(&[9, 0, 0]),
            Err(ControlError::UnknownOpcode { got: 9 })
        );
    }

    #[test]
    fn the_resume_rule() {
        let p = |newest, held, after| plan_resume(Some(newest), held, after);
        assert_eq!(p(100, 80, 100), ResumePlan { replay: 0, lost: 0 });
        assert_eq!(
            p(100, 80, 90),
            ResumePlan {
                replay: 10,
                lost: 0
            }
        );
        assert_eq!(
            p(100, 80, 20),
            ResumePlan {
                replay: 80,
                lost: 0
            }
        );
        assert_eq!(
            p(100, 80, 10),
            ResumePlan {
                replay: 80,
                lost: 10
            }
        );
        // Across the wrap.
        assert_eq!(
            p(5, 80, 65_530),
            ResumePlan {
                replay: 11,
                lost: 0
            }
        );
        // Ahead of the module (it was reset): live.
        assert_eq!(p(5, 80, 300), ResumePlan { replay: 0, lost: 0 });
        assert_eq!(plan_resume(None, 0, 7), ResumePlan { replay: 0, lost: 0 });
    }

    /// A decoder that saw frames 0..=39, then a disconnect during which 40..=59 were produced,
    /// gets 40..=59 from the ring and then 60.. live: no gap, every sample.
    #[test]
    fn a_replay_fills_the_gap_before_live_frames() {
        let mut enc = Encoder::new(100.0).with_samples_per_frame(10);
        let frames: Vec<Vec<u8>> = (0..70)
            .map(|k| enc.encode(k * 100_000, &[RawSample::default(); 10]))
            .collect();
        let mut ring = FrameRing::new(FrameRing::capacity_for(8.0, 100.0, 10));
        let mut dec = Decoder::with_sample_rate(100.0);
        let mut seen = Vec::new();
        let mut drain = |dec: &mut Decoder, seen: &mut Vec<u16>| {
            while let Some(r) = dec.poll() {
                seen.push(r.expect("no error").seq);
            }
        };
        for (k, f) in frames.iter().enumerate().take(60) {
            ring.push(k as u16, f.clone());
            if k < 40 {
                dec.push(f);
                drain(&mut dec, &mut seen);
            }
        }
        let (replay, lost) = ring.answer(ControlRequest::ResumeAfter { seq: 39 });
        assert_eq!((replay.len(), lost), (20, 0));
        for f in replay {
            dec.push(f);
        }
        for f in &frames[60..] {
            dec.push(f);
        }
        drain(&mut dec, &mut seen);
        assert_eq!(seen, (0..70).collect::<Vec<u16>>());
        assert_eq!(dec.stats().gaps, 0);
        // 8 s at 100 Hz in frames of 10: 80 frames of 173 bytes.
        assert_eq!(FrameRing::capacity_for(8.0, 100.0, 10), 80 * 173);
    }

    #[test]
    fn a_ring_too_small_loses_only_what_it_could_not_hold() {
        let mut enc = Encoder::new(100.0).with_samples_per_frame(10);
        let mut ring = FrameRing::new(5 * 173);
        for k in 0..30u16 {
            ring.push(
                k,
                enc.encode(u64::from(k) * 100_000, &[RawSample::default(); 10]),
            );
        }
        assert_eq!(ring.len(), 5);
        let (replay, lost) = ring.answer(ControlRequest::ResumeAfter { seq: 9 });
        assert_eq!((replay.len(), lost), (5, 15));
    }
}
