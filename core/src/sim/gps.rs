//! Simulated phone GPS: 1 Hz fixes of the true path with the errors real receivers make.
//!
//! The error of a fix is the sum of
//! - a **correlated (multipath) error**: a first-order Gauss-Markov process per axis with time
//!   constant [`GpsQuality::tau_s`] (tens of seconds) and 1-sigma [`GpsQuality::sigma_m`], not
//!   white noise;
//! - a small **white** part (10 % of the sigma);
//! - **outliers**: a fraction [`GpsQuality::outlier_rate`] of fixes displaced by 15-50 m (the
//!   reported accuracy does not know);
//! - **re-acquisition jumps**: after an outage the receiver comes back with a fresh error and an
//!   extra offset of [`GpsQuality::reacquire_jump_m`] that fades with the time constant;
//! - **stationary wander**: while the walker stands, the fixes drift (a slow Gauss-Markov of
//!   2 x sigma, 120 s) and snap back once walking;
//! - **urban canyon**: an optional bias of [`GpsQuality::urban_canyon_m`] in a direction that
//!   changes every 60-200 s (street by street), which the reported accuracy does not include;
//! - **outages**: random ones (outdoor), explicit windows, and an on/off duty cycle.
//!
//! The receiver is carried on the **body** (a phone in a pocket or a hand), not on the shoe:
//! fixes and Doppler measure the body's path, [`body_enu`] (the foot's path through a Gaussian
//! of [`BODY_SMOOTHING_S`]: the foot stands still for most of a stride and then swings, the
//! body moves on smoothly). Measuring the foot itself made the Doppler speed a function of the
//! gait phase (2 to 3 foot swings in a 3 s window: -27 % to +10 % of the mean speed, skewed)
//! and the fusion's chi-square gate clipped its long low tail: the learned scale came out 1 %
//! (and up to 4 % with a tight accuracy) above the truth (docs/learning.md, 18 Dec evening).
//!
//! With each fix, optionally, the receiver's **Doppler velocity** ([`DopplerQuality`]): speed
//! and course over ground with their accuracies, as Android reports them. Doppler is much
//! better than differenced positions: its error is small and nearly white (a white part plus a
//! weak 3 s Gauss-Markov), it knows nothing of the position's multipath bias; the velocity is
//! the body's ([`body_velocity_enu`]), not the foot's. The course
//! is meaningless when slow: its accuracy is the speed error over the speed (up to 180
//! degrees), and below 0.2 m/s there is none. The poor variant adds Doppler outliers (0.5-2
//! m/s, 3 % of fixes) that the reported accuracy does not know.
//!
//! Geodesy (ENU <-> WGS84) is [`crate::geo`]'s.

use rand::Rng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::geo::{GeoPoint, LocalFrame};
use crate::types::{GpsFix, GpsVelocity};

