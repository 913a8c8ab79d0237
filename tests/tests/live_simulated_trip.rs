//! End to end on the simulated shoe module, through the facade's live session. A 1 s
//! disconnect mid-walk is backfilled from the module's 8 s ring buffer: no sample lost, the
//! distance that of the clean walk (within 0.5 %). A 30 m walk with 2 % of the notifications
//! lost and a 10 s disconnect (longer than the buffer): the trip is stored and finished, the
//! gap (what the buffer could not hold) and the lost samples are recorded, the listener hears
//! positions, steps and the link going down and up, and the distance is what the samples that
//! arrived support (the gap's distance is not invented).
//!
//! Runs on tokio's paused clock: the module plays at real pace in virtual time, instantly.

use plasys_core::link::simulated::{Faults, Outage};
use plasys_mobile::{
    run_simulated_trip_async, LinkState, LinkStatus, PositionUpdate, SimulatedTripOptions,
    StepUpdate, TripListener, TripResult,
};
use plasys_storage::{Database, DecoderEventKind, TripState};
use std::sync::{Arc, Mutex};

#[derive(Default)]
struct Recorder {
    positions: Mutex<Vec<PositionUpdate>>,
    steps: Mutex<Vec<StepUpdate>>,
    links: Mutex<Vec<LinkStatus>>,
    gps: Mutex<Vec<plasys_core::GpsFix>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl TripListener for Recorder {
    fn on_position(&self, u: PositionUpdate) {
        lock(&self.positions).push(u);
    }
    fn on_step(&self, s: StepUpdate) {
        lock(&self.steps).push(s);
    }
    fn on_link_status(&self, l: LinkStatus) {
        lock(&self.links).push(l);
    }
    fn on_gps_fix(&self, f: plasys_core::GpsFix) {
        lock(&self.gps).push(f);
    }
}

const OUTAGE_AT_S: f64 = 7.0;
/// Longer than the simulated module's 8 s buffer.
const OUTAGE_FOR_S: f64 = 10.0;
/// What the module's ring buffer holds, s (`SimOptions::default().backfill_s`).
const BUFFER_S: f64 = 8.0;

fn options(faults: Faults) -> SimulatedTripOptions {
    options_m(10.0, faults)
}

fn options_m(distance_m: f64, faults: Faults) -> SimulatedTripOptions {
    let mut o = SimulatedTripOptions::new(distance_m, 11);
    o.faults = faults;
    o
}

async fn run(db: &std::path::Path, faults: Faults) -> (TripResult, Arc<Recorder>) {
    run_m(db, 10.0, faults).await
}

async fn run_m(
    db: &std::path::Path,
    distance_m: f64,
    faults: Faults,
) -> (TripResult, Arc<Recorder>) {
    let rec = Arc::new(Recorder::default());
    let r = run_simulated_trip_async(db, &options_m(distance_m, faults), rec.clone())
        .await
        .expect("simulated trip");
    (r, rec)
}

#[tokio::test(start_paused = true)]
async fn a_disconnect_shorter_than_the_buffer_is_backfilled_and_loses_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");
    let (clean, _) = run(&db_path, Faults::default()).await;
    let faults = Faults {
        outages: vec![Outage {
            at_s: OUTAGE_AT_S,
            for_s: 1.0,
        }],
        seed: 5,
        ..Faults::default()
    };
    let (r, rec) = run(&db_path, faults).await;
    assert_eq!(r.link.disconnects, 1, "{:?}", r.link);
    assert_eq!(r.link.reconnects, 1, "{:?}", r.link);
    assert!(r.link.downtime_s >= 1.0, "{:?}", r.link);
    assert_eq!(r.link.lost_samples, 0, "{:?}", r.link);
    assert_eq!(r.link.gaps, 0, "{:?}", r.link);
    assert_eq!(r.link.samples, clean.link.samples, "{:?}", r.link);
    assert!(r.summary.gap_s < 0.05, "gap {}", r.summary.gap_s);
    let (d, d0) = (r.summary.distance_m, clean.summary.distance_m);
    assert!(
        (d - d0).abs() <= 0.005 * d0,
        "distance {d:.3} m vs clean {d0:.3} m"
    );
    let db = Database::open(&db_path).expect("open");
    let events = db.decoder_events(r.trip_id).expect("events");
    let count = |k: DecoderEventKind| events.iter().filter(|e| e.kind == k).count();
    assert_eq!(count(DecoderEventKind::Disconnect), 1, "{events:?}");
    assert_eq!(count(DecoderEventKind::Reconnect), 1, "{events:?}");
    assert_eq!(count(DecoderEventKind::Gap), 0, "{events:?}");
    let positions = lock(&rec.positions).clone();
    assert!(positions.windows(2).all(|w| w[0].t_s <= w[1].t_s));
}

