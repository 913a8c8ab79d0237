//! Records a simulated walk into a PLASYS database as the app would: the module's frames and
//! the phone's GPS fixes through a `TripWriter`, navigated live, finished with the summary.
//!
//! `cargo run -p plasys-storage --example sim_trip -- DB [DISTANCE_M] [SEED] [--interrupt]`
//! (`--interrupt` stops without finishing, leaving an `interrupted` trip).

use plasys_core::nav::{Method, NavConfig, Navigator};
use plasys_core::protocol::{Decoder, SampleConverter};
use plasys_core::sim::{simulate, Gait, Scenario, WalkSpec};
use plasys_storage::{Database, DecoderEvent, NewTrip};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(db_path) = args.first() else {
        eprintln!("usage: sim_trip DB [DISTANCE_M] [SEED] [--interrupt]");
        std::process::exit(2);
    };
    let distance_m: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(120.0);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let interrupt = args.iter().any(|a| a == "--interrupt");

    let sim = simulate(&WalkSpec::new(
        Scenario::Outdoor,
        distance_m,
        Gait::Normal,
        seed,
    ))?;
    let mut db = Database::open(db_path)?;
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)?
        .as_secs_f64();
    let mut w = db.start_trip(&NewTrip {
        started_at_unix_s: started,
        device: Some(sim.device_info.clone()),
        user: None,
        method: Method::Ekf,
    })?;
    let mut decoder = Decoder::for_device(&sim.device_info);
    let mut conv = SampleConverter::new(&sim.device_info)?;
    let mut nav = Navigator::new(NavConfig::default())?;
    let (mut samples, mut events) = (Vec::new(), Vec::new());
    let period = 1.0 / f64::from(sim.device_info.sample_rate_hz);
    let mut gps = sim.gps.iter().peekable();
    for (k, frame) in sim.frames(10).iter().enumerate() {
        let arrival = ((k + 1) * 10 - 1) as f64 * period;
        while let Some(fix) = gps.next_if(|g| g.t_s <= arrival) {
            w.push_gps(*fix)?;
        }
        w.push_frame(arrival, frame)?;
        decoder.push(frame);
        while let Some(r) = decoder.poll() {
            match r {
                Ok(f) => {
                    samples.clear();
                    conv.convert(&f, &mut samples);
                    for s in &samples {
                        nav.push(s, &mut events)?;
                        events.clear();
                    }
                }
                Err(e) => w.push_event(DecoderEvent::from_frame_error(arrival, &e))?,
            }
        }
    }
    let id = w.trip_id();
    if interrupt {
        w.interrupt()?;
        println!("trip {id}: interrupted");
    } else {
        let summary = nav.finish()?;
        w.finish(&summary, started + sim.samples.len() as f64 * period)?;
        println!(
            "trip {id}: {:.1} m, {} strides (true {:.1} m)",
            summary.distance_m, summary.strides, sim.truth.distance_m
        );
    }
    Ok(())
}
