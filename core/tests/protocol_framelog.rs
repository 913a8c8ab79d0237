//! The raw frame log: round trip, exact replay, truncated logs, bad headers.

use hex_literal::hex;
use plasys_core::protocol::framelog::{
    FRAMELOG_CRC, FRAMELOG_HEADER_LEN, RECORD_CRC_LEN, RECORD_HEADER_LEN,
};
use plasys_core::protocol::{
    decode_all, is_frame_log, notify_chunks, replay, Decoder, DecoderStats, DeviceInfo, Encoder,
    FrameError, FrameLogError, FrameLogReader, FrameLogWriter, LogRecord, RawSample,
    SampleConverter,
};
use plasys_core::types::ImuSample;

fn info() -> DeviceInfo {
    DeviceInfo::thesis_module(hex!("de ad be ef 00 00 00 01"))
}

/// A 3 s recording at 100 Hz, 5 samples a frame, cut into 20-byte notifications; one
/// notification dropped in the middle so the log holds a gap.
fn notifications() -> Vec<Vec<u8>> {
    let mut e = Encoder::new(100.0).with_samples_per_frame(5);
    let samples: Vec<RawSample> = (0..300)
        .map(|k| RawSample {
            accel: [k as i16, 0, 256],
            gyro: [0, -(k as i16), 0],
            fsr_heel: 100,
            fsr_toe: 900,
        })
        .collect();
    let mut n = notify_chunks(&e.encode(0, &samples), 20);
    n.remove(n.len() / 2);
    n
}

fn write_log(notes: &[Vec<u8>]) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Vec::new(), &info()).expect("header");
    for (k, n) in notes.iter().enumerate() {
        w.write_record(1_000 + k as u64 * 2_500, n).expect("record");
    }
    assert_eq!(w.records(), notes.len() as u64);
    w.into_inner().expect("flush")
}

#[test]
fn header_layout_is_as_documented() {
    let log = write_log(&[]);
    let di = info().encode();
    assert_eq!(&log[..8], b"PLASFLOG");
    assert_eq!(&log[8..10], &[2, 0]);
    assert_eq!(&log[10..12], &(di.len() as u16).to_le_bytes());
    assert_eq!(&log[12..12 + di.len()], di.as_slice());
    let crc = FRAMELOG_CRC.checksum(&log[..12 + di.len()]);
    assert_eq!(&log[12 + di.len()..], &crc.to_le_bytes());
    let one = {
        let mut w = FrameLogWriter::new(Vec::new(), &info()).expect("header");
        w.write_record(0x0102_0304_0506_0708, &[0xAA, 0xBB])
            .expect("rec");
        w.into_inner().expect("flush")
    };
    let rec = &one[log.len()..];
    assert_eq!(
        &rec[..14],
        hex!("c3 3c  08 07 06 05 04 03 02 01  02 00  aa bb")
    );
    assert_eq!(&rec[14..], &FRAMELOG_CRC.checksum(&rec[..14]).to_le_bytes());
}

#[test]
fn round_trip_keeps_every_byte_and_time() {
    let notes = notifications();
    let log = write_log(&notes);
    let reader = FrameLogReader::new(log.as_slice()).expect("header");
    assert_eq!(reader.device_info(), &info());
    assert_eq!(reader.device_info_bytes(), info().encode().as_slice());
    let records: Vec<LogRecord> = reader.map(|r| r.expect("complete")).collect();
    assert_eq!(records.len(), notes.len());
    for (k, (r, n)) in records.iter().zip(&notes).enumerate() {
        assert_eq!(&r.bytes, n);
        assert_eq!(r.arrival_us, 1_000 + k as u64 * 2_500);
    }
}

#[test]
fn replay_equals_live_decoding() {
    let notes = notifications();
    let log = write_log(&notes);
    // Live: the decoder fed the notifications as they came.
    let mut live = Decoder::for_device(&info());
    let mut live_out = Vec::new();
    for n in &notes {
        live.push(n);
        while let Some(ev) = live.poll() {
            live_out.push(ev);
        }
    }
    // Replay from the log.
    let mut reader = FrameLogReader::new(log.as_slice()).expect("header");
    let mut dec = Decoder::for_device(reader.device_info());
    let mut out = Vec::new();
    let mut arrivals = Vec::new();
    let summary = replay(&mut reader, &mut dec, |t, ev| {
        arrivals.push(t);
        out.push(ev);
    })
    .expect("clean log");
    assert_eq!(summary.records, notes.len() as u64);
    assert_eq!(out, live_out);
    assert_eq!(dec.stats(), live.stats());
    assert!(arrivals.windows(2).all(|w| w[0] <= w[1]));
    // The dropped notification tore one frame: the frame after it comes with a gap.
    assert_eq!(dec.stats().gaps, 1);
    assert!(out
        .iter()
        .any(|e| matches!(e, Err(FrameError::SequenceGap { .. }))));
    assert!(dec.stats().frames >= 57);
}

