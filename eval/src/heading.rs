//! The heading experiment of `plasys eval --heading`: how the navigator's yaw error grows with
//! time on long simulated loops, with the gyroscope's error sources switched on one at a time
//! over its white noise (perfect gyroscope, noise only, noise + constant bias, noise + bias
//! random walk, noise + scale and misalignment, all, all but the scale and misalignment (what a
//! heading reference would have to calibrate); and without the heel-strike impacts). The
//! noise is in every single-source row because without it the 70 mdps counts are not dithered:
//! a still foot reads a quantised rate, a moving one the mean, and that difference (up to half a
//! count, 120 deg/h) is an artefact of the experiment, not a part of the heading error. The yaw error is measured in the middle of every true foot-flat
//! (where the foot's attitude is known exactly: level, heading from the truth) against the
//! filter's attitude at that sample, so it is the navigator's own heading error, free of the
//! stride bookkeeping.

use nalgebra::{Rotation3, UnitQuaternion};
use plasys_core::nav::ekf::wrap_pi;
use plasys_core::nav::{NavConfig, Navigator};
use plasys_core::sim::{simulate, Gait, GyroErrorSources, LowPass, Scenario, SimWalk, WalkSpec};
use serde::Serialize;

use crate::EvalError;

/// The walks: 5 km loops at normal pace (about an hour each), the first the seed 5.
pub const WALK_SEEDS: [u64; 4] = [5, 6, 7, 8];
/// Loop length, m.
pub const LOOP_M: f64 = 5000.0;
/// Times after the first foot-flat at which the yaw error is reported, s.
pub const HORIZONS_S: [f64; 6] = [60.0, 300.0, 600.0, 1200.0, 1800.0, 3000.0];

/// One run of the experiment: the gyroscope's error sources, the heel-strike impacts (a 35 Hz
/// damped oscillation of the module, in both sensors) on or off, the sensors' low-pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingVariant {
    /// Name of the gyroscope variant.
    pub gyro: &'static str,
    /// The gyroscope's error sources that are on.
    pub sources: GyroErrorSources,
    /// Heel-strike impacts simulated.
    pub impacts: bool,
    /// The sensors' low-pass.
    pub low_pass: LowPass,
}

/// The variants: every gyroscope variant of [`gyro_variants`] with the default low-pass (the
/// thesis module's), then the noise-only and the default gyroscope with every other low-pass.
pub fn variants() -> Vec<HeadingVariant> {
    let mut v: Vec<HeadingVariant> = gyro_variants()
        .into_iter()
        .map(|(gyro, sources, impacts)| HeadingVariant {
            gyro,
            sources,
            impacts,
            low_pass: LowPass::default(),
        })
        .collect();
    for lp in LowPass::ALL {
        if lp == LowPass::default() {
            continue;
        }
        for (gyro, sources) in [
            (
                "noise only",
                GyroErrorSources {
                    noise: true,
                    ..GyroErrorSources::NONE
                },
            ),
            ("all (default sim)", GyroErrorSources::ALL),
        ] {
            v.push(HeadingVariant {
                gyro,
                sources,
                impacts: true,
                low_pass: lp,
            });
        }
    }
    v
}

/// The gyroscope variants: a name, the error sources that are on, and whether the heel-strike
/// impacts are simulated.
pub fn gyro_variants() -> Vec<(&'static str, GyroErrorSources, bool)> {
    let none = GyroErrorSources::NONE;
    let noisy = GyroErrorSources {
        noise: true,
        ..none
    };
    let mut v: Vec<(&'static str, GyroErrorSources, bool)> = vec![
        ("perfect gyro", none),
        ("noise only", noisy),
        (
            "noise + bias",
            GyroErrorSources {
                bias: true,
                ..noisy
            },
        ),
        (
            "noise + bias walk",
            GyroErrorSources {
                bias_walk: true,
                ..noisy
            },
        ),
        (
            "noise + scale+misal.",
            GyroErrorSources {
                scale_misalignment: true,
                ..noisy
            },
        ),
        ("all (default sim)", GyroErrorSources::ALL),
        (
            "all but scale+misal.",
            GyroErrorSources {
                scale_misalignment: false,
                ..GyroErrorSources::ALL
            },
        ),
    ]
    .into_iter()
    .map(|(n, g)| (n, g, true))
    .collect();
    v.push(("noise only, no impacts", noisy, false));
    v.push(("all, no impacts", GyroErrorSources::ALL, false));
    v
}

