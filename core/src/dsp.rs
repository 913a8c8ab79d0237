//! Second-order IIR sections shared by the simulated sensors' low-pass (`sim::lowpass`) and the
//! navigator's gyroscope bandwidth restoration (`nav::restore`): bilinear-transform designs,
//! pre-warped at their corner frequency, run in direct form II transposed.

use std::f64::consts::{PI, SQRT_2};

/// Quality factor of a second-order Butterworth low-pass.
pub(crate) const BUTTERWORTH_Q: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Quality factors of the two sections of a fourth-order Butterworth low-pass.
pub(crate) const BUTTERWORTH4_Q: [f64; 2] = [0.541_196_100_146_197, 1.306_562_964_876_376_6];

/// Highest corner accepted, as a fraction of the sample rate (below Nyquist).
pub(crate) const MAX_CORNER_FRACTION: f64 = 0.45;

/// Low-frequency group delay of a second-order Butterworth low-pass with cut-off `fc_hz`, s.
pub(crate) fn butterworth2_group_delay_s(fc_hz: f64) -> f64 {
    SQRT_2 / (2.0 * PI * fc_hz)
}

/// One IIR section `(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)` with its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

/// The pre-warped bilinear constant `tan(pi fc / fs)`, the corner clamped below Nyquist.
fn prewarp(fc_hz: f64, rate_hz: f64) -> f64 {
    let fc = fc_hz.clamp(1e-3, MAX_CORNER_FRACTION * rate_hz);
    (PI * fc / rate_hz).tan()
}

/// Denominator `[1, a1, a2]` and numerator gain `b0` of a second-order low-pass at `fc_hz`
/// with quality factor `q` (numerator `b0 (1 + z^-1)^2`, unit gain at DC).
fn second_order_design(fc_hz: f64, q: f64, rate_hz: f64) -> (f64, [f64; 2]) {
    let k = prewarp(fc_hz, rate_hz);
    let norm = 1.0 / (1.0 + k / q + k * k);
    (
        k * k * norm,
        [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
    )
}

impl Biquad {
    /// A section with these coefficients, started in the steady state of a constant input `x0`
    /// (its DC gain must be 1, as for every design here).
    fn with_coeffs(b: [f64; 3], a: [f64; 2], x0: f64) -> Self {
        Self {
            b,
            a,
            z: [(1.0 - b[0]) * x0, (b[2] - a[1]) * x0],
        }
    }

    /// A second-order low-pass at `fc_hz` with quality factor `q`, at sample rate `rate_hz`.
    pub(crate) fn low_pass(fc_hz: f64, q: f64, rate_hz: f64, x0: f64) -> Self {
        let (b0, a) = second_order_design(fc_hz, q, rate_hz);
        Self::with_coeffs([b0, 2.0 * b0, b0], a, x0)
    }

    /// A second-order Butterworth low-pass at `fc_hz`.
    pub(crate) fn butterworth(fc_hz: f64, rate_hz: f64, x0: f64) -> Self {
        Self::low_pass(fc_hz, BUTTERWORTH_Q, rate_hz, x0)
    }

    /// A first-order low-pass at `fc_hz` (one pole, one zero at Nyquist).
    pub(crate) fn first_order(fc_hz: f64, rate_hz: f64, x0: f64) -> Self {
        let k = prewarp(fc_hz, rate_hz);
        let b0 = k / (1.0 + k);
        Self::with_coeffs([b0, b0, 0.0], [(k - 1.0) / (1.0 + k), 0.0], x0)
    }

    /// The section that turns a second-order Butterworth low-pass at `from_hz` into one at
    /// `to_hz`: its zeros cancel the first one's poles and its poles are the second one's
    /// (both share the numerator `b0 (1 + z^-1)^2`), so the cascade is exactly the wider
    /// Butterworth. Stable for any corners; it amplifies between `from_hz` and `to_hz` by up
    /// to `(to_hz / from_hz)^2`.
    pub(crate) fn butterworth_widening(from_hz: f64, to_hz: f64, rate_hz: f64, x0: f64) -> Self {
        let (b0_from, a_from) = second_order_design(from_hz, BUTTERWORTH_Q, rate_hz);
        let (b0_to, a_to) = second_order_design(to_hz, BUTTERWORTH_Q, rate_hz);
        let g = b0_to / b0_from;
        Self::with_coeffs([g, g * a_from[0], g * a_from[1]], a_to, x0)
    }

    /// Filters one sample.
    pub(crate) fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Steady-state amplitude of `f` (a fresh chain of sections) for a sine at `freq_hz`.
    pub(crate) fn gain_of(mut f: Vec<Biquad>, freq_hz: f64, rate_hz: f64) -> f64 {
        let n = (rate_hz * 4.0) as usize;
        let mut peak: f64 = 0.0;
        for i in 0..n {
            let t = i as f64 / rate_hz;
            let mut y = (2.0 * PI * freq_hz * t).sin();
            for s in f.iter_mut() {
                y = s.step(y);
            }
            if i > n / 2 {
                peak = peak.max(y.abs());
            }
        }
        peak
    }

    #[test]
    fn every_design_passes_a_constant_from_its_first_sample() {
        let designs = [
            Biquad::butterworth(12.5, 100.0, 2.0),
            Biquad::first_order(12.5, 100.0, 2.0),
            Biquad::low_pass(12.5, BUTTERWORTH4_Q[1], 100.0, 2.0),
            Biquad::butterworth_widening(12.5, 40.0, 100.0, 2.0),
        ];
        for mut d in designs {
            for _ in 0..50 {
                assert!((d.step(2.0) - 2.0).abs() < 1e-12, "{d:?}");
            }
        }
    }

    #[test]
    fn every_low_pass_is_minus_3_db_at_its_corner() {
        let r = 800.0;
        let half = 0.5f64.sqrt();
        let bw2 = gain_of(vec![Biquad::butterworth(12.5, r, 0.0)], 12.5, r);
        let first = gain_of(vec![Biquad::first_order(12.5, r, 0.0)], 12.5, r);
        let bw4 = gain_of(
            BUTTERWORTH4_Q
                .iter()
                .map(|&q| Biquad::low_pass(12.5, q, r, 0.0))
                .collect(),
            12.5,
            r,
        );
        for g in [bw2, first, bw4] {
            assert!((g - half).abs() < 0.01, "{g}");
        }
    }

    #[test]
    fn widening_a_butterworth_gives_the_wider_butterworth() {
        let r = 100.0;
        for f in [1.0, 5.0, 10.0, 20.0, 30.0, 40.0] {
            let cascade = gain_of(
                vec![
                    Biquad::butterworth(12.5, r, 0.0),
                    Biquad::butterworth_widening(12.5, 40.0, r, 0.0),
                ],
                f,
                r,
            );
            let wide = gain_of(vec![Biquad::butterworth(40.0, r, 0.0)], f, r);
            assert!((cascade - wide).abs() < 1e-3, "{f} Hz: {cascade} vs {wide}");
        }
    }
}
