//! The thesis's methods on simulated 10 m straight walks (the thesis's Table 15 set-up:
//! 20 walks each slow / normal / fast), with the true foot-flat intervals as the stance flag.
//!
//! `cargo test -p plasys-core --release --test thesis_sim_eval -- --ignored --nocapture`
//! prints the tables (stance flag from the truth, then from the `accel`, `fsr` and `adaptive`
//! detectors, then the truth on a level mounting); the non-ignored tests check a small subset.
//! The set-up calibration is built by hand from the true still period (mean, 3 sigma).

mod thesis_common;

use plasys_core::nav::config::StanceParams;
use plasys_core::nav::stance::StanceDetector;
use plasys_core::nav::steps::{StepDetectorConfig, StepLengthModel, StepNav};
use plasys_core::nav::thesis::{ThesisIns, ThesisMethod};
use plasys_core::nav::StanceKind;
use plasys_core::sim::{self, Gait, Scenario, SimWalk, WalkSpec};
use plasys_core::ImuSample;
use thesis_common::calib_from_still;

fn walk(gait: Gait, seed: u64, distance_m: f64) -> SimWalk {
    walk_mounted(gait, seed, distance_m, None)
}

fn walk_mounted(gait: Gait, seed: u64, distance_m: f64, mounting: Option<[f64; 3]>) -> SimWalk {
    let mut spec = WalkSpec::new(Scenario::Straight, distance_m, gait, seed);
    spec.mounting_rpy_deg = mounting;
    sim::simulate(&spec).expect("valid spec")
}

/// Where the stance flag comes from.
#[derive(Clone, Copy, Debug)]
enum Flag {
    /// The simulator's true foot-flat intervals.
    Truth,
    /// One of the navigation engineer's detectors.
    Detector(StanceKind),
}

/// Relative distance error of a thesis INS method.
fn ins_error(w: &SimWalk, m: ThesisMethod) -> f64 {
    ins_error_with(w, m, Flag::Truth)
}

fn ins_error_with(w: &SimWalk, m: ThesisMethod, flag: Flag) -> f64 {
    let still_end = w.truth.stance_s.first().map_or(0.0, |s| s[1]);
    let calib = calib_from_still(&w.samples, still_end);
    let mut ins = ThesisIns::new(m, &calib);
    let mut det = match flag {
        Flag::Truth => None,
        Flag::Detector(k) => Some(StanceDetector::new(k, &StanceParams::default(), &calib)),
    };
    let mut decided: Vec<(ImuSample, bool)> = Vec::new();
    for s in &w.samples {
        match det.as_mut() {
            None => ins.push(s, w.truth.in_stance(s.t_s)),
            Some(d) => {
                // The adaptive detector decides with a lag: feed the INS what is final.
                d.push(s, &mut decided);
                for (x, st) in decided.drain(..) {
                    ins.push(&x, st);
                }
            }
        }
    }
    (ins.distance_m() - w.truth.distance_m).abs() / w.truth.distance_m
}

fn steps_error(w: &SimWalk, model: StepLengthModel) -> f64 {
    let mut nav = StepNav::new(model, StepDetectorConfig::default());
    for s in &w.samples {
        nav.push(s);
    }
    let sum = nav.finish();
    (sum.distance_m - w.truth.distance_m).abs() / w.truth.distance_m
}

/// Least-squares `step = a + b cadence` over training walks, from the detector's strides and
/// the true distance (stand-in for the GPS-learned calibration).
fn fit_calibrated(train: &[SimWalk]) -> (f64, f64) {
    let mut pts = Vec::new();
    for w in train {
        let mut nav = StepNav::new(
            StepLengthModel::Thesis { height_m: 1.8 },
            StepDetectorConfig::default(),
        );
        for s in &w.samples {
            nav.push(s);
        }
        let t = nav.stride_times_s();
        if t.len() < 3 {
            continue;
        }
        let dur = t[t.len() - 1] - t[0];
        let cadence = 2.0 * (t.len() - 1) as f64 / dur;
        let step = w.truth.distance_m / f64::from(w.truth.steps.max(1));
        pts.push((cadence, step));
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mx, b)
}

#[test]
#[ignore = "evaluation: 60+ simulated walks; run with --release --ignored --nocapture"]
fn table_15_on_the_simulator() {
    // The simulator's mounting drawn from the seed (roll +-10, pitch +-20, yaw +-30 degrees),
    // then a level module (as the thesis's appears to have been).
    for (mounting, flag) in [
        (None, Flag::Truth),
        (None, Flag::Detector(StanceKind::Accel)),
        (None, Flag::Detector(StanceKind::Fsr)),
        (None, Flag::Detector(StanceKind::Adaptive)),
        (Some([0.0, 0.0, 0.0]), Flag::Truth),
    ] {
        table(mounting, flag);
    }
}

