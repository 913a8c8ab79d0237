//! The whole storage pipeline on a simulated walk: record frames and GPS live, finish with
//! the navigator's summary, reprocess with other methods, export an interrupted trip.

mod common;

use plasys_core::nav::{self, Method, NavConfig};
use plasys_core::protocol::{Decoder, SampleConverter};
use plasys_core::sim::{simulate, Gait, Scenario, SimWalk, WalkSpec};
use plasys_storage::export::{self, ExportOptions};
use plasys_storage::reprocess::{decode_trip, load_input_or_navigate, reprocess};
use plasys_storage::{Database, NewTrip, TripState};

const SAMPLES_PER_FRAME: usize = 10;

fn walk() -> SimWalk {
    let mut spec = WalkSpec::new(Scenario::Loop, 80.0, Gait::Normal, 7);
    spec.gps_outages = false;
    simulate(&spec).expect("simulate")
}

/// Records `frames` of the walk (arrival time = time of the frame's last sample) with the GPS
/// fixes up to then. Returns the writer, not finished.
fn record(db: &mut Database, sim: &SimWalk, frames: usize) -> plasys_storage::TripWriter {
    let mut w = db
        .start_trip(&NewTrip {
            started_at_unix_s: 1.75e9,
            device: Some(sim.device_info.clone()),
            user: None,
            method: Method::Ekf,
        })
        .expect("start");
    let period = 1.0 / f64::from(sim.device_info.sample_rate_hz);
    let mut gps = sim.gps.iter().peekable();
    for (k, f) in sim
        .frames(SAMPLES_PER_FRAME)
        .iter()
        .take(frames)
        .enumerate()
    {
        let arrival = ((k + 1) * SAMPLES_PER_FRAME - 1) as f64 * period;
        while let Some(fix) = gps.next_if(|g| g.t_s <= arrival) {
            w.push_gps(*fix).expect("gps");
        }
        w.push_frame(arrival, f).expect("frame");
    }
    w
}

#[test]
fn stored_frames_reprocess_to_the_live_result() {
    let sim = walk();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let w = record(&mut db, &sim, usize::MAX);
    let id = w.trip_id();
    // Live, the app decodes the notifications as they come and navigates the samples.
    let mut decoder = Decoder::for_device(&sim.device_info);
    let mut conv = SampleConverter::new(&sim.device_info).expect("converter");
    let mut live_samples = Vec::new();
    for f in sim.frames(SAMPLES_PER_FRAME) {
        decoder.push(&f);
        while let Some(r) = decoder.poll() {
            conv.convert(&r.expect("good frame"), &mut live_samples);
        }
    }
    assert_eq!(live_samples.len(), sim.samples.len());
    let cfg = NavConfig::default();
    // As the live session does: aligned to the module's sensors from its device info
    // (reprocessing aligns the same way).
    let live_cfg = cfg.clone().aligned_to(&sim.device_info);
    assert!(
        live_cfg.filter.gyro_lowpass_hz > 0.0 && live_cfg.filter.accel_delay_s > 0.0,
        "the thesis module's gyro is restored and lags what is left"
    );
    let live = nav::navigate(&live_cfg, &live_samples).expect("navigate live");
    w.finish(&live, 1.75e9 + 200.0).expect("finish");

    // The fixes come back as they were pushed, with the receiver's Doppler speed and course.
    let stored = db.gps_fixes(id).expect("fixes");
    assert!(stored.len() > 10, "{}", stored.len());
    assert!(stored.iter().all(|f| f.velocity.is_some()));
    assert_eq!(stored, sim.gps[..stored.len()].to_vec());

    // Lossless: the stored frames decode to exactly the samples navigated live.
    let decoded = decode_trip(&mut db, id).expect("decode");
    assert_eq!(decoded.frame_errors, 0);
    assert!(
        decoded.samples == live_samples,
        "stored frames decode differently"
    );

    // Reprocess with the same method gives the same result; with another, a new track.
    let same = reprocess(&mut db, id, &cfg, 1.75e9 + 300.0).expect("reprocess");
    assert!(
        same.summary == live,
        "reprocessing differs from the live result"
    );
    let other_cfg = NavConfig {
        method: Method::EkfSmoothed,
        ..Default::default()
    };
    let other = reprocess(&mut db, id, &other_cfg, 1.75e9 + 400.0).expect("reprocess 2");
    assert_eq!(other.summary.method, Method::EkfSmoothed);
    let tracks = db.tracks(id).expect("tracks");
    assert_eq!(tracks.len(), 3, "live kept, two reprocessings added");
    assert_eq!(tracks[0].source, "live");
    assert_eq!(tracks[2].method, "ekf-smoothed");
    // The trip row keeps the live summary.
    let row = db.trip_row(id).expect("row");
    assert_eq!(row.distance_m, Some(live.distance_m));
    // The stored track reads back as the navigator's summary.
    let t = db.track(tracks[0].id).expect("track");
    assert!(
        t.to_summary().expect("summary") == live,
        "stored track differs"
    );
    assert!(
        live.distance_m > 0.5 * sim.truth.distance_m,
        "{}",
        live.distance_m
    );
}

#[test]
fn interrupted_trip_is_exportable_and_reprocessable() {
    let sim = walk();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let total = sim.raw.len() / SAMPLES_PER_FRAME;
    let w = record(&mut db, &sim, total * 2 / 3);
    let id = w.trip_id();
    drop(w); // the app went away mid-walk
    assert_eq!(db.trip_row(id).expect("row").state, TripState::Interrupted);
    assert!(db.tracks(id).expect("tracks").is_empty());

    // Export navigates the stored frames on the fly (nothing stored) and anchors on GPS.
    let input = load_input_or_navigate(&mut db, id, &ExportOptions::default()).expect("input");
    assert_eq!(input.track.info.source, "unsaved");
    assert!(input.track.info.strides > 5);
    assert!(!input.gps.is_empty());
    let mut gpx = Vec::new();
    export::write_gpx(&input, &ExportOptions::default(), &mut gpx).expect("gpx");
    let doc = gpx::read(gpx.as_slice()).expect("gpx parses");
    assert_eq!(
        doc.tracks[0].segments[0].points.len(),
        input.track.points.len() + 1
    );
    assert!(
        db.tracks(id).expect("tracks").is_empty(),
        "export stores nothing"
    );

    let r = reprocess(&mut db, id, &NavConfig::default(), 1.75e9 + 100.0).expect("reprocess");
    assert_eq!(r.summary.strides, input.track.info.strides);
    assert_eq!(db.tracks(id).expect("tracks").len(), 1);
}
