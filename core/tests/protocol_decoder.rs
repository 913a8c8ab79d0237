//! Decoder behaviour a receiver relies on: any chunking, resynchronisation, corruption,
//! sequence gaps, duplicates, restarts, clock wrap, bounded memory on hostile input.

use plasys_core::protocol::{
    decode_all, encode_frame, frame_len, notify_chunks, notify_chunks_per_frame, Decoder,
    DecoderStats, Encoder, Frame, FrameError, RawSample, FLAG_STREAM_START, MAX_FRAME_LEN,
    MAX_SAMPLES_PER_FRAME,
};
use proptest::prelude::*;

fn sample(k: i32) -> RawSample {
    let v = (k * 37 % 2000) as i16;
    RawSample {
        accel: [v, -v, 256 + v / 4],
        gyro: [v / 2, 3 * v, -v],
        fsr_heel: (k * 7 % 1024) as u16,
        fsr_toe: (k * 11 % 1024) as u16,
    }
}

fn samples(from: i32, n: usize) -> Vec<RawSample> {
    (from..from + n as i32).map(sample).collect()
}

/// Pushes `chunks` one by one, polling after each, and collects everything.
fn decode_chunks(d: &mut Decoder, chunks: &[Vec<u8>]) -> Vec<Result<Frame, FrameError>> {
    let mut out = Vec::new();
    for c in chunks {
        d.push(c);
        while let Some(ev) = d.poll() {
            out.push(ev);
        }
        assert!(d.buffered_len() < MAX_FRAME_LEN, "decoder holds too much");
    }
    out
}

fn oks(out: &[Result<Frame, FrameError>]) -> Vec<Frame> {
    out.iter()
        .filter_map(|r| r.as_ref().ok().cloned())
        .collect()
}

fn check_byte_accounting(d: &Decoder) {
    let s: DecoderStats = d.stats();
    assert_eq!(
        s.bytes_in,
        s.bytes_framed + s.bytes_skipped + d.buffered_len() as u64,
        "{s:?}"
    );
}

/// 40 frames of 10 samples at 100 Hz, starting at t = 2 s.
fn stream() -> (Vec<u8>, Vec<Frame>) {
    let mut e = Encoder::new(100.0).with_samples_per_frame(10);
    let all = samples(0, 400);
    let bytes = e.encode(2_000_000, &all);
    let frames = (0..40)
        .map(|k| Frame {
            version: 1,
            flags: if k == 0 { FLAG_STREAM_START } else { 0 },
            seq: k as u16,
            t0_us_raw: 2_000_000 + k * 100_000,
            t0_us: u64::from(2_000_000 + k * 100_000),
            samples: all[k as usize * 10..(k as usize + 1) * 10].to_vec(),
        })
        .collect();
    (bytes, frames)
}

#[test]
fn byte_by_byte_equals_one_push() {
    let (bytes, frames) = stream();
    let mut d = Decoder::new();
    let chunks: Vec<Vec<u8>> = bytes.iter().map(|&b| vec![b]).collect();
    let out = decode_chunks(&mut d, &chunks);
    assert_eq!(out, frames.iter().cloned().map(Ok).collect::<Vec<_>>());
    assert_eq!(d.stats().samples, 400);
    check_byte_accounting(&d);
}

#[test]
fn mtu_20_and_244_packings_decode_the_same() {
    let (bytes, frames) = stream();
    for mtu in [20, 23, 244, 512] {
        let mut d = Decoder::new();
        assert_eq!(
            oks(&decode_chunks(&mut d, &notify_chunks(&bytes, mtu))),
            frames
        );
        let per_frame: Vec<&[u8]> = bytes.chunks(frame_len(10)).collect();
        let mut d = Decoder::new();
        let out = decode_chunks(&mut d, &notify_chunks_per_frame(per_frame, mtu));
        assert_eq!(oks(&out), frames);
        assert_eq!(out.len(), frames.len(), "no errors");
    }
}

