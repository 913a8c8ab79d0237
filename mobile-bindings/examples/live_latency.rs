//! Measures the live pipeline's latency: notification arrival -> the listener's position
//! update, on the simulated module, and prints p50 / p99 / max.
//!
//! ```text
//! cargo run --release -p plasys-mobile --example live_latency -- [DISTANCE_M] [PACE]
//! ```
//! Defaults: a 30 m walk at real pace (100 Hz, 4 samples per frame, 20-byte notifications:
//! 100 notifications/s). PACE 10 plays it ten times faster (1000 notifications/s).

use plasys_core::nav::{NavConfig, Navigator};
use plasys_core::protocol::{Decoder, SampleConverter};
use plasys_mobile::{run_simulated_trip_async, NoListener, SimulatedTripOptions};
use std::sync::Arc;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let distance_m: f64 = args.next().map_or(Ok(30.0), |s| s.parse())?;
    let pace: f64 = args.next().map_or(Ok(1.0), |s| s.parse())?;
    let dir = tempfile::tempdir()?;
    let db = dir.path().join("bench.db");
    let mut opts = SimulatedTripOptions::new(distance_m, 1);
    opts.pace = pace;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let r = rt.block_on(run_simulated_trip_async(&db, &opts, Arc::new(NoListener)))?;
    let l = &r.listener;
    println!(
        "live latency (notification arrival -> listener position update), {distance_m} m walk at pace {pace}x:"
    );
    println!(
        "  notifications {}  positions delivered {}  coalesced {}",
        r.link.notifications, l.positions_delivered, l.positions_coalesced
    );
    println!(
        "  p50 {} us   p99 {} us   max {} us   (target p99 < 2000 us)",
        l.latency_p50_us, l.latency_p99_us, l.latency_max_us
    );
    println!(
        "  of which decoding + navigation (arrival -> queued for the listener): p50 {} us   p99 {} us",
        l.pipeline_p50_us, l.pipeline_p99_us
    );
    println!(
        "  trip: {:.2} m, {} steps, {:.1} s",
        r.summary.distance_m, r.summary.steps, r.duration_s
    );

    // The same notifications, replayed on one thread with no waiting: the pipeline's own work
    // per notification (decode, convert, navigate), without any thread wake-up.
    let mut db = plasys_storage::Database::open(&db)?;
    let frames = db.frames(r.trip_id)?;
    let mut dec = Decoder::for_device(&r.device_info);
    let mut conv = SampleConverter::new(&r.device_info)?;
    let mut nav = Navigator::new(NavConfig::default())?;
    let (mut samples, mut events) = (Vec::new(), Vec::new());
    let mut per_chunk_ns: Vec<u128> = Vec::with_capacity(frames.len());
    for f in &frames {
        let t = Instant::now();
        dec.push(&f.data);
        while let Some(fr) = dec.poll() {
            if let Ok(fr) = fr {
                samples.clear();
                conv.convert(&fr, &mut samples);
                for s in &samples {
                    events.clear();
                    nav.push(s, &mut events)?;
                }
            }
        }
        per_chunk_ns.push(t.elapsed().as_nanos());
    }
    if per_chunk_ns.is_empty() {
        return Ok(());
    }
    per_chunk_ns.sort_unstable();
    let q = |p: f64| per_chunk_ns[((per_chunk_ns.len() - 1) as f64 * p).round() as usize];
    println!(
        "  compute per notification (replayed, one thread): p50 {:.1} us   p99 {:.1} us   max {:.1} us",
        q(0.5) as f64 / 1e3,
        q(0.99) as f64 / 1e3,
        q(1.0) as f64 / 1e3
    );
    Ok(())
}
