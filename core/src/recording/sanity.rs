//! Unit checks: a recording whose numbers only make sense in another unit than the one it was
//! read in (times in ms read as s, accelerations in g read as m/s^2, a gyroscope in deg/s read
//! as rad/s). Navigating such a file gives a confident, wrong distance, so `replay` refuses it
//! (or, forced, warns); [`unit_problems`] says which flag is probably wrong.
//!
//! The checks work on an [`InspectReport`] (computed in one streaming pass, see
//! [`super::Inspector`]):
//!
//! - **rate**: a foot IMU samples at [`MIN_RATE_HZ`]..=[`MAX_RATE_HZ`]; outside it, the time
//!   unit (or `--rate-hz`) under which the rate would be plausible is named;
//! - **gravity at rest**: the accelerometer magnitude in the first still period must be within
//!   [`GRAVITY_TOLERANCE_MPS2`] of 9.81 m/s^2; a factor of 9.81 names the accelerometer unit;
//! - **gyroscope**: no still period by the gyroscope while the accelerometer rests, with a
//!   resting gyroscope reading that is noise in deg/s (deg/s read as rad/s); a peak beyond
//!   40 rad/s (deg/s read as rad/s); or a moving foot (accelerometer peak beyond 2 g) whose
//!   gyroscope never exceeds 0.5 rad/s (rad/s read as deg/s).

use std::fmt;

use serde::Serialize;

use super::csv_import::{AccelUnit, GyroUnit, ImportOptions, TimeUnit};
use super::inspect::InspectReport;
use crate::types::STANDARD_GRAVITY_MPS2;

/// Lowest plausible sample rate of a foot IMU, Hz.
pub const MIN_RATE_HZ: f64 = 25.0;
/// Highest plausible sample rate of a foot IMU, Hz.
pub const MAX_RATE_HZ: f64 = 2000.0;
/// Largest distance of the resting accelerometer magnitude from 9.81 m/s^2 accepted, m/s^2
/// (a 20 % scale error: far beyond any calibrated sensor, far below a unit factor of 9.81).
pub const GRAVITY_TOLERANCE_MPS2: f64 = 2.0;
/// A gyroscope peak beyond this is not a foot (about 2300 deg/s), rad/s.
pub const MAX_PLAUSIBLE_GYRO_PEAK_RAD_S: f64 = 40.0;

/// Where the recording's units came from: the import flags (CSV) or the module (frame log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UnitSource<'a> {
    /// A CSV read with these options; `time_column` false when the times come from the rate.
    Csv {
        /// The import options used.
        opts: &'a ImportOptions,
        /// True when the file's time column was used.
        time_column: bool,
    },
    /// A frame log: units come from the module's device info.
    FrameLog,
}

/// A unit that is probably wrong, with the evidence and the likely fix.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum UnitProblem {
    /// The sample rate is outside [`MIN_RATE_HZ`]..=[`MAX_RATE_HZ`].
    Rate {
        /// The rate measured (median interval), Hz.
        rate_hz: f64,
        /// The time unit under which it would be plausible, if one is.
        likely_time_unit: Option<TimeUnit>,
        /// The flag that set it: `--time-unit`, `--rate-hz` or the device info.
        flag: &'static str,
    },
    /// The accelerometer magnitude at rest is far from 9.81 m/s^2.
    Gravity {
        /// Magnitude at rest as read, m/s^2.
        rest_norm_mps2: f64,
        /// The accelerometer unit under which it would be about 9.81, if one is.
        likely_accel_unit: Option<AccelUnit>,
    },
    /// The gyroscope's readings only make sense in another unit.
    Gyro {
        /// What was seen.
        evidence: String,
        /// The gyroscope unit that fits.
        likely_gyro_unit: GyroUnit,
    },
}

impl UnitProblem {
    /// The flag the user should check, with the value that would fit when there is one.
    pub fn advice(&self, source: UnitSource<'_>) -> String {
        let csv = matches!(source, UnitSource::Csv { .. });
        match self {
            UnitProblem::Rate {
                likely_time_unit: Some(u),
                flag,
                ..
            } if csv && *flag == "--time-unit" => format!("use --time-unit {u}"),
            UnitProblem::Rate { flag, .. } if csv => format!("check {flag}"),
            UnitProblem::Gravity {
                likely_accel_unit: Some(u),
                ..
            } if csv => format!("use --accel-unit {u}"),
            UnitProblem::Gravity { .. } if csv => "check --accel-unit".to_owned(),
            UnitProblem::Gyro {
                likely_gyro_unit, ..
            } if csv => format!("use --gyro-unit {likely_gyro_unit}"),
            _ => "check the module's device info (sample rate and scale factors)".to_owned(),
        }
    }
}