#[test]
fn truncated_log_yields_every_complete_record_then_the_offset() {
    let notes: Vec<Vec<u8>> = notifications().into_iter().take(6).collect();
    let log = write_log(&notes);
    let header = FRAMELOG_HEADER_LEN + info().encode().len() + RECORD_CRC_LEN;
    // Record k starts at `starts[k]`.
    let mut starts = vec![header];
    for n in &notes {
        let last = *starts.last().expect("non-empty");
        starts.push(last + RECORD_HEADER_LEN + n.len() + RECORD_CRC_LEN);
    }
    assert_eq!(*starts.last().expect("end"), log.len());
    for cut in header..log.len() {
        let reader = FrameLogReader::new(&log[..cut]).expect("header intact");
        let (records, err) = reader.read_all();
        let complete = starts.iter().skip(1).filter(|&&s| s <= cut).count();
        assert_eq!(records.len(), complete, "cut {cut}");
        assert_eq!(records, write_back(&notes[..complete]));
        match err {
            None => assert_eq!(cut, starts[complete], "clean end only at a record boundary"),
            Some(FrameLogError::Truncated {
                offset,
                what,
                expected,
                got,
            }) => {
                assert_eq!(offset, starts[complete] as u64, "cut {cut}");
                assert_eq!(what, "record");
                assert_eq!(got, cut - starts[complete]);
                assert!(expected > got);
            }
            Some(other) => panic!("cut {cut}: {other}"),
        }
    }
}

fn write_back(notes: &[Vec<u8>]) -> Vec<LogRecord> {
    notes
        .iter()
        .enumerate()
        .map(|(k, n)| LogRecord {
            arrival_us: 1_000 + k as u64 * 2_500,
            bytes: n.clone(),
        })
        .collect()
}

#[test]
fn replay_of_a_truncated_log_decodes_what_is_there_then_errors() {
    let notes = notifications();
    let log = write_log(&notes);
    let cut = log.len() - 7;
    let mut reader = FrameLogReader::new(&log[..cut]).expect("header");
    let mut dec = Decoder::new();
    let mut frames = 0;
    let res = replay(&mut reader, &mut dec, |_, ev| {
        frames += usize::from(ev.is_ok())
    });
    assert!(matches!(res, Err(FrameLogError::Truncated { .. })));
    assert!(frames >= 55, "{frames}");
}

#[test]
fn truncated_header_and_bad_headers_are_typed() {
    let log = write_log(&[]);
    for cut in 0..log.len() {
        match FrameLogReader::new(&log[..cut]) {
            Err(FrameLogError::Truncated { offset, what, .. }) => {
                if cut < FRAMELOG_HEADER_LEN {
                    assert_eq!((offset, what), (0, "file header"));
                } else {
                    assert_eq!((offset, what), (12, "device info"));
                }
            }
            other => panic!("cut {cut}: {other:?}"),
        }
    }
    let mut bad = log.clone();
    bad[0] = b'X';
    assert!(matches!(
        FrameLogReader::new(bad.as_slice()),
        Err(FrameLogError::BadMagic { .. })
    ));
    let mut bad = log.clone();
    bad[8] = 9;
    assert!(matches!(
        FrameLogReader::new(bad.as_slice()),
        Err(FrameLogError::UnsupportedVersion {
            got: 9,
            supported: 2
        })
    ));
    let mut bad = log.clone();
    bad[12] = 7; // device info protocol version
    assert!(matches!(
        FrameLogReader::new(bad.as_slice()),
        Err(FrameLogError::HeaderCrc { .. })
    ));
    let n = log.len() - RECORD_CRC_LEN;
    let crc = FRAMELOG_CRC.checksum(&bad[..n]);
    bad[n..].copy_from_slice(&crc.to_le_bytes());
    let err = FrameLogReader::new(bad.as_slice()).expect_err("bad device info");
    assert!(matches!(err, FrameLogError::DeviceInfo(_)), "{err}");
    // The cause is printed once when the chain is printed (as the CLI does): the message
    // does not repeat its source.
    let cause = std::error::Error::source(&err)
        .expect("a cause")
        .to_string();
    assert!(!err.to_string().contains(&cause), "{err} repeats {cause}");
}

