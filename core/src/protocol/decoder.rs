//! The push decoder: bytes in (any chunking), frames and typed errors out.
//!
//! Sans-IO: [`Decoder::push`] hands it bytes as they arrive, [`Decoder::poll`] returns what
//! they contain. It resynchronises on the sync bytes after garbage, checks the CRC, tracks the
//! sequence number (gaps, duplicates, restarts) and unwraps the 32-bit device clock.
//! The receiver rules it implements are normative in `docs/protocol.md` ("Receiver rules").

use super::frame::{
    frame_crc, frame_len, get_sample, Frame, FLAG_STREAM_START, HEADER_LEN, MAX_SAMPLES_PER_FRAME,
    OFF_COUNT, OFF_FLAGS, OFF_SEQ, OFF_T0, OFF_VERSION, SAMPLE_LEN, SYNC,
};
use super::types::{DeviceInfo, RawSample};
use super::PROTOCOL_VERSION;

/// Something the decoder found in the stream that is not a good, in-order frame.
///
/// `offset` is always the stream byte offset (bytes pushed before it since
/// [`Decoder::new`]) of the first byte of the frame concerned (its sync byte).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The CRC in the frame does not match the CRC of its bytes; the frame is dropped and the
    /// decoder rescans from the byte after this sync.
    #[error(
        "frame CRC mismatch at byte {offset}: computed {expected:#06x}, frame says {got:#06x}"
    )]
    CrcMismatch {
        /// CRC-16/IBM-3740 computed over the received header and samples.
        expected: u16,
        /// CRC carried in the frame's last two bytes.
        got: u16,
        /// Stream byte offset of the frame's first sync byte.
        offset: u64,
    },
    /// A sync word followed by a version byte this decoder does not speak.
    #[error(
        "frame at byte {offset} has protocol version {got}, this receiver supports {supported}"
    )]
    UnsupportedVersion {
        /// Version byte found.
        got: u8,
        /// The version this decoder supports ([`PROTOCOL_VERSION`]).
        supported: u8,
        /// Stream byte offset of the sync byte.
        offset: u64,
    },
    /// A sync word followed by a sample count outside 1..=[`MAX_SAMPLES_PER_FRAME`].
    #[error("frame at byte {offset} claims {got} samples, allowed 1..={max}")]
    SampleCountOutOfRange {
        /// Sample count byte found.
        got: u8,
        /// Largest allowed.
        max: usize,
        /// Stream byte offset of the sync byte.
        offset: u64,
    },
    /// Frames were lost between the previous good frame and the next one, which the following
    /// [`Decoder::poll`] returns.
    #[error(
        "sequence gap before byte {offset}: expected seq {expected_seq}, got {got_seq}, \
         about {lost_samples} samples lost"
    )]
    SequenceGap {
        /// Sequence number that should have come next.
        expected_seq: u16,
        /// Sequence number that came.
        got_seq: u16,
        /// Frames missing (sequence difference).
        lost_frames: u16,
        /// Estimated samples missing: from the timestamps and the sample period when the
        /// period is known, otherwise lost frames times the previous frame's sample count.
        lost_samples: u64,
        /// Stream byte offset of the frame after the gap.
        offset: u64,
    },
    /// The module restarted (frame flagged [`FLAG_STREAM_START`], or sequence number or clock
    /// going backwards): the time lost is unknown. The following [`Decoder::poll`] returns the
    /// frame, its `t0_us` continuing right after the previous frame's last sample.
    #[error("stream restart at byte {offset}: last seq {last_seq}, got {got_seq}")]
    StreamRestart {
        /// Sequence number of the last frame before the restart.
        last_seq: u16,
        /// Sequence number of the first frame after it.
        got_seq: u16,
        /// True when the module flagged the restart, false when the decoder inferred it.
        flagged: bool,
        /// Stream byte offset of the first frame after the restart.
        offset: u64,
    },
}

impl FrameError {
    /// Stream byte offset the error refers to.
    pub fn offset(&self) -> u64 {
        match self {
            Self::CrcMismatch { offset, .. }
            | Self::UnsupportedVersion { offset, .. }
            | Self::SampleCountOutOfRange { offset, .. }
            | Self::SequenceGap { offset, .. }
            | Self::StreamRestart { offset, .. } => *offset,
        }
    }

