//! The exported API from Rust: what the Kotlin and Python tests exercise, checked here too so
//! that `cargo test` catches a broken facade without the JVM.

use plasys_mobile::calibration::{CalibrationListener, CalibrationOutcome, CalibrationProgress};
use plasys_mobile::records::{
    ExportFormat, ExportOptions, GpsFixRecord, LinkStatusRecord, LivePosition, LiveStep,
    ModuleSource, SimulatedFaults, SimulatedWalk,
};
use plasys_mobile::{GpsStatus, LiveTripListener, Plasys, PlasysError};
use std::sync::{Arc, Mutex};

fn simulated(distance_m: f64, pace: f64, seed: u64) -> ModuleSource {
    ModuleSource::Simulated {
        walk: SimulatedWalk {
            distance_m,
            seed,
            pace,
            feed_gps: true,
            faults: SimulatedFaults::default(),
        },
    }
}

#[derive(Default)]
struct Last(Mutex<Option<f64>>);
struct LastRef(Arc<Last>);
impl LiveTripListener for LastRef {
    fn on_position(&self, p: LivePosition) {
        *self.0 .0.lock().expect("lock") = Some(p.distance_m);
    }
    fn on_step(&self, _s: LiveStep) {}
    fn on_link_status(&self, _s: LinkStatusRecord) {}
    fn on_gps_fix(&self, _f: GpsFixRecord) {}
    fn on_gps_status(&self, _s: GpsStatus) {}
}

#[test]
fn a_simulated_trip_is_stored_with_the_distance_the_listener_saw() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    let last = Arc::new(Last::default());
    let trip = p
        .start_live_trip(
            simulated(10.0, 50.0, 3),
            Box::new(LastRef(Arc::clone(&last))),
        )
        .expect("start");
    assert!(matches!(
        p.start_live_trip(simulated(10.0, 50.0, 3), Box::new(LastRef(Arc::clone(&last)))),
        Err(PlasysError::AlreadyRecording { trip_id: Some(id) }) if id == trip.trip_id()
    ));
    assert!(trip.wait_walk_finished(60.0));
    let s = trip.stop().expect("stop");
    assert_eq!(*last.0.lock().expect("lock"), Some(s.nav.distance_m));
    let listed = p.list_trips(0, 10).expect("list");
    assert_eq!(listed[0].distance_m, Some(s.nav.distance_m));
    let gpx = p
        .export_trip(s.trip_id, ExportFormat::Gpx, ExportOptions::default())
        .expect("gpx");
    assert!(gpx.contains("<trkpt"), "{gpx:.200}");
    p.shutdown().expect("shutdown");
    assert!(matches!(p.trip_count(), Err(PlasysError::Closed { .. })));
}

#[derive(Default)]
struct Progress(Mutex<Vec<CalibrationProgress>>);
struct ProgressRef(Arc<Progress>);
impl CalibrationListener for ProgressRef {
    fn on_progress(&self, p: CalibrationProgress) {
        self.0 .0.lock().expect("lock").push(p);
    }
}

#[test]
fn a_guided_calibration_walk_runs_on_the_simulated_module_and_its_outcome_is_stored() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    assert!(!p.profile().expect("profile").calibrated);
    let progress = Arc::new(Progress::default());
    let walk = Arc::clone(&p)
        .start_calibration_walk(
            simulated(400.0, 40.0, 7),
            Box::new(ProgressRef(Arc::clone(&progress))),
        )
        .expect("start");
    assert!(walk.wait_walk_finished(120.0));
    let outcome = walk.finish().expect("finish");
    assert!(matches!(walk.finish(), Err(PlasysError::Closed { .. })));
    let seen = progress.0.lock().expect("lock").clone();
    assert!(seen.len() > 100, "{} progress updates", seen.len());
    assert!(
        seen.windows(2).all(|w| w[0].elapsed_s <= w[1].elapsed_s),
        "progress in time order"
    );
    let profile = p.profile().expect("profile");
    match outcome {
        CalibrationOutcome::Calibrated {
            profile: got,
            trip_id,
        } => {
            assert_eq!(trip_id, walk.trip_id());
            assert!(got.calibrated && got.walks == 1);
            assert_eq!((profile.walks, profile.calibrated), (1, true));
        }
        CalibrationOutcome::Refused { reason, trip_id } => {
            // The learning layer's verdict (its gate and targets); the refusal is kept.
            assert_eq!(trip_id, walk.trip_id());
            assert!(!reason.is_empty());
            assert_eq!(profile.walks_refused, 1);
            assert!(!profile.calibrated);
        }
    }
}

#[test]
fn a_known_distance_walk_on_the_simulated_module_produces_a_profile() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    let trip = p
        .start_live_trip(
            simulated(40.0, 50.0, 9),
            Box::new(LastRef(Arc::new(Last::default()))),
        )
        .expect("start");
    assert!(trip.wait_walk_finished(60.0));
    let s = trip.stop().expect("stop");
    let profile = p
        .calibrate_known_distance(s.trip_id, 40.0, 0.1)
        .expect("calibrate");
    assert!(profile.calibrated, "{profile:?}");
    assert_eq!(profile.walks, 1);
    assert_eq!(profile.scales.len(), 1);
    let stored = p.profile().expect("profile");
    assert_eq!((stored.walks, stored.scales.len()), (1, 1));
    assert!((stored.scales[0].scale - profile.scales[0].scale).abs() < 1e-12);
    assert!(matches!(
        p.calibrate_known_distance(s.trip_id, 5.0, 0.1),
        Err(PlasysError::InvalidInput { .. })
    ));
    assert!(!p.reset_profile().expect("reset").calibrated);
    assert!(!p.profile().expect("profile").calibrated);
}
