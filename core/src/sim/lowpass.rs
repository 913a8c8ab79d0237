//! The module's sensor low-pass filters: what a MEMS part does to its signal before (or while)
//! it produces a sample at the output data rate. The thesis's L3G4200D runs its digital LPF2
//! (12.5 Hz at 100 Hz ODR) before its samples; the ADXL345's digital filter has a bandwidth of
//! half its output rate. Without them (`LowPass::None`) the simulator point-samples the
//! continuous signal, heel-strike impacts included, which aliases them.
//!
//! Model: the continuous signals (motion, impacts, errors, noise) are evaluated at an internal
//! rate of at least [`INTERNAL_RATE_MIN_HZ`] (an integer multiple of the output rate), each axis
//! is filtered by a second-order Butterworth low-pass (bilinear transform, pre-warped) at the
//! part's cut-off, and every `oversampling`-th filtered value is the output sample. The filter
//! delays the signal (group delay at DC `sqrt(2) / (2 pi fc)`: 18 ms at 12.5 Hz), so a filtered
//! gyroscope lags the accelerometer as it does on the real part.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::SimError;
use crate::dsp::{Biquad, BUTTERWORTH4_Q};

/// Lowest internal rate of a filtered simulation, Hz (the 35 Hz impact has ~23 samples per
/// period there).
pub const INTERNAL_RATE_MIN_HZ: f64 = 800.0;

/// The sensor low-pass of the simulated module (a family of parts; default: the thesis's).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LowPass {
    /// No filter: the continuous signal point-sampled at the output rate (the simulator before
    /// 18 Dec 2026).
    #[serde(rename = "none")]
    None,
    /// The thesis module: L3G4200D LPF2 at 12.5 Hz (its setting at 100 Hz ODR), ADXL345
    /// bandwidth half the output rate.
    #[default]
    #[serde(rename = "thesis")]
    Thesis,
    /// The thesis module's cut-offs with a first-order gyroscope filter: the part's LPF2 order is
    /// not in its datasheet, so the receiver, which assumes a second-order response, is judged on
    /// other shapes too.
    #[serde(rename = "thesis-1st")]
    ThesisFirstOrder,
    /// The thesis module's cut-offs with a fourth-order Butterworth gyroscope filter.
    #[serde(rename = "thesis-4th")]
    ThesisFourthOrder,
    /// The L3G4200D at its other 100 Hz setting (LPF2 25 Hz), ADXL345 as in the thesis.
    #[serde(rename = "lpf2-25")]
    Lpf2At25Hz,
    /// An MPU-6050-class digital low-pass (DLPF_CFG 3): gyroscope 42 Hz, accelerometer 44 Hz.
    #[serde(rename = "dlpf-42")]
    Dlpf42Hz,
}

impl LowPass {
    /// Every variant.
    pub const ALL: [LowPass; 6] = [
        LowPass::None,
        LowPass::Thesis,
        LowPass::ThesisFirstOrder,
        LowPass::ThesisFourthOrder,
        LowPass::Lpf2At25Hz,
        LowPass::Dlpf42Hz,
    ];

    /// The name used on the command line and in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            LowPass::None => "none",
            LowPass::Thesis => "thesis",
            LowPass::ThesisFirstOrder => "thesis-1st",
            LowPass::ThesisFourthOrder => "thesis-4th",
            LowPass::Lpf2At25Hz => "lpf2-25",
            LowPass::Dlpf42Hz => "dlpf-42",
        }
    }

    /// The gyroscope's cut-off (-3 dB), Hz, at output rate `rate_hz` (`None`: unfiltered).
    pub fn gyro_cutoff_hz(self, _rate_hz: f64) -> Option<f64> {
        match self {
            LowPass::None => None,
            LowPass::Thesis | LowPass::ThesisFirstOrder | LowPass::ThesisFourthOrder => {
                Some(crate::protocol::L3G4200D_LPF2_CUTOFF_AT_100_HZ)
            }
            LowPass::Lpf2At25Hz => Some(25.0),
            LowPass::Dlpf42Hz => Some(42.0),
        }
    }

    /// The accelerometer's cut-off (-3 dB), Hz, at output rate `rate_hz` (`None`: unfiltered).
    pub fn accel_cutoff_hz(self, rate_hz: f64) -> Option<f64> {
        match self {
            LowPass::None => None,
            LowPass::Thesis
            | LowPass::ThesisFirstOrder
            | LowPass::ThesisFourthOrder
            | LowPass::Lpf2At25Hz => Some(0.5 * rate_hz),
            LowPass::Dlpf42Hz => Some(44.0),
        }
    }

    /// The shape of the gyroscope's filter (every accelerometer filter is a second-order
    /// Butterworth).
    pub fn gyro_shape(self) -> FilterShape {
        match self {
            LowPass::ThesisFirstOrder => FilterShape::FirstOrder,
            LowPass::ThesisFourthOrder => FilterShape::Butterworth4,
            _ => FilterShape::Butterworth2,
        }
    }

    /// The filters as a receiver told the parts and rate knows them (`None` unfiltered): the
    /// cut-offs, not the shape (the `thesis-1st` and `thesis-4th` parts are not second-order).
    pub fn sensor_filters(self, rate_hz: f64) -> Option<crate::types::SensorFilters> {
        Some(crate::types::SensorFilters {
            gyro_cutoff_hz: self.gyro_cutoff_hz(rate_hz)?,
            accel_cutoff_hz: self.accel_cutoff_hz(rate_hz)?,
            rate_hz,
        })
    }

    /// How much the gyroscope lags the accelerometer as such a receiver assumes it, s
    /// ([`SensorFilters::gyro_lag_s`]; 13.5 ms for the thesis module at 100 Hz).
    ///
    /// [`SensorFilters::gyro_lag_s`]: crate::types::SensorFilters::gyro_lag_s
    pub fn gyro_lag_s(self, rate_hz: f64) -> f64 {
        self.sensor_filters(rate_hz).map_or(0.0, |f| f.gyro_lag_s())
    }

    /// Internal samples per output sample at `rate_hz` (1 without a filter).
    pub fn oversampling(self, rate_hz: f64) -> usize {
        if self == LowPass::None {
            1
        } else {
            (INTERNAL_RATE_MIN_HZ / rate_hz).ceil().max(1.0) as usize
        }
    }
}

