//! Simulated phone GPS: 1 Hz fixes of the true path with Gauss-Markov correlated error, a
//! reported accuracy, occasional outliers and (outdoor) outages. WGS84 geodesy for ENU <-> lat/lon.

use rand::Rng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::types::GpsFix;

const WGS84_A_M: f64 = 6_378_137.0;
const WGS84_F: f64 = 1.0 / 298.257_223_563;

fn normal(rng: &mut ChaCha20Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// Geodetic (lat deg, lon deg, h m) to ECEF, m.
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, alt_m: f64) -> [f64; 3] {
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (so, co) = lon_deg.to_radians().sin_cos();
    let n = WGS84_A_M / (1.0 - e2() * sl * sl).sqrt();
    [
        (n + alt_m) * cl * co,
        (n + alt_m) * cl * so,
        (n * (1.0 - e2()) + alt_m) * sl,
    ]
}

/// ECEF (m) to geodetic (lat deg, lon deg, h m), iterative (converges to < 1 mm in a few rounds).
pub fn ecef_to_geodetic(p: [f64; 3]) -> [f64; 3] {
    let lon = p[1].atan2(p[0]);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let mut lat = p[2].atan2(r * (1.0 - e2()));
    let mut h = 0.0;
    for _ in 0..8 {
        let sl = lat.sin();
        let n = WGS84_A_M / (1.0 - e2() * sl * sl).sqrt();
        h = if lat.cos().abs() > 1e-9 {
            r / lat.cos() - n
        } else {
            p[2].abs() - n * (1.0 - e2())
        };
        lat = p[2].atan2(r * (1.0 - e2() * n / (n + h)));
    }
    [lat.to_degrees(), lon.to_degrees(), h]
}

/// ENU offset (m) from `origin` (lat deg, lon deg, alt m) to geodetic.
pub fn enu_to_geodetic(origin: [f64; 3], enu: [f64; 3]) -> [f64; 3] {
    let o = geodetic_to_ecef(origin[0], origin[1], origin[2]);
    let (sl, cl) = origin[0].to_radians().sin_cos();
    let (so, co) = origin[1].to_radians().sin_cos();
    let [e, n, u] = enu;
    let dx = -so * e - sl * co * n + cl * co * u;
    let dy = co * e - sl * so * n + cl * so * u;
    let dz = cl * n + sl * u;
    ecef_to_geodetic([o[0] + dx, o[1] + dy, o[2] + dz])
}

/// Geodetic to ENU offset (m) from `origin`.
pub fn geodetic_to_enu(origin: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let o = geodetic_to_ecef(origin[0], origin[1], origin[2]);
    let x = geodetic_to_ecef(p[0], p[1], p[2]);
    let d = [x[0] - o[0], x[1] - o[1], x[2] - o[2]];
    let (sl, cl) = origin[0].to_radians().sin_cos();
    let (so, co) = origin[1].to_radians().sin_cos();
    [
        -so * d[0] + co * d[1],
        -sl * co * d[0] - sl * so * d[1] + cl * d[2],
        cl * co * d[0] + cl * so * d[1] + sl * d[2],
    ]
}

/// What the GPS model drew, for the truth record.
#[derive(Clone, Debug, Default)]
pub(crate) struct GpsRun {
    pub fixes: Vec<GpsFix>,
    /// Outages `[start, end]`, s.
    pub outages_s: Vec<[f64; 2]>,
    /// Times of the fixes made outliers, s.
    pub outlier_t_s: Vec<f64>,
}

/// Generates 1 Hz fixes over `[0, end_s]` from `truth_enu(t)`.
pub(crate) fn simulate_gps(
    rng: &mut ChaCha20Rng,
    origin: [f64; 3],
    end_s: f64,
    outages: bool,
    truth_enu: impl Fn(f64) -> [f64; 3],
) -> GpsRun {
    const TAU_S: f64 = 30.0;
    let sigma_h = rng.random_range(1.2..3.0); // per axis, m
    let sigma_v = 1.6 * sigma_h;
    let mut outages_s = Vec::new();
    if outages && end_s > 60.0 {
        // One outage per ~4 minutes, at least one, each 15-60 s, not in the first 30 s.
        let count = ((end_s / 240.0).round() as usize).max(1);
        for k in 0..count {
            let slot = (end_s - 30.0) / count as f64;
            let len = rng.random_range(15.0..60.0f64).min(0.5 * slot);
            let start = 30.0 + k as f64 * slot + rng.random_range(0.0..(slot - len).max(1e-3));
            outages_s.push([start, start + len]);
        }
    }
    let mut run = GpsRun {
        outages_s,
        ..GpsRun::default()
    };
    let phase = rng.random_range(0.0..1.0);
    let mut err = [
        sigma_h * normal(rng),
        sigma_h * normal(rng),
        sigma_v * normal(rng),
    ];
    let a = (-1.0 / TAU_S).exp();
    let b = (1.0 - a * a).sqrt();
    let mut t = phase;
    while t <= end_s {
        for (e, s) in err.iter_mut().zip([sigma_h, sigma_h, sigma_v]) {
            *e = a * *e + b * s * normal(rng);
        }
        let near_outage = run
            .outages_s
            .iter()
            .map(|o| (o[0] - t).max(t - o[1]))
            .fold(f64::INFINITY, f64::min);
        let in_outage = near_outage < 0.0;
        // Accuracy degrades close to an outage (the receiver loses satellites).
        let degrade = if near_outage < 10.0 {
            1.0 + (10.0 - near_outage.max(0.0)) / 5.0
        } else {
            1.0
        };
        let outlier = rng.random_bool(0.01);
        if !in_outage {
            let mut d = [err[0] * degrade, err[1] * degrade, err[2] * degrade];
            if outlier {
                let r = rng.random_range(15.0..50.0);
                let az = rng.random_range(0.0..std::f64::consts::TAU);
                d[0] += r * az.cos();
                d[1] += r * az.sin();
                run.outlier_t_s.push(t);
            }
            let p = truth_enu(t);
            let llh = enu_to_geodetic(origin, [p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
            // Reported 1-sigma horizontal accuracy: the radial error scale, itself uncertain.
            let h_acc_m =
                sigma_h * std::f64::consts::SQRT_2 * degrade * rng.random_range(0.8..1.25);
            run.fixes.push(GpsFix {
                t_s: t,
                lat_deg: llh[0],
                lon_deg: llh[1],
                alt_m: llh[2],
                h_acc_m,
            });
        }
        t += 1.0;
    }
    run
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // 1 degree of latitude is about 111 km.
        let d = geodetic_to_enu([45.0, 0.0, 0.0], [46.0, 0.0, 0.0]);
        assert!((d[1] - 111_141.0).abs() < 200.0, "{d:?}");
    }
}
