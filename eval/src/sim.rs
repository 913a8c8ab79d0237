//! The simulator part of `plasys eval`: the thesis's protocol (20 straight 10 m walks at each
//! of slow, normal and fast, every method) and longer walks (turns, loop, stairs, running).

use plasys_core::nav::thesis::ThesisMethod;
use plasys_core::nav::{navigate, Activity, Method, NavConfig, StanceKind};
use plasys_core::sim::{
    simulate, ForceModel, Gait, LowPass, Scenario, SimWalk, StrideDirection, WalkSpec,
};
use serde::Serialize;

use crate::EvalError;

/// Walks per gait in the thesis protocol.
pub const WALKS_PER_GAIT: u64 = 20;

/// One method at one gait over the protocol's walks.
#[derive(Debug, Clone, Serialize)]
pub struct ProtocolCell {
    /// Method name.
    pub method: String,
    /// Gait.
    pub gait: String,
    /// Mean absolute distance error, % of the true distance.
    pub mean_abs_distance_error_pct: f64,
    /// Walks whose stride count was exact.
    pub exact_strides: u32,
    /// Walks run.
    pub walks: u32,
    /// Walks that failed (error), not included in the mean.
    pub failed: u32,
    /// The thesis's figure for this method (Table 15, all gaits), %.
    pub thesis_pct: Option<f64>,
}

/// One longer simulated walk.
#[derive(Debug, Clone, Serialize)]
pub struct LongWalk {
    /// Scenario name.
    pub scenario: String,
    /// Gait.
    pub gait: String,
    /// Method.
    pub method: String,
    /// True distance, m.
    pub truth_distance_m: f64,
    /// Our distance, m.
    pub distance_m: f64,
    /// Signed distance error, %.
    pub distance_error_pct: f64,
    /// Horizontal end-position error, % of the true distance (loop closure for the loop).
    pub end_error_pct_of_distance: f64,
    /// Stride count error (ours - truth).
    pub stride_count_error: i64,
}

/// Simulator results.
#[derive(Debug, Clone, Serialize, Default)]
pub struct SimResults {
    /// The thesis protocol: one cell per method and gait.
    pub protocol: Vec<ProtocolCell>,
    /// Longer walks.
    pub long_walks: Vec<LongWalk>,
    /// The force-sensor family: every load profile and sensor behaviour, every stance
    /// detector, with and without the force sensors.
    pub force_sensors: Vec<ForceCell>,
    /// Activity per stride against the simulator's truth.
    pub activity: ActivityResults,
    /// The family of sensor low-pass filters ([`LOW_PASS_CASES`]): the EKF on the thesis
    /// protocol and the longer walks with each (the tables above use the default, the thesis
    /// module's).
    pub low_pass: Vec<LowPassRow>,
}

/// The sensor low-pass variants `plasys eval` reports on: the filter and the output rate, Hz
/// (the last a higher-rate module without a filter, like the x-io recordings' 400 Hz).
pub const LOW_PASS_CASES: [(LowPass, f64); 7] = [
    (LowPass::None, 100.0),
    (LowPass::Thesis, 100.0),
    (LowPass::ThesisFirstOrder, 100.0),
    (LowPass::ThesisFourthOrder, 100.0),
    (LowPass::Lpf2At25Hz, 100.0),
    (LowPass::Dlpf42Hz, 100.0),
    (LowPass::None, 400.0),
];

/// The EKF with one sensor low-pass variant: the thesis protocol and the longer walks.
#[derive(Debug, Clone, Serialize)]
pub struct LowPassRow {
    /// The low-pass variant's name.
    pub low_pass: String,
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// The navigator's `filter.accel_delay_s`, s (the part's gyroscope lag, or 0: not
    /// aligned).
    pub accel_delay_s: f64,
    /// The protocol, one cell per gait of [`GAITS`] (method ekf).
    pub protocol: Vec<ProtocolCell>,
    /// The longer walks (method ekf).
    pub long_walks: Vec<LongWalk>,
}