/// One gyroscope variant over the walks.
#[derive(Clone, Debug, Serialize)]
pub struct HeadingRow {
    /// Gyroscope variant (and whether the heel-strike impacts are on).
    pub gyro: String,
    /// The sensors' low-pass variant.
    pub low_pass: String,
    /// Walks run.
    pub walks: u32,
    /// RMS over the walks of the yaw error at each of [`HORIZONS_S`], rad (NaN past a walk's
    /// end).
    pub rms_yaw_error_rad: Vec<f64>,
    /// Heading random walk: the per-minute yaw error with each walk's straight line removed,
    /// RMS of its increments per sqrt(60 s), rad/sqrt(s).
    pub heading_walk_rad_per_sqrt_s: f64,
    /// RMS over the walks of the fitted linear yaw drift, rad/s.
    pub rms_drift_rad_s: f64,
    /// Loop closure per walk, % of the distance.
    pub closure_pct: Vec<f64>,
    /// Stride count error per walk (ours - truth).
    pub stride_count_error: Vec<i64>,
}

/// The experiment's result.
#[derive(Clone, Debug, Serialize)]
pub struct HeadingReport {
    /// [`HORIZONS_S`].
    pub horizons_s: Vec<f64>,
    /// One row per gyroscope variant.
    pub rows: Vec<HeadingRow>,
}

/// The yaw error of the filter in the middle of every true foot-flat after the set-up:
/// `(t_s, yaw error rad)`, relative to the first one (the initial heading is unobservable).
/// Also returns the navigator's summary.
pub fn yaw_trace(
    walk: &SimWalk,
    cfg: &NavConfig,
) -> Result<(Vec<(f64, f64)>, plasys_core::nav::NavSummary), EvalError> {
    let what = || format!("heading walk seed {}", walk.truth.seed);
    let nav_err = |source| EvalError::Nav {
        what: what(),
        source,
    };
    let mount = walk.truth.initial_nav_from_sensor();
    let targets: Vec<(f64, f64)> = walk
        .truth
        .stance_s
        .iter()
        .zip(&walk.truth.heading_rad)
        .skip(1)
        .map(|(s, h)| (0.5 * (s[0] + s[1]), *h))
        .collect();
    let mut nav = Navigator::new(cfg.clone()).map_err(nav_err)?;
    let mut events = Vec::new();
    let mut next = 0;
    let mut out = Vec::with_capacity(targets.len());
    let mut first: Option<f64> = None;
    for s in &walk.samples {
        nav.push(s, &mut events).map_err(nav_err)?;
        events.clear();
        let Some(t) = nav.filter_t_s() else {
            continue;
        };
        while next < targets.len() && targets[next].0 <= t {
            let (tt, h) = targets[next];
            next += 1;
            // Only the sample at the target itself (a stance the filter skipped past, e.g.
            // during calibration, is left out).
            if t - tt > 0.02 {
                continue;
            }
            let Some(x) = nav.filter_state() else {
                continue;
            };
            let truth = Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), h) * mount;
            let err = x.att * UnitQuaternion::from_rotation_matrix(&truth).inverse();
            let yaw = err.euler_angles().2;
            let y0 = *first.get_or_insert(yaw);
            out.push((tt, wrap_pi(yaw - y0)));
        }
    }
    let summary = nav.finish().map_err(nav_err)?;
    // Unwrap the trace (errors beyond +-pi on an hour's walk with a bad gyro).
    let mut prev_raw = 0.0;
    let mut prev = 0.0;
    for p in &mut out {
        let raw = p.1;
        p.1 = prev + wrap_pi(raw - prev_raw);
        prev_raw = raw;
        prev = p.1;
    }
    Ok((out, summary))
}

/// The yaw error at `t_s` after the trace's start (nearest foot-flat), rad.
fn at(trace: &[(f64, f64)], t_s: f64) -> Option<f64> {
    let t0 = trace.first()?.0;
    let i = trace.partition_point(|p| p.0 - t0 < t_s);
    trace.get(i).map(|p| p.1)
}