impl fmt::Display for UnitProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnitProblem::Rate {
                rate_hz,
                likely_time_unit,
                ..
            } => {
                write!(
                    f,
                    "sample rate {} Hz is outside the {MIN_RATE_HZ}-{MAX_RATE_HZ} Hz of a foot IMU",
                    sane(*rate_hz)
                )?;
                if let Some(u) = likely_time_unit {
                    write!(f, ": the times are probably in {u}")?;
                }
                Ok(())
            }
            UnitProblem::Gravity {
                rest_norm_mps2,
                likely_accel_unit,
            } => {
                write!(
                    f,
                    "accelerometer magnitude at rest is {} m/s^2, not about 9.81",
                    sane(*rest_norm_mps2)
                )?;
                if let Some(u) = likely_accel_unit {
                    write!(f, ": the accelerometer is probably in {u}")?;
                }
                Ok(())
            }
            UnitProblem::Gyro {
                evidence,
                likely_gyro_unit,
            } => write!(
                f,
                "{evidence}: the gyroscope is probably in {}",
                match likely_gyro_unit {
                    GyroUnit::Dps => "deg/s",
                    GyroUnit::Rads => "rad/s",
                }
            ),
        }
    }
}

/// A number with 4 significant digits, in scientific notation when it is very large or small.
pub fn sane(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_owned()
    } else if (1e-3..1e6).contains(&a) {
        let digits = if a >= 100.0 {
            1
        } else if a >= 1.0 {
            3
        } else {
            4
        };
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

fn time_scale(u: TimeUnit) -> f64 {
    match u {
        TimeUnit::S => 1.0,
        TimeUnit::Ms => 1e-3,
        TimeUnit::Us => 1e-6,
    }
}

fn accel_scale(u: AccelUnit) -> f64 {
    match u {
        AccelUnit::G => STANDARD_GRAVITY_MPS2,
        AccelUnit::Mps2 => 1.0,
    }
}

/// The unit problems of a recording (empty when its units look right).
pub fn unit_problems(report: &InspectReport, source: UnitSource<'_>) -> Vec<UnitProblem> {
    let mut out = Vec::new();
    if report.samples < 2 {
        return out;
    }
    // Rate.
    let rate = report.rate_hz;
    if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(&rate) {
        let (likely, flag) = match source {
            UnitSource::Csv {
                opts,
                time_column: true,
            } => {
                let given = time_scale(opts.time_unit);
                let likely = [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us]
                    .into_iter()
                    .filter(|&u| u != opts.time_unit)
                    .find(|&u| {
                        (MIN_RATE_HZ..=MAX_RATE_HZ).contains(&(rate * given / time_scale(u)))
                    });
                (likely, "--time-unit")
            }
            UnitSource::Csv { .. } => (None, "--rate-hz"),
            UnitSource::FrameLog => (None, "the device info"),
        };
        out.push(UnitProblem::Rate {
            rate_hz: rate,
            likely_time_unit: likely,
            flag,
        });
    }
    // Gravity at rest.
    let rest = report.rest_accel_norm_mps2;
    if (rest - STANDARD_GRAVITY_MPS2).abs() > GRAVITY_TOLERANCE_MPS2 {
        let likely = match source {
            UnitSource::Csv { opts, .. } => {
                let given = accel_scale(opts.accel_unit);
                [AccelUnit::G, AccelUnit::Mps2]
                    .into_iter()
                    .filter(|&u| u != opts.accel_unit)
                    .find(|&u| {
                        (rest / given * accel_scale(u) - STANDARD_GRAVITY_MPS2).abs()
                            <= GRAVITY_TOLERANCE_MPS2
                    })
            }
            UnitSource::FrameLog => None,
        };
        out.push(UnitProblem::Gravity {
            rest_norm_mps2: rest,
            likely_accel_unit: likely,
        });
    }
    // Gyroscope.
    let deg = std::f64::consts::PI / 180.0;
    if report.gyro_norm_max_rad_s > MAX_PLAUSIBLE_GYRO_PEAK_RAD_S {
        out.push(UnitProblem::Gyro {
            evidence: format!(
                "gyroscope peaks at {} rad/s, more than a foot turns",
                sane(report.gyro_norm_max_rad_s)
            ),
            likely_gyro_unit: GyroUnit::Dps,
        });
    } else if report.still_periods.is_empty() {
        if let Some(p) = report
            .accel_still_periods
            .first()
            .filter(|p| p.gyro_norm_rad_s * deg < 0.1 && p.gyro_norm_rad_s >= 0.1)
        {
            out.push(UnitProblem::Gyro {
                evidence: format!(
                    "no still period by the gyroscope, but the accelerometer rests from {} s to {} s with the gyroscope at {} rad/s, the noise of a gyroscope in deg/s",
                    sane(p.from_s),
                    sane(p.to_s),
                    sane(p.gyro_norm_rad_s)
                ),
                likely_gyro_unit: GyroUnit::Dps,
            });
        }
    } else if report.accel_norm_max_mps2 > 2.0 * STANDARD_GRAVITY_MPS2
        && report.gyro_norm_max_rad_s < 0.5
    {
        out.push(UnitProblem::Gyro {
            evidence: format!(
                "the foot moves (|accel| up to {} m/s^2) but the gyroscope never exceeds {} rad/s",
                sane(report.accel_norm_max_mps2),
                sane(report.gyro_norm_max_rad_s)
            ),
            likely_gyro_unit: GyroUnit::Rads,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::inspect;
    use crate::types::ImuSample;

    /// 2 s still, then 4 s of a foot swinging, at 100 Hz, in SI.
    fn walk() -> Vec<ImuSample> {
        (0..600)
            .map(|i| {
                let t = i as f64 * 0.01;
                if t < 2.0 {
                    ImuSample::new(t, [0.0, 0.1, 9.8], [0.002, -0.001, 0.001])
                } else {
                    let ph = (t * 6.0).sin();
                    ImuSample::new(t, [5.0 * ph, 0.0, 9.8 + 15.0 * ph], [0.0, 6.0 * ph, 0.0])
                }
            })
            .collect()
    }

    fn scaled(samples: &[ImuSample], t: f64, a: f64, g: f64) -> Vec<ImuSample> {
        samples
            .iter()
            .map(|s| {
                ImuSample::new(
                    s.t_s * t,
                    s.accel_mps2.map(|v| v * a),
                    s.gyro_rad_s.map(|v| v * g),
                )
            })
            .collect()
    }

    fn problems(samples: &[ImuSample]) -> Vec<UnitProblem> {
        let opts = ImportOptions::default();
        unit_problems(
            &inspect(samples, 0, 0),
            UnitSource::Csv {
                opts: &opts,
                time_column: true,
            },
        )
    }

    #[test]
    fn a_right_recording_has_no_problem() {
        assert_eq!(problems(&walk()), vec![]);
    }

    #[test]
    fn times_in_ms_or_us_read_as_s_name_the_time_unit() {
        for (factor, unit) in [(1e3, TimeUnit::Ms), (1e6, TimeUnit::Us)] {
            let p = problems(&scaled(&walk(), factor, 1.0, 1.0));
            assert!(
                matches!(p.as_slice(), [UnitProblem::Rate { likely_time_unit: Some(u), .. }] if *u == unit),
                "{p:?}"
            );
            let opts = ImportOptions::default();
            let src = UnitSource::Csv {
                opts: &opts,
                time_column: true,
            };
            assert_eq!(p[0].advice(src), format!("use --time-unit {unit}"));
        }
    }

    #[test]
    fn g_read_as_mps2_names_the_accel_unit() {
        let p = problems(&scaled(&walk(), 1.0, 1.0 / STANDARD_GRAVITY_MPS2, 1.0));
        assert!(
            p.iter().any(|p| matches!(
                p,
                UnitProblem::Gravity {
                    likely_accel_unit: Some(AccelUnit::G),
                    ..
                }
            )),
            "{p:?}"
        );
    }

    #[test]
    fn dps_read_as_rads_names_the_gyro_unit() {
        let p = problems(&scaled(&walk(), 1.0, 1.0, 180.0 / std::f64::consts::PI));
        assert!(
            p.iter().any(|p| matches!(
                p,
                UnitProblem::Gyro {
                    likely_gyro_unit: GyroUnit::Dps,
                    ..
                }
            )),
            "{p:?}"
        );
        // Resting noise alone (no big peak) is enough.
        let quiet: Vec<ImuSample> = (0..300)
            .map(|i| ImuSample::new(i as f64 * 0.01, [0.0, 0.0, 9.8], [0.3, -0.2, 0.25]))
            .collect();
        let p = problems(&quiet);
        assert!(
            matches!(
                p.as_slice(),
                [UnitProblem::Gyro {
                    likely_gyro_unit: GyroUnit::Dps,
                    ..
                }]
            ),
            "{p:?}"
        );
    }

    #[test]
    fn rads_read_as_dps_names_the_gyro_unit() {
        let p = problems(&scaled(&walk(), 1.0, 1.0, std::f64::consts::PI / 180.0));
        assert!(
            matches!(
                p.as_slice(),
                [UnitProblem::Gyro {
                    likely_gyro_unit: GyroUnit::Rads,
                    ..
                }]
            ),
            "{p:?}"
        );
    }

    #[test]
    fn sane_numbers() {
        assert_eq!(sane(1e308), "1.000e308");
        assert_eq!(sane(-3.6e20), "-3.600e20");
        assert_eq!(sane(9.81), "9.810");
        assert_eq!(sane(1234.5), "1234.5");
        assert_eq!(sane(0.0), "0");
    }
}
