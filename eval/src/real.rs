//! The real recordings in a datasets folder (`../shared/datasets` here): x-io loops, the MicroStrain footprint walks
//! (ruler-measured ground control points) and the gaitmap motion-capture walk.

use std::path::Path;

use plasys_core::nav::{navigate, NavConfig, NavSummary};
use plasys_core::recording::{import_csv, ImportOptions, Preset};
use plasys_core::ImuSample;
use serde::Serialize;

use crate::EvalError;

/// One x-io loop walk.
#[derive(Debug, Clone, Serialize)]
pub struct LoopResult {
    /// File name.
    pub name: String,
    /// Nominal walked length from the upstream README, m.
    pub nominal_length_m: f64,
    /// Our distance, m.
    pub distance_m: f64,
    /// Strides found.
    pub strides: u32,
    /// Horizontal distance between start and end, m (truth: 0).
    pub closure_m: f64,
    /// Closure as % of our distance.
    pub closure_pct_of_distance: f64,
    /// Closure as % of the nominal length.
    pub closure_pct_of_nominal: f64,
}

/// One footprint walk.
#[derive(Debug, Clone, Serialize)]
pub struct FootprintResult {
    /// Experiment number.
    pub exp_id: u32,
    /// Format A (200 Hz, g) or B (250 Hz, m/s^2).
    pub format: char,
    /// GCP polyline length, m.
    pub truth_distance_m: f64,
    /// Our distance, m.
    pub distance_m: f64,
    /// Signed distance error, %.
    pub distance_error_pct: f64,
    /// Number of strides in the ground truth.
    pub truth_strides: u32,
    /// Our strides.
    pub strides: u32,
    /// Mean per-footprint horizontal position error after aligning the initial heading
    /// (rotation fitted on the first 3 strides, better of the two handednesses), m.
    pub mean_stride_position_error_m: f64,
    /// Largest per-footprint error, m.
    pub max_stride_position_error_m: f64,
    /// Error of the last footprint compared, m.
    pub final_position_error_m: f64,
    /// The handedness used: +1 as stored, -1 with y negated.
    pub handedness: i8,
}

/// One foot of the motion-capture walk.
#[derive(Debug, Clone, Serialize)]
pub struct MocapResult {
    /// left or right.
    pub foot: String,
    /// Truth: the sum of the heel marker's horizontal displacements between consecutive
    /// foot-flat phases of the motion capture (stride lengths, start and end standing
    /// included), m. This is what our distance measures (see [`mocap_stride_distance`]).
    pub truth_distance_m: f64,
    /// Foot-flat phases found in the motion capture (start and end standing included).
    pub truth_stances: u32,
    /// For reference: the heel marker's horizontal path length frame to frame at 100 Hz, m
    /// (the truth until 15 Dec; longer by the swing's sideways curve and the marker jitter).
    pub heel_path_m: f64,
    /// Our distance, m.
    pub distance_m: f64,
    /// Signed error, %.
    pub distance_error_pct: f64,
    /// Our strides.
    pub strides: u32,
    /// Hand-labelled straight-walking strides of this foot (turns excluded; for reference).
    pub labelled_strides: u32,
    /// Horizontal start-to-end distance, m (truth: about 0.13 m).
    pub closure_m: f64,
}

/// Everything measured on the real recordings for one configuration.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RealResults {
    /// x-io loops.
    pub xio: Vec<LoopResult>,
    /// Footprint walks.
    pub footprints: Vec<FootprintResult>,
    /// Mean absolute distance error over the format-A walks (31-40), %.
    pub footprints_a_mean_abs_distance_error_pct: f64,
    /// Format-A walks with the exact stride count.
    pub footprints_a_exact_strides: u32,
    /// Format-A walks.
    pub footprints_a_count: u32,
    /// Mean per-footprint position error over the format-A walks, m.
    pub footprints_a_mean_position_error_m: f64,
    /// Motion-capture walk, per foot.
    pub mocap: Vec<MocapResult>,
    /// What was not found.
    pub missing: Vec<String>,
}

fn load(path: &Path, opts: &ImportOptions) -> Result<Vec<ImuSample>, EvalError> {
    let f = std::fs::File::open(path).map_err(|source| EvalError::Io {
        path: path.to_owned(),
        source,
    })?;
    let rec = import_csv(
        std::io::BufReader::new(f),
        &path.display().to_string(),
        opts,
    )
    .map_err(|source| EvalError::Import {
        path: path.to_owned(),
        source,
    })?;
    Ok(rec.samples)
}

