//! The data frame: layout constants, CRC, the [`Frame`] value, the encoder.
//!
//! Layout (all multi-byte fields little-endian; normative table in `docs/protocol.md`):
//!
//! | offset     | size   | field                                       |
//! |------------|--------|---------------------------------------------|
//! | 0          | 2      | sync `A5 5A`                                |
//! | 2          | 1      | protocol version (1)                        |
//! | 3          | 1      | flags                                       |
//! | 4          | 2      | sequence number, u16                        |
//! | 6          | 4      | timestamp of sample 0, u32 microseconds     |
//! | 10         | 1      | sample count N, 1..=32                      |
//! | 11         | 16 N   | N samples                                   |
//! | 11 + 16 N  | 2      | CRC-16/IBM-3740 over bytes 0 .. 11 + 16 N   |

use super::types::RawSample;
use super::PROTOCOL_VERSION;

/// The two sync bytes that start every frame, in wire order.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// Bytes before the first sample: sync (2), version (1), flags (1), seq (2), t0 (4), N (1).
pub const HEADER_LEN: usize = 11;
/// Bytes of one sample on the wire: accel i16 x3, gyro i16 x3, heel u16, toe u16.
pub const SAMPLE_LEN: usize = 16;
/// Bytes of the CRC at the end of a frame.
pub const CRC_LEN: usize = 2;
/// Most samples one frame may carry (the decoder rejects larger N before buffering anything).
pub const MAX_SAMPLES_PER_FRAME: usize = 32;
/// Length of the shortest valid frame (N = 1), bytes.
pub const MIN_FRAME_LEN: usize = frame_len(1);
/// Length of the longest valid frame (N = [`MAX_SAMPLES_PER_FRAME`]), bytes.
pub const MAX_FRAME_LEN: usize = frame_len(MAX_SAMPLES_PER_FRAME);

/// Offset of the version byte.
pub(crate) const OFF_VERSION: usize = 2;
/// Offset of the flags byte.
pub(crate) const OFF_FLAGS: usize = 3;
/// Offset of the sequence number.
pub(crate) const OFF_SEQ: usize = 4;
/// Offset of the timestamp.
pub(crate) const OFF_T0: usize = 6;
/// Offset of the sample count.
pub(crate) const OFF_COUNT: usize = 10;

/// Flag bit 0: first frame after the module reset its sequence counter and clock (power-up,
/// reset). The receiver starts a new segment instead of reporting a gap.
pub const FLAG_STREAM_START: u8 = 0x01;
/// Flag bit 1: the module's battery is low (at or below 10 %).
pub const FLAG_BATTERY_LOW: u8 = 0x02;
/// Flag bits defined by protocol version 1; the others are reserved (sent as 0, ignored).
pub const FLAGS_DEFINED: u8 = FLAG_STREAM_START | FLAG_BATTERY_LOW;

/// The frame CRC: CRC-16/IBM-3740 (a.k.a. CRC-16/CCITT-FALSE): width 16, poly 0x1021,
/// init 0xFFFF, refin false, refout false, xorout 0x0000, check 0x29B1.
pub const FRAME_CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// CRC-16/IBM-3740 of `bytes` (the check value of `b"123456789"` is `0x29B1`).
pub fn frame_crc(bytes: &[u8]) -> u16 {
    FRAME_CRC.checksum(bytes)
}

/// Length in bytes of a frame carrying `n` samples.
pub const fn frame_len(n: usize) -> usize {
    HEADER_LEN + n * SAMPLE_LEN + CRC_LEN
}

/// One decoded data frame.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    /// Protocol version byte of the frame (always [`PROTOCOL_VERSION`] once decoded).
    pub version: u8,
    /// Flag bits as sent (see [`FLAG_STREAM_START`], [`FLAG_BATTERY_LOW`]).
    pub flags: u8,
    /// Sequence number, wraps at 65536.
    pub seq: u16,
    /// Device timestamp of sample 0 as sent, microseconds, wraps every 2^32 us (~71.6 min).
    pub t0_us_raw: u32,
    /// Device timestamp of sample 0 unwrapped to 64 bits by the decoder, microseconds;
    /// non-decreasing over a decoder's lifetime.
    pub t0_us: u64,
    /// The samples, raw counts, 1..=[`MAX_SAMPLES_PER_FRAME`] of them.
    pub samples: Vec<RawSample>,
}

impl Frame {
    /// True when the module marked this frame as the first after a reset.
    pub fn is_stream_start(&self) -> bool {
        self.flags & FLAG_STREAM_START != 0
    }