/// Per-minute means, straight line removed: (increments' RMS per sqrt(60 s), slope rad/s).
fn walk_and_drift(trace: &[(f64, f64)]) -> Option<(f64, f64)> {
    let t0 = trace.first()?.0;
    let mut per_min: Vec<(f64, f64)> = Vec::new();
    let (mut sum, mut n, mut k) = (0.0, 0usize, 0usize);
    for &(t, y) in trace {
        let m = ((t - t0) / 60.0).floor() as usize;
        if m != k && n > 0 {
            per_min.push((60.0 * (k as f64 + 0.5), sum / n as f64));
            sum = 0.0;
            n = 0;
        }
        k = m;
        sum += y;
        n += 1;
    }
    if per_min.len() < 4 {
        return None;
    }
    let nn = per_min.len() as f64;
    let mt = per_min.iter().map(|p| p.0).sum::<f64>() / nn;
    let my = per_min.iter().map(|p| p.1).sum::<f64>() / nn;
    let sxy: f64 = per_min.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    let sxx: f64 = per_min.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let slope = sxy / sxx.max(1e-9);
    let res: Vec<f64> = per_min
        .iter()
        .map(|p| p.1 - my - slope * (p.0 - mt))
        .collect();
    let inc: Vec<f64> = res.windows(2).map(|r| r[1] - r[0]).collect();
    let rms = (inc.iter().map(|x| x * x).sum::<f64>() / inc.len() as f64).sqrt();
    Some((rms / 60f64.sqrt(), slope))
}

fn rms(v: &[f64]) -> f64 {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Runs the experiment with `cfg` over [`WALK_SEEDS`] (or the first `walks` of them) and
/// every gyroscope variant; `tick` gets the name of each walk before it runs.
pub fn evaluate(
    cfg: &NavConfig,
    walks: usize,
    mut tick: impl FnMut(&str),
) -> Result<HeadingReport, EvalError> {
    let seeds = &WALK_SEEDS[..walks.clamp(1, WALK_SEEDS.len())];
    let mut rows = Vec::new();
    for var in variants() {
        let name = var.gyro;
        let mut at_h: Vec<Vec<f64>> = vec![Vec::new(); HORIZONS_S.len()];
        let (mut walks_q, mut drifts, mut closure, mut strides) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &seed in seeds {
            tick(&format!(
                "{name}, low-pass {}, loop seed {seed}",
                var.low_pass
            ));
            let mut spec = WalkSpec::new(Scenario::Loop, LOOP_M, Gait::Normal, seed);
            spec.gyro_errors = var.sources;
            spec.low_pass = var.low_pass;
            if !var.impacts {
                spec.impact_scale = 0.0;
            }
            spec.gps = false;
            let walk = simulate(&spec).map_err(|source| EvalError::Sim {
                what: format!("heading loop seed {seed}"),
                source,
            })?;
            // The navigator configured for the simulated module (its gyroscope lag).
            let c = NavConfig {
                height_m: walk.truth.height_m,
                ..crate::sim::cfg_for(cfg, &spec, true)
            };
            let (trace, s) = yaw_trace(&walk, &c)?;
            for (i, h) in HORIZONS_S.iter().enumerate() {
                at_h[i].push(at(&trace, *h).unwrap_or(f64::NAN));
            }
            if let Some((q, d)) = walk_and_drift(&trace) {
                walks_q.push(q);
                drifts.push(d);
            }
            let fin = s.final_position_m;
            closure.push(100.0 * fin[0].hypot(fin[1]) / walk.truth.distance_m);
            strides.push(s.strides as i64 - walk.truth.strides as i64);
        }
        rows.push(HeadingRow {
            gyro: name.to_owned(),
            low_pass: var.low_pass.to_string(),
            walks: seeds.len() as u32,
            rms_yaw_error_rad: at_h.iter().map(|v| rms(v)).collect(),
            heading_walk_rad_per_sqrt_s: rms(&walks_q),
            rms_drift_rad_s: rms(&drifts),
            closure_pct: closure,
            stride_count_error: strides,
        });
    }
    Ok(HeadingReport {
        horizons_s: HORIZONS_S.to_vec(),
        rows,
    })
}

/// Prints the table.
pub fn print(r: &HeadingReport) {
    println!(
        "== Heading: yaw error growth on {LOOP_M} m loops (normal pace), per gyroscope error =="
    );
    print!("  {:<24} {:<8}", "gyro", "low-pass");
    for h in &r.horizons_s {
        print!(" {:>9}", format!("{:.0} s", h));
    }
    println!(
        " {:>11} {:>10}  closure % per walk",
        "q rad/rs", "drift d/h"
    );
    for row in &r.rows {
        print!("  {:<24} {:<8}", row.gyro, row.low_pass);
        for v in &row.rms_yaw_error_rad {
            print!(" {:>8.2}d", v.to_degrees());
        }
        let cl: Vec<String> = row.closure_pct.iter().map(|c| format!("{c:.2}")).collect();
        println!(
            " {:>11.2e} {:>10.2}  {}",
            row.heading_walk_rad_per_sqrt_s,
            row.rms_drift_rad_s.to_degrees() * 3600.0,
            cl.join(" / ")
        );
    }
}