/// Import options for a MicroStrain footprint walk: experiments up to 40 are format A
/// (scaled outputs), the later ones format B (the filter's estimated outputs).
pub fn gdins_preset(exp_id: u32) -> Preset {
    if exp_id <= 40 {
        Preset::SensorconnectScaled
    } else {
        Preset::SensorconnectEstimated
    }
}

/// The import preset for one foot (`left` or `right`) of the gaitmap walk.
pub fn gaitmap_preset(foot: &str) -> Preset {
    if foot == "left" {
        Preset::GaitmapLeft
    } else {
        Preset::GaitmapRight
    }
}

fn read_rows(path: &Path, skip: usize) -> Result<Vec<Vec<f64>>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.to_owned(),
        source,
    })?;
    Ok(text
        .lines()
        .skip(skip)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect())
}

/// Per-footprint error after the best rotation (fitted on the first `k_fit` strides) and the
/// better handedness. `ours` and `truth` start with the origin.
pub fn footprint_errors(
    ours: &[[f64; 2]],
    truth: &[[f64; 2]],
    k_fit: usize,
) -> (f64, f64, f64, i8) {
    let n = ours.len().min(truth.len());
    let mut best = (f64::INFINITY, 0.0, 0.0, 1i8);
    if n < 2 {
        return (0.0, 0.0, 0.0, 1);
    }
    for hand in [1i8, -1] {
        let t: Vec<[f64; 2]> = truth.iter().map(|p| [p[0], p[1] * hand as f64]).collect();
        let (mut sc, mut cc) = (0.0, 0.0);
        for k in 1..n.min(k_fit + 1) {
            let (a, b) = (t[k], ours[k]);
            cc += a[0] * b[0] + a[1] * b[1];
            sc += a[0] * b[1] - a[1] * b[0];
        }
        let th = sc.atan2(cc);
        let (s, c) = th.sin_cos();
        let errs: Vec<f64> = (1..n)
            .map(|k| {
                let p = t[k];
                let r = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
                (r[0] - ours[k][0]).hypot(r[1] - ours[k][1])
            })
            .collect();
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        let max = errs.iter().cloned().fold(0.0, f64::max);
        let last = *errs.last().unwrap_or(&0.0);
        if mean < best.0 {
            best = (mean, max, last, hand);
        }
    }
    best
}

/// A foot is flat (at rest) in a motion-capture frame when every one of its markers moves
/// horizontally slower than this, m/s.
pub const MOCAP_FLAT_SPEED_MPS: f64 = 0.1;
/// Foot-flat phases separated by less than this are one stance (as `min_swing_s`), s.
pub const MOCAP_MIN_SWING_S: f64 = 0.3;

/// Stride-length truth from motion capture: the sum of the horizontal displacements of the
/// reference marker (`markers[..][0]`) between consecutive foot-flat phases, the quantity a
/// zero-velocity-aided foot INS measures (and gaitmap's own stride length, from min_vel to
/// min_vel). `markers[i]` holds the horizontal positions (m) of the foot's markers in frame
/// `i`; a frame is foot-flat when each marker's central-difference speed is below
/// [`MOCAP_FLAT_SPEED_MPS`]. Each phase is represented by its slowest frame; the walk's first
/// and last frames stand for the standing start and end when the foot is flat there.
/// Returns (distance, phases). The frame-to-frame path length is not this: it adds the
/// swing's sideways curve and the marker jitter (about 2 % on the gaitmap walk).
pub fn mocap_stride_distance(markers: &[Vec<[f64; 2]>], rate_hz: f64) -> (f64, u32) {
    let n = markers.len();
    if n < 3 {
        return (0.0, 0);
    }
    let speed: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = (b - a) as f64 / rate_hz;
            markers[a]
                .iter()
                .zip(&markers[b])
                .map(|(p, q)| (q[0] - p[0]).hypot(q[1] - p[1]) / dt)
                .fold(0.0, f64::max)
        })
        .collect();
    let min_gap = (MOCAP_MIN_SWING_S * rate_hz).round() as usize;
    let mut phases: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < n {
        if speed[i] < MOCAP_FLAT_SPEED_MPS {
            let from = i;
            while i < n && speed[i] < MOCAP_FLAT_SPEED_MPS {
                i += 1;
            }
            match phases.last_mut() {
                Some(last) if from - last.1 < min_gap => last.1 = i - 1,
                _ => phases.push((from, i - 1)),
            }
        } else {
            i += 1;
        }
    }
    let mut frames: Vec<usize> = phases
        .iter()
        .map(|&(a, b)| {
            (a..=b)
                .min_by(|&x, &y| speed[x].total_cmp(&speed[y]))
                .unwrap_or(a)
        })
        .collect();
    if let (Some(f), Some(p)) = (frames.first_mut(), phases.first()) {
        if p.0 == 0 {
            *f = 0;
        }
    }
    if let (Some(f), Some(p)) = (frames.last_mut(), phases.last()) {
        if p.1 == n - 1 {
            *f = n - 1;
        }
    }
    let d = frames
        .windows(2)
        .map(|w| {
            let (p, q) = (markers[w[0]][0], markers[w[1]][0]);
            (q[0] - p[0]).hypot(q[1] - p[1])
        })
        .sum();
    (d, frames.len() as u32)
}