    /// True for errors about corrupt bytes (CRC, version, count), false for sequence events.
    pub fn is_corruption(&self) -> bool {
        matches!(
            self,
            Self::CrcMismatch { .. }
                | Self::UnsupportedVersion { .. }
                | Self::SampleCountOutOfRange { .. }
        )
    }
}

/// Counters of everything a [`Decoder`] has seen.
///
/// Invariant: `bytes_in == bytes_framed + bytes_skipped + Decoder::buffered_len()`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DecoderStats {
    /// Good frames returned (duplicates not included).
    pub frames: u64,
    /// Samples in those frames.
    pub samples: u64,
    /// Bytes pushed.
    pub bytes_in: u64,
    /// Bytes that were part of a frame with a good CRC (returned or dropped as duplicates).
    pub bytes_framed: u64,
    /// Bytes discarded while resynchronising (garbage, corrupt frames).
    pub bytes_skipped: u64,
    /// Frames rejected for a CRC mismatch.
    pub crc_errors: u64,
    /// Sync words followed by a bad version or sample count.
    pub header_errors: u64,
    /// Sequence gaps reported.
    pub gaps: u64,
    /// Samples estimated lost in those gaps.
    pub lost_samples: u64,
    /// Duplicate frames dropped.
    pub duplicates: u64,
    /// Stream restarts reported.
    pub restarts: u64,
}

/// What the decoder remembers of the last good frame.
#[derive(Clone, Copy, Debug)]
struct Track {
    seq: u16,
    t0_us_raw: u32,
    t0_us: u64,
    n: usize,
}

/// How many recently accepted frames a duplicate is looked for among.
pub const DUPLICATE_WINDOW: usize = 16;

/// The push decoder. See the module docs.
///
/// Memory: between calls the decoder holds at most the bytes of one incomplete frame (less
/// than [`MAX_FRAME_LEN`](super::frame::MAX_FRAME_LEN)), plus whatever was pushed and not yet
/// polled: call [`Decoder::poll`] until `None` after every [`Decoder::push`]. Its buffer's
/// capacity is that of the largest push plus one frame.
#[derive(Clone, Debug, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    pos: usize,
    /// Stream offset of `buf[0]`.
    base: u64,
    pending: Option<Frame>,
    track: Option<Track>,
    /// (seq, t0_us_raw) of the last [`DUPLICATE_WINDOW`] accepted frames, a ring.
    recent: [Option<(u16, u32)>; DUPLICATE_WINDOW],
    recent_next: usize,
    period_us: Option<f64>,
    learned_period_us: Option<f64>,
    stats: DecoderStats,
}

impl Decoder {
    /// A decoder that does not know the sample rate: it estimates lost samples of a gap as
    /// lost frames times the previous frame's sample count, and learns the sample period from
    /// consecutive frames for rebasing after a restart.
    pub fn new() -> Self {
        Self::default()
    }

