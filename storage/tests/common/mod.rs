//! Helpers shared by the storage tests.
#![allow(dead_code)]

use plasys_core::nav::{Activity, Method, NavSummary, StrideRecord};
use plasys_core::protocol::DeviceInfo;
use plasys_storage::{Database, NewTrip};

/// A hand-built stride track: `n` strides of 1.4 m heading north-east along a gentle curve,
/// growing uncertainty.
pub fn summary(method: Method, n: usize) -> NavSummary {
    let mut track = Vec::with_capacity(n);
    let (mut e, mut nn) = (0.0_f64, 0.0_f64);
    let mut heading = 0.3_f64;
    for i in 0..n {
        heading += 0.02;
        e += 1.4 * heading.cos();
        nn += 1.4 * heading.sin();
        track.push(StrideRecord {
            t_s: 2.0 + 1.1 * i as f64,
            position_m: [e, nn, 0.01 * i as f64],
            heading_rad: heading,
            sigma_m: [0.05 + 0.01 * i as f64, 0.05 + 0.012 * i as f64, 0.02],
            activity: Activity::default(),
            floor: 0,
        });
    }
    NavSummary {
        method,
        distance_m: 1.4 * n as f64,
        strides: n as u32,
        steps: 2 * n as u32,
        duration_s: 3.0 + 1.1 * n as f64,
        final_position_m: track.last().map(|r| r.position_m).unwrap_or([0.0; 3]),
        gap_s: 0.0,
        skipped_samples: 0,
        track,
        activity: Default::default(),
        stairs_height_m: 0.0,
        floor: 0,
    }
}

/// The bytes of test frame `i` (deterministic, varying length).
pub fn frame_bytes(i: u64) -> Vec<u8> {
    let len = 40 + (i % 23) as usize;
    (0..len).map(|k| (i as usize * 31 + k * 7) as u8).collect()
}

/// A trip started now with the thesis module.
pub fn new_trip(started_at: f64) -> NewTrip {
    NewTrip {
        started_at_unix_s: started_at,
        device: Some(DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8])),
        user: None,
        method: Method::Ekf,
    }
}

/// Records and finishes a trip with `frames` frames and `strides` strides.
pub fn finished_trip(db: &mut Database, started_at: f64, frames: u64, strides: usize) -> i64 {
    let mut w = db.start_trip(&new_trip(started_at)).expect("start");
    for i in 0..frames {
        w.push_frame(i as f64 * 0.1, &frame_bytes(i))
            .expect("frame");
    }
    w.push_gps(plasys_core::GpsFix {
        t_s: 0.5,
        lat_deg: 48.0,
        lon_deg: 11.0,
        alt_m: 500.0,
        h_acc_m: 5.0,
        velocity: None,
    })
    .expect("gps");
    let id = w.trip_id();
    w.finish(&summary(Method::Ekf, strides), started_at + 60.0)
        .expect("finish");
    id
}
