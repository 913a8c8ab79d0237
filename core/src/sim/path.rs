//! Footfall planning: where each foot-flat pose lies, per scenario.

use std::f64::consts::PI;

use rand::Rng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};

use super::gait::{STAIR_RISER_M, STAIR_TREAD_M};
use super::motion::Pose;
use super::{Scenario, SimError};

/// Coefficient of variation of stride length (normal walkers: ~2 %).
const STRIDE_LENGTH_CV: f64 = 0.02;

/// Which way a stride moves the foot relative to where it points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrideDirection {
    /// Ahead (walking, running, stairs).
    Forward,
    /// Across, the foot pointing ahead (a side step).
    Side,
    /// Back, the foot pointing ahead (walking backwards).
    Backward,
}

/// A planned walk: the foot-flat poses, the first being the start.
#[derive(Clone, Debug)]
pub(crate) struct Plan {
    /// `strides + 1` poses.
    pub poses: Vec<Pose>,
    /// Direction of each stride (`strides` entries).
    pub directions: Vec<StrideDirection>,
}

/// Side-step length of one foot as a fraction of the walker's forward stride (a side step
/// of ~0.45 m for a 1.75 m walker).
pub(crate) const SIDE_STEP_FRACTION: f64 = 0.31;
/// Backward stride as a fraction of the forward one (backward steps are about half as long).
pub(crate) const BACKWARD_FRACTION: f64 = 0.5;

/// Strides in blocks: `pattern` repeated until the distance is covered (whole strides), each
/// entry `(direction, count)`; forward strides `stride_m`, side steps alternate left/right per
/// block, backward strides go back along the heading. At least one whole pattern.
fn plan_blocks(
    distance_m: f64,
    stride_m: f64,
    pattern: &[(StrideDirection, usize)],
) -> (Vec<Pose>, Vec<StrideDirection>) {
    let min: usize = pattern.iter().map(|p| p.1).sum();
    let mut pos = [0.0; 3];
    let mut poses = vec![Pose {
        pos,
        heading_rad: 0.0,
    }];
    let mut dirs = Vec::new();
    let mut walked = 0.0;
    let mut side_sign = 1.0;
    'outer: loop {
        for &(dir, count) in pattern {
            for _ in 0..count {
                let (dx, dy) = match dir {
                    StrideDirection::Forward => (stride_m, 0.0),
                    StrideDirection::Side => (0.0, side_sign * SIDE_STEP_FRACTION * stride_m),
                    StrideDirection::Backward => (-BACKWARD_FRACTION * stride_m, 0.0),
                };
                pos[0] += dx;
                pos[1] += dy;
                walked += dx.hypot(dy);
                poses.push(Pose {
                    pos,
                    heading_rad: 0.0,
                });
                dirs.push(dir);
            }
            if dir == StrideDirection::Side {
                side_sign = -side_sign;
            }
            if walked >= distance_m && dirs.len() >= min {
                break 'outer;
            }
        }
    }
    (poses, dirs)
}