    /// A decoder that knows the nominal sample rate: lost samples of a gap are estimated from
    /// the timestamps. A non-positive or non-finite rate is ignored.
    pub fn with_sample_rate(sample_rate_hz: f32) -> Self {
        let mut d = Self::new();
        if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
            d.period_us = Some(1e6 / f64::from(sample_rate_hz));
        }
        d
    }

    /// A decoder for the module described by `info` (uses its sample rate).
    pub fn for_device(info: &DeviceInfo) -> Self {
        Self::with_sample_rate(info.sample_rate_hz)
    }

    /// Hands the decoder the next bytes of the stream (one notification, any part of one,
    /// or several).
    pub fn push(&mut self, chunk: &[u8]) {
        if self.pos > 0 {
            self.buf.drain(..self.pos);
            self.base += self.pos as u64;
            self.pos = 0;
        }
        self.buf.extend_from_slice(chunk);
        self.stats.bytes_in += chunk.len() as u64;
    }

    /// The counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes held, waiting for the rest of a frame (less than
    /// [`MAX_FRAME_LEN`](super::frame::MAX_FRAME_LEN) once [`Decoder::poll`] returned `None`).
    pub fn buffered_len(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Stream offset of the next byte the decoder will look at.
    pub fn stream_offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    fn skip(&mut self, n: usize) {
        self.pos += n;
        self.stats.bytes_skipped += n as u64;
    }

    fn period(&self) -> Option<f64> {
        self.period_us.or(self.learned_period_us)
    }

    /// Returns the next frame or error the pushed bytes contain, `None` when more bytes are
    /// needed. Call until `None`. Duplicates are dropped silently (see
    /// [`DecoderStats::duplicates`]).
    pub fn poll(&mut self) -> Option<Result<Frame, FrameError>> {
        if let Some(frame) = self.pending.take() {
            return Some(Ok(frame));
        }
        loop {
            let avail = self.buf.get(self.pos..).unwrap_or(&[]);
            match avail.windows(2).position(|w| w == SYNC) {
                Some(i) => self.skip(i),
                None => {
                    // Keep a trailing first sync byte: its partner may come next.
                    let keep = usize::from(avail.last() == Some(&SYNC[0]));
                    let n = avail.len() - keep;
                    self.skip(n);
                    return None;
                }
            }
            let offset = self.stream_offset();
            let avail = self.buf.get(self.pos..).unwrap_or(&[]);
            if avail.len() < HEADER_LEN {
                return None;
            }
            let version = avail[OFF_VERSION];
            if version != PROTOCOL_VERSION {
                self.skip(1);
                self.stats.header_errors += 1;
                tracing::debug!(offset, version, "frame with unsupported version");
                return Some(Err(FrameError::UnsupportedVersion {
                    got: version,
                    supported: PROTOCOL_VERSION,
                    offset,
                }));
            }
            let count = avail[OFF_COUNT];
            let n = usize::from(count);
            if n == 0 || n > MAX_SAMPLES_PER_FRAME {
                self.skip(1);
                self.stats.header_errors += 1;
                tracing::debug!(offset, count, "frame with bad sample count");
                return Some(Err(FrameError::SampleCountOutOfRange {
                    got: count,
                    max: MAX_SAMPLES_PER_FRAME,
                    offset,
                }));
            }
            let len = frame_len(n);
            let bytes = avail.get(..len)?;
            let body = &bytes[..len - 2];
            let expected = frame_crc(body);
            let got = u16::from_le_bytes([bytes[len - 2], bytes[len - 1]]);
            if expected != got {
                self.skip(1);
                self.stats.crc_errors += 1;
                tracing::debug!(offset, expected, got, "frame CRC mismatch");
                return Some(Err(FrameError::CrcMismatch {
                    expected,
                    got,
                    offset,
                }));
            }
            let flags = bytes[OFF_FLAGS];
            let seq = u16::from_le_bytes([bytes[OFF_SEQ], bytes[OFF_SEQ + 1]]);
            let t0_us_raw = u32::from_le_bytes([
                bytes[OFF_T0],
                bytes[OFF_T0 + 1],
                bytes[OFF_T0 + 2],
                bytes[OFF_T0 + 3],
            ]);
            let samples: Vec<RawSample> = bytes[HEADER_LEN..len - 2]
                .chunks_exact(SAMPLE_LEN)
                .filter_map(|c| <&[u8; SAMPLE_LEN]>::try_from(c).ok().map(get_sample))
                .collect();
            self.pos += len;
            self.stats.bytes_framed += len as u64;

            let mut frame = Frame {
                version,
                flags,
                seq,
                t0_us_raw,
                t0_us: u64::from(t0_us_raw),
                samples,
            };
            let event = match self.track {
                None => None,
                Some(tr) => {
                    if self.recent.contains(&Some((seq, t0_us_raw))) {
                        self.stats.duplicates += 1;
                        tracing::trace!(offset, seq, "duplicate frame dropped");
                        continue;
                    }
                    self.sequence(tr, &mut frame, offset)
                }
            };
            self.recent[self.recent_next] = Some((seq, t0_us_raw));
            self.recent_next = (self.recent_next + 1) % DUPLICATE_WINDOW;
            self.track = Some(Track {
                seq,
                t0_us_raw,
                t0_us: frame.t0_us,
                n: frame.samples.len(),
            });
            self.stats.frames += 1;
            self.stats.samples += frame.samples.len() as u64;
            return Some(match event {
                Some(err) => {
                    self.pending = Some(frame);
                    Err(err)
                }
                None => Ok(frame),
            });
        }
    }

    /// Places `frame` after the previous good frame `tr`: sets its unwrapped time and
    /// returns the gap or restart event to report before it, if any.
    fn sequence(&mut self, tr: Track, frame: &mut Frame, offset: u64) -> Option<FrameError> {
        let expected_seq = tr.seq.wrapping_add(1);
        let lost_frames = frame.seq.wrapping_sub(expected_seq);
        let dt = frame.t0_us_raw.wrapping_sub(tr.t0_us_raw);
        let flagged = frame.flags & FLAG_STREAM_START != 0;
        let backwards = lost_frames >= 0x8000 || dt >= 0x8000_0000;
        if flagged || backwards {
            // Unknown time lost: continue right after the previous frame's last sample.
            let span = self.period().map_or(0.0, |p| (tr.n as f64 * p).round());
            frame.t0_us = tr.t0_us.saturating_add(span as u64);
            self.stats.restarts += 1;
            tracing::debug!(offset, last_seq = tr.seq, seq = frame.seq, "stream restart");
            return Some(FrameError::StreamRestart {
                last_seq: tr.seq,
                got_seq: frame.seq,
                flagged,
                offset,
            });
        }
        frame.t0_us = tr.t0_us.saturating_add(u64::from(dt));
        if lost_frames == 0 {
            if self.period_us.is_none() && dt > 0 && tr.n > 0 {
                self.learned_period_us = Some(f64::from(dt) / tr.n as f64);
            }
            return None;
        }
        let by_seq = u64::from(lost_frames) * tr.n as u64;
        let lost_samples = match self.period() {
            Some(p) if p > 0.0 => {
                let missing_us = f64::from(dt) - tr.n as f64 * p;
                let est = (missing_us / p).round();
                if est >= 1.0 {
                    est as u64
                } else {
                    by_seq
                }
            }
            _ => by_seq,
        };
        self.stats.gaps += 1;
        self.stats.lost_samples += lost_samples;
        tracing::debug!(
            offset,
            expected_seq,
            seq = frame.seq,
            lost_samples,
            "sequence gap"
        );
        Some(FrameError::SequenceGap {
            expected_seq,
            got_seq: frame.seq,
            lost_frames,
            lost_samples,
            offset,
        })
    }
}

