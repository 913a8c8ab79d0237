//! `plasys eval --learning`: the learning layer's protocol (docs/learning.md).
//!
//! One shoe module (a module seed) and user; a calibration walk teaches a profile; test walks
//! on other walk seeds have GPS for their first 2 minutes, then none: the horizontal error at
//! 2, 5, 10 and 30 minutes into the outage, as % of the distance walked during it, with and
//! without the profile. Truth is the simulator's, never GPS. Also: the 5 km loop with GPS 5 of
//! every 15 minutes, GPS throughout with 30 % and 50 % outliers, `steps-calibrated` at other
//! paces, the calibration walk's convergence time and the cost of the fusion.

use std::time::Instant;

use plasys_core::learn::{
    fuse_trip, walk_own_sigmas, CalibrationConfig, CalibrationOutcome, CalibrationWalk, Estimate,
    Fusion, FusionConfig, FusionResult, GateCounts, GateDecision, Merged, Priors, Profile,
    TimeMerge,
};
use plasys_core::nav::{navigate, Method, NavConfig, NavSummary};
use plasys_core::sim::{
    self,
    gps::{geodetic_to_enu, DopplerQuality},
    Gait, GyroErrorSources, Scenario, SimWalk, WalkSpec,
};
use plasys_core::GpsFix;
use serde::Serialize;

use crate::EvalError;

type Result<T> = std::result::Result<T, EvalError>;

/// Outage lengths scored, minutes.
pub const OUTAGE_MIN: [f64; 4] = [2.0, 5.0, 10.0, 30.0];
/// GPS before the outage, s.
pub const GPS_BEFORE_S: f64 = 120.0;

/// Median and 95th percentile of a set of errors, %.
#[derive(Clone, Debug, Serialize)]
pub struct Stat {
    /// Median, %.
    pub median_pct: f64,
    /// 95th percentile, %.
    pub p95_pct: f64,
    /// Walks.
    pub n: usize,
}

/// Mean of the finite values (NaN when there are none).
fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

fn stat(mut v: Vec<f64>) -> Stat {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if v.is_empty() {
            f64::NAN
        } else {
            let i = ((v.len() - 1) as f64 * p).round() as usize;
            v[i]
        }
    };
    Stat {
        median_pct: q(0.5),
        p95_pct: q(0.95),
        n: v.len(),
    }
}

/// One outage length's scores.
#[derive(Clone, Debug, Serialize)]
pub struct OutageRow {
    /// Outage, min.
    pub outage_min: f64,
    /// With the profile.
    pub with_profile: Stat,
    /// Without (default priors).
    pub without_profile: Stat,
    /// The floor a profile cannot go below: the same walks on the same module with its
    /// gyroscope's learnable errors removed (scale, misalignment and the constant bias off; the
    /// noise and the bias random walk kept), fused with a perfect profile's priors (see
    /// [`perfect_profile_priors`]).
    pub perfect_profile: Stat,
}

/// Everything `eval --learning` measures.
#[derive(Clone, Debug, Serialize)]
pub struct LearningResults {
    /// Module seed.
    pub module_seed: u64,
    /// The profile after the calibration walk.
    pub profile: Profile,
    /// Calibration walk: accepted, convergence time, good-GPS metres.
    pub calibration_accepted: bool,
    /// Why not, if refused.
    pub calibration_reason: Option<String>,
    /// Seconds from start to convergence.
    pub calibration_converged_after_s: Option<f64>,
    /// The calibration walk's learned scale and its sigma, %.
    pub calibration_scale_pct: f64,
    /// ... its sigma, %.
    pub calibration_scale_sigma_pct: f64,
    /// The walk's true scale (the truth's chord lengths between the stride times over the
    /// INS's), %: what the learned scale should be.
    pub calibration_true_scale_pct: f64,
    /// The same walk cut at 5 minutes (fused with the calibration's fusion settings): scale,
    /// sigma and true scale over those 5 minutes, %.
    pub calibration_5min_pct: [f64; 3],
    /// Outage table.
    pub outages: Vec<OutageRow>,
    /// 5 km loop, GPS 5 min of every 15: error at the end of each 10-minute outage / distance
    /// since the last fix, %, the worst of the outages.
    pub loop_duty_end_pct: f64,
    /// ... and the distance since the last fix, m.
    pub loop_duty_since_fix_m: f64,
    /// The same loop without the profile, worst outage-end error, %.
    pub loop_duty_no_profile_pct: f64,
    /// The same loop with a perfect profile (the module without its gyroscope's learnable
    /// errors, [`perfect_profile_priors`]), worst outage-end error, %: the floor.
    pub loop_duty_perfect_pct: f64,
    /// 5 km loop, GPS in the first 5 minutes only, with the profile: end error / distance
    /// since the last fix, %.
    pub loop_first5_profile_pct: f64,
    /// ... without the profile.
    pub loop_first5_no_profile_pct: f64,
    /// ... with a perfect profile (as `loop_duty_perfect_pct`).
    pub loop_first5_perfect_pct: f64,
    /// GPS throughout, 30 % outliers: fused RMS error, m.
    pub outliers30_fused_rms_m: f64,
    /// ... the GPS's own RMS error (outliers excluded), m.
    pub outliers30_gps_rms_m: f64,
    /// ... largest fused position change caused by a rejected fix, m.
    pub outliers30_max_jump_m: f64,
    /// ... gate counts.
    pub outliers30_counts: GateCounts,
    /// 50 % outliers: fused RMS, m.
    pub outliers50_fused_rms_m: f64,
    /// ... the GPS's own RMS (outliers excluded), m.
    pub outliers50_gps_rms_m: f64,
    /// ... gate counts.
    pub outliers50_counts: GateCounts,
    /// `steps-calibrated` distance error after the calibration walk, % per gait (slow, normal,
    /// fast).
    pub steps_calibrated_pct: Vec<(String, f64)>,
    /// Fusion time / navigation time over the test walks, %.
    pub fusion_cost_pct: f64,
    /// Heading random walk of the INS measured on the test walks (after removing each walk's
    /// linear drift), rad/sqrt(s).
    pub ins_heading_walk_rad_per_sqrt_s: f64,
    /// What the Doppler speed and course do, per receiver variant and use.
    pub doppler: Vec<DopplerRow>,
    /// The fused distance against the INS's, per walk length and GPS quality.
    pub distance: Vec<DistanceRow>,
}