    /// True when the module reports a low battery.
    pub fn is_battery_low(&self) -> bool {
        self.flags & FLAG_BATTERY_LOW != 0
    }

    /// Length of this frame on the wire, bytes.
    pub fn wire_len(&self) -> usize {
        frame_len(self.samples.len())
    }
}

/// Why a frame could not be encoded.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// A frame carries 1..=[`MAX_SAMPLES_PER_FRAME`] samples.
    #[error("a frame carries 1..={max} samples, got {got}")]
    SampleCount {
        /// Samples given.
        got: usize,
        /// Largest allowed.
        max: usize,
    },
}

/// Appends one sample's 16 wire bytes to `out`.
pub(crate) fn put_sample(out: &mut Vec<u8>, s: &RawSample) {
    for v in s.accel {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in s.gyro {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&s.fsr_heel.to_le_bytes());
    out.extend_from_slice(&s.fsr_toe.to_le_bytes());
}

/// Reads one sample from exactly [`SAMPLE_LEN`] bytes.
pub(crate) fn get_sample(b: &[u8; SAMPLE_LEN]) -> RawSample {
    let i = |k: usize| i16::from_le_bytes([b[2 * k], b[2 * k + 1]]);
    let u = |k: usize| u16::from_le_bytes([b[2 * k], b[2 * k + 1]]);
    RawSample {
        accel: [i(0), i(1), i(2)],
        gyro: [i(3), i(4), i(5)],
        fsr_heel: u(6),
        fsr_toe: u(7),
    }
}

/// Appends one complete frame (header, samples, CRC) to `out`.
///
/// `flags` is sent as given (reserved bits included, so tests can build odd frames).
pub fn encode_frame_into(
    out: &mut Vec<u8>,
    seq: u16,
    t0_us_raw: u32,
    flags: u8,
    samples: &[RawSample],
) -> Result<(), EncodeError> {
    let n = samples.len();
    if n == 0 || n > MAX_SAMPLES_PER_FRAME {
        return Err(EncodeError::SampleCount {
            got: n,
            max: MAX_SAMPLES_PER_FRAME,
        });
    }
    let start = out.len();
    out.reserve(frame_len(n));
    out.extend_from_slice(&SYNC);
    out.push(PROTOCOL_VERSION);
    out.push(flags);
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&t0_us_raw.to_le_bytes());
    // n <= MAX_SAMPLES_PER_FRAME = 32 fits in a byte.
    out.push(n as u8);
    for s in samples {
        put_sample(out, s);
    }
    let crc = frame_crc(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(())
}

/// One complete frame with explicit sequence number, raw timestamp and flags (for tests that
/// build duplicate, wrapped or corrupt streams, and for firmware authors checking their output).
pub fn encode_frame(
    seq: u16,
    t0_us_raw: u32,
    flags: u8,
    samples: &[RawSample],
) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::with_capacity(frame_len(samples.len().min(MAX_SAMPLES_PER_FRAME)));
    encode_frame_into(&mut out, seq, t0_us_raw, flags, samples)?;
    Ok(out)
}

/// The module side of the protocol: numbers frames, truncates time, splits long sample runs.
///
/// Used by the simulator and the tests; it behaves as `docs/protocol.md` asks of firmware.
#[derive(Clone, Debug)]
pub struct Encoder {
    sample_period_us: f64,
    samples_per_frame: usize,
    next_seq: u16,
    started: bool,
    flags: u8,
}