fn normal(rng: &mut ChaCha20Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// ENU offset (m) from `origin` (lat deg, lon deg, alt m) to geodetic `[lat deg, lon deg, alt m]`
/// (through [`crate::geo`]).
pub fn enu_to_geodetic(origin: [f64; 3], enu: [f64; 3]) -> [f64; 3] {
    let f = LocalFrame::new(GeoPoint {
        lat_deg: origin[0],
        lon_deg: origin[1],
        alt_m: origin[2],
    });
    let p = f.to_geo(enu);
    [p.lat_deg, p.lon_deg, p.alt_m]
}

/// Geodetic `[lat deg, lon deg, alt m]` to the ENU offset (m) from `origin` (through
/// [`crate::geo`]).
pub fn geodetic_to_enu(origin: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let f = LocalFrame::new(GeoPoint {
        lat_deg: origin[0],
        lon_deg: origin[1],
        alt_m: origin[2],
    });
    f.to_enu(GeoPoint {
        lat_deg: p[0],
        lon_deg: p[1],
        alt_m: p[2],
    })
}

/// 1-sigma of the Gaussian that turns the foot's path into the body's, s. At walking cadences
/// (a stride of 0.7-1.4 s) it leaves less than 0.5 % of the foot's stride-periodic motion
/// (`exp(-(2 pi sigma / T)^2 / 2)`: 3e-3 at a 1.3 s stride) and lags nothing (centred).
pub const BODY_SMOOTHING_S: f64 = 0.7;

/// Kernel offsets (s) and weights of [`BODY_SMOOTHING_S`]: +-3 sigma every 50 ms.
fn body_kernel() -> impl Iterator<Item = (f64, f64)> {
    const STEP_S: f64 = 0.05;
    let n = (3.0 * BODY_SMOOTHING_S / STEP_S).round() as i32;
    (-n..=n).map(move |i| {
        let tau = f64::from(i) * STEP_S;
        (tau, (-0.5 * (tau / BODY_SMOOTHING_S).powi(2)).exp())
    })
}

/// The body's position at `t` (ENU, m) from the foot's path `foot_enu`: the foot's path through
/// a centred Gaussian of [`BODY_SMOOTHING_S`] (exact for a foot moving at constant velocity;
/// at a foot's mid-stance it is that stance's position, the body being over the foot).
pub fn body_enu(foot_enu: impl Fn(f64) -> [f64; 3], t: f64) -> [f64; 3] {
    let (mut sum, mut wsum) = ([0.0; 3], 0.0);
    for (tau, w) in body_kernel() {
        let p = foot_enu(t + tau);
        for k in 0..3 {
            sum[k] += w * p[k];
        }
        wsum += w;
    }
    sum.map(|v| v / wsum)
}

/// The body's velocity at `t` (east, north, m/s): the time derivative of [`body_enu`]
/// (derivative-of-Gaussian weights normalised so that a constant velocity is exact).
pub fn body_velocity_enu(foot_enu: impl Fn(f64) -> [f64; 3], t: f64) -> [f64; 2] {
    let (mut sum, mut norm) = ([0.0; 2], 0.0);
    for (tau, w) in body_kernel() {
        let p = foot_enu(t + tau);
        sum[0] += w * tau * p[0];
        sum[1] += w * tau * p[1];
        norm += w * tau * tau;
    }
    [sum[0] / norm, sum[1] / norm]
}

/// The receiver's Doppler velocity with each fix: a family of variants.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DopplerQuality {
    /// No speed or course with the fixes (an old receiver, or a file without the columns).
    None,
    /// A good phone receiver under open sky: 0.08 m/s per axis.
    #[default]
    Good,
    /// A poor one (cheap antenna, in a pocket): 0.3 m/s per axis, 3 % Doppler outliers.
    Poor,
}

impl DopplerQuality {
    /// Every variant, for evaluations.
    pub const ALL: [DopplerQuality; 3] = [Self::None, Self::Good, Self::Poor];

    /// 1-sigma per axis of the velocity error, m/s, and the outlier rate.
    fn params(self) -> Option<(f64, f64)> {
        match self {
            Self::None => None,
            Self::Good => Some((0.08, 0.0)),
            Self::Poor => Some((0.3, 0.03)),
        }
    }

    /// The name used on the command line and in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Good => "good",
            Self::Poor => "poor",
        }
    }
}

impl std::fmt::Display for DopplerQuality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for DopplerQuality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|d| d.as_str() == s)
            .ok_or_else(|| format!("{s:?}: expected none, good or poor"))
    }
}

/// How good the simulated GPS is. [`GpsQuality::default`] is an ordinary phone under open sky.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GpsQuality {
    /// 1-sigma per axis of the correlated horizontal error, m; `None`: drawn from the seed
    /// (1.2-3.0 m). The vertical error is 1.6 times it.
    pub sigma_m: Option<f64>,
    /// Time constant of the correlated error, s (1-600).
    pub tau_s: f64,
    /// Fraction of fixes that are outliers, 0-0.5.
    pub outlier_rate: f64,
    /// 1-sigma of the extra offset after an outage (re-acquisition jump), m.
    pub reacquire_jump_m: f64,
    /// Fixes wander while the walker stands still.
    pub stationary_wander: bool,
    /// Urban-canyon bias magnitude, m (0 = open sky).
    pub urban_canyon_m: f64,
    /// Outage windows `[start, end]`, s, in addition to the random ones.
    pub outages_s: Vec<[f64; 2]>,
    /// Duty cycle `[on_s, off_s]`: GPS for `on_s`, then none for `off_s`, repeating from t = 0.
    pub duty_s: Option<[f64; 2]>,
    /// The Doppler speed and course reported with each fix.
    pub doppler: DopplerQuality,
}

