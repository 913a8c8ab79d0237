//! The exported API from Rust: what the Kotlin and Python tests exercise, checked here too so
//! that `cargo test` catches a broken facade without the JVM.

use plasys_mobile::calibration::{CalibrationListener, CalibrationOutcome, CalibrationProgress};
use plasys_mobile::records::{
    ExportFormat, ExportOptions, GpsFixRecord, LinkStatusRecord, LivePosition, LiveStep,
    ModuleSource, SimulatedFaults, SimulatedWalk,
};
use plasys_mobile::{FusionState, GpsStatus, LiveTripListener, Plasys, PlasysError};
use std::sync::{Arc, Mutex};

fn simulated(distance_m: f64, pace: f64, seed: u64) -> ModuleSource {
    ModuleSource::Simulated {
        walk: sim_walk(distance_m, pace, seed),
    }
}

fn sim_walk(distance_m: f64, pace: f64, seed: u64) -> SimulatedWalk {
    SimulatedWalk {
        distance_m,
        seed,
        pace,
        feed_gps: true,
        faults: SimulatedFaults::default(),
        gps_until_s: None,
        module_seed: 7,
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
fn a_calibration_walk_on_the_simulated_module_produces_a_profile_of_that_module() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    assert!(!p.profile(None).expect("profile").calibrated);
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
    let last = seen.last().expect("progress");
    // The simulated GPS is good: almost every fix is used (the live path feeds the walk in
    // time order, like `plasys calibrate --simulate`).
    assert!(
        last.gps_rejected * 20 < last.gps_used,
        "{} used, {} rejected",
        last.gps_used,
        last.gps_rejected
    );
    let CalibrationOutcome::Calibrated {
        profile: got,
        trip_id,
    } = outcome
    else {
        panic!("the walk was refused: {outcome:?}");
    };
    assert_eq!(trip_id, walk.trip_id());
    assert!(got.calibrated && got.walks == 1);
    // The profile belongs to the simulated module (its device id), which is now paired.
    let module = p
        .trip(trip_id)
        .expect("trip")
        .trip
        .device_id
        .expect("device");
    assert_eq!(got.module, module);
    let profile = p.profile(None).expect("profile");
    assert_eq!(
        (profile.module.as_str(), profile.walks, profile.calibrated),
        (module.as_str(), 1, true)
    );
    assert!(profile.scales[0].sigma < 0.01, "{profile:?}");
    // Another module has nothing learned.
    assert!(
        !p.profile(Some("0011223344556677".into()))
            .expect("other")
            .calibrated
    );
    assert!(matches!(
        p.profile(Some("not a module".into())),
        Err(PlasysError::InvalidInput { .. })
    ));
}

#[test]
fn a_calibration_walk_without_gps_is_refused_with_its_reason() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    let mut w = sim_walk(60.0, 50.0, 3);
    w.feed_gps = false;
    let walk = Arc::clone(&p)
        .start_calibration_walk(
            ModuleSource::Simulated { walk: w },
            Box::new(ProgressRef(Arc::new(Progress::default()))),
        )
        .expect("start");
    assert!(walk.wait_walk_finished(60.0));
    match walk.finish().expect("finish") {
        CalibrationOutcome::Refused { reason, trip_id } => {
            assert_eq!(trip_id, walk.trip_id());
            assert_eq!(reason, "no usable GPS fix");
        }
        o => panic!("a walk without GPS was accepted: {o:?}"),
    }
    let profile = p.profile(None).expect("profile");
    assert!(!profile.calibrated);
    assert_eq!(profile.walks_refused, 1);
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
    let stored = p.profile(None).expect("profile");
    assert_eq!((stored.walks, stored.scales.len()), (1, 1));
    assert!((stored.scales[0].scale - profile.scales[0].scale).abs() < 1e-12);
    assert!(matches!(
        p.calibrate_known_distance(s.trip_id, 5.0, 0.1),
        Err(PlasysError::InvalidInput { .. })
    ));
    assert!(!p.reset_profile(None).expect("reset").calibrated);
    assert!(!p.profile(None).expect("profile").calibrated);
}

#[derive(Default)]
struct FusionSeen {
    statuses: Mutex<Vec<GpsStatus>>,
    positions: Mutex<Vec<LivePosition>>,
}
struct FusionRef(Arc<FusionSeen>);
impl LiveTripListener for FusionRef {
    fn on_position(&self, p: LivePosition) {
        self.0.positions.lock().expect("lock").push(p);
    }
    fn on_step(&self, _s: LiveStep) {}
    fn on_link_status(&self, _s: LinkStatusRecord) {}
    fn on_gps_fix(&self, _f: GpsFixRecord) {}
    fn on_gps_status(&self, s: GpsStatus) {
        self.0.statuses.lock().expect("lock").push(s);
    }
}