impl Encoder {
    /// An encoder for a module sampling at `sample_rate_hz`, starting at sequence 0, with
    /// [`MAX_SAMPLES_PER_FRAME`] samples per frame. Its first frame carries
    /// [`FLAG_STREAM_START`]. A non-positive or non-finite rate is treated as 100 Hz.
    pub fn new(sample_rate_hz: f32) -> Self {
        let rate = if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
            f64::from(sample_rate_hz)
        } else {
            100.0
        };
        Self {
            sample_period_us: 1e6 / rate,
            samples_per_frame: MAX_SAMPLES_PER_FRAME,
            next_seq: 0,
            started: false,
            flags: 0,
        }
    }

    /// Sets how many samples go into one frame (clamped to 1..=[`MAX_SAMPLES_PER_FRAME`]).
    pub fn with_samples_per_frame(mut self, n: usize) -> Self {
        self.samples_per_frame = n.clamp(1, MAX_SAMPLES_PER_FRAME);
        self
    }

    /// Sets the sequence number of the next frame (e.g. to test wrap-around).
    pub fn with_next_seq(mut self, seq: u16) -> Self {
        self.next_seq = seq;
        self
    }

    /// Samples per frame this encoder emits (the last frame of a run may be shorter).
    pub fn samples_per_frame(&self) -> usize {
        self.samples_per_frame
    }

    /// Sequence number the next frame will carry.
    pub fn next_seq(&self) -> u16 {
        self.next_seq
    }

    /// Sets or clears [`FLAG_BATTERY_LOW`] on the following frames.
    pub fn set_battery_low(&mut self, low: bool) {
        if low {
            self.flags |= FLAG_BATTERY_LOW;
        } else {
            self.flags &= !FLAG_BATTERY_LOW;
        }
    }

    /// Skips `frames` sequence numbers, as a module does for frames it produced but could not
    /// send (no connection, full queue): the receiver then sees a gap.
    pub fn skip_frames(&mut self, frames: u16) {
        self.next_seq = self.next_seq.wrapping_add(frames);
    }

    /// Encodes `samples` (sample 0 measured at device time `t0_us`) as one or more consecutive
    /// frames of at most [`Self::samples_per_frame`] samples; frame k starts at
    /// `t0_us + k * samples_per_frame * period`, truncated to 32 bits. Each frame takes the next
    /// sequence number. No samples, no bytes.
    pub fn encode(&mut self, t0_us: u64, samples: &[RawSample]) -> Vec<u8> {
        let mut out = Vec::with_capacity(
            samples.len().div_ceil(self.samples_per_frame) * HEADER_LEN
                + samples.len() * SAMPLE_LEN
                + CRC_LEN,
        );
        self.encode_into(&mut out, t0_us, samples);
        out
    }

    /// Like [`Self::encode`], appending to `out`.
    pub fn encode_into(&mut self, out: &mut Vec<u8>, t0_us: u64, samples: &[RawSample]) {
        for (k, chunk) in samples.chunks(self.samples_per_frame).enumerate() {
            let offset_us = ((k * self.samples_per_frame) as f64 * self.sample_period_us).round();
            let t = t0_us.wrapping_add(offset_us as u64);
            let mut flags = self.flags;
            if !self.started {
                flags |= FLAG_STREAM_START;
                self.started = true;
            }
            // Truncation to 32 bits is the wire format: the device clock wraps.
            let t_raw = (t & 0xFFFF_FFFF) as u32;
            // chunks() yields 1..=samples_per_frame <= MAX items, so this cannot fail.
            if encode_frame_into(out, self.next_seq, t_raw, flags, chunk).is_ok() {
                self.next_seq = self.next_seq.wrapping_add(1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_check_value() {
        assert_eq!(frame_crc(b"123456789"), 0x29B1);
    }

    #[test]
    fn lengths() {
        assert_eq!(MIN_FRAME_LEN, 29);
        assert_eq!(MAX_FRAME_LEN, 525);
    }

    #[test]
    fn sample_bytes_round_trip() {
        let s = RawSample {
            accel: [-1, 2, i16::MIN],
            gyro: [i16::MAX, 0, -300],
            fsr_heel: 1023,
            fsr_toe: u16::MAX,
        };
        let mut v = Vec::new();
        put_sample(&mut v, &s);
        let arr: [u8; SAMPLE_LEN] = v.as_slice().try_into().expect("16 bytes");
        assert_eq!(get_sample(&arr), s);
    }

    #[test]
    fn encode_rejects_bad_counts() {
        assert!(encode_frame(0, 0, 0, &[]).is_err());
        let many = vec![RawSample::default(); MAX_SAMPLES_PER_FRAME + 1];
        assert_eq!(
            encode_frame(0, 0, 0, &many),
            Err(EncodeError::SampleCount { got: 33, max: 32 })
        );
    }

    #[test]
    fn encoder_splits_and_numbers() {
        let mut e = Encoder::new(100.0).with_samples_per_frame(10);
        let bytes = e.encode(5_000, &vec![RawSample::default(); 25]);
        assert_eq!(bytes.len(), 2 * frame_len(10) + frame_len(5));
        assert_eq!(e.next_seq(), 3);
        // second frame starts 10 samples (100 ms) later
        let f2 = &bytes[frame_len(10)..];
        assert_eq!(u32::from_le_bytes([f2[6], f2[7], f2[8], f2[9]]), 105_000);
        assert_eq!(bytes[OFF_FLAGS], FLAG_STREAM_START);
        assert_eq!(f2[OFF_FLAGS], 0);
    }
}