impl Default for GpsQuality {
    fn default() -> Self {
        Self {
            sigma_m: None,
            tau_s: 30.0,
            outlier_rate: 0.01,
            reacquire_jump_m: 3.0,
            stationary_wander: true,
            urban_canyon_m: 0.0,
            outages_s: Vec::new(),
            duty_s: None,
            doppler: DopplerQuality::default(),
        }
    }
}

impl GpsQuality {
    /// Checks the ranges; `Err((field, value, expected))`.
    pub(crate) fn check(&self) -> Result<(), (&'static str, f64, &'static str)> {
        let within = |field, v: f64, lo: f64, hi: f64, exp| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err((field, v, exp))
            }
        };
        if let Some(s) = self.sigma_m {
            within("gps sigma_m", s, 0.0, 100.0, "0 <= sigma_m <= 100")?;
        }
        within("gps tau_s", self.tau_s, 1.0, 600.0, "1 <= tau_s <= 600")?;
        within(
            "gps outlier_rate",
            self.outlier_rate,
            0.0,
            0.5,
            "0 <= outlier_rate <= 0.5",
        )?;
        within(
            "gps reacquire_jump_m",
            self.reacquire_jump_m,
            0.0,
            200.0,
            "0 <= reacquire_jump_m <= 200",
        )?;
        within(
            "gps urban_canyon_m",
            self.urban_canyon_m,
            0.0,
            200.0,
            "0 <= urban_canyon_m <= 200",
        )?;
        for o in &self.outages_s {
            within("gps outage start_s", o[0], 0.0, 1e6, "0 <= start <= end")?;
            within("gps outage end_s", o[1], o[0], 1e6, "start <= end")?;
        }
        if let Some([on, off]) = self.duty_s {
            within("gps duty on_s", on, 1.0, 1e6, "on_s >= 1")?;
            within("gps duty off_s", off, 0.0, 1e6, "off_s >= 0")?;
        }
        Ok(())
    }

    fn duty_off(&self, t: f64) -> bool {
        match self.duty_s {
            Some([on, off]) if off > 0.0 => (t % (on + off)) >= on,
            _ => false,
        }
    }
}

/// What the GPS model drew, for the truth record.
#[derive(Clone, Debug, Default)]
pub(crate) struct GpsRun {
    pub fixes: Vec<GpsFix>,
    /// Outages `[start, end]`, s (random and explicit; not the duty cycle's).
    pub outages_s: Vec<[f64; 2]>,
    /// Times of the fixes made outliers, s.
    pub outlier_t_s: Vec<f64>,
    /// The drawn sigma of the correlated error, m.
    pub sigma_m: f64,
}