/// Distance error of the INS alone and of the fusion, on walks of one length with GPS
/// throughout (default priors), over the study's walk seeds.
#[derive(Clone, Debug, Serialize)]
pub struct DistanceRow {
    /// Walk length, m.
    pub length_m: f64,
    /// GPS: "sigma S m, doppler Q".
    pub gps: String,
    /// |INS distance - truth|, % (median / p95).
    pub ins: Stat,
    /// |fused - truth| with the distance weighted by the scale's evidence, %.
    pub fused: Stat,
    /// |fused - truth| with each stride's scale summed (the old running distance), %.
    pub fused_running: Stat,
    /// Mean of (INS - truth) / truth, %: the INS's bias over the walks.
    pub ins_bias_pct: f64,
    /// Mean of (fused - truth) / truth, %: the fused distance's bias over the walks.
    pub fused_bias_pct: f64,
}

/// One receiver variant and use of its Doppler velocity, over the study's walks.
#[derive(Clone, Debug, Serialize)]
pub struct DopplerRow {
    /// The simulated receiver's Doppler (none, good, poor).
    pub quality: String,
    /// What the fusion used: "position", "+speed", "+course", "+both".
    pub used: String,
    /// After 5 minutes of open-sky walking (default priors): the filter's scale sigma, %
    /// (median over the walks).
    pub scale_sigma_5min_pct: f64,
    /// ... |estimated - true scale|, % (median / p95; the true scale: the truth's distance over
    /// the INS's over those 5 minutes).
    pub scale_error_5min: Stat,
    /// ... mean of (estimated - true scale), %: the scale's bias over the walks.
    pub scale_bias_5min_pct: f64,
    /// Heading error at the end of the 2 minutes of GPS (no profile), degrees (median / p95 in
    /// the Stat's fields).
    pub heading_error_deg: Stat,
    /// Outage error after 2 minutes of GPS, no profile: 10 min, % (median / p95).
    pub outage_10min: Stat,
    /// ... 30 min.
    pub outage_30min: Stat,
}

fn walk(scenario: Scenario, distance_m: f64, gait: Gait, seed: u64, module: u64) -> WalkSpec {
    let mut s = WalkSpec::new(scenario, distance_m, gait, seed);
    s.module_seed = Some(module);
    s.gps_outages = false;
    s
}

/// Walk lengths of the distance study, m.
pub const DISTANCE_LENGTHS_M: [f64; 4] = [60.0, 300.0, 1000.0, 5000.0];

/// The fused distance vs the INS's: walks of each length, GPS throughout at a good (1.2 m) and
/// a poor (4 m) sigma, with and without Doppler, `walks` seeds each (fewer for 5 km).
pub fn distance_study(
    walks: u64,
    module: u64,
    progress: &dyn Fn(&str),
) -> Result<Vec<DistanceRow>> {
    let mut rows = Vec::new();
    for length_m in DISTANCE_LENGTHS_M {
        progress(&format!("distance study: {length_m} m"));
        for (sigma, q) in [
            (1.2, DopplerQuality::Good),
            (4.0, DopplerQuality::None),
            (4.0, DopplerQuality::Poor),
        ] {
            let n = if length_m > 2000.0 {
                walks.min(4)
            } else {
                walks
            };
            let (mut ins, mut fused, mut running) = (Vec::new(), Vec::new(), Vec::new());
            let (mut ins_signed, mut fused_signed) = (Vec::new(), Vec::new());
            for seed in 1..=n {
                let mut spec = walk(
                    Scenario::Outdoor,
                    length_m,
                    Gait::Normal,
                    700 + seed,
                    module,
                );
                spec.gps_quality.sigma_m = Some(sigma);
                spec.gps_quality.doppler = q;
                let (w, s, _) = simulate_and_navigate(&spec)?;
                let truth = w.truth.distance_m.max(1.0);
                ins.push(100.0 * (s.distance_m - truth).abs() / truth);
                ins_signed.push(100.0 * (s.distance_m - truth) / truth);
                for (cfg_evidence, out) in [(true, &mut fused), (false, &mut running)] {
                    let cfg = FusionConfig {
                        distance_by_evidence: cfg_evidence,
                        ..FusionConfig::default()
                    };
                    let r = fuse_trip(&cfg, Priors::default(), &s.track, &w.gps, false)?;
                    out.push(100.0 * (r.distance_m - truth).abs() / truth);
                    if cfg_evidence {
                        fused_signed.push(100.0 * (r.distance_m - truth) / truth);
                    }
                }
            }
            rows.push(DistanceRow {
                length_m,
                gps: format!("sigma {sigma} m, doppler {q}"),
                ins: stat(ins),
                fused: stat(fused),
                fused_running: stat(running),
                ins_bias_pct: mean(&ins_signed),
                fused_bias_pct: mean(&fused_signed),
            });
        }
    }
    Ok(rows)
}