#[test]
fn resynchronises_after_garbage_including_fake_sync() {
    let (bytes, frames) = stream();
    let one = frame_len(10);
    let mut s = Vec::new();
    s.extend_from_slice(&[0x00, 0xA5, 0x5A, 0x01]); // fake sync, header cut by real data
    s.extend_from_slice(&bytes[..one]);
    s.extend_from_slice(&[0xA5, 0xA5, 0x5A, 0x02, 0, 0, 0, 0, 0, 0, 1, 0xFF]); // bad version
    s.extend_from_slice(&bytes[one..2 * one]);
    s.extend_from_slice(&[0xA5, 0x5A, 0x01, 0, 0, 0, 0, 0, 0, 0, 200]); // N = 200
    s.extend_from_slice(&bytes[2 * one..]);
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &s);
    assert_eq!(oks(&out), frames);
    let errs: Vec<&FrameError> = out.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(errs.iter().all(|e| e.is_corruption()), "{errs:?}");
    assert!(errs.iter().any(|e| matches!(
        e,
        FrameError::UnsupportedVersion {
            got: 2,
            supported: 1,
            ..
        }
    )));
    assert!(errs
        .iter()
        .any(|e| matches!(e, FrameError::SampleCountOutOfRange { got: 200, .. })));
    assert_eq!(d.stats().frames, 40);
    assert!(d.stats().bytes_skipped >= 4 + 12 + 11);
    check_byte_accounting(&d);
}

#[test]
fn corruption_at_every_byte_is_rejected_and_the_next_frame_survives() {
    let z = encode_frame(99, 1_000_000, 0, &samples(0, 4)).expect("enc");
    let a = encode_frame(100, 1_040_000, 0, &samples(4, 4)).expect("enc");
    let b = encode_frame(101, 1_080_000, 0, &samples(8, 4)).expect("enc");
    let off_a = z.len() as u64;
    for i in 0..a.len() {
        for pattern in [0x01u8, 0x80, 0xFF, 0x5A] {
            let mut bad = a.clone();
            bad[i] ^= pattern;
            let stream = [z.clone(), bad, b.clone()].concat();
            let mut d = Decoder::with_sample_rate(25.0);
            let out = decode_all(&mut d, &stream);
            let good = oks(&out);
            let seqs: Vec<u16> = good.iter().map(|f| f.seq).collect();
            assert_eq!(seqs, vec![99, 101], "byte {i} ^ {pattern:#x}: {out:?}");
            assert_eq!(good[1].samples, samples(8, 4));
            // The frame after the lost one is announced by a gap of one frame (4 samples).
            assert!(out.iter().any(|r| matches!(
                r,
                Err(FrameError::SequenceGap {
                    expected_seq: 100,
                    got_seq: 101,
                    lost_frames: 1,
                    lost_samples: 4,
                    ..
                })
            )));
            let at_a = out
                .iter()
                .filter(|r| matches!(r, Err(e) if e.is_corruption() && e.offset() == off_a))
                .count();
            if i < 2 {
                // A broken sync word hides the frame: its bytes are skipped as garbage.
                assert_eq!(at_a, 0, "byte {i}");
            } else {
                assert_eq!(at_a, 1, "byte {i} ^ {pattern:#x}: {out:?}");
            }
            check_byte_accounting(&d);
        }
    }
}

#[test]
fn sequence_gap_reports_lost_samples_from_sequence_without_rate() {
    let mut e = Encoder::new(200.0).with_samples_per_frame(8);
    let mut s = e.encode(0, &samples(0, 16)); // seq 0, 1
    e.skip_frames(3); // frames 2, 3, 4 never sent
    s.extend(e.encode(200_000, &samples(40, 8))); // seq 5
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &s);
    assert_eq!(out.len(), 4);
    assert_eq!(
        out[2],
        Err(FrameError::SequenceGap {
            expected_seq: 2,
            got_seq: 5,
            lost_frames: 3,
            lost_samples: 24,
            offset: 2 * frame_len(8) as u64,
        })
    );
    assert_eq!(out[3].as_ref().map(|f| f.seq), Ok(5));
    assert_eq!((d.stats().gaps, d.stats().lost_samples), (1, 24));
}