/// Decodes a whole byte slice at once (tests, replay): every frame and error in order.
pub fn decode_all(decoder: &mut Decoder, bytes: &[u8]) -> Vec<Result<Frame, FrameError>> {
    decoder.push(bytes);
    std::iter::from_fn(|| decoder.poll()).collect()
}

#[cfg(test)]
mod tests {
    use super::super::frame::{encode_frame, Encoder};
    use super::*;

    fn s(v: i16) -> RawSample {
        RawSample {
            accel: [v, -v, 1],
            gyro: [2, v, 3],
            fsr_heel: 100,
            fsr_toe: 200,
        }
    }

    #[test]
    fn two_frames_one_push() {
        let mut e = Encoder::new(100.0).with_samples_per_frame(4);
        let bytes = e.encode(0, &(0..8).map(s).collect::<Vec<_>>());
        let mut d = Decoder::new();
        let out = decode_all(&mut d, &bytes);
        assert_eq!(out.len(), 2);
        let f1 = out[1].clone().expect("frame");
        assert_eq!(f1.seq, 1);
        assert_eq!(f1.t0_us, 40_000);
        assert_eq!(f1.samples[0], s(4));
        assert_eq!(d.stats().frames, 2);
        assert_eq!(d.buffered_len(), 0);
    }

    #[test]
    fn gap_then_frame() {
        let a = encode_frame(7, 1_000, 0, &[s(1); 5]).expect("enc");
        let b = encode_frame(10, 1_000 + 150_000, 0, &[s(1); 5]).expect("enc");
        let mut d = Decoder::with_sample_rate(100.0);
        let out = decode_all(&mut d, &[a.clone(), b].concat());
        assert!(out[0].is_ok());
        assert_eq!(
            out[1],
            Err(FrameError::SequenceGap {
                expected_seq: 8,
                got_seq: 10,
                lost_frames: 2,
                lost_samples: 10,
                offset: a.len() as u64,
            })
        );
        assert_eq!(out[2].as_ref().map(|f| f.seq), Ok(10));
    }
}