/// The fusion's uses of the Doppler velocity compared by the study.
fn doppler_uses() -> [(&'static str, FusionConfig); 4] {
    let c = |speed, bearing| FusionConfig {
        doppler_speed: speed,
        doppler_bearing: bearing,
        ..FusionConfig::default()
    };
    [
        ("position", c(false, false)),
        ("+speed", c(true, false)),
        ("+course", c(false, true)),
        ("+both", c(true, true)),
    ]
}

/// True heading error of the fused track at stride `i` (its stride direction vs the truth's),
/// rad.
fn heading_error(w: &SimWalk, r: &FusionResult, i: usize) -> f64 {
    let k = (i.max(3) - 3)..=i;
    let (a, b) = (&r.points[*k.start()], &r.points[*k.end()]);
    let d = [
        b.position_m[0] - a.position_m[0],
        b.position_m[1] - a.position_m[1],
    ];
    let origin_shift = |p: &plasys_core::learn::FusedPoint| {
        p.geo
            .map(|g| geodetic_to_enu(w.gps_origin, [g.lat_deg, g.lon_deg, g.alt_m]))
    };
    let (Some(pa), Some(pb)) = (origin_shift(a), origin_shift(b)) else {
        return f64::NAN;
    };
    let (ta, tb) = (truth_at(w, a.t_s), truth_at(w, b.t_s));
    let g = [tb[0] - ta[0], tb[1] - ta[1]];
    let e = [pb[0] - pa[0], pb[1] - pa[1]];
    let _ = d;
    (e[0] * g[1] - e[1] * g[0]).atan2(e[0] * g[0] + e[1] * g[1])
}

/// What each Doppler variant and use does for calibration (5 minutes of open-sky GPS, default
/// priors) and for the outage after 2 minutes of GPS (no profile), over `walks` walks.
pub fn doppler_study(walks: u64, module: u64, progress: &dyn Fn(&str)) -> Result<Vec<DopplerRow>> {
    let mut rows = Vec::new();
    for q in DopplerQuality::ALL {
        progress(&format!("doppler study: {q}"));
        // Per use: sigma, scale error, heading error, 10 and 30 min outage.
        let mut acc: Vec<[Vec<f64>; 6]> = (0..4).map(|_| Default::default()).collect();
        for seed in 1..=walks {
            // Calibration: 5 minutes of a 1 km open-sky walk.
            let mut spec = walk(Scenario::Outdoor, 1000.0, Gait::Normal, 500 + seed, module);
            spec.gps_quality.doppler = q;
            let (w, s, _) = simulate_and_navigate(&spec)?;
            let t_end = s.track.first().map_or(0.0, |p| p.t_s) + 300.0;
            let track: Vec<_> = s.track.iter().copied().filter(|p| p.t_s <= t_end).collect();
            let ins: f64 = track
                .windows(2)
                .map(|p| {
                    (p[1].position_m[0] - p[0].position_m[0])
                        .hypot(p[1].position_m[1] - p[0].position_m[1])
                })
                .sum();
            let (t0, t1) = (
                track.first().map_or(0.0, |p| p.t_s),
                track.last().map_or(0.0, |p| p.t_s),
            );
            // The truth's chord lengths between the same stride times (what the scale scales).
            let chords: f64 = track
                .windows(2)
                .map(|p| {
                    let (a, b) = (truth_at(&w, p[0].t_s), truth_at(&w, p[1].t_s));
                    (b[0] - a[0]).hypot(b[1] - a[1])
                })
                .sum();
            let _ = (t0, t1);
            let true_scale = chords / ins.max(1.0) - 1.0;
            let fixes = fixes_until(&w, t_end);
            // The outage walk (as the protocol's test walks).
            let dist = 1.35 * (GPS_BEFORE_S + 31.0 * 60.0);
            let mut ospec = walk(Scenario::Outdoor, dist, Gait::Normal, seed, module);
            ospec.gps_quality.doppler = q;
            let (ow, os, _) = simulate_and_navigate(&ospec)?;
            let ofixes = fixes_until(&ow, GPS_BEFORE_S);
            let t_last = ofixes.last().map_or(0.0, |f| f.t_s);
            for (u, (_, cfg)) in doppler_uses().iter().enumerate() {
                let r = fuse_trip(cfg, Priors::default(), &track, &fixes, false)?;
                acc[u][0].push(100.0 * r.estimate.scale.sigma);
                acc[u][1].push(100.0 * (r.estimate.scale.value - true_scale).abs());
                acc[u][5].push(100.0 * (r.estimate.scale.value - true_scale));
                let r = fuse_trip(cfg, Priors::default(), &os.track, &ofixes, false)?;
                let i = r.points.partition_point(|p| p.t_s <= t_last);
                if i > 0 {
                    acc[u][2].push(heading_error(&ow, &r, i - 1).to_degrees().abs());
                }
                for (k, m) in [(3, 10.0), (4, 30.0)] {
                    let t = t_last + m * 60.0;
                    let i = r.points.partition_point(|p| p.t_s <= t);
                    if i == 0 || r.points[i - 1].t_s < t - 5.0 {
                        continue;
                    }
                    let d = truth_distance(&ow, t_last, r.points[i - 1].t_s);
                    acc[u][k].push(100.0 * fused_error(&ow, &r, i - 1) / d);
                }
            }
        }
        for (u, (name, _)) in doppler_uses().iter().enumerate() {
            if q == DopplerQuality::None && u > 0 {
                continue; // nothing to use
            }
            let [sig, err, head, o10, o30, bias] = std::mem::take(&mut acc[u]);
            rows.push(DopplerRow {
                quality: q.to_string(),
                used: (*name).to_string(),
                scale_sigma_5min_pct: stat(sig).median_pct,
                scale_error_5min: stat(err),
                scale_bias_5min_pct: mean(&bias),
                heading_error_deg: stat(head),
                outage_10min: stat(o10),
                outage_30min: stat(o30),
            });
        }
    }
    Ok(rows)
}

fn simulate_and_navigate(spec: &WalkSpec) -> Result<(SimWalk, NavSummary, f64)> {
    let w = sim::simulate(spec)?;
    let t = Instant::now();
    // As every path with the module's device info navigates (aligned to its sensors).
    let s = navigate(&NavConfig::default().aligned_to(&w.device_info), &w.samples)?;
    Ok((w, s, t.elapsed().as_secs_f64()))
}

/// Truth module position (east, north) at `t_s`, interpolated.
fn truth_at(w: &SimWalk, t_s: f64) -> [f64; 2] {
    let p = &w.truth.path_m;
    let x = (t_s * sim::TRUTH_PATH_RATE_HZ).clamp(0.0, (p.len() - 1) as f64);
    let i = (x.floor() as usize).min(p.len().saturating_sub(2));
    let a = x - i as f64;
    [
        p[i][1] + a * (p[i + 1][1] - p[i][1]),
        p[i][2] + a * (p[i + 1][2] - p[i][2]),
    ]
}

/// Truth path length between two times, m.
fn truth_distance(w: &SimWalk, t0: f64, t1: f64) -> f64 {
    let p = &w.truth.path_m;
    p.windows(2)
        .filter(|s| s[0][0] >= t0 && s[1][0] <= t1)
        .map(|s| (s[1][1] - s[0][1]).hypot(s[1][2] - s[0][2]))
        .sum()
}

/// The error at the end of an outage of `minutes` that starts at the last fix `t_last_s`, % of
/// the distance walked during it (`None` when the walk ends before it).
fn outage_end_error_pct(w: &SimWalk, r: &FusionResult, t_last_s: f64, minutes: f64) -> Option<f64> {
    let t_end = t_last_s + minutes * 60.0;
    let i = r.points.partition_point(|p| p.t_s <= t_end);
    if i == 0 || r.points[i - 1].t_s < t_end - 5.0 {
        return None;
    }
    let d = truth_distance(w, t_last_s, r.points[i - 1].t_s);
    Some(100.0 * fused_error(w, r, i - 1) / d)
}

/// What a perfect profile would give the fusion: the module's part of the heading drift and
/// turn gain known exactly (zero, on a module without those errors), so only each walk's own
/// part is left (`profile::walk_own_sigmas`, what `Profile::priors` keeps after any number of
/// walks); the distance scale as `learned` says.
pub fn perfect_profile_priors(learned: &Priors) -> Priors {
    let (drift_sigma, turn_sigma) = walk_own_sigmas();
    let zero = |sigma: f64| Estimate { value: 0.0, sigma };
    Priors {
        scale_by_band: learned.scale_by_band,
        drift_rad_s: zero(drift_sigma),
        turn_gain: zero(turn_sigma),
        from_profile: true,
    }
}

/// Horizontal error of a fused point against the truth, m.
fn fused_error(w: &SimWalk, r: &FusionResult, i: usize) -> f64 {
    let p = &r.points[i];
    let Some(g) = p.geo else {
        return f64::NAN;
    };
    let e = geodetic_to_enu(w.gps_origin, [g.lat_deg, g.lon_deg, g.alt_m]);
    let t = truth_at(w, p.t_s);
    (e[0] - t[0]).hypot(e[1] - t[1])
}

/// Horizontal RMS error of the (non-outlier) fixes against the truth, m.
fn gps_rms(w: &SimWalk) -> f64 {
    let out: std::collections::HashSet<u64> = w
        .truth
        .gps_outlier_t_s
        .iter()
        .map(|t| t.to_bits())
        .collect();
    let e: Vec<f64> = w
        .gps
        .iter()
        .filter(|f| !out.contains(&f.t_s.to_bits()))
        .map(|f| {
            let e = geodetic_to_enu(w.gps_origin, [f.lat_deg, f.lon_deg, f.alt_m]);
            let t = truth_at(w, f.t_s);
            (e[0] - t[0]).powi(2) + (e[1] - t[1]).powi(2)
        })
        .collect();
    (e.iter().sum::<f64>() / e.len().max(1) as f64).sqrt()
}

/// End error as % of the distance since the last accepted fix.
/// A walk's fixes up to `t_s` (the GPS before an outage that lasts to the walk's end).
fn fixes_until(w: &SimWalk, t_s: f64) -> Vec<GpsFix> {
    w.gps.iter().copied().filter(|f| f.t_s <= t_s).collect()
}

/// The worst error at the end of an outage (the last stride before GPS returns after a gap of
/// a minute or more), % of the distance walked since the last fix, and that distance, m.
fn worst_outage_end(w: &SimWalk, r: &FusionResult) -> (f64, f64) {
    let mut worst = (0.0f64, 0.0f64);
    for pair in w.gps.windows(2) {
        let (a, b) = (pair[0].t_s, pair[1].t_s);
        if b - a < 60.0 {
            continue;
        }
        let i = r.points.partition_point(|p| p.t_s < b);
        if i == 0 {
            continue;
        }
        let e = fused_error(w, r, i - 1);
        let d = truth_distance(w, a, r.points[i - 1].t_s);
        let pct = 100.0 * e / d.max(1.0);
        if pct > worst.0 {
            worst = (pct, d);
        }
    }
    worst
}

/// The same walk on the same module without the gyroscope's learnable errors (scale,
/// misalignment and the constant bias off; the noise and the bias random walk kept): what a
/// perfect profile would leave.
fn without_learnable_errors(spec: &WalkSpec) -> WalkSpec {
    let mut s = spec.clone();
    s.gyro_errors = GyroErrorSources {
        noise: true,
        bias_walk: true,
        ..GyroErrorSources::NONE
    };
    s
}

fn end_since_fix_pct(w: &SimWalk, r: &FusionResult, last_fix_t: f64) -> (f64, f64) {
    let i = r.points.len() - 1;
    let e = fused_error(w, r, i);
    let d = truth_distance(w, last_fix_t, r.points[i].t_s);
    (100.0 * e / d.max(1.0), d)
}

/// A finished walk's strides and fixes in the order the fusion takes them ([`TimeMerge`]).
fn in_fusion_order(track: &[plasys_core::nav::StrideRecord], fixes: &[GpsFix]) -> Vec<Merged> {
    let mut m = TimeMerge::default();
    for f in fixes {
        m.push_fix(*f);
    }
    for s in track {
        m.push_stride(*s);
    }
    std::iter::from_fn(|| m.finish()).collect()
}

fn calibrate(module: u64) -> Result<Calibrated> {
    let spec = walk(
        Scenario::Outdoor,
        1500.0,
        Gait::Normal,
        9_000 + module,
        module,
    );
    let (w, s, _) = simulate_and_navigate(&spec)?;
    let mut cal = CalibrationWalk::new(CalibrationConfig::default())?;
    for item in in_fusion_order(&s.track, &w.gps) {
        match item {
            Merged::Fix(f) => {
                cal.push_fix(&f);
            }
            Merged::Stride(st) => {
                cal.push_stride(&st);
            }
        }
    }
    let outcome = cal.finish();
    let true_scale = |t_end: f64| {
        let track: Vec<_> = s.track.iter().filter(|p| p.t_s <= t_end).collect();
        let (ins, chords) = track.windows(2).fold((0.0, 0.0), |(i, c), p| {
            let (a, b) = (truth_at(&w, p[0].t_s), truth_at(&w, p[1].t_s));
            (
                i + (p[1].position_m[0] - p[0].position_m[0])
                    .hypot(p[1].position_m[1] - p[0].position_m[1]),
                c + (b[0] - a[0]).hypot(b[1] - a[1]),
            )
        });
        100.0 * (chords / f64::max(ins, 1.0) - 1.0)
    };
    let whole = true_scale(f64::INFINITY);
    let t5 = s.track.first().map_or(0.0, |p| p.t_s) + 300.0;
    let track5: Vec<_> = s.track.iter().copied().filter(|p| p.t_s <= t5).collect();
    let fixes5 = fixes_until(&w, t5);
    let r5 = fuse_trip(
        &CalibrationConfig::default().fusion,
        Priors::default(),
        &track5,
        &fixes5,
        false,
    )?;
    let at5 = [
        100.0 * r5.estimate.scale.value,
        100.0 * r5.estimate.scale.sigma,
        true_scale(t5),
    ];
    let mut profile = Profile::new();
    match &outcome {
        CalibrationOutcome::Accepted(r) => {
            profile.learn(&r.fusion);
        }
        CalibrationOutcome::Refused { fusion, .. } => {
            // Still report what the walk would have taught (the numbers show why).
            profile.learn(fusion);
        }
    }
    Ok(Calibrated {
        profile,
        outcome,
        true_scale_pct: whole,
        at_5min_pct: at5,
    })
}

/// What the calibration walk gave, with its truth.
struct Calibrated {
    profile: Profile,
    outcome: CalibrationOutcome,
    true_scale_pct: f64,
    at_5min_pct: [f64; 3],
}

/// Runs the protocol over `walks` test walks.
pub fn evaluate(walks: u64, module: u64, progress: &dyn Fn(&str)) -> Result<LearningResults> {
    let fcfg = FusionConfig::default();
    progress("calibration walk");
    let cal = calibrate(module)?;
    let (profile, outcome) = (cal.profile, cal.outcome);
    let cal_fusion = match &outcome {
        CalibrationOutcome::Accepted(r) => &r.fusion,
        CalibrationOutcome::Refused { fusion, .. } => fusion,
    };
    let calibration_scale_pct = 100.0 * cal_fusion.estimate.scale.value;
    let calibration_scale_sigma_pct = 100.0 * cal_fusion.estimate.scale.sigma;
    let (calibration_accepted, calibration_reason, calibration_converged_after_s) = match &outcome {
        CalibrationOutcome::Accepted(r) => (true, None, r.converged_after_s),
        CalibrationOutcome::Refused { reason, .. } => (false, Some(reason.describe()), None),
    };
    let priors = profile.priors();

    // Test walks: 2 min GPS then 30 min outage.
    let mut with: Vec<Vec<f64>> = vec![Vec::new(); OUTAGE_MIN.len()];
    let mut without: Vec<Vec<f64>> = vec![Vec::new(); OUTAGE_MIN.len()];
    let mut perfect: Vec<Vec<f64>> = vec![Vec::new(); OUTAGE_MIN.len()];
    let perfect_priors = perfect_profile_priors(&priors);
    let (mut nav_s, mut fus_s) = (0.0_f64, 0.0_f64);
    let mut walk_rw = Vec::new();
    for seed in 1..=walks {
        progress(&format!("test walk {seed}/{walks}"));
        let dist = 1.35 * (GPS_BEFORE_S + 31.0 * 60.0);
        let spec = walk(Scenario::Outdoor, dist, Gait::Normal, seed, module);
        let (w, s, t_nav) = simulate_and_navigate(&spec)?;
        nav_s += t_nav;
        let fixes = fixes_until(&w, GPS_BEFORE_S);
        let t_last = fixes.last().map_or(0.0, |f| f.t_s);
        let t0 = Instant::now();
        let rp = fuse_trip(&fcfg, priors.clone(), &s.track, &fixes, false)?;
        fus_s += t0.elapsed().as_secs_f64();
        let rn = fuse_trip(&fcfg, Priors::default(), &s.track, &fixes, false)?;
        let (wo, so, _) = simulate_and_navigate(&without_learnable_errors(&spec))?;
        let fixes_o = fixes_until(&wo, GPS_BEFORE_S);
        let ro = fuse_trip(&fcfg, perfect_priors.clone(), &so.track, &fixes_o, false)?;
        let t_last_o = fixes_o.last().map_or(0.0, |f| f.t_s);
        for (k, m) in OUTAGE_MIN.iter().enumerate() {
            if let Some(e) = outage_end_error_pct(&w, &rp, t_last, *m) {
                with[k].push(e);
            }
            if let Some(e) = outage_end_error_pct(&w, &rn, t_last, *m) {
                without[k].push(e);
            }
            if let Some(e) = outage_end_error_pct(&wo, &ro, t_last_o, *m) {
                perfect[k].push(e);
            }
        }
        walk_rw.push(heading_walk(&w, &s));
    }
    let outages = OUTAGE_MIN
        .iter()
        .enumerate()
        .map(|(k, m)| OutageRow {
            outage_min: *m,
            with_profile: stat(with[k].clone()),
            without_profile: stat(without[k].clone()),
            perfect_profile: stat(perfect[k].clone()),
        })
        .collect();

    // The 5 km loop (seed 5), GPS 5 of every 15 minutes, and GPS in the first 5 minutes only.
    progress("5 km loop");
    let mut spec = walk(Scenario::Loop, 5000.0, Gait::Normal, 5, module);
    spec.gps_quality.duty_s = Some([300.0, 600.0]);
    let (w, s, _) = simulate_and_navigate(&spec)?;
    let (wo, so, _) = simulate_and_navigate(&without_learnable_errors(&spec))?;
    let r = fuse_trip(&fcfg, priors.clone(), &s.track, &w.gps, false)?;
    let (loop_duty_end_pct, loop_duty_since_fix_m) = worst_outage_end(&w, &r);
    let r = fuse_trip(&fcfg, Priors::default(), &s.track, &w.gps, false)?;
    let loop_duty_no_profile_pct = worst_outage_end(&w, &r).0;
    let r = fuse_trip(&fcfg, perfect_priors.clone(), &so.track, &wo.gps, false)?;
    let loop_duty_perfect_pct = worst_outage_end(&wo, &r).0;
    let (fixes, fixes_o) = (fixes_until(&w, 300.0), fixes_until(&wo, 300.0));
    let last5 = fixes.last().map_or(0.0, |f| f.t_s);
    let r = fuse_trip(&fcfg, priors.clone(), &s.track, &fixes, false)?;
    let loop_first5_profile_pct = end_since_fix_pct(&w, &r, last5).0;
    let r = fuse_trip(&fcfg, Priors::default(), &s.track, &fixes, false)?;
    let loop_first5_no_profile_pct = end_since_fix_pct(&w, &r, last5).0;
    let r = fuse_trip(&fcfg, perfect_priors.clone(), &so.track, &fixes_o, false)?;
    let last5_o = fixes_o.last().map_or(0.0, |f| f.t_s);
    let loop_first5_perfect_pct = end_since_fix_pct(&wo, &r, last5_o).0;

    // Outliers.
    progress("outliers");
    let outliers = |rate: f64| -> Result<(f64, f64, f64, GateCounts)> {
        let mut spec = walk(Scenario::Outdoor, 1500.0, Gait::Normal, 77, module);
        spec.gps_quality.outlier_rate = rate;
        let (w, s, _) = simulate_and_navigate(&spec)?;
        let mut f = Fusion::new(fcfg.clone(), priors.clone())?;
        let mut max_jump: f64 = 0.0;
        for item in in_fusion_order(&s.track, &w.gps) {
            match item {
                Merged::Fix(fix) => {
                    let before = f.position_m();
                    let d = f.push_fix(&fix);
                    let after = f.position_m();
                    if matches!(d, GateDecision::Rejected { .. }) {
                        max_jump = max_jump.max((after[0] - before[0]).hypot(after[1] - before[1]));
                    }
                }
                Merged::Stride(st) => {
                    f.push_stride(&st);
                }
            }
        }
        let r = f.finish();
        let e: Vec<f64> = (0..r.points.len())
            .map(|i| fused_error(&w, &r, i))
            .filter(|e| e.is_finite())
            .collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        Ok((rms, gps_rms(&w), max_jump, r.counts))
    };
    let (outliers30_fused_rms_m, outliers30_gps_rms_m, outliers30_max_jump_m, outliers30_counts) =
        outliers(0.3)?;
    let (outliers50_fused_rms_m, outliers50_gps_rms_m, _, outliers50_counts) = outliers(0.5)?;

    // steps-calibrated at other paces.
    progress("steps-calibrated");
    let mut steps_calibrated_pct = Vec::new();
    for gait in [Gait::Slow, Gait::Normal, Gait::Fast] {
        let spec = walk(Scenario::Outdoor, 600.0, gait, 300, module);
        let w = sim::simulate(&spec)?;
        let mut c = NavConfig {
            method: Method::StepsCalibrated,
            ..NavConfig::default()
        };
        c.step.calibrated_a_m = profile.step_model.a_m;
        c.step.calibrated_b_m_s = profile.step_model.b_m_s;
        let s = navigate(&c, &w.samples)?;
        steps_calibrated_pct.push((
            gait.to_string(),
            100.0 * (s.distance_m - w.truth.distance_m) / w.truth.distance_m,
        ));
    }
    let doppler = doppler_study(walks.min(10), module, progress)?;
    let distance = distance_study(walks.min(8), module, progress)?;
    walk_rw.retain(|x| x.is_finite());
    let ins_heading_walk_rad_per_sqrt_s =
        (walk_rw.iter().map(|x| x * x).sum::<f64>() / walk_rw.len().max(1) as f64).sqrt();
    Ok(LearningResults {
        module_seed: module,
        profile,
        calibration_accepted,
        calibration_reason,
        calibration_converged_after_s,
        calibration_scale_pct,
        calibration_scale_sigma_pct,
        calibration_true_scale_pct: cal.true_scale_pct,
        calibration_5min_pct: cal.at_5min_pct,
        outages,
        loop_duty_end_pct,
        loop_duty_since_fix_m,
        loop_duty_no_profile_pct,
        loop_duty_perfect_pct,
        loop_first5_profile_pct,
        loop_first5_no_profile_pct,
        loop_first5_perfect_pct,
        outliers30_fused_rms_m,
        outliers30_gps_rms_m,
        outliers30_max_jump_m,
        outliers30_counts,
        outliers50_fused_rms_m,
        outliers50_gps_rms_m,
        outliers50_counts,
        steps_calibrated_pct,
        fusion_cost_pct: 100.0 * fus_s / nav_s.max(1e-9),
        ins_heading_walk_rad_per_sqrt_s,
        doppler,
        distance,
    })
}

/// The INS's heading error random walk on one walk: the true heading error per minute (INS
/// stride directions vs true ones), a straight line fitted (the learnable drift), the
/// residual increments' RMS per sqrt(60 s).
fn heading_walk(w: &SimWalk, s: &NavSummary) -> f64 {
    let mut per_min: Vec<(f64, f64)> = Vec::new();
    let (mut acc, mut len, mut t0) = (0.0, 0.0, 0.0);
    let mut offset = None;
    for k in 1..s.track.len() {
        let (a, b) = (&s.track[k - 1], &s.track[k]);
        let d = [
            b.position_m[0] - a.position_m[0],
            b.position_m[1] - a.position_m[1],
        ];
        let (pa, pb) = (truth_at(w, a.t_s), truth_at(w, b.t_s));
        let g = [pb[0] - pa[0], pb[1] - pa[1]];
        let li = d[0].hypot(d[1]);
        if li < 0.3 {
            continue;
        }
        let ang = (d[0] * g[1] - d[1] * g[0]).atan2(d[0] * g[0] + d[1] * g[1]);
        let o = *offset.get_or_insert(ang);
        let mut x = ang - o;
        x = (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        acc += x * li;
        len += li;
        if b.t_s - t0 >= 60.0 {
            per_min.push((b.t_s, acc / len));
            acc = 0.0;
            len = 0.0;
            t0 = b.t_s;
        }
    }
    if per_min.len() < 4 {
        return f64::NAN;
    }
    // Least-squares line, then the residuals' first differences.
    let n = per_min.len() as f64;
    let mt = per_min.iter().map(|p| p.0).sum::<f64>() / n;
    let my = per_min.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = per_min.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    let sxx: f64 = per_min.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let slope = sxy / sxx.max(1e-9);
    let res: Vec<f64> = per_min
        .iter()
        .map(|p| p.1 - my - slope * (p.0 - mt))
        .collect();
    let inc: Vec<f64> = res.windows(2).map(|r| r[1] - r[0]).collect();
    let rms = (inc.iter().map(|x| x * x).sum::<f64>() / inc.len() as f64).sqrt();
    rms / 60f64.sqrt()
}

/// Prints the tables.
pub fn print(r: &LearningResults) {
    println!("learning layer (module seed {}):", r.module_seed);
    println!(
        "  calibration walk: {} {}",
        if r.calibration_accepted {
            "accepted"
        } else {
            "refused"
        },
        r.calibration_reason.clone().unwrap_or_default()
    );
    if let Some(t) = r.calibration_converged_after_s {
        println!("  converged after {t:.0} s");
    }
    println!(
        "  calibration walk scale {:+.3} % +- {:.3} %, true {:+.3} % (error {:+.3} %); at 5 min {:+.3} % +- {:.3} %, true {:+.3} % (error {:+.3} %)",
        r.calibration_scale_pct,
        r.calibration_scale_sigma_pct,
        r.calibration_true_scale_pct,
        r.calibration_scale_pct - r.calibration_true_scale_pct,
        r.calibration_5min_pct[0],
        r.calibration_5min_pct[1],
        r.calibration_5min_pct[2],
        r.calibration_5min_pct[0] - r.calibration_5min_pct[2],
    );
    let p = &r.profile;
    for (b, v) in &p.scale_by_band {
        println!(
            "  profile scale[{}] = {:+.3} % +- {:.3} %",
            b.as_str(),
            100.0 * v.value,
            100.0 * v.sigma
        );
    }
    println!(
        "  profile drift = {:+.2} +- {:.2} deg/h, turn gain = {:+.4} +- {:.4}, step = {:.3} + {:.3} x cadence",
        p.drift_rad_s.value.to_degrees() * 3600.0,
        p.drift_rad_s.sigma.to_degrees() * 3600.0,
        p.turn_gain.value,
        p.turn_gain.sigma,
        p.step_model.a_m,
        p.step_model.b_m_s
    );
    println!(
        "  outage after 2 min GPS | with profile median / p95 | without median / p95 | perfect profile median / p95 | walks"
    );
    for o in &r.outages {
        println!(
            "  {:>4.0} min              | {:>6.2} % / {:>6.2} %      | {:>6.2} % / {:>6.2} %  | {:>6.2} % / {:>6.2} %             | {}",
            o.outage_min,
            o.with_profile.median_pct,
            o.with_profile.p95_pct,
            o.without_profile.median_pct,
            o.without_profile.p95_pct,
            o.perfect_profile.median_pct,
            o.perfect_profile.p95_pct,
            o.with_profile.n
        );
    }
    println!(
        "  (perfect profile: the same walks with the gyroscope's scale, misalignment and constant bias off, fused with priors that know them: the floor for any profile)"
    );
    println!(
        "  5 km loop, GPS 5 of 15 min: worst outage-end error {:.2} % of the {:.0} m since the last fix ({:.2} % without profile, {:.2} % perfect profile)",
        r.loop_duty_end_pct, r.loop_duty_since_fix_m, r.loop_duty_no_profile_pct, r.loop_duty_perfect_pct
    );
    println!(
        "  5 km loop, GPS first 5 min only: {:.2} % with profile, {:.2} % without, {:.2} % perfect profile",
        r.loop_first5_profile_pct, r.loop_first5_no_profile_pct, r.loop_first5_perfect_pct
    );
    println!(
        "  30 % outliers: fused RMS {:.2} m vs GPS {:.2} m, largest move on a rejected fix {:.3} m, gate {:?}",
        r.outliers30_fused_rms_m, r.outliers30_gps_rms_m, r.outliers30_max_jump_m, r.outliers30_counts
    );
    println!(
        "  50 % outliers: fused RMS {:.2} m vs GPS {:.2} m, gate {:?}",
        r.outliers50_fused_rms_m, r.outliers50_gps_rms_m, r.outliers50_counts
    );
    for (g, e) in &r.steps_calibrated_pct {
        println!("  steps-calibrated at {g} pace: {e:+.2} %");
    }
    println!(
        "  fusion cost: {:.2} % of navigation time",
        r.fusion_cost_pct
    );
    println!(
        "  INS heading random walk (unlearnable): {:.2e} rad/sqrt(s)",
        r.ins_heading_walk_rad_per_sqrt_s
    );
    println!("  Doppler | used     | scale sigma 5 min | |scale err| 5 min med / p95 | scale bias | heading err at outage med / p95 | 10 min outage med / p95 | 30 min med");
    for d in &r.doppler {
        println!(
            "  {:<7} | {:<8} | {:>6.3} %          | {:>6.3} % / {:>6.3} %         | {:>+7.3} %  | {:>5.2} / {:>5.2} deg                | {:>5.2} % / {:>5.2} %        | {:>5.2} %",
            d.quality,
            d.used,
            d.scale_sigma_5min_pct,
            d.scale_error_5min.median_pct,
            d.scale_error_5min.p95_pct,
            d.scale_bias_5min_pct,
            d.heading_error_deg.median_pct,
            d.heading_error_deg.p95_pct,
            d.outage_10min.median_pct,
            d.outage_10min.p95_pct,
            d.outage_30min.median_pct
        );
    }
    println!("  distance | GPS                     | INS alone med / p95 | fused (evidence) med / p95 | fused (running) med / p95 | bias INS / fused");
    for d in &r.distance {
        println!(
            "  {:>6.0} m | {:<23} | {:>5.2} % / {:>5.2} %   | {:>5.2} % / {:>5.2} %          | {:>5.2} % / {:>5.2} %         | {:>+5.2} % / {:>+5.2} %",
            d.length_m,
            d.gps,
            d.ins.median_pct,
            d.ins.p95_pct,
            d.fused.median_pct,
            d.fused.p95_pct,
            d.fused_running.median_pct,
            d.fused_running.p95_pct,
            d.ins_bias_pct,
            d.fused_bias_pct
        );
    }
}