#[tokio::test(start_paused = true)]
async fn a_disconnect_longer_than_the_buffer_is_recorded_with_its_gap() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");

    let (clean, _) = run_m(&db_path, 30.0, Faults::default()).await;
    let faults = Faults {
        loss_pct: 2.0,
        outages: vec![Outage {
            at_s: OUTAGE_AT_S,
            for_s: OUTAGE_FOR_S,
        }],
        seed: 5,
        ..Faults::default()
    };
    let (r, rec) = run_m(&db_path, 30.0, faults).await;
    eprintln!("clean: {:?}\n{:?}", clean.link, clean.summary.distance_m);
    eprintln!(
        "faulty: {:?}\nsummary distance {:.2} m gap {:.2} s steps {} strides {} duration {:.1}",
        r.link,
        r.summary.distance_m,
        r.summary.gap_s,
        r.summary.steps,
        r.summary.strides,
        r.summary.duration_s
    );

    // The clean run is the reference for what navigation makes of this walk.
    assert_eq!(clean.link.disconnects, 0);
    assert_eq!(clean.link.lost_samples, 0);
    assert!(
        clean.summary.gap_s < 0.05,
        "clean gap {}",
        clean.summary.gap_s
    );
    assert!(
        (clean.summary.distance_m - 30.0).abs() < 2.0,
        "clean distance {:.2} m",
        clean.summary.distance_m
    );

    // The link: one drop, one return, samples lost to both faults.
    assert_eq!(r.link.disconnects, 1, "{:?}", r.link);
    assert_eq!(r.link.reconnects, 1, "{:?}", r.link);
    assert!(!r.link.lost);
    assert!(
        r.link.downtime_s >= OUTAGE_FOR_S && r.link.downtime_s < OUTAGE_FOR_S + 0.6,
        "downtime {:.2} s",
        r.link.downtime_s
    );
    // At 100 Hz the outage costs what the 8 s buffer could not hold, about 200 samples; 2 %
    // loss some more.
    assert!(r.link.lost_samples >= 180, "{:?}", r.link);

    // The gap is in the summary: at least the outage beyond the buffer, not the whole trip.
    let gap = r.summary.gap_s;
    let beyond = OUTAGE_FOR_S - BUFFER_S;
    assert!(
        (beyond * 0.9..beyond + 1.5).contains(&gap),
        "gap_s {gap:.2}"
    );
    // Distance: about the clean run's minus what was walked in the gap (~1.3 m/s), never more
    // than the clean run plus noise: nothing is invented across the gap.
    let d = r.summary.distance_m;
    assert!(
        d <= clean.summary.distance_m + 0.5,
        "distance {d:.2} m vs clean {:.2}",
        clean.summary.distance_m
    );
    assert!(
        d >= 30.0 - 1.3 * gap - 3.0,
        "distance {d:.2} m, gap {gap:.2} s"
    );

    // Stored: finished, with its summary, frames and the link events.
    let mut db = Database::open(&db_path).expect("open");
    let row = db.trip_row(r.trip_id).expect("trip row");
    assert_eq!(row.state, TripState::Finished);
    let frames = db.frames(r.trip_id).expect("frames");
    assert_eq!(frames.len() as u64, r.link.notifications);
    let events = db.decoder_events(r.trip_id).expect("events");
    let count = |k: DecoderEventKind| events.iter().filter(|e| e.kind == k).count();
    assert_eq!(count(DecoderEventKind::Disconnect), 1, "{events:?}");
    assert_eq!(count(DecoderEventKind::Reconnect), 1, "{events:?}");
    assert!(count(DecoderEventKind::Gap) >= 1, "{events:?}");
    let stored = db
        .latest_track(r.trip_id)
        .expect("track")
        .and_then(|t| t.to_summary())
        .expect("stored summary");
    assert!((stored.distance_m - d).abs() < 1e-9);
    assert!((stored.gap_s - gap).abs() < 1e-9);
    let gps = db.gps_fixes(r.trip_id).expect("gps");
    assert!(!gps.is_empty(), "the simulated phone's GPS was fed in");
    assert_eq!(
        lock(&rec.gps).len(),
        gps.len(),
        "the listener saw every stored fix"
    );

    // The listener heard it all.
    let positions = lock(&rec.positions).clone();
    // A listener slower than the updates gets the newest position and the ones in between are
    // counted as coalesced (by design: the map wants the newest); on a loaded machine that is
    // most of them at this pace. Delivered + coalesced is every position the trip produced.
    let produced = positions.len() as u64 + r.listener.positions_coalesced;
    assert!(
        !positions.is_empty() && produced >= 5,
        "{} positions delivered, {} coalesced",
        positions.len(),
        r.listener.positions_coalesced
    );
    assert!(positions.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    let last = positions.last().expect("a position");
    assert!(
        (last.distance_m - d).abs() < 0.5,
        "{} vs {d}",
        last.distance_m
    );
    assert!(!lock(&rec.steps).is_empty());
    let links = lock(&rec.links).clone();
    assert!(matches!(
        links.first().map(|l| &l.state),
        Some(LinkState::Connected { .. })
    ));
    assert!(links
        .iter()
        .any(|l| matches!(l.state, LinkState::Reconnecting { .. })));
    assert!(matches!(
        links.last().map(|l| &l.state),
        Some(LinkState::Connected { .. })
    ));
    assert!(links.iter().any(|l| l.lost_samples > 0));
}