/// Activity per stride (EKF) against labels from the simulator's truth: stairs when the true
/// stride rises or falls more than 0.1 m, side step or backwards from the planned stride
/// direction, run for the running gait, walk otherwise.
#[derive(Debug, Clone, Serialize, Default)]
pub struct ActivityResults {
    /// Row and column labels (activity names).
    pub labels: Vec<String>,
    /// `confusion[truth][ours]`: strides.
    pub confusion: Vec<Vec<u32>>,
    /// Strides compared.
    pub strides: u32,
    /// Strides classified as the truth says.
    pub correct: u32,
    /// `correct / strides`, %.
    pub accuracy_pct: f64,
    /// Walks whose stride count differed from the truth (not compared).
    pub skipped_walks: u32,
    /// Walks run.
    pub walks: u32,
}

/// The walks of the activity table: scenario, distance (m), gait.
pub const ACTIVITY_WALKS: [(Scenario, f64, Gait); 20] = [
    (Scenario::Straight, 30.0, Gait::Slow),
    (Scenario::Straight, 30.0, Gait::Normal),
    (Scenario::Straight, 30.0, Gait::Fast),
    (Scenario::Straight, 60.0, Gait::Run),
    (Scenario::Turns, 50.0, Gait::Slow),
    (Scenario::Turns, 50.0, Gait::Normal),
    (Scenario::Turns, 50.0, Gait::Fast),
    (Scenario::Turns, 60.0, Gait::Run),
    (Scenario::Stairs, 12.0, Gait::Slow),
    (Scenario::Stairs, 12.0, Gait::Normal),
    (Scenario::Stairs, 12.0, Gait::Fast),
    (Scenario::Loop, 60.0, Gait::Normal),
    (Scenario::Loop, 80.0, Gait::Run),
    (Scenario::StairsDown, 12.0, Gait::Slow),
    (Scenario::StairsDown, 12.0, Gait::Normal),
    (Scenario::StairsDown, 12.0, Gait::Fast),
    (Scenario::SideSteps, 40.0, Gait::Slow),
    (Scenario::SideSteps, 40.0, Gait::Normal),
    (Scenario::Backwards, 40.0, Gait::Slow),
    (Scenario::Backwards, 40.0, Gait::Normal),
];

/// The truth's activity for stride `k` (1-based) of a simulated walk.
pub fn true_activity(walk: &SimWalk, k: usize) -> Option<Activity> {
    let p = &walk.truth.stride_positions_m;
    let (a, b) = (p.get(k - 1)?, p.get(k)?);
    let dz = b[3] - a[3];
    let direction = walk.truth.stride_direction.get(k - 1)?;
    Some(if dz > 0.1 {
        Activity::StairsUp
    } else if dz < -0.1 {
        Activity::StairsDown
    } else if *direction == StrideDirection::Side {
        Activity::SideStep
    } else if *direction == StrideDirection::Backward {
        Activity::Backwards
    } else if walk.truth.gait == Gait::Run {
        Activity::Run
    } else {
        Activity::Walk
    })
}

/// Runs the activity table with `cfg` (method EKF).
pub fn evaluate_activity(
    cfg: &NavConfig,
    mut tick: impl FnMut(&str),
) -> Result<ActivityResults, EvalError> {
    let n = Activity::ALL.len();
    let mut out = ActivityResults {
        labels: Activity::ALL.iter().map(|a| a.name().to_owned()).collect(),
        confusion: vec![vec![0; n]; n],
        ..ActivityResults::default()
    };
    let idx = |a: Activity| Activity::ALL.iter().position(|x| *x == a).unwrap_or(0);
    for (i, (sc, d, gait)) in ACTIVITY_WALKS.into_iter().enumerate() {
        tick(&format!("activity {sc} {gait}"));
        let spec = WalkSpec::new(sc, d, gait, 80_000 + i as u64);
        let walk = sim(&spec)?;
        let c = NavConfig {
            method: Method::Ekf,
            height_m: walk.truth.height_m,
            ..cfg_for(cfg, &spec, true)
        };
        out.walks += 1;
        let Ok(s) = navigate(&c, &walk.samples) else {
            out.skipped_walks += 1;
            continue;
        };
        if s.strides != walk.truth.strides {
            out.skipped_walks += 1;
            continue;
        }
        for k in 1..s.track.len() {
            let Some(t) = true_activity(&walk, k) else {
                continue;
            };
            let ours = s.track[k].activity;
            out.confusion[idx(t)][idx(ours)] += 1;
            out.strides += 1;
            if ours == t {
                out.correct += 1;
            }
        }
    }
    out.accuracy_pct = if out.strides > 0 {
        100.0 * f64::from(out.correct) / f64::from(out.strides)
    } else {
        f64::NAN
    };
    Ok(out)
}