impl fmt::Display for LowPass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for LowPass {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        LowPass::ALL
            .into_iter()
            .find(|x| x.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| SimError::UnknownLowPass { got: s.to_owned() })
    }
}

/// The shape of a part's low-pass response (the datasheets give the cut-off, rarely the order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterShape {
    /// One pole.
    FirstOrder,
    /// Second-order Butterworth (maximally flat).
    Butterworth2,
    /// Fourth-order Butterworth (two sections).
    Butterworth4,
}

/// The filters of one three-axis sensor (or none): one to two sections per axis.
pub(crate) struct AxisFilters(Vec<[Biquad; 3]>);

impl AxisFilters {
    pub(crate) fn new(
        cutoff_hz: Option<f64>,
        shape: FilterShape,
        internal_rate_hz: f64,
        x0: [f64; 3],
    ) -> Self {
        let Some(c) = cutoff_hz else {
            return Self(Vec::new());
        };
        let r = internal_rate_hz;
        Self(match shape {
            FilterShape::FirstOrder => vec![x0.map(|x| Biquad::first_order(c, r, x))],
            FilterShape::Butterworth2 => vec![x0.map(|x| Biquad::butterworth(c, r, x))],
            FilterShape::Butterworth4 => BUTTERWORTH4_Q
                .iter()
                .map(|&q| x0.map(|x| Biquad::low_pass(c, q, r, x)))
                .collect(),
        })
    }

    pub(crate) fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        self.0
            .iter_mut()
            .fold(x, |y, f| std::array::from_fn(|i| f[i].step(y[i])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain_at(freq_hz: f64, cutoff_hz: f64, rate_hz: f64) -> f64 {
        crate::dsp::tests::gain_of(
            vec![Biquad::butterworth(cutoff_hz, rate_hz, 0.0)],
            freq_hz,
            rate_hz,
        )
    }

    #[test]
    fn butterworth_has_unit_dc_gain_and_minus_3_db_at_the_cutoff() {
        let mut f = Biquad::butterworth(12.5, 800.0, 2.0);
        for _ in 0..100 {
            assert!((f.step(2.0) - 2.0).abs() < 1e-12);
        }
        let g = gain_at(12.5, 12.5, 800.0);
        assert!((g - 0.5f64.sqrt()).abs() < 0.01, "{g}");
        // The 35 Hz heel-strike ring is cut to ~1/8 by the thesis gyroscope's filter.
        let g35 = gain_at(35.0, 12.5, 800.0);
        assert!(g35 < 0.15 && g35 > 0.08, "{g35}");
        assert!(gain_at(2.0, 12.5, 800.0) > 0.99);
    }

    #[test]
    fn names_round_trip() {
        for v in LowPass::ALL {
            assert_eq!(v.as_str().parse::<LowPass>().ok(), Some(v));
            let j = serde_json::to_string(&v).unwrap_or_default();
            assert_eq!(j, format!("\"{}\"", v.as_str()));
        }
        assert!("lpf9".parse::<LowPass>().is_err());
        assert_eq!(LowPass::default(), LowPass::Thesis);
        assert_eq!(LowPass::None.oversampling(100.0), 1);
        assert_eq!(LowPass::Thesis.oversampling(100.0), 8);
        assert_eq!(LowPass::Thesis.oversampling(400.0), 2);
        assert!((LowPass::Thesis.gyro_lag_s(100.0) - 0.0135).abs() < 1e-4);
        // What the receiver derives from the module's device info is the simulated part's lag.
        let info = crate::protocol::DeviceInfo::thesis_module([1; 8]);
        assert!((info.gyro_lag_s() - LowPass::Thesis.gyro_lag_s(100.0)).abs() < 1e-12);
        let mut other = info.clone();
        other.gyro_model = "BMI270".to_owned();
        assert_eq!(other.gyro_lag_s(), 0.0, "unknown parts are not aligned");
        assert_eq!(LowPass::None.gyro_lag_s(100.0), 0.0);
    }
}