#[test]
fn sequence_gap_uses_timestamps_when_rate_known() {
    // Frames of varying size: the sequence difference alone would mis-count.
    let a = encode_frame(1, 0, 0, &samples(0, 5)).expect("enc"); // 0..5
    let b = encode_frame(3, 170_000, 0, &samples(17, 3)).expect("enc"); // 12 lost (5..17)
    let mut d = Decoder::with_sample_rate(100.0);
    let out = decode_all(&mut d, &[a, b].concat());
    assert!(matches!(
        out[1],
        Err(FrameError::SequenceGap {
            lost_frames: 1,
            lost_samples: 12,
            ..
        })
    ));
}

#[test]
fn duplicates_are_dropped_and_counted() {
    let a = encode_frame(7, 1_000, 0, &samples(0, 3)).expect("enc");
    let b = encode_frame(8, 31_000, 0, &samples(3, 3)).expect("enc");
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &[a.clone(), a.clone(), b.clone(), b].concat());
    let seqs: Vec<u16> = out
        .iter()
        .map(|r| r.as_ref().map(|f| f.seq).expect("no errors"))
        .collect();
    assert_eq!(seqs, vec![7, 8]);
    assert_eq!(d.stats().duplicates, 2);
    assert_eq!(d.stats().gaps, 0);
    check_byte_accounting(&d);
}

#[test]
fn late_copy_of_a_recent_frame_is_a_duplicate_not_a_restart() {
    let f: Vec<Vec<u8>> = (0..5u16)
        .map(|k| encode_frame(k, u32::from(k) * 30_000, 0, &samples(0, 3)).expect("enc"))
        .collect();
    // 0 1 2 1 3 0 4: the copies of 1 and 0 come after newer frames.
    let wire = [&f[0], &f[1], &f[2], &f[1], &f[3], &f[0], &f[4]]
        .map(|v| v.as_slice())
        .concat();
    let mut d = Decoder::with_sample_rate(100.0);
    let out = decode_all(&mut d, &wire);
    let seqs: Vec<u16> = out
        .iter()
        .map(|r| r.as_ref().map(|f| f.seq).expect("no restart, no gap"))
        .collect();
    assert_eq!(seqs, vec![0, 1, 2, 3, 4]);
    assert_eq!(d.stats().duplicates, 2);
    assert_eq!(d.stats().restarts, 0);
}

#[test]
fn sequence_number_wraps_without_a_gap() {
    let mut e = Encoder::new(100.0)
        .with_samples_per_frame(4)
        .with_next_seq(65_534);
    let s = e.encode(0, &samples(0, 16));
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &s);
    let seqs: Vec<u16> = out.iter().map(|r| r.as_ref().expect("ok").seq).collect();
    assert_eq!(seqs, vec![65_534, 65_535, 0, 1]);
}

#[test]
fn timestamp_wrap_is_unwrapped_monotonically() {
    // Encoder: device time crosses 2^32 us inside the run.
    let t0 = (1u64 << 32) - 250_000;
    let mut e = Encoder::new(100.0).with_samples_per_frame(10);
    let s = e.encode(t0, &samples(0, 100));
    let mut d = Decoder::new();
    let frames = oks(&decode_all(&mut d, &s));
    assert_eq!(frames.len(), 10);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.t0_us, t0 + k as u64 * 100_000);
        assert_eq!(u64::from(f.t0_us_raw), f.t0_us & 0xFFFF_FFFF);
    }
    assert!(
        frames[3].t0_us_raw < frames[2].t0_us_raw,
        "raw clock wrapped"
    );

    // Several wraps, a quarter of the clock range per frame.
    let step = 1u64 << 30;
    let s: Vec<u8> = (0..12u64)
        .flat_map(|k| {
            encode_frame(
                k as u16,
                ((k * step) & 0xFFFF_FFFF) as u32,
                0,
                &samples(0, 1),
            )
            .expect("enc")
        })
        .collect();
    let mut d = Decoder::new();
    let ts: Vec<u64> = oks(&decode_all(&mut d, &s))
        .iter()
        .map(|f| f.t0_us)
        .collect();
    assert_eq!(ts, (0..12).map(|k| k * step).collect::<Vec<_>>());
}