/// One stance detector on one force-sensor model at one gait, with or without the force
/// sensors (the same walks, the force columns removed).
#[derive(Debug, Clone, Serialize)]
pub struct ForceCell {
    /// The force model's name (profile, walker or behaviour).
    pub model: String,
    /// Gait.
    pub gait: String,
    /// Stance detector.
    pub detector: String,
    /// The force sensors were in the samples.
    pub with_force_sensors: bool,
    /// Mean absolute distance error, % of the true distance.
    pub mean_abs_distance_error_pct: f64,
    /// Walks whose stride count was exact.
    pub exact_strides: u32,
    /// Walks run.
    pub walks: u32,
    /// Walks that failed (error), not in the mean.
    pub failed: u32,
}

/// Straight 10 m walks per gait and force model.
pub const FORCE_WALKS_PER_GAIT: u64 = 10;

/// Runs the force-sensor family: each model of [`ForceModel::family`] at each gait,
/// [`FORCE_WALKS_PER_GAIT`] straight 10 m walks, each detector (only `adaptive` with
/// `adaptive_only`) with and without the force sensors.
pub fn evaluate_force_family(
    cfg: &NavConfig,
    adaptive_only: bool,
    mut tick: impl FnMut(&str),
) -> Result<Vec<ForceCell>, EvalError> {
    let detectors: Vec<StanceKind> = if adaptive_only {
        vec![StanceKind::Adaptive]
    } else {
        StanceKind::ALL.to_vec()
    };
    let mut out = Vec::new();
    for (mi, (name, model)) in ForceModel::family().into_iter().enumerate() {
        tick(&name);
        for (gi, gait) in GAITS.into_iter().enumerate() {
            // per detector and with/without: (sum abs err, exact, n, failed)
            let mut acc = vec![[(0.0f64, 0u32, 0u32, 0u32); 2]; detectors.len()];
            for k in 0..FORCE_WALKS_PER_GAIT {
                let seed = 50_000 + 1000 * mi as u64 + 100 * gi as u64 + k;
                let mut spec = WalkSpec::new(Scenario::Straight, 10.0, gait, seed);
                spec.force_model = model;
                let walk = sim(&spec)?;
                let truth = walk.truth.distance_m;
                let mut bare = walk.samples.clone();
                for s in &mut bare {
                    s.fsr_heel = None;
                    s.fsr_toe = None;
                }
                for (di, det) in detectors.iter().enumerate() {
                    let c = NavConfig {
                        method: Method::Ekf,
                        stance: *det,
                        height_m: walk.truth.height_m,
                        ..cfg_for(cfg, &spec, true)
                    };
                    for (wi, samples) in [&walk.samples, &bare].into_iter().enumerate() {
                        let a = &mut acc[di][wi];
                        match navigate(&c, samples) {
                            Ok(s) => {
                                a.0 += 100.0 * ((s.distance_m - truth) / truth).abs();
                                if s.strides == walk.truth.strides {
                                    a.1 += 1;
                                }
                                a.2 += 1;
                            }
                            Err(_) => a.3 += 1,
                        }
                    }
                }
            }
            for (di, det) in detectors.iter().enumerate() {
                for (wi, with) in [true, false].into_iter().enumerate() {
                    let (sum, exact, n, failed) = acc[di][wi];
                    out.push(ForceCell {
                        model: name.clone(),
                        gait: gait.to_string(),
                        detector: det.to_string(),
                        with_force_sensors: with,
                        mean_abs_distance_error_pct: if n > 0 { sum / n as f64 } else { f64::NAN },
                        exact_strides: exact,
                        walks: n,
                        failed,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The thesis protocol's gaits.
pub const GAITS: [Gait; 3] = [Gait::Slow, Gait::Normal, Gait::Fast];

fn methods() -> Vec<Method> {
    let mut m: Vec<Method> = Method::ALL.into_iter().collect();
    m.sort_by_key(|m| match m {
        Method::Ekf => 0,
        Method::EkfSmoothed => 1,
        _ => 2,
    });
    m
}

/// The longer walks: scenario, distance (m), gait, seed.
pub const LONG_WALKS: [(Scenario, f64, Gait, u64); 5] = [
    (Scenario::Turns, 100.0, Gait::Normal, 7001),
    (Scenario::Loop, 60.0, Gait::Normal, 7002),
    (Scenario::Stairs, 12.0, Gait::Normal, 7003),
    (Scenario::Straight, 100.0, Gait::Run, 7004),
    (Scenario::Loop, 60.0, Gait::Fast, 7005),
];

/// Progress ticks of [`evaluate`] (walks of the protocol, long walks, force models).
pub fn ticks() -> u64 {
    GAITS.len() as u64 * WALKS_PER_GAIT
        + LONG_WALKS.len() as u64
        + ForceModel::family().len() as u64
        + ACTIVITY_WALKS.len() as u64
        + LOW_PASS_CASES.len() as u64
}

fn sim(spec: &WalkSpec) -> Result<SimWalk, EvalError> {
    simulate(spec).map_err(|source| EvalError::Sim {
        what: format!(
            "{} {} m {} seed {}",
            spec.scenario, spec.distance_m, spec.gait, spec.seed
        ),
        source,
    })
}

/// `cfg` for a simulated walk: with `align`, configured as a receiver told the simulated
/// part's filters is ([`NavConfig::aligned_to_filters`]: the gyroscope's bandwidth restored,
/// the accelerometer delayed by the lag left).
pub fn cfg_for(cfg: &NavConfig, spec: &WalkSpec, align: bool) -> NavConfig {
    match spec.low_pass.sensor_filters(spec.rate_hz) {
        Some(f) if align && spec.sensor_errors => cfg.clone().aligned_to_filters(&f),
        _ => cfg.clone(),
    }
}

/// The thesis protocol and the longer walks with methods `ms`, every walk's spec passed
/// through `adjust` first; `align`: see [`cfg_for`].
fn protocol_and_long_walks(
    cfg: &NavConfig,
    ms: &[Method],
    long_methods: &[Method],
    adjust: impl Fn(&mut WalkSpec),
    align: bool,
    tick: &mut impl FnMut(&str),
) -> Result<(Vec<ProtocolCell>, Vec<LongWalk>), EvalError> {
    let mut protocol = Vec::new();
    let mut long_walks = Vec::new();
    for (gi, gait) in GAITS.into_iter().enumerate() {
        // sums per method: (sum abs err, exact, n, failed)
        let mut acc = vec![(0.0f64, 0u32, 0u32, 0u32); ms.len()];
        for k in 0..WALKS_PER_GAIT {
            tick(&format!("{gait} #{k}"));
            let seed = 1000 * (gi as u64 + 1) + k;
            let mut spec = WalkSpec::new(Scenario::Straight, 10.0, gait, seed);
            adjust(&mut spec);
            let walk = sim(&spec)?;
            let truth = walk.truth.distance_m;
            for (mi, m) in ms.iter().enumerate() {
                let c = NavConfig {
                    method: *m,
                    height_m: walk.truth.height_m,
                    ..cfg_for(cfg, &spec, align)
                };
                match navigate(&c, &walk.samples) {
                    Ok(s) => {
                        acc[mi].0 += 100.0 * ((s.distance_m - truth) / truth).abs();
                        if s.strides == walk.truth.strides {
                            acc[mi].1 += 1;
                        }
                        acc[mi].2 += 1;
                    }
                    Err(_) => acc[mi].3 += 1,
                }
            }
        }
        for (mi, m) in ms.iter().enumerate() {
            let (sum, exact, n, failed) = acc[mi];
            protocol.push(ProtocolCell {
                method: m.name().into(),
                gait: gait.to_string(),
                mean_abs_distance_error_pct: if n > 0 { sum / n as f64 } else { f64::NAN },
                exact_strides: exact,
                walks: n,
                failed,
                thesis_pct: ThesisMethod::from_method(*m).and_then(|t| t.thesis_error_pct()),
            });
        }
    }
    for (sc, d, gait, seed) in LONG_WALKS {
        tick(&format!("{sc} {d} m {gait}"));
        let mut spec = WalkSpec::new(sc, d, gait, seed);
        adjust(&mut spec);
        let walk = sim(&spec)?;
        let truth = walk.truth.distance_m;
        let tr = walk.truth.displacement_m;
        for &m in long_methods {
            let c = NavConfig {
                method: m,
                height_m: walk.truth.height_m,
                ..cfg_for(cfg, &spec, align)
            };
            if let Ok(s) = navigate(&c, &walk.samples) {
                // Our frame has the first stride along +east; compare the end-point error in a
                // rotation-free way for the loop (closure) and by distance from the start
                // otherwise.
                let ours_d = s.final_position_m[0].hypot(s.final_position_m[1]);
                let true_d = tr[0].hypot(tr[1]);
                let end_err = if sc == Scenario::Loop {
                    ours_d
                } else {
                    (ours_d - true_d).abs()
                };
                long_walks.push(LongWalk {
                    scenario: sc.to_string(),
                    gait: gait.to_string(),
                    method: m.name().into(),
                    truth_distance_m: truth,
                    distance_m: s.distance_m,
                    distance_error_pct: 100.0 * (s.distance_m - truth) / truth,
                    end_error_pct_of_distance: 100.0 * end_err / truth,
                    stride_count_error: s.strides as i64 - walk.truth.strides as i64,
                });
            }
        }
    }
    Ok((protocol, long_walks))
}

/// Runs the simulated protocol (every method, or only the EKF with `ekf_only`); `tick` is
/// called with the name of each walk before it runs. A method that fails on a walk is counted
/// in [`ProtocolCell::failed`], not an error. Then the force-sensor family, the activity table
/// and the low-pass family ([`LOW_PASS_CASES`], EKF only).
pub fn evaluate(
    cfg: &NavConfig,
    ekf_only: bool,
    mut tick: impl FnMut(&str),
) -> Result<SimResults, EvalError> {
    let mut out = SimResults::default();
    let ms = if ekf_only {
        vec![Method::Ekf]
    } else {
        methods()
    };
    let long_methods: &[Method] = if ekf_only {
        &[Method::Ekf]
    } else {
        &[
            Method::Ekf,
            Method::EkfSmoothed,
            Method::KalmanZuptAupt,
            Method::StepsThesis,
        ]
    };
    (out.protocol, out.long_walks) =
        protocol_and_long_walks(cfg, &ms, long_methods, |_| {}, true, &mut tick)?;
    out.force_sensors = evaluate_force_family(cfg, ekf_only, &mut tick)?;
    out.activity = evaluate_activity(cfg, &mut tick)?;
    for (lp, rate_hz) in LOW_PASS_CASES {
        tick(&format!("low-pass {lp} at {rate_hz} Hz"));
        for align in [true, false] {
            if !align && lp.gyro_lag_s(rate_hz) == 0.0 {
                continue;
            }
            let (protocol, long_walks) = protocol_and_long_walks(
                cfg,
                &[Method::Ekf],
                &[Method::Ekf],
                |spec| {
                    spec.low_pass = lp;
                    spec.rate_hz = rate_hz;
                },
                align,
                &mut |_| {},
            )?;
            out.low_pass.push(LowPassRow {
                low_pass: lp.to_string(),
                rate_hz,
                accel_delay_s: match lp.sensor_filters(rate_hz) {
                    Some(f) if align => cfg.clone().aligned_to_filters(&f).filter.accel_delay_s,
                    _ => 0.0,
                },
                protocol,
                long_walks,
            });
        }
    }
    Ok(out)
}