fn normal(rng: &mut ChaCha20Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Stride lengths with a little natural variability, rescaled so that they sum to `total_m`.
fn jittered_lengths(rng: &mut ChaCha20Rng, n: usize, total_m: f64) -> Vec<f64> {
    let raw: Vec<f64> = (0..n)
        .map(|_| (1.0 + STRIDE_LENGTH_CV * normal(rng)).clamp(0.9, 1.1))
        .collect();
    let sum: f64 = raw.iter().sum();
    raw.iter().map(|r| r * total_m / sum).collect()
}

/// Walks the strides: each stride goes along the mean of the headings before and after it.
fn integrate(lengths: &[f64], headings: &[f64], climbs: &[f64]) -> Vec<Pose> {
    let mut poses = Vec::with_capacity(lengths.len() + 1);
    let mut pos = [0.0; 3];
    poses.push(Pose {
        pos,
        heading_rad: headings[0],
    });
    for k in 0..lengths.len() {
        let dir = 0.5 * (headings[k] + headings[k + 1]);
        pos[0] += lengths[k] * dir.cos();
        pos[1] += lengths[k] * dir.sin();
        pos[2] += climbs[k];
        poses.push(Pose {
            pos,
            heading_rad: headings[k + 1],
        });
    }
    poses
}

fn stride_count(distance_m: f64, stride_m: f64) -> usize {
    ((distance_m / stride_m).round() as usize).max(1)
}

fn too_short(
    scenario: Scenario,
    distance_m: f64,
    strides: usize,
    min: usize,
    stride_m: f64,
) -> SimError {
    SimError::TooShort {
        scenario,
        distance_m,
        strides,
        min_strides: min,
        min_distance_m: min as f64 * stride_m,
    }
}

/// Plans the foot-flat poses of a walk.
pub(crate) fn plan(
    scenario: Scenario,
    distance_m: f64,
    stride_m: f64,
    rng: &mut ChaCha20Rng,
) -> Result<Plan, SimError> {
    let mut directions = None;
    let poses = match scenario {
        Scenario::Straight => {
            let n = stride_count(distance_m, stride_m);
            let lengths = jittered_lengths(rng, n, distance_m);
            integrate(&lengths, &vec![0.0; n + 1], &vec![0.0; n])
        }
        Scenario::Loop => plan_loop(distance_m, stride_m)?,
        Scenario::Turns => plan_turns(distance_m, stride_m, rng)?,
        Scenario::Stairs => {
            let n = stride_count(distance_m, 2.0 * STAIR_TREAD_M);
            // One body step per stair: each foot moves two treads and climbs two risers.
            let lengths = vec![2.0 * STAIR_TREAD_M; n];
            integrate(&lengths, &vec![0.0; n + 1], &vec![2.0 * STAIR_RISER_M; n])
        }
        Scenario::StairsDown => {
            let n = stride_count(distance_m, 2.0 * STAIR_TREAD_M);
            let lengths = vec![2.0 * STAIR_TREAD_M; n];
            integrate(&lengths, &vec![0.0; n + 1], &vec![-2.0 * STAIR_RISER_M; n])
        }
        Scenario::Outdoor => plan_outdoor(distance_m, stride_m, rng),
        Scenario::SideSteps => {
            use StrideDirection::{Forward, Side};
            let (p, d) = plan_blocks(
                distance_m,
                stride_m,
                &[(Forward, 3), (Side, 4), (Forward, 3), (Side, 4)],
            );
            directions = Some(d);
            p
        }
        Scenario::Backwards => {
            use StrideDirection::{Backward, Forward};
            let (p, d) = plan_blocks(distance_m, stride_m, &[(Forward, 5), (Backward, 4)]);
            directions = Some(d);
            p
        }
    };
    let n = poses.len().saturating_sub(1);
    Ok(Plan {
        directions: directions.unwrap_or_else(|| vec![StrideDirection::Forward; n]),
        poses,
    })
}

/// A stadium (two straights, two half circles, turning left) with equal chords: closes exactly.
fn plan_loop(distance_m: f64, stride_m: f64) -> Result<Vec<Pose>, SimError> {
    let mut n = stride_count(distance_m, stride_m);
    n += n % 2;
    const MIN: usize = 6;
    if n < MIN {
        return Err(too_short(Scenario::Loop, distance_m, n, MIN, stride_m));
    }
    let arc = ((0.2 * n as f64).round() as usize).max(3);
    let straight = n / 2 - arc.min(n / 2);
    let arc = n / 2 - straight;
    let turn = PI / arc as f64;
    let mut headings = vec![0.0];
    let mut h = 0.0;
    for half in 0..2 {
        for _ in 0..straight {
            headings.push(h);
        }
        for j in 0..arc {
            h = half as f64 * PI + (j + 1) as f64 * turn;
            headings.push(h);
        }
    }
    let chord = distance_m / n as f64;
    let mut poses = integrate(&vec![chord; n], &headings, &vec![0.0; n]);
    if let Some(last) = poses.last_mut() {
        // The stadium is point-symmetric, so the sum is zero up to rounding: make it exact.
        last.pos = [0.0; 3];
        last.heading_rad = 2.0 * PI;
    }
    Ok(poses)
}

/// Legs of 2-5 strides (the last one up to 7) joined by 90 degree turns (left or right, from the seed) spread over
/// two strides.
fn plan_turns(
    distance_m: f64,
    stride_m: f64,
    rng: &mut ChaCha20Rng,
) -> Result<Vec<Pose>, SimError> {
    let n = stride_count(distance_m, stride_m);
    const MIN: usize = 5;
    if n < MIN {
        return Err(too_short(Scenario::Turns, distance_m, n, MIN, stride_m));
    }
    let mut headings = vec![0.0];
    let mut h: f64 = 0.0;
    let mut k = 0;
    while k < n {
        let mut leg = rng.random_range(2..=5usize).min(n - k);
        if n - k - leg < 3 {
            // Too little left for a turn and a stride after it: finish on this leg (but the
            // first leg always leaves room for one turn).
            leg = if k == 0 { n - 3 } else { n - k };
        }
        for _ in 0..leg {
            headings.push(h);
        }
        k += leg;
        if k < n {
            let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            for _ in 0..2 {
                h += side * PI / 4.0;
                headings.push(h);
                k += 1;
            }
        }
    }
    let lengths = jittered_lengths(rng, n, distance_m);
    Ok(integrate(&lengths, &headings, &vec![0.0; n]))
}

/// A long walk: gently wandering heading, a 90 degree street corner every 50-150 m, gentle
/// slopes (grades up to about 4 %).
fn plan_outdoor(distance_m: f64, stride_m: f64, rng: &mut ChaCha20Rng) -> Vec<Pose> {
    let n = stride_count(distance_m, stride_m);
    let lengths = jittered_lengths(rng, n, distance_m);
    let mut headings = vec![0.0];
    let (mut h, mut wander, mut grade): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut next_corner = rng.random_range(50.0..150.0);
    let mut corner_left = 0;
    let mut corner_side = 1.0;
    let mut walked = 0.0;
    let mut climbs = Vec::with_capacity(n);
    for len in &lengths {
        walked += len;
        wander = 0.9 * wander + 0.6f64.to_radians() * normal(rng);
        h += wander;
        if corner_left > 0 {
            h += corner_side * PI / 6.0;
            corner_left -= 1;
        } else if walked >= next_corner {
            corner_side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            corner_left = 3;
            next_corner = walked + rng.random_range(50.0..150.0);
        }
        headings.push(h);
        grade = (0.98 * grade + 0.004 * normal(rng)).clamp(-0.04, 0.04);
        climbs.push(grade * len);
    }
    integrate(&lengths, &headings, &climbs)
}
