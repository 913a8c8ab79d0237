//! Storage benchmarks: raw-frame ingest through the live `TripWriter` (samples/s), and listing
//! 10,000 trips.
//!
//! `cargo bench -p plasys-storage` (criterion prints time per iteration and throughput).

#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use plasys_core::nav::Method;
use plasys_core::protocol::{DeviceInfo, Encoder, RawSample};
use plasys_storage::{Database, NewTrip};
use std::hint::black_box;
use std::time::Duration;

/// Samples per frame, as the shoe module sends them (10 samples per BLE notification).
const SAMPLES_PER_FRAME: usize = 10;
/// Frames pushed per measured iteration.
const FRAMES_PER_ITER: usize = 2_000;

fn new_trip() -> NewTrip {
    NewTrip {
        started_at_unix_s: 1.7e9,
        device: Some(DeviceInfo::thesis_module([9; 8])),
        user: None,
        method: Method::Ekf,
    }
}

fn ingest(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("bench.db")).expect("open");
    let mut g = c.benchmark_group("ingest");
    g.throughput(Throughput::Elements(
        (FRAMES_PER_ITER * SAMPLES_PER_FRAME) as u64,
    ));
    g.measurement_time(Duration::from_secs(8));
    // A real wire frame of 10 samples (173 bytes) from the protocol encoder.
    let samples: Vec<RawSample> = (0..SAMPLES_PER_FRAME)
        .map(|i| RawSample {
            accel: [i as i16, -3, 256],
            gyro: [7, i as i16 * 11, -2],
            fsr_heel: 500,
            fsr_toe: 20,
        })
        .collect();
    let frame = Encoder::new(100.0)
        .with_samples_per_frame(SAMPLES_PER_FRAME)
        .encode(0, &samples);
    assert_eq!(
        frame.len(),
        plasys_core::protocol::frame_len(SAMPLES_PER_FRAME)
    );
    // Arrival times as at 100 Hz: one frame of 10 samples every 0.1 s of data time, so the
    // writer commits every 10 frames (its one-second rule), the worst case for throughput.
    let mut w = db.start_trip(&new_trip()).expect("start");
    let mut t = 0.0;
    g.bench_function("frames_of_10_samples_100hz", |b| {
        b.iter(|| {
            for _ in 0..FRAMES_PER_ITER {
                w.push_frame(t, black_box(&frame)).expect("push");
                t += 0.1;
            }
        })
    });
    w.flush().expect("flush");
    drop(w);
    g.finish();
}

fn list(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("list.db")).expect("open");
    db.write(|tx| -> rusqlite::Result<()> {
        let mut stmt = tx.prepare(
            "INSERT INTO trips (started_at, ended_at, state, method, distance_m, strides, steps,
                duration_s, final_e_m, final_n_m, final_u_m, gap_s)
             VALUES (?1, ?2, 'finished', 'ekf', ?3, ?4, ?5, ?6, 1.0, 2.0, 0.0, 0.0)",
        )?;
        for i in 0..10_000 {
            let start = 1.6e9 + 3600.0 * i as f64;
            stmt.execute(rusqlite::params![
                start,
                start + 1800.0,
                1.4 * i as f64,
                i,
                2 * i,
                1800.0
            ])?;
        }
        Ok(())
    })
    .expect("fill");
    let mut g = c.benchmark_group("list");
    g.bench_function("all_10000_trips", |b| {
        b.iter(|| {
            let rows = db.list_trips(10_000, 0).expect("list");
            assert_eq!(rows.len(), 10_000);
            black_box(rows)
        })
    });
    g.bench_function("page_50_of_10000", |b| {
        b.iter(|| black_box(db.list_trips(50, 5_000).expect("list")))
    });
    g.bench_function("open_and_list_all", |b| {
        b.iter_batched(
            || (),
            |_| {
                let db = Database::open(db.path()).expect("open");
                black_box(db.list_trips(10_000, 0).expect("list"))
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default();
    targets = ingest, list
}
criterion_main!(benches);