#[test]
fn oversized_record_is_refused_by_the_writer() {
    let mut w = FrameLogWriter::new(Vec::new(), &info()).expect("header");
    assert!(matches!(
        w.write_record(0, &vec![0u8; 70_000]),
        Err(FrameLogError::RecordTooLong { len: 70_000, .. })
    ));
    // The log is still valid after the refusal.
    w.write_record(5, &[1]).expect("small record");
    let bytes = w.into_inner().expect("flush");
    let (recs, err) = FrameLogReader::new(bytes.as_slice())
        .expect("header")
        .read_all();
    assert!(err.is_none());
    assert_eq!(recs.len(), 1);
}

#[test]
fn log_of_whole_frames_decodes_identically_to_the_stream() {
    let mut e = Encoder::new(100.0);
    let stream = e.encode(0, &vec![RawSample::default(); 64]);
    let mut w = FrameLogWriter::new(Vec::new(), &info()).expect("header");
    w.write_record(0, &stream).expect("rec");
    let log = w.into_inner().expect("flush");
    let mut reader = FrameLogReader::new(log.as_slice()).expect("header");
    let mut d1 = Decoder::new();
    let mut out = Vec::new();
    replay(&mut reader, &mut d1, |_, ev| out.push(ev)).expect("clean");
    let mut d2 = Decoder::new();
    assert_eq!(out, decode_all(&mut d2, &stream));
}

/// Replay + conversion, as `plasys decode` does: every sample back in SI, the lost ones counted.
fn replay_to_si(log: &[u8]) -> (Vec<ImuSample>, DecoderStats, Result<(), FrameLogError>) {
    let mut reader = FrameLogReader::new(log).expect("header intact");
    let mut conv = SampleConverter::new(reader.device_info()).expect("valid info");
    let mut dec = Decoder::for_device(reader.device_info());
    let mut out = Vec::new();
    let res = replay(&mut reader, &mut dec, |_, ev| {
        if let Ok(f) = ev {
            conv.convert(&f, &mut out);
        }
    });
    (out, dec.stats(), res.map(|_| ()))
}

#[test]
fn replayed_log_converts_to_si_and_survives_truncation() {
    let log = write_log(&notifications());
    assert!(is_frame_log(&log));
    assert!(!is_frame_log(b"t_s,ax,ay"));
    let (full, stats, res) = replay_to_si(&log);
    assert!(res.is_ok());
    assert_eq!(full.len() as u64, stats.samples);
    assert_eq!(stats.samples + stats.lost_samples, 300, "{stats:?}");
    // Time: 100 Hz, monotonic, the last sample at 2.99 s although some were lost before it.
    let ts: Vec<f64> = full.iter().map(|s| s.t_s).collect();
    assert_eq!(ts[0], 0.0);
    assert!(ts.windows(2).all(|w| w[1] > w[0]));
    assert!((ts[ts.len() - 1] - 2.99).abs() < 1e-9);
    // Gravity on z: 256 counts * 3.9 mg.
    assert!((full[0].accel_mps2[2] - 256.0 * 0.0039 * 9.80665).abs() < 1e-4);

    let (cut, _, res) = replay_to_si(&log[..log.len() - 3]);
    assert!(matches!(res, Err(FrameLogError::Truncated { .. })));
    assert!(cut.len() < full.len());
    assert_eq!(cut[..], full[..cut.len()]);
}

/// A version 1 log (no header CRC; records of time, length and payload) written byte by byte
/// as the old writer did.
fn write_v1_log(notes: &[Vec<u8>]) -> Vec<u8> {
    let di = info().encode();
    let mut out = b"PLASFLOG".to_vec();
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&(di.len() as u16).to_le_bytes());
    out.extend_from_slice(&di);
    for (k, n) in notes.iter().enumerate() {
        out.extend_from_slice(&(1_000 + k as u64 * 2_500).to_le_bytes());
        out.extend_from_slice(&(n.len() as u16).to_le_bytes());
        out.extend_from_slice(n);
    }
    out
}