#[tokio::test(start_paused = true)]
async fn corrupt_and_duplicated_notifications_do_not_break_the_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");
    let faults = Faults {
        corrupt_pct: 3.0,
        duplicate_pct: 3.0,
        jitter_s: 0.02,
        seed: 9,
        ..Faults::default()
    };
    let (r, _) = run(&db_path, faults).await;
    assert!(r.link.corrupt_frames > 0, "{:?}", r.link);
    assert!(
        r.summary.distance_m > 6.0 && r.summary.distance_m < 12.0,
        "{:?}",
        r.summary.distance_m
    );
    let db = Database::open(&db_path).expect("open");
    assert_eq!(
        db.trip_row(r.trip_id).expect("row").state,
        TripState::Finished
    );
}

#[tokio::test(start_paused = true)]
async fn a_session_dropped_without_stop_leaves_the_trip_interrupted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db_path = dir.path().join("trips.db");
    let s = plasys_mobile::SimulatedSession::start(
        &db_path,
        &options(Faults::default()),
        Arc::new(plasys_mobile::NoListener),
    )
    .await
    .expect("start");
    let trip = s.session.trip_id();
    tokio::time::sleep(std::time::Duration::from_secs(3)).await;
    drop(s);
    // The pipeline notices, closes the link and marks the trip.
    let mut state = None;
    for _ in 0..100 {
        // Real time for the writer thread; the runtime keeps running the pipeline meanwhile.
        tokio::task::spawn_blocking(|| std::thread::sleep(std::time::Duration::from_millis(50)))
            .await
            .expect("sleep");
        let db = Database::open(&db_path).expect("open");
        let st = db.trip_row(trip).expect("row").state;
        if st != TripState::Recording {
            state = Some(st);
            break;
        }
    }
    assert_eq!(state, Some(TripState::Interrupted));
}
