//! The simulator part of `plasys eval`: the thesis's protocol (20 straight 10 m walks at each
//! of slow, normal and fast, every method) and longer walks (turns, loop, stairs, running).

use plasys_core::nav::thesis::ThesisMethod;
use plasys_core::nav::{navigate, Method, NavConfig};
use plasys_core::sim::{simulate, Gait, Scenario, SimWalk, WalkSpec};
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

/// Simulated walks [`evaluate`] runs (for progress bars).
pub const WALKS: u64 = GAITS.len() as u64 * WALKS_PER_GAIT + LONG_WALKS.len() as u64;

fn sim(spec: &WalkSpec) -> Result<SimWalk, EvalError> {
    simulate(spec).map_err(|source| EvalError::Sim {
        what: format!(
            "{} {} m {} seed {}",
            spec.scenario, spec.distance_m, spec.gait, spec.seed
        ),
        source,
    })
}

/// Runs the simulated protocol (every method, or only the EKF with `ekf_only`); `tick` is
/// called with the name of each walk before it runs. A method that fails on a walk is counted
/// in [`ProtocolCell::failed`], not an error.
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
    for (gi, gait) in GAITS.into_iter().enumerate() {
        // sums per method: (sum abs err, exact, n, failed)
        let mut acc = vec![(0.0f64, 0u32, 0u32, 0u32); ms.len()];
        for k in 0..WALKS_PER_GAIT {
            tick(&format!("{gait} #{k}"));
            let seed = 1000 * (gi as u64 + 1) + k;
            let walk = sim(&WalkSpec::new(Scenario::Straight, 10.0, gait, seed))?;
            let truth = walk.truth.distance_m;
            for (mi, m) in ms.iter().enumerate() {
                let c = NavConfig {
                    method: *m,
                    height_m: walk.truth.height_m,
                    ..cfg.clone()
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
            out.protocol.push(ProtocolCell {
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
        let walk = sim(&WalkSpec::new(sc, d, gait, seed))?;
        let truth = walk.truth.distance_m;
        let tr = walk.truth.displacement_m;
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
        for &m in long_methods {
            let c = NavConfig {
                method: m,
                height_m: walk.truth.height_m,
                ..cfg.clone()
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
                out.long_walks.push(LongWalk {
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
    Ok(out)
}
