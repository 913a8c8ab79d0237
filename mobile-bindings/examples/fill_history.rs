//! Fills a data directory with a trip history for the bindings' performance measurement:
//! `cargo run --release -p plasys-mobile --example fill_history -- DIR [TRIPS] [STRIDES]`
//! stores TRIPS finished trips (default 10,000) with a few strides each, and one more (the
//! newest) with STRIDES strides (default 3,500: a 1-hour walk). Prints that trip's id.

use plasys_core::nav::{Method, NavSummary, StrideRecord};
use plasys_storage::{Database, NewTrip};

fn summary(strides: u32) -> NavSummary {
    let track: Vec<StrideRecord> = (0..=strides)
        .map(|i| {
            let x = f64::from(i) * 1.4;
            StrideRecord {
                t_s: f64::from(i) * 1.03,
                position_m: [x, (x / 50.0).sin() * 5.0, 0.0],
                heading_rad: 0.0,
                sigma_m: [0.1 + x * 0.001, 0.1 + x * 0.001, 0.05],
                activity: Default::default(),
                floor: 0,
            }
        })
        .collect();
    let last = track.last().map_or([0.0; 3], |r| r.position_m);
    NavSummary {
        method: Method::Ekf,
        distance_m: f64::from(strides) * 1.4,
        strides,
        steps: strides * 2,
        duration_s: f64::from(strides) * 1.03,
        final_position_m: last,
        gap_s: 0.0,
        skipped_samples: 0,
        track,
        activity: Default::default(),
        stairs_height_m: 0.0,
        floor: 0,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .ok_or("usage: fill_history DIR [TRIPS] [STRIDES]")?;
    let trips: u32 = args.next().map_or(Ok(10_000), |s| s.parse())?;
    let strides: u32 = args.next().map_or(Ok(3_500), |s| s.parse())?;
    std::fs::create_dir_all(&dir)?;
    let mut db = Database::open(std::path::Path::new(&dir).join("plasys.db"))?;
    let small = summary(5);
    let mut last_id = 0;
    for i in 0..=trips {
        let s = if i == trips {
            summary(strides)
        } else {
            small.clone()
        };
        let w = db.start_trip(&NewTrip {
            started_at_unix_s: 1.7e9 + f64::from(i) * 60.0,
            device: None,
            user: None,
            method: Method::Ekf,
        })?;
        last_id = w.trip_id();
        w.finish(&s, 1.7e9 + f64::from(i) * 60.0 + 30.0)?;
    }
    println!("{last_id}");
    Ok(())
}