fn kind(f: &FusionState) -> &'static str {
    match f {
        FusionState::Off => "off",
        FusionState::Waiting => "waiting",
        FusionState::Fusing { .. } => "fusing",
        FusionState::Coasting { .. } => "coasting",
    }
}

/// Runs a simulated live trip; returns what the listener saw and the summary.
fn live_trip(
    p: &Plasys,
    walk: SimulatedWalk,
) -> (
    Vec<GpsStatus>,
    Vec<LivePosition>,
    plasys_mobile::records::TripSummary,
    Vec<LivePosition>,
) {
    let seen = Arc::new(FusionSeen::default());
    let trip = p
        .start_live_trip(
            ModuleSource::Simulated { walk },
            Box::new(FusionRef(Arc::clone(&seen))),
        )
        .expect("start");
    assert!(trip.wait_walk_finished(120.0));
    let s = trip.stop().expect("stop");
    let statuses = seen.statuses.lock().expect("lock").clone();
    let positions = seen.positions.lock().expect("lock").clone();
    (statuses, positions, s, trip.fused_track())
}

#[test]
fn live_gps_fusion_places_the_trip_coasts_through_an_outage_and_beats_foot_navigation_alone() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    let (distance_m, pace, seed) = (500.0, 40.0, 11);
    // Good GPS for the first 150 s, then an outage to the end (about 230 s more).
    let mut walk = sim_walk(distance_m, pace, seed);
    walk.gps_until_s = Some(150.0);
    let (statuses, positions, fused, track) = live_trip(&p, walk.clone());

    // The status sequence: waiting for good GPS, using it, then coasting once it is gone.
    let mut kinds: Vec<&str> = Vec::new();
    for s in &statuses {
        let k = kind(&s.fusion);
        if kinds.last() != Some(&k) {
            kinds.push(k);
        }
    }
    assert_eq!(
        kinds,
        ["off", "waiting", "fusing", "coasting"],
        "{statuses:?}"
    );
    let last = statuses.last().expect("status");
    assert!(last.accepted > 100, "{last:?}");
    assert!(last.rejected * 10 < last.accepted, "{last:?}");
    assert!(!last.profile_applied);
    assert!(fused.fused && fused.gps_accepted == last.accepted);

    // The distance the listener saw last is the stored one, and positions are on Earth.
    let final_pos = positions.last().expect("positions");
    assert_eq!(final_pos.distance_m, fused.nav.distance_m);
    let stored = p.list_trips(0, 1).expect("list");
    assert_eq!(stored[0].distance_m, Some(fused.nav.distance_m));
    let (lat, lon) = (
        final_pos.lat_deg.expect("placed"),
        final_pos.lon_deg.expect("placed"),
    );
    assert!(final_pos.sigma_east_m > 0.0);

    // The positions delivered before the fusion laid the trip on GPS were in the foot
    // navigation's frame: the anchoring revised them (counted in the status), and the
    // revised track has every fused stride on Earth, the last one where the listener saw it.
    let revision = statuses.iter().map(|s| s.track_revision).max();
    assert!(revision >= Some(1), "{statuses:?}");
    let before_anchoring = positions.iter().filter(|q| q.lat_deg.is_none()).count();
    assert!(before_anchoring > 0, "no position before anchoring");
    // One per stride of the navigator (its first, the start, is the fusion's first).
    assert!(
        (track.len() as i64 - i64::from(fused.nav.strides)).abs() <= 2,
        "{} fused strides, {} strides",
        track.len(),
        fused.nav.strides
    );
    assert!(track
        .iter()
        .all(|q| q.lat_deg.is_some() && q.lon_deg.is_some()));
    assert!(track.windows(2).all(|w| w[0].t_s < w[1].t_s));
    let last_fused = track.last().expect("track");
    let shown = positions
        .iter()
        .rev()
        .find(|q| q.t_s == last_fused.t_s)
        .expect("the last fused stride was delivered");
    assert!(
        (shown.east_m - last_fused.east_m).hypot(shown.north_m - last_fused.north_m) < 1e-3,
        "{shown:?} vs {last_fused:?}"
    );

    // Truth: the same simulated walk.
    let mut spec = plasys_core::sim::WalkSpec::new(
        plasys_core::sim::Scenario::Straight,
        distance_m,
        plasys_core::sim::Gait::Normal,
        seed,
    );
    spec.module_seed = Some(7);
    let truth = plasys_core::sim::simulate(&spec).expect("sim");
    let frame = plasys_core::geo::LocalFrame::new(plasys_core::geo::GeoPoint {
        lat_deg: truth.gps_origin[0],
        lon_deg: truth.gps_origin[1],
        alt_m: truth.gps_origin[2],
    });
    let start = truth.truth.path_m[0];
    let end = *truth.truth.path_m.last().expect("path");
    let enu = frame.to_enu(plasys_core::geo::GeoPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: truth.gps_origin[2],
    });
    let fused_err = (enu[0] - end[1]).hypot(enu[1] - end[2]);

    // While GPS is good, the live positions stay within the GPS's own error of the truth.
    let path = &truth.truth.path_m;
    let mut worst_with_gps: f64 = 0.0;
    for q in positions.iter().filter(|q| q.t_s <= 150.0) {
        if let (Some(lat_deg), Some(lon_deg)) = (q.lat_deg, q.lon_deg) {
            let e = frame.to_enu(plasys_core::geo::GeoPoint {
                lat_deg,
                lon_deg,
                alt_m: truth.gps_origin[2],
            });
            let i = path.partition_point(|r| r[0] < q.t_s).min(path.len() - 1);
            worst_with_gps = worst_with_gps.max((e[0] - path[i][1]).hypot(e[1] - path[i][2]));
        }
    }
    assert!(
        worst_with_gps > 0.0 && worst_with_gps < 10.0,
        "live error with GPS up to {worst_with_gps:.2} m (GPS sigma {:.2} m)",
        truth.truth.gps_sigma_m
    );

    // Foot navigation alone: the same walk without GPS, from the true start.
    let mut alone = walk;
    alone.feed_gps = false;
    let (st_alone, _, ins, track_alone) = live_trip(&p, alone);
    assert!(!ins.fused);
    assert!(track_alone.is_empty());
    assert!(st_alone.iter().all(|s| s.fusion == FusionState::Off));
    let d = [ins.nav.final_east_m, ins.nav.final_north_m];
    let ins_err = (d[0] - (end[1] - start[1])).hypot(d[1] - (end[2] - start[2]));
    eprintln!("end error: fused {fused_err:.2} m, foot navigation alone {ins_err:.2} m");
    assert!(
        fused_err < ins_err,
        "fused {fused_err:.2} m vs foot navigation alone {ins_err:.2} m"
    );
    assert!(fused_err < 0.05 * distance_m, "{fused_err:.2} m");
}

