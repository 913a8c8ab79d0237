//! Gait parameters from the walker's height and the gait (biomechanics rules of thumb).
//!
//! Sources for the numbers (see also `docs/sim.md`):
//! - Step length about 0.41 x height at a normal pace (the common 0.413/0.415 x height rule),
//!   so a stride (two steps) about 0.83 x height; slower walking shortens, faster lengthens it.
//! - Cadence about 110 steps/min at a normal pace, 90 slow, 125 fast, about 160 running at
//!   3 m/s (Perry & Burnfield, *Gait Analysis*; Novacheck 1998, *The biomechanics of running*).
//!   Cadence scales with 1/sqrt(height) (dynamic similarity, Froude number; Alexander 1984).
//! - Gait cycle, walking: stance ~60 % (loading response ~10 %, mid-stance/foot flat ~20-30 %,
//!   terminal stance + pre-swing ~20-25 %), swing ~40 %. Running: stance ~35-40 %, no foot-flat
//!   plateau but a short near-still instant at mid-stance.
//! - Foot length about 0.15 x height; the ball of the foot (metatarsal heads), about which the
//!   heel rises, at ~73 % of the foot length from the heel.
//! - Stairs: riser 0.17 m, tread 0.28 m (Blondel: 2 R + T ~ 0.63 m).

use super::Gait;

/// Riser height of the simulated stairs, m.
pub const STAIR_RISER_M: f64 = 0.17;
/// Tread depth of the simulated stairs, m.
pub const STAIR_TREAD_M: f64 = 0.28;

/// Nominal gait parameters for one walker and gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GaitParams {
    /// Nominal stride length (one foot's move), m.
    pub stride_length_m: f64,
    /// Cadence, body steps per minute.
    pub cadence_steps_per_min: f64,
    /// Fractions of the gait cycle: foot flat, heel-off (heel rises, ball pinned), swing,
    /// loading (heel strike to foot flat). They sum to 1.
    pub frac_flat: f64,
    /// See `frac_flat`.
    pub frac_heel_off: f64,
    /// See `frac_flat`.
    pub frac_swing: f64,
    /// See `frac_flat`.
    pub frac_loading: f64,
    /// Foot pitch at toe-off (toe down, heel up), rad.
    pub pitch_toe_off_rad: f64,
    /// Peak dorsiflexion before heel strike (toe up), rad, positive.
    pub pitch_heel_strike_rad: f64,
    /// Extra lift of the module in swing above the pivot-blend path, m.
    pub lift_m: f64,
    /// Peak heel-strike impact acceleration, m/s^2.
    pub impact_mps2: f64,
}

impl GaitParams {
    /// Stride (gait cycle) duration, s.
    pub(crate) fn stride_s(&self) -> f64 {
        120.0 / self.cadence_steps_per_min
    }
}

/// Nominal parameters for a walker of `height_m` with `gait`.
pub(crate) fn params(gait: Gait, height_m: f64) -> GaitParams {
    let g = crate::types::STANDARD_GRAVITY_MPS2;
    let froude = (1.75 / height_m).sqrt();
    let (stride_per_h, cadence, flat, heel_off, swing, loading, to_deg, hs_deg, lift, impact_g) =
        match gait {
            Gait::Slow => (0.65, 90.0, 0.28, 0.24, 0.37, 0.11, 55.0, 15.0, 0.08, 4.0),
            Gait::Normal => (0.83, 110.0, 0.20, 0.27, 0.40, 0.13, 70.0, 22.0, 0.10, 7.0),
            Gait::Fast => (0.95, 125.0, 0.16, 0.25, 0.44, 0.15, 75.0, 25.0, 0.12, 9.0),
            Gait::Run => (1.30, 160.0, 0.08, 0.18, 0.62, 0.12, 60.0, 20.0, 0.18, 12.0),
        };
    GaitParams {
        stride_length_m: stride_per_h * height_m,
        cadence_steps_per_min: cadence * froude,
        frac_flat: flat,
        frac_heel_off: heel_off,
        frac_swing: swing,
        frac_loading: loading,
        pitch_toe_off_rad: f64::to_radians(to_deg),
        pitch_heel_strike_rad: f64::to_radians(hs_deg),
        lift_m: lift * height_m / 1.75,
        impact_mps2: impact_g * g,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractions_sum_to_one_and_speeds_are_human() {
        for gait in [Gait::Slow, Gait::Normal, Gait::Fast, Gait::Run] {
            let p = params(gait, 1.75);
            let sum = p.frac_flat + p.frac_heel_off + p.frac_swing + p.frac_loading;
            assert!((sum - 1.0).abs() < 1e-12, "{gait}: {sum}");
            let speed = p.stride_length_m / p.stride_s();
            let (lo, hi) = match gait {
                Gait::Slow => (0.6, 1.1),
                Gait::Normal => (1.1, 1.6),
                Gait::Fast => (1.5, 2.1),
                Gait::Run => (2.5, 4.0),
            };
            assert!((lo..hi).contains(&speed), "{gait}: {speed} m/s");
        }
    }
}