#[test]
fn restart_is_reported_and_time_stays_monotonic() {
    let mut s = encode_frame(10, 5_000_000, 0, &samples(0, 4)).expect("enc");
    s.extend(encode_frame(11, 5_040_000, 0, &samples(4, 4)).expect("enc"));
    // Module rebooted: counters back at zero, flagged.
    s.extend(encode_frame(0, 1_000, FLAG_STREAM_START, &samples(8, 4)).expect("enc"));
    s.extend(encode_frame(1, 41_000, 0, &samples(12, 4)).expect("enc"));
    // Then (buggy firmware) another reset without the flag.
    s.extend(encode_frame(0, 500, 0, &samples(16, 4)).expect("enc"));
    let mut d = Decoder::with_sample_rate(100.0);
    let out = decode_all(&mut d, &s);
    let restarts: Vec<bool> = out
        .iter()
        .filter_map(|r| match r {
            Err(FrameError::StreamRestart { flagged, .. }) => Some(*flagged),
            _ => None,
        })
        .collect();
    assert_eq!(restarts, vec![true, false]);
    let ts: Vec<u64> = oks(&out).iter().map(|f| f.t0_us).collect();
    assert_eq!(
        ts,
        vec![5_000_000, 5_040_000, 5_080_000, 5_120_000, 5_160_000]
    );
    assert_eq!(d.stats().restarts, 2);
    assert_eq!(d.stats().gaps, 0);
}

#[test]
fn oversized_count_is_rejected_before_buffering() {
    let mut d = Decoder::new();
    d.push(&[0xA5, 0x5A, 0x01, 0x00, 0, 0, 0, 0, 0, 0, 0xFF]);
    assert_eq!(
        d.poll(),
        Some(Err(FrameError::SampleCountOutOfRange {
            got: 255,
            max: MAX_SAMPLES_PER_FRAME,
            offset: 0
        }))
    );
    assert_eq!(d.poll(), None);
    assert!(d.buffered_len() <= 1);
}

#[test]
fn endless_valid_looking_headers_keep_memory_bounded() {
    // A header promising 32 samples, followed by a stream of sync words: the decoder holds at
    // most one frame's worth of bytes.
    let mut d = Decoder::new();
    d.push(&[0xA5, 0x5A, 0x01, 0x00, 0, 0, 0, 0, 0, 0, 32]);
    for _ in 0..10_000 {
        d.push(&[0xA5, 0x5A, 0x01, 0x00, 0, 0, 0, 0, 0, 0, 32]);
        while d.poll().is_some() {}
        assert!(d.buffered_len() < MAX_FRAME_LEN);
    }
    assert!(d.stats().crc_errors > 0);
    check_byte_accounting(&d);
}

fn arb_sample() -> impl Strategy<Value = RawSample> {
    (
        any::<[i16; 3]>(),
        any::<[i16; 3]>(),
        any::<u16>(),
        any::<u16>(),
    )
        .prop_map(|(accel, gyro, fsr_heel, fsr_toe)| RawSample {
            accel,
            gyro,
            fsr_heel,
            fsr_toe,
        })
}

/// Splits `bytes` at the given cut points (taken modulo the length).
fn cut(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    points.push(0);
    points.push(bytes.len());
    points.sort_unstable();
    points
        .windows(2)
        .map(|w| bytes[w[0]..w[1]].to_vec())
        .collect()
}

