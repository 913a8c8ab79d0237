//! Decoder throughput: `cargo bench -p plasys-core --bench decoder`.
//!
//! A 100 Hz stream (10 samples a frame) cut into 20-byte and 244-byte notifications, pushed
//! notification by notification as the link would; reported as MB/s (bytes) and samples/s.

// criterion_group! generates an undocumented `pub fn` in this bench binary.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use plasys_core::protocol::{
    notify_chunks, Decoder, DeviceInfo, Encoder, RawSample, SampleConverter,
};
use std::hint::black_box;

const SAMPLES: usize = 100_000;

fn stream(samples_per_frame: usize) -> Vec<u8> {
    let samples: Vec<RawSample> = (0..SAMPLES)
        .map(|k| {
            let v = (k % 4000) as i16 - 2000;
            RawSample {
                accel: [v, -v, 256],
                gyro: [v / 3, 7, -v],
                fsr_heel: (k % 1024) as u16,
                fsr_toe: 1023 - (k % 1024) as u16,
            }
        })
        .collect();
    Encoder::new(100.0)
        .with_samples_per_frame(samples_per_frame)
        .encode(0, &samples)
}

fn decode(notes: &[Vec<u8>]) -> u64 {
    let mut d = Decoder::with_sample_rate(100.0);
    let mut n = 0u64;
    for c in notes {
        d.push(c);
        while let Some(ev) = d.poll() {
            if let Ok(f) = ev {
                n += f.samples.len() as u64;
            }
        }
    }
    n
}

fn bench(c: &mut Criterion) {
    for per_frame in [10usize, 32] {
        let bytes = stream(per_frame);
        for mtu in [20usize, 244] {
            let notes = notify_chunks(&bytes, mtu);
            let id = format!("{per_frame}spf/mtu{mtu}");
            let mut g = c.benchmark_group("decode_bytes");
            g.throughput(Throughput::Bytes(bytes.len() as u64));
            g.bench_with_input(BenchmarkId::from_parameter(&id), &notes, |b, n| {
                b.iter(|| assert_eq!(decode(black_box(n)), SAMPLES as u64))
            });
            g.finish();
            let mut g = c.benchmark_group("decode_samples");
            g.throughput(Throughput::Elements(SAMPLES as u64));
            g.bench_with_input(BenchmarkId::from_parameter(&id), &notes, |b, n| {
                b.iter(|| assert_eq!(decode(black_box(n)), SAMPLES as u64))
            });
            g.finish();
        }
    }

    // Decode and convert to SI: what the live session does per notification.
    let info = DeviceInfo::thesis_module([0; 8]);
    let notes = notify_chunks(&stream(10), 20);
    let mut g = c.benchmark_group("decode_convert_samples");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("10spf/mtu20", |b| {
        b.iter(|| {
            let mut d = Decoder::for_device(&info);
            let mut conv = match SampleConverter::new(&info) {
                Ok(c) => c,
                Err(e) => panic!("thesis module device info is valid: {e}"),
            };
            let mut out = Vec::with_capacity(SAMPLES);
            for n in black_box(&notes) {
                d.push(n);
                while let Some(ev) = d.poll() {
                    if let Ok(f) = ev {
                        conv.convert(&f, &mut out);
                    }
                }
            }
            assert_eq!(out.len(), SAMPLES);
            out
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
