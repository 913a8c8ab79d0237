//! Stored raw frames decode back to the samples that were sent, across any notification
//! chunking, and what the decoder notices (corrupt frames, gaps) is reported.

mod common;

use common::new_trip;
use plasys_core::protocol::{notify_chunks, DeviceInfo, Encoder, RawSample, SampleConverter};
use plasys_storage::reprocess::decode_trip;
use plasys_storage::{Database, DecoderEventKind};

fn raw(i: usize) -> RawSample {
    RawSample {
        accel: [(i % 300) as i16, -(i as i16 % 200), 256],
        gyro: [(i * 3 % 1000) as i16, 5, -7],
        fsr_heel: (i % 1024) as u16,
        fsr_toe: 1023 - (i % 1024) as u16,
    }
}

#[test]
fn stored_frames_decode_to_the_samples_sent() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let info = DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8]);
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    let samples: Vec<RawSample> = (0..1000).map(raw).collect();
    let mut enc = Encoder::new(info.sample_rate_hz).with_samples_per_frame(10);
    let mut stream = enc.encode(0, &samples[..500]);
    // Corrupt one frame's CRC (the 20th frame of the first half) and lose 3 frames later.
    let frame = plasys_core::protocol::frame_len(10);
    stream[20 * frame - 1] ^= 0xFF;
    enc.skip_frames(3);
    stream.extend(enc.encode(5_300_000, &samples[530..]));
    // Notifications of 20 bytes (an MTU that cuts frames anywhere).
    for (k, chunk) in notify_chunks(&stream, 20).iter().enumerate() {
        w.push_frame(k as f64 * 0.01, chunk).expect("push");
    }
    w.interrupt().expect("stop");

    let decoded = decode_trip(&mut db, id).expect("decode");
    assert_eq!(decoded.frames, stream.len().div_ceil(20));
    assert_eq!(decoded.frame_errors, 1);
    assert_eq!(decoded.samples.len(), 1000 - 10 - 30);
    let conv = SampleConverter::new(&info).expect("converter");
    // Sample 0 and the first after the corrupt frame match the originals in SI.
    let want0 = conv.convert_sample(0.0, &samples[0]);
    assert_eq!(decoded.samples[0].accel_mps2, want0.accel_mps2);
    assert_eq!(decoded.samples[0].gyro_rad_s, want0.gyro_rad_s);
    let after = &decoded.samples[190];
    let want = conv.convert_sample(after.t_s, &samples[200]);
    assert_eq!(after.accel_mps2, want.accel_mps2);
    assert!(
        (after.t_s - 2.0).abs() < 1e-9,
        "time of sample 200 is 2.0 s, got {}",
        after.t_s
    );
    let kinds: Vec<DecoderEventKind> = decoded.events.iter().map(|e| e.kind).collect();
    assert!(kinds.contains(&DecoderEventKind::CrcError), "{kinds:?}");
    assert!(kinds.contains(&DecoderEventKind::Gap), "{kinds:?}");
    // Per-sample CSV of the decoded trip.
    let mut csv = Vec::new();
    plasys_storage::export::write_csv_samples(&decoded.samples, &mut csv).expect("csv");
    assert_eq!(
        String::from_utf8(csv).expect("utf8").lines().count(),
        1 + 960
    );
}

#[test]
fn trip_without_device_info_cannot_be_decoded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let mut trip = new_trip(1.7e9);
    trip.device = None;
    let mut w = db.start_trip(&trip).expect("start");
    let id = w.trip_id();
    w.push_frame(0.0, &[0xA5, 0x5A]).expect("push");
    w.interrupt().expect("stop");
    let err = decode_trip(&mut db, id).expect_err("no device info");
    assert!(err.to_string().contains("device info"), "{err}");
}

#[test]
fn trip_that_cannot_be_navigated_is_reported_as_unprocessable() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let info = DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8]);
    let cfg = plasys_core::nav::NavConfig::default();
    // No frames at all.
    let w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let empty = w.trip_id();
    w.interrupt().expect("stop");
    let err = plasys_storage::reprocess::reprocess(&mut db, empty, &cfg, 1.7e9)
        .expect_err("nothing to navigate");
    assert!(
        matches!(err, plasys_storage::StorageError::Unprocessable(ref m) if m.contains("no decodable samples")),
        "{err:?}"
    );
    // A fifth of a second of a shaking module: no still period to calibrate on.
    let mut w = db.start_trip(&new_trip(1.7e9 + 1.0)).expect("start");
    let short = w.trip_id();
    let samples: Vec<RawSample> = (0..20).map(|i| raw(i * 97)).collect();
    let stream = Encoder::new(info.sample_rate_hz)
        .with_samples_per_frame(10)
        .encode(0, &samples);
    w.push_frame(0.1, &stream).expect("push");
    w.interrupt().expect("stop");
    let err = plasys_storage::reprocess::reprocess(&mut db, short, &cfg, 1.7e9)
        .expect_err("cannot navigate");
    assert!(
        matches!(
            err,
            plasys_storage::StorageError::Unprocessable(_)
                | plasys_storage::StorageError::InvalidRequest(_)
        ),
        "{err:?}"
    );
    assert!(
        db.tracks(short).expect("tracks").is_empty(),
        "nothing stored on failure"
    );
}