/// Generates 1 Hz fixes over `[0, end_s]` of the body carrying the receiver, from the foot's
/// path `truth_enu(t)` ([`body_enu`]).
pub(crate) fn simulate_gps(
    rng: &mut ChaCha20Rng,
    origin: [f64; 3],
    end_s: f64,
    random_outages: bool,
    q: &GpsQuality,
    truth_enu: impl Fn(f64) -> [f64; 3],
) -> GpsRun {
    // The Doppler model draws from its own stream: the position errors stay those of the same
    // seed without Doppler.
    let mut vrng = rng.clone();
    vrng.set_stream(rng.get_stream() ^ 0x0044_6f70_706c_6572);
    let doppler = q.doppler.params();
    let mut verr = [0.0f64; 2];
    let drawn_sigma = rng.random_range(1.2..3.0);
    let sigma_h = q.sigma_m.unwrap_or(drawn_sigma); // per axis, m
    let sigma_v = 1.6 * sigma_h;
    let mut outages_s = q.outages_s.clone();
    if random_outages && end_s > 60.0 {
        // One outage per ~4 minutes, at least one, each 15-60 s, not in the first 30 s.
        let count = ((end_s / 240.0).round() as usize).max(1);
        for k in 0..count {
            let slot = (end_s - 30.0) / count as f64;
            let len = rng.random_range(15.0..60.0f64).min(0.5 * slot);
            let start = 30.0 + k as f64 * slot + rng.random_range(0.0..(slot - len).max(1e-3));
            outages_s.push([start, start + len]);
        }
    }
    outages_s.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut run = GpsRun {
        outages_s,
        sigma_m: sigma_h,
        ..GpsRun::default()
    };
    let phase = rng.random_range(0.0..1.0);
    let mut err = [
        sigma_h * normal(rng),
        sigma_h * normal(rng),
        sigma_v * normal(rng),
    ];
    let a = (-1.0 / q.tau_s).exp();
    let b = (1.0 - a * a).sqrt();
    let mut jump = [0.0f64; 2];
    let mut wander = [0.0f64; 2];
    let mut canyon = [0.0f64; 2];
    let mut canyon_until = 0.0;
    let mut last_fix_t = f64::NEG_INFINITY;
    let mut prev_pos = body_enu(&truth_enu, phase);
    let mut still_s = 0.0;
    let mut t = phase;
    while t <= end_s {
        for (e, s) in err.iter_mut().zip([sigma_h, sigma_h, sigma_v]) {
            *e = a * *e + b * s * normal(rng);
        }
        for j in &mut jump {
            *j *= a;
        }
        let p = body_enu(&truth_enu, t);
        let moved = (p[0] - prev_pos[0]).hypot(p[1] - prev_pos[1]);
        prev_pos = p;
        still_s = if moved < 0.1 { still_s + 1.0 } else { 0.0 };
        if q.stationary_wander {
            if still_s > 3.0 {
                let (aw, sw) = ((-1.0f64 / 120.0).exp(), 2.0 * sigma_h);
                let bw = (1.0 - aw * aw).sqrt();
                for w in &mut wander {
                    *w = aw * *w + bw * sw * normal(rng);
                }
            } else {
                let aw = (-1.0f64 / 5.0).exp();
                for w in &mut wander {
                    *w *= aw;
                }
            }
        }
        if q.urban_canyon_m > 0.0 && t >= canyon_until {
            let az = rng.random_range(0.0..std::f64::consts::TAU);
            let m = q.urban_canyon_m * rng.random_range(0.5..1.0);
            canyon = [m * az.cos(), m * az.sin()];
            canyon_until = t + rng.random_range(60.0..200.0);
        }
        let near_outage = run
            .outages_s
            .iter()
            .map(|o| (o[0] - t).max(t - o[1]))
            .fold(f64::INFINITY, f64::min);
        let in_outage = near_outage < 0.0 || q.duty_off(t);
        // Accuracy degrades close to an outage (the receiver loses satellites).
        let degrade = if near_outage < 10.0 {
            1.0 + (10.0 - near_outage.max(0.0)) / 5.0
        } else {
            1.0
        };
        let outlier = q.outlier_rate > 0.0 && rng.random_bool(q.outlier_rate);
        if !in_outage {
            if t - last_fix_t > 10.0 && last_fix_t.is_finite() {
                // Re-acquisition: a fresh correlated error and a jump that fades.
                for (e, s) in err.iter_mut().zip([sigma_h, sigma_h, sigma_v]) {
                    *e = s * normal(rng);
                }
                jump = [
                    q.reacquire_jump_m * normal(rng),
                    q.reacquire_jump_m * normal(rng),
                ];
            }
            last_fix_t = t;
            let white = 0.1 * sigma_h;
            let mut d = [
                err[0] * degrade + jump[0] + wander[0] + canyon[0] + white * normal(rng),
                err[1] * degrade + jump[1] + wander[1] + canyon[1] + white * normal(rng),
                err[2] * degrade,
            ];
            if outlier {
                let r = rng.random_range(15.0..50.0);
                let az = rng.random_range(0.0..std::f64::consts::TAU);
                d[0] += r * az.cos();
                d[1] += r * az.sin();
                run.outlier_t_s.push(t);
            }
            let llh = enu_to_geodetic(origin, [p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
            // Reported horizontal accuracy (68 % radius, as Android's getAccuracy()): the radial
            // error scale of the correlated error, itself uncertain; urban-canyon bias unknown.
            let h_acc_m = (sigma_h * 1.51 * degrade * rng.random_range(0.8..1.25)).max(0.5);
            let velocity = doppler.map(|(sv, outlier_rate)| {
                doppler_velocity(
                    &mut vrng,
                    &mut verr,
                    sv * degrade,
                    outlier_rate,
                    &truth_enu,
                    t,
                )
            });
            run.fixes.push(GpsFix {
                t_s: t,
                lat_deg: llh[0],
                lon_deg: llh[1],
                alt_m: llh[2],
                h_acc_m,
                velocity,
            });
        }
        t += 1.0;
    }
    run
}

/// One Doppler velocity at `t`: the body's velocity ([`body_velocity_enu`]) plus the
/// receiver's error (`verr`: the weak correlated part, carried between
/// fixes), as speed and course with their reported (68 %) accuracies.
fn doppler_velocity(
    rng: &mut ChaCha20Rng,
    verr: &mut [f64; 2],
    sigma_mps: f64,
    outlier_rate: f64,
    truth_enu: impl Fn(f64) -> [f64; 3],
    t: f64,
) -> GpsVelocity {
    let body = body_velocity_enu(truth_enu, t);
    // 70 % of the variance white, 30 % a 3 s Gauss-Markov: nearly uncorrelated fix to fix.
    let (sw, sc) = (sigma_mps * 0.7f64.sqrt(), sigma_mps * 0.3f64.sqrt());
    let ac = (-1.0f64 / 3.0).exp();
    let bc = (1.0 - ac * ac).sqrt();
    let mut v = [0.0; 2];
    for k in 0..2 {
        verr[k] = ac * verr[k] + bc * sc * normal(rng);
        v[k] = body[k] + verr[k] + sw * normal(rng);
    }
    if outlier_rate > 0.0 && rng.random_bool(outlier_rate) {
        let m = rng.random_range(0.5..2.0);
        let az = rng.random_range(0.0..std::f64::consts::TAU);
        v[0] += m * az.cos();
        v[1] += m * az.sin();
    }
    let speed_mps = v[0].hypot(v[1]);
    let reported = sigma_mps * rng.random_range(0.8..1.25);
    let speed_acc_mps = Some(reported.max(0.05));
    let (bearing_deg, bearing_acc_deg) = if speed_mps >= 0.2 {
        // East/north -> degrees clockwise from north.
        let b = v[0].atan2(v[1]).to_degrees().rem_euclid(360.0);
        let acc = (reported / speed_mps).atan().to_degrees().min(180.0);
        (Some(b), Some(acc.max(0.5)))
    } else {
        (None, None)
    };
    GpsVelocity {
        speed_mps,
        speed_acc_mps,
        bearing_deg,
        bearing_acc_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn enu_round_trip_is_millimetre_exact() {
        for origin in [
            [41.178, -8.608, 120.0],
            [-33.9, 151.2, 5.0],
            [69.6, 18.9, 300.0],
        ] {
            let enu = [1234.5, -678.9, 12.3];
            let llh = enu_to_geodetic(origin, enu);
            let back = geodetic_to_enu(origin, llh);
            for i in 0..3 {
                assert!((back[i] - enu[i]).abs() < 1e-3, "{origin:?} {back:?}");
            }
        }
    }

    fn errors_of(q: &GpsQuality, seed: u64, speed_mps: f64) -> (Vec<[f64; 2]>, GpsRun) {
        let origin = [41.0, -8.0, 100.0];
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let run = simulate_gps(&mut rng, origin, 3600.0, false, q, |t| {
            [speed_mps * t, 0.0, 0.0]
        });
        let errs = run
            .fixes
            .iter()
            .map(|f| {
                let p = geodetic_to_enu(origin, [f.lat_deg, f.lon_deg, f.alt_m]);
                [p[0] - speed_mps * f.t_s, p[1]]
            })
            .collect();
        (errs, run)
    }

    #[test]
    fn correlated_error_has_the_configured_sigma_and_memory() {
        let q = GpsQuality {
            sigma_m: Some(3.0),
            outlier_rate: 0.0,
            ..GpsQuality::default()
        };
        let (e, _) = errors_of(&q, 3, 1.3);
        let n = e.len() as f64;
        let rms = (e.iter().map(|d| d[0] * d[0]).sum::<f64>() / n).sqrt();
        assert!((rms - 3.0).abs() < 1.0, "rms {rms}");
        // Lag-1 autocorrelation close to exp(-1/30): not white.
        let c1: f64 = e.windows(2).map(|w| w[0][0] * w[1][0]).sum::<f64>() / n;
        let c0: f64 = e.iter().map(|d| d[0] * d[0]).sum::<f64>() / n;
        assert!(c1 / c0 > 0.9, "lag-1 correlation {}", c1 / c0);
    }

    #[test]
    fn outlier_rate_and_duty_cycle_are_honoured() {
        let q = GpsQuality {
            sigma_m: Some(2.0),
            outlier_rate: 0.3,
            duty_s: Some([300.0, 600.0]),
            ..GpsQuality::default()
        };
        let (_, run) = errors_of(&q, 4, 1.3);
        let frac = run.outlier_t_s.len() as f64 / run.fixes.len() as f64;
        assert!((frac - 0.3).abs() < 0.05, "outliers {frac}");
        // 4 cycles of 15 min, 5 min on each: about 1200 fixes.
        assert!(
            (1150..=1250).contains(&run.fixes.len()),
            "{}",
            run.fixes.len()
        );
        assert!(run.fixes.iter().all(|f| f.t_s % 900.0 < 300.0));
    }

    /// A foot that stands for 60 % of a 1.1 s stride and swings 1.4 m in the rest.
    fn stepping_foot(t: f64) -> [f64; 3] {
        let (period, length) = (1.1, 1.4);
        let k = (t / period).floor();
        let phase = (t / period - k - 0.3).clamp(0.0, 0.4) / 0.4;
        let s = phase - (std::f64::consts::TAU * phase).sin() / std::f64::consts::TAU;
        [length * (k + s), 0.0, 0.0]
    }

    #[test]
    fn the_receiver_measures_the_body_not_the_stepping_foot() {
        let v = 1.4 / 1.1;
        for i in 0..200 {
            let t = 10.0 + 0.0137 * f64::from(i);
            let b = body_velocity_enu(stepping_foot, t);
            assert!((b[0] - v).abs() < 0.005 * v, "t {t}: {} vs {v}", b[0]);
            // Moves on at the walking speed, over the foot at mid-stance (the foot stands at
            // j x 1.4 m around t = j x 1.1 s).
            let p = body_enu(stepping_foot, t)[0];
            assert!((p - v * t).abs() < 0.02, "t {t}: {p} vs {}", v * t);
        }
        // The foot's own mean velocity over 3 s (what the Doppler was before) depends on the
        // gait phase by far more.
        let spread = (0..200)
            .map(|i| {
                let t = 10.0 + 0.0137 * f64::from(i);
                (stepping_foot(t + 1.5)[0] - stepping_foot(t - 1.5)[0]) / 3.0 / v - 1.0
            })
            .fold(0.0f64, |m, e| m.max(e.abs()));
        assert!(spread > 0.1, "{spread}");
    }

    #[test]
    fn standing_walker_fixes_wander() {
        let q = GpsQuality {
            sigma_m: Some(1.0),
            outlier_rate: 0.0,
            ..GpsQuality::default()
        };
        let (e_still, _) = errors_of(&q, 5, 0.0);
        let (e_walk, _) = errors_of(&q, 5, 1.3);
        let rms = |e: &[[f64; 2]]| {
            (e.iter().map(|d| d[0] * d[0] + d[1] * d[1]).sum::<f64>() / e.len() as f64).sqrt()
        };
        assert!(
            rms(&e_still) > 1.5 * rms(&e_walk),
            "{} vs {}",
            rms(&e_still),
            rms(&e_walk)
        );
    }
}
