//! Navigation throughput: the EKF over a simulated 100 m walk at 400 Hz (criterion).
//! `plasys bench --json` reports the same kind of number on a real recording.
// criterion_group! generates an undocumented `pub fn` in this bench binary.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plasys_core::nav::{navigate, Method, NavConfig};
use plasys_core::sim::{simulate, Gait, Scenario, WalkSpec};

fn bench_nav(c: &mut Criterion) {
    let mut spec = WalkSpec::new(Scenario::Turns, 100.0, Gait::Normal, 1);
    spec.rate_hz = 400.0;
    let Ok(walk) = simulate(&spec) else {
        return;
    };
    let mut g = c.benchmark_group("navigate");
    g.throughput(Throughput::Elements(walk.samples.len() as u64));
    g.sample_size(10);
    for m in [Method::Ekf, Method::EkfSmoothed] {
        let cfg = NavConfig {
            method: m,
            ..NavConfig::default()
        };
        g.bench_function(m.name(), |b| b.iter(|| navigate(&cfg, &walk.samples)));
    }
    g.finish();
}

criterion_group!(benches, bench_nav);
criterion_main!(benches);
