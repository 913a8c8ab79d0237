//! Review: listing with paging, detail, devices, users, calibration walks, extra tracks.

mod common;

use common::*;
use plasys_core::nav::Method;
use plasys_core::protocol::DeviceInfo;
use plasys_storage::{Database, DecoderEvent, DecoderEventKind, NewTrip, StorageError, TripState};
use proptest::prelude::*;

#[test]
fn list_is_newest_first_with_paging() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    // Started out of order; two with the same start time (then the larger id first).
    let starts = [5.0, 1.0, 3.0, 3.0, 9.0];
    let ids: Vec<i64> = starts
        .iter()
        .map(|s| finished_trip(&mut db, 1.7e9 + s, 2, 2))
        .collect();
    let all = db.list_trips(100, 0).expect("list");
    let got: Vec<i64> = all.iter().map(|r| r.id).collect();
    assert_eq!(got, [ids[4], ids[0], ids[3], ids[2], ids[1]]);
    let page: Vec<i64> = db
        .list_trips(2, 2)
        .expect("page")
        .iter()
        .map(|r| r.id)
        .collect();
    assert_eq!(page, [ids[3], ids[2]]);
    assert!(db.list_trips(10, 5).expect("past end").is_empty());
    assert_eq!(db.count_trips().expect("count"), 5);
    assert_eq!(all[0].device_id.as_deref(), Some("0102030405060708"));
}

#[test]
fn detail_counts_events_fixes_and_tracks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    for i in 0..30 {
        w.push_frame(i as f64 * 0.1, &frame_bytes(i))
            .expect("frame");
    }
    for (t, kind) in [
        (0.5, DecoderEventKind::CrcError),
        (1.0, DecoderEventKind::Gap),
        (2.0, DecoderEventKind::Gap),
        (2.5, DecoderEventKind::Disconnect),
    ] {
        w.push_event(DecoderEvent {
            t_s: t,
            kind,
            value: Some(1.0),
            detail: "test".into(),
        })
        .expect("event");
    }
    assert!(w.push_frame(f64::NAN, &[1]).is_err(), "NaN arrival refused");
    w.finish(&summary(Method::Ekf, 4), 1.7e9 + 10.0)
        .expect("finish");
    db.add_track(id, &summary(Method::StepsThesis, 5), 1.7e9 + 20.0)
        .expect("track");
    let d = db.trip(id).expect("detail");
    assert_eq!(d.frames, 30);
    assert!((d.last_frame_s.expect("last") - 2.9).abs() < 1e-9);
    assert_eq!(
        d.events,
        vec![
            ("crc_error".to_owned(), 1),
            ("disconnect".to_owned(), 1),
            ("gap".to_owned(), 2)
        ]
    );
    assert_eq!(d.tracks.len(), 2);
    assert_eq!(d.tracks[0].source, "live");
    assert_eq!(d.tracks[1].source, "reprocess");
    assert_eq!(d.tracks[1].method, "steps-thesis");
    // The newest track is the reprocessed one; the live one is still there.
    let latest = db.latest_track(id).expect("latest").expect("some");
    assert_eq!(latest.info.id, d.tracks[1].id);
    assert_eq!(db.track(d.tracks[0].id).expect("live").points.len(), 4);
    assert_eq!(
        d.device_info,
        Some(DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8]))
    );
    let events = db.decoder_events(id).expect("events");
    assert_eq!(events.len(), 4);
    assert_eq!(events[3].kind, DecoderEventKind::Disconnect);
    // The trip row keeps the live summary.
    assert_eq!(d.trip.strides, Some(4));
    assert_eq!(d.trip.state, TripState::Finished);
}

/// Each stride's activity and floor are stored with the track and read back, and the summary
/// rebuilt from a stored track counts them.
#[test]
fn activity_and_floor_are_stored_with_the_track() {
    use plasys_core::nav::Activity;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    let mut sm = summary(Method::Ekf, 6);
    let kinds = [
        Activity::Still,
        Activity::Walk,
        Activity::Run,
        Activity::StairsUp,
        Activity::StairsDown,
        Activity::SideStep,
    ];
    for (k, (p, a)) in sm.track.iter_mut().zip(kinds).enumerate() {
        p.activity = a;
        p.floor = k as i32 - 2;
    }
    w.finish(&sm, 1.7e9 + 10.0).expect("finish");
    let t = db.latest_track(id).expect("latest").expect("some");
    let got: Vec<(Activity, i32)> = t.points.iter().map(|p| (p.activity, p.floor)).collect();
    let want: Vec<(Activity, i32)> = sm.track.iter().map(|p| (p.activity, p.floor)).collect();
    assert_eq!(got, want);
    let back = t.to_summary().expect("summary");
    assert_eq!(back.activity.run, 1);
    assert_eq!(back.activity.stairs_up, 1);
    assert_eq!(back.activity.still, 0, "the first record is the start");
    assert_eq!(back.floor, 3);
}