proptest! {
    /// encode -> any chunking -> decode = identity.
    #[test]
    fn round_trip_any_chunking(
        runs in prop::collection::vec(
            (prop::collection::vec(arb_sample(), 1..80), 1usize..=MAX_SAMPLES_PER_FRAME),
            1..6,
        ),
        start_seq in any::<u16>(),
        t0_us in any::<u64>(),
        cuts in prop::collection::vec(any::<usize>(), 0..40),
    ) {
        let t0_us = t0_us >> 12; // leave room so that t0 + run stays in u64
        let mut e = Encoder::new(100.0).with_next_seq(start_seq);
        let mut bytes = Vec::new();
        let mut expected = Vec::new();
        let mut t = t0_us;
        for (samples, per_frame) in &runs {
            e = e.with_samples_per_frame(*per_frame);
            bytes.extend(e.encode(t, samples));
            expected.extend(samples.iter().copied());
            // next run starts a whole number of samples later, in frame-aligned time
            t += samples.len() as u64 * 10_000;
        }
        let mut d = Decoder::with_sample_rate(100.0);
        let out = decode_chunks(&mut d, &cut(&bytes, &cuts));
        let mut got = Vec::new();
        let mut last_t = None;
        for (k, ev) in out.iter().enumerate() {
            let f = ev.as_ref().map_err(|e| TestCaseError::fail(format!("{e}")))?;
            prop_assert_eq!(f.seq, start_seq.wrapping_add(k as u16));
            if let Some(lt) = last_t { prop_assert!(f.t0_us > lt); }
            last_t = Some(f.t0_us);
            got.extend(f.samples.iter().copied());
        }
        prop_assert_eq!(got, expected);
        prop_assert_eq!(d.buffered_len(), 0);
        check_byte_accounting(&d);
    }

    /// Arbitrary bytes in arbitrary chunks: never a panic, memory bounded, bytes accounted.
    #[test]
    fn arbitrary_bytes_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..4096),
        cuts in prop::collection::vec(any::<usize>(), 0..20),
    ) {
        let mut d = Decoder::new();
        let _ = decode_chunks(&mut d, &cut(&bytes, &cuts));
        check_byte_accounting(&d);
    }

    /// Arbitrary bytes biased towards sync words and valid headers.
    #[test]
    fn syncy_bytes_never_panic(
        parts in prop::collection::vec(
            prop_oneof![
                Just(vec![0xA5u8, 0x5A, 0x01]),
                Just(vec![0xA5u8]),
                prop::collection::vec(any::<u8>(), 0..40),
                (0u16..4, 1usize..4).prop_map(|(seq, n)| {
                    encode_frame(seq, u32::from(seq) * 1000, 0, &vec![RawSample::default(); n])
                        .unwrap_or_default()
                }),
            ],
            0..60,
        ),
        cuts in prop::collection::vec(any::<usize>(), 0..20),
    ) {
        let bytes = parts.concat();
        let mut d = Decoder::new();
        let out = decode_chunks(&mut d, &cut(&bytes, &cuts));
        // Time never runs backwards, whatever the input.
        let ts: Vec<u64> = oks(&out).iter().map(|f| f.t0_us).collect();
        prop_assert!(ts.windows(2).all(|w| w[0] <= w[1]), "{:?}", ts);
        check_byte_accounting(&d);
    }

    /// Random corruption of a stream: never a panic; a clean frame after it still decodes.
    #[test]
    fn random_corruption_then_clean_frame(
        flips in prop::collection::vec((any::<usize>(), 1u8..=255), 1..8),
    ) {
        let (mut bytes, frames) = stream();
        let n = bytes.len();
        for (pos, x) in flips { bytes[pos % n] ^= x; }
        // Clean frames after the damage, more bytes than the longest frame: a flip that makes
        // the last damaged frame claim more samples can hold back at most that many bytes
        // (until its CRC fails), so the last clean frame always decodes.
        let mut tail_frames = 0u16;
        let mut tail_len = 0;
        while tail_len <= MAX_FRAME_LEN {
            let seq = 40 + tail_frames;
            let t0 = 6_000_000 + u32::from(tail_frames) * 100_000;
            let tail = encode_frame(seq, t0, 0, &samples(1, 10)).expect("enc");
            tail_len += tail.len();
            bytes.extend_from_slice(&tail);
            tail_frames += 1;
        }
        let mut d = Decoder::new();
        let out = decode_chunks(&mut d, &notify_chunks(&bytes, 20));
        let good = oks(&out);
        let last = good.last().expect("the clean frames decode");
        prop_assert_eq!(last.seq, 40 + tail_frames - 1);
        prop_assert_eq!(&last.samples, &samples(1, 10));
        prop_assert!(good.len() <= frames.len() + usize::from(tail_frames));
        check_byte_accounting(&d);
    }
}