#[test]
fn version_1_logs_are_still_read() {
    let notes = notifications();
    let v1 = write_v1_log(&notes);
    let reader = FrameLogReader::new(v1.as_slice()).expect("v1 header");
    assert_eq!(reader.version(), 1);
    assert_eq!(reader.device_info(), &info());
    let (records, err) = reader.read_all();
    assert!(err.is_none(), "{err:?}");
    assert_eq!(records, write_back(&notes));
    // And a cut v1 log still says where.
    let (records, err) = FrameLogReader::new(&v1[..v1.len() - 3])
        .expect("header")
        .read_all();
    assert_eq!(records.len(), notes.len() - 1);
    assert!(matches!(err, Some(FrameLogError::Truncated { .. })));
}

/// The simulator's notifications for a short walk, as `plasys simulate` logs them.
fn real_notifications() -> (DeviceInfo, Vec<Vec<u8>>) {
    use plasys_core::sim::{Gait, Scenario, WalkSpec};
    let mut spec = WalkSpec::new(Scenario::Straight, 6.0, Gait::Normal, 7);
    spec.still_s = 1.0;
    spec.end_still_s = 0.5;
    let walk = plasys_core::sim::simulate(&spec).expect("simulates");
    let frames = walk.frames(10);
    let notes = plasys_core::protocol::notify_chunks_per_frame(
        frames.iter(),
        plasys_core::protocol::DEFAULT_MTU_PAYLOAD,
    );
    (walk.device_info, notes)
}

/// Flipping any one byte of a record loses that record only: the reader resynchronises on
/// the next good record, keeps every other record intact and in order, and never invents one.
/// Flipping a header byte is refused with an error (the device info cannot be trusted).
#[test]
fn flipping_any_byte_loses_only_the_record_it_is_in() {
    let (dev, mut notes) = real_notifications();
    notes.truncate(120);
    let mut w = FrameLogWriter::new(Vec::new(), &dev).expect("header");
    for (k, n) in notes.iter().enumerate() {
        w.write_record(k as u64 * 10_000, n).expect("record");
    }
    let log = w.into_inner().expect("flush");
    let header = FRAMELOG_HEADER_LEN + dev.encode().len() + RECORD_CRC_LEN;
    let mut starts = vec![header];
    for n in &notes {
        let last = *starts.last().expect("non-empty");
        starts.push(last + RECORD_HEADER_LEN + n.len() + RECORD_CRC_LEN);
    }
    assert_eq!(*starts.last().expect("end"), log.len());
    let all: Vec<LogRecord> = notes
        .iter()
        .enumerate()
        .map(|(k, n)| LogRecord {
            arrival_us: k as u64 * 10_000,
            bytes: n.clone(),
        })
        .collect();
    let (clean, _) = plasys_core::recording::decode_frame_log(log.as_slice())
        .map(|l| (l.samples.len(), l.stats))
        .expect("decodes");
    for i in 0..log.len() {
        for mask in [0xFF_u8, 0x01, 0x80] {
            let mut bad = log.clone();
            bad[i] ^= mask;
            if i < header {
                assert!(FrameLogReader::new(bad.as_slice()).is_err(), "byte {i}");
                continue;
            }
            let k = starts.iter().rposition(|&s| s <= i).expect("in a record");
            let reader = FrameLogReader::new(bad.as_slice()).expect("header intact");
            let (records, err) = reader.read_all();
            let mut expect = all.clone();
            expect.remove(k);
            if k == notes.len() - 1 {
                // The last record damaged: nothing good after it, so it reads as a cut log.
                assert!(
                    matches!(err, Some(FrameLogError::Truncated { .. }) | None),
                    "byte {i}: {err:?}"
                );
            } else {
                assert!(err.is_none(), "byte {i} mask {mask:#x}: {err:?}");
            }
            assert_eq!(records, expect, "byte {i} mask {mask:#x}");
        }
    }
    // Decoded: one damaged record costs at most the samples of the frames it touches.
    let mut bad = log.clone();
    bad[starts[40] + 11] ^= 0xFF; // the length field of record 40
    let dec = plasys_core::recording::decode_frame_log(bad.as_slice()).expect("decodes");
    assert!(dec.truncated.is_none());
    assert_eq!(dec.log_stats.resyncs, 1);
    assert!(
        dec.samples.len() + 10 >= clean,
        "{} of {clean}",
        dec.samples.len()
    );
}
