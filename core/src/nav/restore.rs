//! The gyroscope's bandwidth restored at the edge.
//!
//! A part that low-passes its gyroscope (the thesis module's L3G4200D: LPF2 at 12.5 Hz) smears
//! the swing's fast rotation over the next stance: its output still reads tens of mrad/s when
//! the foot is already flat, and the stance's zero-angular-rate updates take that tail for gyro
//! bias, which with `zupt_gyro_bias = "tilt"` turns into a heading drift (5.2 deg/h on the
//! simulated hour with the gyroscope's noise alone, 2.3 deg/h restored). When the
//! receiver knows the part's cut-off it divides the (assumed second-order Butterworth) response
//! out and puts a wider one in its place (`filter.gyro_restore_hz`), before anything else sees
//! the samples: the cascade is a Butterworth at the restored corner, the accelerometer delay is
//! set for its smaller lag, and DC (the bias) passes unchanged.

use crate::dsp::Biquad;

/// The three axes' widening sections, restarted (in the steady state of the reading) after a
/// gap in the samples.
#[derive(Clone, Debug)]
pub(crate) struct GyroRestore {
    from_hz: f64,
    to_hz: f64,
    rate_hz: f64,
    last_t_s: Option<f64>,
    axes: Option<[Biquad; 3]>,
}

/// A gap in the samples longer than this many periods restarts the filters.
const RESTART_AFTER_PERIODS: f64 = 1.5;

impl GyroRestore {
    /// Restores a part's `from_hz` low-pass to `to_hz` for samples at `rate_hz`.
    pub(crate) fn new(from_hz: f64, to_hz: f64, rate_hz: f64) -> Self {
        Self {
            from_hz,
            to_hz,
            rate_hz,
            last_t_s: None,
            axes: None,
        }
    }

    /// The restored reading of `gyro_rad_s` taken at `t_s`.
    pub(crate) fn step(&mut self, t_s: f64, gyro_rad_s: [f64; 3]) -> [f64; 3] {
        let gap = self
            .last_t_s
            .is_none_or(|t| t_s - t > RESTART_AFTER_PERIODS / self.rate_hz);
        self.last_t_s = Some(t_s);
        let (from, to, rate) = (self.from_hz, self.to_hz, self.rate_hz);
        if gap {
            self.axes = None;
        }
        let axes = self.axes.get_or_insert_with(|| {
            gyro_rad_s.map(|x| Biquad::butterworth_widening(from, to, rate, x))
        });
        std::array::from_fn(|i| axes[i].step(gyro_rad_s[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A 40 Hz-restored 12.5 Hz gyroscope follows a stance's sharp stop the way a 40 Hz part
    /// does: a few samples after the foot stops it reads near zero, where the raw part still
    /// reads a large share of the swing's rate.
    #[test]
    fn the_swings_tail_is_gone_soon_after_the_foot_stops() {
        let rate = 100.0;
        let mut part = Biquad::butterworth(12.5, rate, 0.0);
        let mut restore = GyroRestore::new(12.5, 40.0, rate);
        let mut wide = Biquad::butterworth(40.0, rate, 0.0);
        let (mut raw_tail, mut restored_tail, mut wide_tail) = (0.0, 0.0, 0.0);
        for i in 0..100 {
            let t = i as f64 / rate;
            // A swing that heel strike stops at 3.5 rad/s, then the foot is still.
            let w = if t < 0.3 {
                5.0 * (PI * t / 0.4).sin()
            } else {
                0.0
            };
            let y = part.step(w);
            let r = restore.step(t, [y, 0.0, 0.0])[0];
            let v = wide.step(w);
            // 20 ms after the stop.
            if (t - 0.32).abs() < 1e-9 {
                (raw_tail, restored_tail, wide_tail) = (y, r, v);
            }
        }
        assert!(raw_tail.abs() > 0.1, "the part's tail {raw_tail}");
        assert!(
            (restored_tail - wide_tail).abs() < 1e-6,
            "{restored_tail} vs {wide_tail}"
        );
        assert!(
            restored_tail.abs() < 0.3 * raw_tail.abs(),
            "{restored_tail} vs {raw_tail}"
        );
    }

    #[test]
    fn a_constant_bias_passes_unchanged_and_a_gap_restarts() {
        let mut r = GyroRestore::new(12.5, 40.0, 100.0);
        let b = [0.01, -0.02, 0.03];
        for i in 0..20 {
            assert_eq!(
                r.step(i as f64 * 0.01, b).map(|x| (x * 1e9).round()),
                b.map(|x| (x * 1e9).round())
            );
        }
        // After a 2 s gap a new reading starts in its own steady state (no ringing).
        let c = [0.5, 0.0, 0.0];
        let y = r.step(2.2, c);
        assert!((y[0] - 0.5).abs() < 1e-12 && y[1].abs() < 1e-12, "{y:?}");
    }
}