#[derive(Clone, Copy, Debug)]
enum Link {
    Send,
    Drop,
    Duplicate,
}

proptest! {
    /// Model check: frames of varying size, some dropped, some sent twice, any chunking. The
    /// decoder delivers exactly the sent frames once, announces each run of dropped frames
    /// with the exact number of lost samples (timestamps, 100 Hz) and counts the copies.
    #[test]
    fn gaps_and_duplicates_match_the_model(
        frames in prop::collection::vec(
            (1usize..=12, prop_oneof![
                6 => Just(Link::Send), 2 => Just(Link::Drop), 1 => Just(Link::Duplicate)
            ]),
            2..60,
        ),
        start_seq in any::<u16>(),
        cuts in prop::collection::vec(any::<usize>(), 0..30),
    ) {
        let mut e = Encoder::new(100.0).with_next_seq(start_seq);
        let mut t_us = 7_000_000u64;
        let mut wire = Vec::new();
        let mut expected_frames = Vec::new();
        let mut expected_gaps = Vec::new(); // (got_seq, lost_frames, lost_samples)
        let mut run = (0u16, 0u64);
        let mut dups = 0;
        let mut seen_any = false;
        let last = frames.len() - 1;
        for (k, (n, link)) in frames.iter().enumerate() {
            let link = if k == 0 || k == last { Link::Send } else { *link };
            let seq = e.next_seq();
            e = e.with_samples_per_frame(*n);
            let bytes = e.encode(t_us, &samples(k as i32, *n));
            t_us += *n as u64 * 10_000;
            match link {
                Link::Drop => {
                    run.0 += 1;
                    run.1 += *n as u64;
                    continue;
                }
                Link::Duplicate => {
                    wire.extend_from_slice(&bytes);
                    dups += 1;
                }
                Link::Send => {}
            }
            wire.extend_from_slice(&bytes);
            if run.0 > 0 && seen_any {
                expected_gaps.push((seq, run.0, run.1));
            }
            run = (0, 0);
            seen_any = true;
            expected_frames.push(seq);
        }
        let mut d = Decoder::with_sample_rate(100.0);
        let out = decode_chunks(&mut d, &cut(&wire, &cuts));
        let got_frames: Vec<u16> = oks(&out).iter().map(|f| f.seq).collect();
        prop_assert_eq!(got_frames, expected_frames);
        let mut gaps = Vec::new();
        for (i, ev) in out.iter().enumerate() {
            match ev {
                Err(FrameError::SequenceGap { got_seq, lost_frames, lost_samples, .. }) => {
                    // immediately followed by the frame it announces
                    let next = out.get(i + 1).and_then(|r| r.as_ref().ok()).map(|f| f.seq);
                    prop_assert_eq!(next, Some(*got_seq));
                    gaps.push((*got_seq, *lost_frames, *lost_samples));
                }
                Err(other) => prop_assert!(false, "unexpected {}", other),
                Ok(_) => {}
            }
        }
        prop_assert_eq!(gaps, expected_gaps);
        prop_assert_eq!(d.stats().duplicates, dups);
        check_byte_accounting(&d);
    }
}