fn run_nav(cfg: &NavConfig, what: &Path, s: &[ImuSample]) -> Result<NavSummary, EvalError> {
    navigate(cfg, s).map_err(|source| EvalError::Nav {
        what: what.display().to_string(),
        source,
    })
}

/// How many recordings [`evaluate`] runs when every one is present (for progress bars).
pub const RECORDINGS: u64 = 17;

/// Runs every real recording found under `dir` with `cfg`; `tick` is called with the name of
/// each recording before it runs. Recordings that are absent are listed in
/// [`RealResults::missing`], not an error.
pub fn evaluate(
    dir: &Path,
    cfg: &NavConfig,
    mut tick: impl FnMut(&str),
) -> Result<RealResults, EvalError> {
    let mut out = RealResults::default();
    // x-io loops.
    let xdir = dir.join("xio-ngimu-loop-walks");
    for (name, len) in [("short_walk", 25.0), ("long_walk", 60.0)] {
        let p = xdir.join(format!("{name}.csv"));
        if !p.exists() {
            out.missing.push(p.display().to_string());
            continue;
        }
        tick(name);
        let s = run_nav(cfg, &p, &load(&p, &Preset::Ngimu.options())?)?;
        let c = s.final_position_m[0].hypot(s.final_position_m[1]);
        out.xio.push(LoopResult {
            name: name.into(),
            nominal_length_m: len,
            distance_m: s.distance_m,
            strides: s.strides,
            closure_m: c,
            closure_pct_of_distance: 100.0 * c / s.distance_m.max(1e-9),
            closure_pct_of_nominal: 100.0 * c / len,
        });
    }
    // Footprint walks.
    let gdir = dir.join("gdins-microstrain-gcp");
    let exp_csv = gdir.join("gcp/experiments.csv");
    if exp_csv.exists() {
        let (mut sum, mut sum_pos, mut n, mut exact) = (0.0, 0.0, 0u32, 0u32);
        for e in read_rows(&exp_csv, 1)? {
            if e.len() < 6 || !e[0].is_finite() {
                continue;
            }
            let id = e[0] as u32;
            let truth_strides = e[1] as u32;
            let truth_len = e[5];
            let raw = gdir.join(format!("raw/SensorConnectData_{id}.csv"));
            let gcp = gdir.join(format!("gcp/SensorConnectData_{id}_gcp.csv"));
            if !raw.exists() || !gcp.exists() {
                out.missing.push(raw.display().to_string());
                continue;
            }
            tick(&format!("footprints {id}"));
            let s = run_nav(cfg, &raw, &load(&raw, &gdins_preset(id).options())?)?;
            let truth: Vec<[f64; 2]> = read_rows(&gcp, 1)?
                .iter()
                .filter(|r| r.len() >= 3)
                .map(|r| [r[1], r[2]])
                .collect();
            let ours: Vec<[f64; 2]> = s
                .track
                .iter()
                .map(|r| [r.position_m[0], r.position_m[1]])
                .collect();
            let (mean, max, last, hand) = footprint_errors(&ours, &truth, 3);
            let err = 100.0 * (s.distance_m / truth_len - 1.0);
            let format = if id <= 40 { 'A' } else { 'B' };
            if format == 'A' {
                sum += err.abs();
                sum_pos += mean;
                n += 1;
                if s.strides == truth_strides {
                    exact += 1;
                }
            }
            out.footprints.push(FootprintResult {
                exp_id: id,
                format,
                truth_distance_m: truth_len,
                distance_m: s.distance_m,
                distance_error_pct: err,
                truth_strides,
                strides: s.strides,
                mean_stride_position_error_m: mean,
                max_stride_position_error_m: max,
                final_position_error_m: last,
                handedness: hand,
            });
        }
        if n > 0 {
            out.footprints_a_mean_abs_distance_error_pct = sum / n as f64;
            out.footprints_a_mean_position_error_m = sum_pos / n as f64;
        }
        out.footprints_a_exact_strides = exact;
        out.footprints_a_count = n;
    } else {
        out.missing.push(exp_csv.display().to_string());
    }
    // Motion-capture walk.
    let mdir = dir.join("gaitmap-mocap-2x20m");
    let imu = mdir.join("imu_sample.csv");
    let mocap = mdir.join("mocap_sample.csv");
    if imu.exists() && mocap.exists() {
        let rows = read_rows(&mocap, 2)?;
        let labels = read_rows(&mdir.join("stride_borders_sample.csv"), 1).unwrap_or_default();
        let label_text =
            std::fs::read_to_string(mdir.join("stride_borders_sample.csv")).unwrap_or_default();
        let _ = labels;
        // Columns after the index: L_TOE 1-3, R_TOE 4-6, L_FCC 7-9, R_FCC 10-12, R_FM5 13-15,
        // L_FM5 16-18 (x, y, z in mm).
        for (foot, heel, toe, fm5) in [("left", 7usize, 1usize, 16usize), ("right", 10, 4, 13)] {
            tick(&format!("mocap {foot}"));
            let mut heel_path = 0.0;
            for w in rows.windows(2) {
                if w[0].len() > heel + 1 && w[1].len() > heel + 1 {
                    let d = (w[1][heel] - w[0][heel]).hypot(w[1][heel + 1] - w[0][heel + 1]);
                    if d.is_finite() {
                        heel_path += d / 1000.0;
                    }
                }
            }
            let markers: Vec<Vec<[f64; 2]>> = rows
                .iter()
                .filter(|r| r.len() > 18)
                .map(|r| {
                    [heel, toe, fm5]
                        .iter()
                        .map(|&c| [r[c] / 1000.0, r[c + 1] / 1000.0])
                        .collect()
                })
                .collect();
            let (truth, truth_stances) = mocap_stride_distance(&markers, 100.0);
            let s = run_nav(cfg, &imu, &load(&imu, &gaitmap_preset(foot).options())?)?;
            let labelled = label_text
                .lines()
                .filter(|l| l.split(',').nth(1) == Some(foot))
                .count() as u32;
            out.mocap.push(MocapResult {
                foot: foot.into(),
                truth_distance_m: truth,
                truth_stances,
                heel_path_m: heel_path,
                distance_m: s.distance_m,
                distance_error_pct: 100.0 * (s.distance_m / truth - 1.0),
                strides: s.strides,
                labelled_strides: labelled,
                closure_m: s.final_position_m[0].hypot(s.final_position_m[1]),
            });
        }
    } else {
        out.missing.push(imu.display().to_string());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A heel that stands, then strides 1.4 m with a 3 cm sideways swing arc and 0.3 mm jitter
    /// while flat: the truth is the stride lengths, not the (longer) frame-to-frame path.
    #[test]
    fn mocap_truth_is_the_stride_lengths_not_the_wiggly_path() {
        let rate = 100.0;
        let (stance, swing) = (40usize, 70usize);
        let mut frames = Vec::new();
        let mut x = 0.0;
        let mut jitter = 0.0003;
        for k in 0..=10 {
            for _ in 0..stance {
                jitter = -jitter;
                let p = [x + jitter, jitter];
                frames.push(vec![p, [p[0] + 0.2, p[1]], [p[0] + 0.15, p[1] - 0.04]]);
            }
            if k == 10 {
                break;
            }
            for j in 1..=swing {
                let u = j as f64 / swing as f64;
                let p = [
                    x + 1.4 * (u - (std::f64::consts::TAU * u).sin() / std::f64::consts::TAU),
                    0.03 * (std::f64::consts::PI * u).sin(),
                ];
                frames.push(vec![p, [p[0] + 0.2, p[1]], [p[0] + 0.15, p[1] - 0.04]]);
            }
            x += 1.4;
        }
        let path: f64 = frames
            .windows(2)
            .map(|w| (w[1][0][0] - w[0][0][0]).hypot(w[1][0][1] - w[0][0][1]))
            .sum();
        let (d, phases) = mocap_stride_distance(&frames, rate);
        assert_eq!(phases, 11);
        assert!((d - 14.0).abs() < 0.005, "stride truth {d}");
        assert!(path > 14.1, "path {path}");
    }
}