#[test]
fn the_phones_doppler_speed_and_course_are_stored_with_its_fix_and_bad_ones_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = Plasys::open(dir.path().display().to_string()).expect("open");
    let mut walk = sim_walk(10.0, 50.0, 4);
    walk.feed_gps = false; // only the phone's fixes below
    let trip = p
        .start_live_trip(
            ModuleSource::Simulated { walk },
            Box::new(LastRef(Arc::new(Last::default()))),
        )
        .expect("start");
    let fix = GpsFixRecord {
        t_s: 1.0,
        lat_deg: 41.178,
        lon_deg: -8.608,
        alt_m: 120.0,
        h_acc_m: 4.0,
        speed_mps: Some(1.4),
        speed_acc_mps: Some(0.1),
        bearing_deg: Some(87.5),
        bearing_acc_deg: Some(6.0),
    };
    trip.push_gps(fix).expect("a fix with its velocity");
    let bad = GpsFixRecord {
        t_s: 2.0,
        speed_mps: Some(f64::NAN),
        ..fix
    };
    match trip.push_gps(bad) {
        Err(PlasysError::InvalidInput { reason }) => {
            assert!(
                reason.contains("speed_mps") && reason.contains("NaN"),
                "{reason}"
            );
        }
        other => panic!("a NaN speed was not refused: {other:?}"),
    }
    // Without a velocity, as before.
    trip.push_gps_now(41.1781, -8.608, 120.0, 4.0)
        .expect("a plain fix");
    assert!(trip.wait_walk_finished(60.0));
    let s = trip.stop().expect("stop");
    let stored = p.gps_fixes(s.trip_id).expect("fixes");
    assert_eq!(stored.len(), 2, "{stored:?}");
    let (with, plain): (Vec<_>, Vec<_>) = stored.into_iter().partition(|f| f.t_s == 1.0);
    assert_eq!(with, vec![fix]);
    assert_eq!(plain[0].speed_mps, None);
    assert_eq!(plain[0].bearing_deg, None);
    p.shutdown().expect("shutdown");
}
