//! Second-order jets: a value with its first and second time derivative.
//!
//! The foot trajectory is written once as a function of time on jets, so that velocity and
//! acceleration (and through them specific force) come out analytically, not by finite
//! differences.

use std::ops::{Add, Mul, Neg, Sub};

/// A scalar function of time with its first two derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Jet {
    /// Value.
    pub v: f64,
    /// First derivative, per second.
    pub d: f64,
    /// Second derivative, per second squared.
    pub dd: f64,
}

impl Jet {
    /// A constant.
    pub(crate) const fn c(v: f64) -> Self {
        Self { v, d: 0.0, dd: 0.0 }
    }

    /// Normalised time `(t - t0) / duration` as a jet in `t`.
    pub(crate) fn ramp(t: f64, t0: f64, duration: f64) -> Self {
        Self {
            v: (t - t0) / duration,
            d: 1.0 / duration,
            dd: 0.0,
        }
    }

    /// Applies a scalar function given its value and first two derivatives at `self.v`
    /// (chain rule).
    pub(crate) fn map(self, f: (f64, f64, f64)) -> Self {
        let (f0, f1, f2) = f;
        Self {
            v: f0,
            d: f1 * self.d,
            dd: f2 * self.d * self.d + f1 * self.dd,
        }
    }

    /// Sine.
    pub(crate) fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.map((s, c, -s))
    }

    /// Cosine.
    pub(crate) fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.map((c, -s, -c))
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet {
            v: self.v - o.v,
            d: self.d - o.d,
            dd: self.dd - o.dd,
        }
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        Jet {
            v: -self.v,
            d: -self.d,
            dd: -self.dd,
        }
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, k: f64) -> Jet {
        Jet {
            v: self.v * k,
            d: self.d * k,
            dd: self.dd * k,
        }
    }
}

/// The septic smooth step: 0 for `u <= 0`, 1 for `u >= 1`, with zero first, second and third
/// derivative at both ends (so anything built from it is C3). Returns value, first and second
/// derivative with respect to `u`.
pub(crate) fn smoothstep7(u: f64) -> (f64, f64, f64) {
    if u <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if u >= 1.0 {
        (1.0, 0.0, 0.0)
    } else {
        let u2 = u * u;
        let u3 = u2 * u;
        let u4 = u3 * u;
        let s = u4 * (35.0 - 84.0 * u + 70.0 * u2 - 20.0 * u3);
        let s1 = 140.0 * u3 * (1.0 - u).powi(3);
        let s2 = 420.0 * u2 * (1.0 - u).powi(2) * (1.0 - 2.0 * u);
        (s, s1, s2)
    }
}

/// The smooth step of time `t` from `t0` over `duration`, as a jet in `t`.
pub(crate) fn step(t: f64, t0: f64, duration: f64) -> Jet {
    Jet::ramp(t, t0, duration).map(smoothstep7(Jet::ramp(t, t0, duration).v))
}

/// The smooth step on warped time `u^p` (`p >= 1`): same end conditions as [`smoothstep7`]
/// (C3), but the rate peaks later (at `u = 0.73` for `p = 2`), as the foot's heel-off rotation
/// does. Returns value, first and second derivative with respect to `u`.
pub(crate) fn smoothstep7_late(u: f64, p: f64) -> (f64, f64, f64) {
    if u <= 0.0 || u >= 1.0 {
        return smoothstep7(u);
    }
    let w = u.powf(p);
    let w1 = p * u.powf(p - 1.0);
    let w2 = p * (p - 1.0) * u.powf(p - 2.0);
    let (s, s1, s2) = smoothstep7(w);
    (s, s1 * w1, s2 * w1 * w1 + s1 * w2)
}

/// [`smoothstep7_late`] of time `t` from `t0` over `duration`, as a jet in `t`.
pub(crate) fn step_late(t: f64, t0: f64, duration: f64, p: f64) -> Jet {
    let u = Jet::ramp(t, t0, duration);
    u.map(smoothstep7_late(u.v, p))
}

/// A smooth pulse of time: 0 before `a`, rising to 1 at `p`, back to 0 at `b` and after
/// (`a < p < b`). C3.
pub(crate) fn pulse(t: f64, a: f64, p: f64, b: f64) -> Jet {
    step(t, a, p - a) - step(t, p, b - p)
}

/// A vector of three jets.
pub(crate) type Jet3 = [Jet; 3];

/// `Rz(yaw) * Ry(pitch) * Rx(roll) * p` for a constant vector `p`, on jets.
pub(crate) fn rotate_zyx(roll: Jet, pitch: Jet, yaw: Jet, p: [f64; 3]) -> Jet3 {
    let (cr, sr) = (roll.cos(), roll.sin());
    let (cp, sp) = (pitch.cos(), pitch.sin());
    let (cy, sy) = (yaw.cos(), yaw.sin());
    let [px, py, pz] = p.map(Jet::c);
    // Rx
    let (x1, y1, z1) = (px, cr * py - sr * pz, sr * py + cr * pz);
    // Ry
    let (x2, y2, z2) = (cp * x1 + sp * z1, y1, -(sp * x1) + cp * z1);
    // Rz
    [cy * x2 - sy * y2, sy * x2 + cy * y2, z2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_derivatives_match_finite_differences() {
        let h = 1e-5;
        for &u in &[0.1, 0.3, 0.5, 0.77, 0.95] {
            let (s, s1, s2) = smoothstep7(u);
            let (sp, s1p, _) = smoothstep7(u + h);
            let (sm, s1m, _) = smoothstep7(u - h);
            assert!((s1 - (sp - sm) / (2.0 * h)).abs() < 1e-6, "u={u}");
            assert!((s2 - (s1p - s1m) / (2.0 * h)).abs() < 1e-5, "u={u}");
            assert!((0.0..=1.0).contains(&s));
        }
        assert_eq!(smoothstep7(0.5).0, 0.5);
        for &u in &[0.1, 0.3, 0.5, 0.77, 0.95] {
            let (_, s1, s2) = smoothstep7_late(u, 1.7);
            let (sp, s1p, _) = smoothstep7_late(u + h, 1.7);
            let (sm, s1m, _) = smoothstep7_late(u - h, 1.7);
            assert!((s1 - (sp - sm) / (2.0 * h)).abs() < 1e-6, "u={u}");
            assert!((s2 - (s1p - s1m) / (2.0 * h)).abs() < 1e-5, "u={u}");
        }
        let (s, s1, s2) = smoothstep7_late(1.0 - 1e-9, 2.0);
        assert!((s - 1.0).abs() < 1e-12 && s1.abs() < 1e-12 && s2.abs() < 1e-9);
    }

    #[test]
    fn rotation_jet_derivatives_match_finite_differences() {
        let f = |t: f64| {
            let roll = Jet {
                v: 0.1 * t,
                d: 0.1,
                dd: 0.0,
            };
            let pitch = Jet::c(0.3) + Jet::ramp(t, 0.0, 1.0).sin();
            let yaw = step(t, 0.0, 2.0) * 1.5;
            rotate_zyx(roll, pitch, yaw, [0.2, -0.1, 0.05])
        };
        let (t, h) = (0.7, 1e-4);
        let (a, p, m) = (f(t), f(t + h), f(t - h));
        for i in 0..3 {
            let d = (p[i].v - m[i].v) / (2.0 * h);
            let dd = (p[i].v - 2.0 * a[i].v + m[i].v) / (h * h);
            assert!((a[i].d - d).abs() < 1e-6);
            assert!((a[i].dd - dd).abs() < 1e-4);
        }
    }
}