#[test]
fn devices_users_and_calibration_walks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let mut info = DeviceInfo::thesis_module([0xAB; 8]);
    let a = db.upsert_device(&info, "left shoe", 100.0).expect("device");
    info.battery_pct = 40;
    let b = db
        .upsert_device(&info, "left shoe v2", 200.0)
        .expect("again");
    assert_eq!(a, b, "same module, same row");
    let devs = db.devices().expect("devices");
    assert_eq!(devs.len(), 1);
    assert_eq!(devs[0].name, "left shoe v2");
    assert_eq!(devs[0].info.battery_pct, 40);
    assert_eq!(devs[0].last_seen_at, 200.0);

    let u = db.add_user("ana", Some(1.68), 1.0).expect("user");
    assert!(matches!(
        db.add_user("ana", None, 2.0),
        Err(StorageError::InvalidRequest(ref m)) if m.contains("exists")
    ));
    assert!(matches!(
        db.add_user("tall", Some(7.0), 2.0),
        Err(StorageError::InvalidRequest(_))
    ));
    let model = serde_json::json!({"k": 0.42, "corrections": [1.01, 0.99]});
    db.set_user_model(u, &model).expect("model");
    assert!(matches!(
        db.set_user_model(999, &model),
        Err(StorageError::NotFound { what: "user", .. })
    ));
    let users = db.users().expect("users");
    assert_eq!(users[0].model.as_ref(), Some(&model));
    assert_eq!(users[0].height_m, Some(1.68));

    let trip = NewTrip {
        user: Some(u),
        ..new_trip(1.7e9)
    };
    let w = db.start_trip(&trip).expect("start");
    let t = w.trip_id();
    w.finish(&summary(Method::StepsCalibrated, 3), 1.7e9 + 5.0)
        .expect("finish");
    assert_eq!(db.trip_row(t).expect("row").user, Some(u));
    db.add_calibration_walk(u, Some(t), 1.7e9, 50.0, Some(48.5), Some(&model))
        .expect("walk");
    assert!(db
        .add_calibration_walk(u, None, 1.7e9, -1.0, None, None)
        .is_err());
    let walks = db.calibration_walks(u).expect("walks");
    assert_eq!(walks.len(), 1);
    assert_eq!(walks[0].measured_distance_m, Some(48.5));
}

#[test]
fn recording_trip_cannot_be_deleted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    let mut other = Database::open(db.path()).expect("second");
    assert!(matches!(
        other.delete_trip(id),
        Err(StorageError::InvalidRequest(_))
    ));
    drop(w);
    other.delete_trip(id).expect("deleted once stopped");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whatever the mix of frame sizes, arrival steps and explicit flushes, a finished trip
    /// holds exactly the frames pushed, in order.
    #[test]
    fn every_pushed_frame_is_stored_in_order(
        ops in proptest::collection::vec((0usize..300, 0.0f64..0.7, any::<bool>()), 1..120)
    ) {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut db = Database::open(dir.path().join("t.db")).expect("open");
        let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
        let id = w.trip_id();
        let mut t = 0.0;
        let mut want = Vec::new();
        for (i, (len, dt, flush)) in ops.iter().enumerate() {
            t += dt;
            let data: Vec<u8> = (0..*len).map(|k| (k + i) as u8).collect();
            w.push_frame(t, &data).expect("push");
            want.push((t, data));
            if *flush {
                w.flush().expect("flush");
                prop_assert_eq!(w.frames_pending(), 0);
            }
            // The one-second rule: what is still pending spans less than a second of data.
            let pending = w.frames_pending();
            if pending > 0 {
                prop_assert!(want[want.len() - pending].0 > t - 1.0);
            }
        }
        w.finish(&summary(Method::Ekf, 2), 1.7e9 + t).expect("finish");
        let got = db.frames(id).expect("frames");
        prop_assert_eq!(got.len(), want.len());
        for (g, (t, d)) in got.iter().zip(&want) {
            prop_assert_eq!(g.arrival_s, *t);
            prop_assert_eq!(&g.data, d);
        }
    }
}

#[test]
fn write_commits_only_on_ok() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let id = finished_trip(&mut db, 1.7e9, 3, 2);
    let r: Result<(), rusqlite::Error> = db.write(|tx| {
        tx.execute("DELETE FROM frames WHERE trip_id = ?1", [id])?;
        // Fails (no such table) after the delete: the whole transaction must roll back.
        tx.execute("DELETE FROM no_such_table", [])?;
        Ok(())
    });
    assert!(r.is_err());
    assert_eq!(db.frames(id).expect("frames").len(), 3, "rolled back");
    db.write(|tx| {
        tx.execute("DELETE FROM frames WHERE trip_id = ?1", [id])
            .map(|_| ())
    })
    .expect("ok commits");
    assert!(db.frames(id).expect("frames").is_empty());
}