fn table(mounting: Option<[f64; 3]>, flag: Flag) {
    println!("\nstance flag: {flag:?}");
    println!(
        "\nmounting: {}",
        mounting.map_or("from the seed".to_owned(), |m| format!("{m:?} deg"))
    );
    let gaits = [Gait::Slow, Gait::Normal, Gait::Fast, Gait::Run];
    let train: Vec<SimWalk> = gaits
        .iter()
        .flat_map(|&g| (1000..1005).map(move |s| walk(g, s, 10.0)))
        .collect();
    let (a, b) = fit_calibrated(&train);
    println!("steps-calibrated: a = {a:.3} m, b = {b:.3} m s (fitted on 20 separate walks)");
    let models = [
        ("steps-zhao", StepLengthModel::Zhao { height_m: 1.75 }),
        ("steps-thesis", StepLengthModel::Thesis { height_m: 1.75 }),
        (
            "steps-calibrated",
            StepLengthModel::Calibrated { a_m: a, b_m_s: b },
        ),
    ];
    let mut rows: Vec<(String, Vec<f64>, Option<f64>)> = Vec::new();
    let walks: Vec<Vec<SimWalk>> = gaits
        .iter()
        .map(|&g| {
            (0..20)
                .map(|s| walk_mounted(g, s, 10.0, mounting))
                .collect()
        })
        .collect();
    for m in ThesisMethod::ALL {
        let per_gait: Vec<f64> = walks
            .iter()
            .map(|ws| {
                100.0 * ws.iter().map(|w| ins_error_with(w, m, flag)).sum::<f64>() / ws.len() as f64
            })
            .collect();
        rows.push((m.method().name().to_owned(), per_gait, m.thesis_error_pct()));
    }
    // The steps methods do not use the stance flag nor the mounting: shown once.
    let show_steps = matches!(flag, Flag::Truth) && mounting.is_none();
    for (name, model) in models.into_iter().filter(|_| show_steps) {
        let per_gait: Vec<f64> = walks
            .iter()
            .map(|ws| {
                100.0 * ws.iter().map(|w| steps_error(w, model)).sum::<f64>() / ws.len() as f64
            })
            .collect();
        rows.push((name.to_owned(), per_gait, None));
    }
    println!("| method | slow | normal | fast | mean (slow-fast) | run | thesis Table 15 |");
    println!("|---|---|---|---|---|---|---|");
    for (name, g, thesis) in rows {
        let mean3 = (g[0] + g[1] + g[2]) / 3.0;
        println!(
            "| {name} | {:.2}% | {:.2}% | {:.2}% | {mean3:.2}% | {:.2}% | {} |",
            g[0],
            g[1],
            g[2],
            g[3],
            thesis.map_or("-".to_owned(), |t| format!("{t:.3}%"))
        );
    }
}

#[test]
fn ladder_on_a_few_simulated_walks() {
    // Three normal 10 m walks with true stance: AUPT and the Kalman variant stay within the
    // thesis's success criterion (90-95% of the distance), ZUPT-only does worse than AUPT.
    let ws: Vec<SimWalk> = (0..3).map(|s| walk(Gait::Normal, s, 10.0)).collect();
    let mean = |m| ws.iter().map(|w| ins_error(w, m)).sum::<f64>() / ws.len() as f64;
    let e5 = mean(ThesisMethod::InsZuptAupt);
    let e6 = mean(ThesisMethod::KalmanZuptAupt);
    assert!(e5 < 0.10, "ins-zupt-aupt {e5}");
    assert!(e6 < 0.10, "kalman-zupt-aupt {e6}");
    let st = ws
        .iter()
        .map(|w| steps_error(w, StepLengthModel::Thesis { height_m: 1.75 }))
        .sum::<f64>()
        / 3.0;
    assert!(st < 0.25, "steps-thesis {st}");
}

#[test]
fn step_detector_counts_simulated_strides() {
    use plasys_core::nav::steps::StepDetector;
    let mut worst = 0u32;
    for gait in [Gait::Slow, Gait::Normal, Gait::Fast, Gait::Run] {
        for rate_hz in [100.0, 400.0] {
            for fsr in [false, true] {
                for seed in 0..2 {
                    let mut spec = WalkSpec::new(Scenario::Turns, 30.0, gait, 50 + seed);
                    spec.rate_hz = rate_hz;
                    spec.force_sensors = fsr;
                    spec.gps = false;
                    let w = sim::simulate(&spec).expect("valid spec");
                    let mut d = StepDetector::new(StepDetectorConfig::default());
                    let n = w.samples.iter().filter_map(|s| d.push(s)).count() as u32;
                    let off = n.abs_diff(w.truth.strides);
                    println!(
                        "{gait} {rate_hz} Hz fsr {fsr} seed {seed}: {n} strides, true {}",
                        w.truth.strides
                    );
                    worst = worst.max(off);
                }
            }
        }
    }
    assert!(worst <= 1, "a walk was off by {worst} strides");
}
