//! What a user checks before trusting a recording: rate, duration, gaps, ranges, saturation,
//! still periods, and hints when the units look wrong.

use serde::{Deserialize, Serialize};

use crate::types::{ImuSample, STANDARD_GRAVITY_MPS2};

/// A stretch of time with no samples, longer than the nominal period allows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// Time of the last sample before the gap, s.
    pub after_t_s: f64,
    /// Length of the gap (time between the two samples around it), s.
    pub length_s: f64,
}

/// A period in which the foot (and the module) was still.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StillPeriod {
    /// Start, s.
    pub from_s: f64,
    /// End, s.
    pub to_s: f64,
    /// Mean accelerometer magnitude in it, m/s^2 (should be near 9.81).
    pub accel_norm_mps2: f64,
}

/// Per-axis minimum and maximum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisRange {
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

/// Saturation: samples sitting at the extreme of an axis for several samples in a row (a
/// clipped signal), or beyond the known full scale.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Saturation {
    /// Accelerometer samples that look clipped.
    pub accel_samples: usize,
    /// Gyroscope samples that look clipped.
    pub gyro_samples: usize,
}

/// The result of [`inspect`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InspectReport {
    /// Samples.
    pub samples: usize,
    /// From the first to the last sample, s.
    pub duration_s: f64,
    /// Sample rate from the median interval, Hz.
    pub rate_hz: f64,
    /// Median sample interval, s.
    pub median_dt_s: f64,
    /// Largest sample interval, s.
    pub max_dt_s: f64,
    /// Rows the importer dropped for repeated or non-increasing timestamps.
    pub dropped_timestamps: usize,
    /// Rows the importer dropped for NaN/inf values.
    pub dropped_non_finite: usize,
    /// Intervals longer than 3 median intervals (lost samples), in time order (at most 100 listed).
    pub gaps: Vec<Gap>,
    /// Number of gaps (all of them, even past the 100 listed).
    pub gap_count: usize,
    /// Accelerometer range per axis, m/s^2.
    pub accel_range_mps2: [AxisRange; 3],
    /// Gyroscope range per axis, rad/s.
    pub gyro_range_rad_s: [AxisRange; 3],
    /// Largest accelerometer magnitude, m/s^2.
    pub accel_norm_max_mps2: f64,
    /// Largest gyroscope magnitude, rad/s.
    pub gyro_norm_max_rad_s: f64,
    /// Clipped samples.
    pub saturation: Saturation,
    /// Still periods of at least 1 s (at most 100 listed).
    pub still_periods: Vec<StillPeriod>,
    /// True when the recording has force sensor values.
    pub has_force_sensors: bool,
    /// Plain-language warnings: what looks wrong and what to do.
    pub warnings: Vec<String>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Counts samples of one axis that sit at the axis extreme for at least `run` samples in a row.
fn clipped(values: impl Iterator<Item = f64> + Clone, extreme: f64, run: usize) -> usize {
    if extreme <= 0.0 {
        return 0;
    }
    let mut total = 0;
    let mut current = 0;
    for v in values {
        if (v.abs() - extreme).abs() <= extreme * 1e-9 {
            current += 1;
        } else {
            if current >= run {
                total += current;
            }
            current = 0;
        }
    }
    if current >= run {
        total += current;
    }
    total
}

/// Inspects samples (already in SI). `dropped_timestamps`/`dropped_non_finite` come from the
/// importer's report and are only copied into the result.
pub fn inspect(
    samples: &[ImuSample],
    dropped_timestamps: usize,
    dropped_non_finite: usize,
) -> InspectReport {
    let mut report = InspectReport {
        samples: samples.len(),
        dropped_timestamps,
        dropped_non_finite,
        ..InspectReport::default()
    };
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        report
            .warnings
            .push("the recording has no samples".to_owned());
        return report;
    };
    report.duration_s = last.t_s - first.t_s;
    report.has_force_sensors = samples
        .iter()
        .any(|s| s.fsr_heel.is_some() || s.fsr_toe.is_some());

    let mut dts: Vec<f64> = samples.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
    report.max_dt_s = dts.iter().copied().fold(0.0, f64::max);
    let med = median(&mut dts.clone());
    report.median_dt_s = med;
    report.rate_hz = if med > 0.0 { 1.0 / med } else { 0.0 };
    if med > 0.0 {
        for w in samples.windows(2) {
            let dt = w[1].t_s - w[0].t_s;
            if dt > 3.0 * med {
                report.gap_count += 1;
                if report.gaps.len() < 100 {
                    report.gaps.push(Gap {
                        after_t_s: w[0].t_s,
                        length_s: dt,
                    });
                }
            }
        }
    }
    dts.clear();

    let mut accel_range = [AxisRange {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
    }; 3];
    let mut gyro_range = accel_range;
    for s in samples {
        for i in 0..3 {
            accel_range[i].min = accel_range[i].min.min(s.accel_mps2[i]);
            accel_range[i].max = accel_range[i].max.max(s.accel_mps2[i]);
            gyro_range[i].min = gyro_range[i].min.min(s.gyro_rad_s[i]);
            gyro_range[i].max = gyro_range[i].max.max(s.gyro_rad_s[i]);
        }
        report.accel_norm_max_mps2 = report.accel_norm_max_mps2.max(norm(&s.accel_mps2));
        report.gyro_norm_max_rad_s = report.gyro_norm_max_rad_s.max(norm(&s.gyro_rad_s));
    }
    report.accel_range_mps2 = accel_range;
    report.gyro_range_rad_s = gyro_range;

    // Clipping: a run of >= 3 samples exactly at the axis's largest magnitude, where that
    // magnitude is beyond what a foot at rest or walking slowly produces (2 g, 5 rad/s): every
    // sensor clips somewhere, and a flat top there is the sign of it.
    for i in 0..3 {
        let a_ext = accel_range[i].min.abs().max(accel_range[i].max.abs());
        let g_ext = gyro_range[i].min.abs().max(gyro_range[i].max.abs());
        let a_ext = if a_ext > 2.0 * STANDARD_GRAVITY_MPS2 {
            a_ext
        } else {
            0.0
        };
        let g_ext = if g_ext > 5.0 { g_ext } else { 0.0 };
        report.saturation.accel_samples +=
            clipped(samples.iter().map(|s| s.accel_mps2[i]), a_ext, 3);
        report.saturation.gyro_samples +=
            clipped(samples.iter().map(|s| s.gyro_rad_s[i]), g_ext, 3);
    }

    report.still_periods = still_periods(samples, 1.0);

    // Hints.
    if report.dropped_timestamps > 0 {
        report.warnings.push(format!(
            "{} rows with repeated or non-increasing timestamps were dropped",
            report.dropped_timestamps
        ));
    }
    if report.dropped_non_finite > 0 {
        report.warnings.push(format!(
            "{} rows with NaN or infinite values were dropped",
            report.dropped_non_finite
        ));
    }
    if report.gap_count > 0 {
        report.warnings.push(format!(
            "{} gaps longer than 3 sample periods (largest {:.3} s)",
            report.gap_count, report.max_dt_s
        ));
    }
    if report.saturation.accel_samples + report.saturation.gyro_samples > 0 {
        report.warnings.push(format!(
            "signal looks clipped: {} accelerometer and {} gyroscope samples at the axis limit",
            report.saturation.accel_samples, report.saturation.gyro_samples
        ));
    }
    let rest_norm = report
        .still_periods
        .first()
        .map(|p| p.accel_norm_mps2)
        .unwrap_or_else(|| norm(&first.accel_mps2));
    if (rest_norm - STANDARD_GRAVITY_MPS2).abs() > 0.5 {
        if (rest_norm - 1.0).abs() < 0.1 {
            report.warnings.push(format!(
                "accelerometer magnitude at rest is {rest_norm:.3}: the file is probably in g; use --accel-unit g"
            ));
        } else {
            report.warnings.push(format!(
                "accelerometer magnitude at rest is {rest_norm:.3} m/s^2, not about 9.81: check --accel-unit"
            ));
        }
    }
    if report.gyro_norm_max_rad_s > 40.0 {
        report.warnings.push(format!(
            "gyroscope peaks at {:.1} rad/s, more than a foot turns: the file is probably in deg/s; use --gyro-unit dps",
            report.gyro_norm_max_rad_s
        ));
    }
    if report.still_periods.is_empty() {
        report.warnings.push(
            "no still period of 1 s or more: set-up calibration needs the foot still at the start"
                .to_owned(),
        );
    } else if report.still_periods[0].from_s - first.t_s > 2.0 {
        report.warnings.push(format!(
            "the first still period starts at {:.1} s, not at the start",
            report.still_periods[0].from_s
        ));
    }
    report
}

/// Still periods of at least `min_s`: windows where the gyroscope magnitude stays below
/// 0.1 rad/s and the accelerometer magnitude within 0.3 m/s^2 of its window mean.
fn still_periods(samples: &[ImuSample], min_s: f64) -> Vec<StillPeriod> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    let mut sum_norm = 0.0;
    let mut ref_norm = 0.0;
    let close = |start: usize, end: usize, sum: f64, out: &mut Vec<StillPeriod>| {
        let (from, to) = (samples[start].t_s, samples[end].t_s);
        if to - from >= min_s && out.len() < 100 {
            out.push(StillPeriod {
                from_s: from,
                to_s: to,
                accel_norm_mps2: sum / (end - start + 1) as f64,
            });
        }
    };
    for (i, s) in samples.iter().enumerate() {
        let a = norm(&s.accel_mps2);
        let still_now = norm(&s.gyro_rad_s) < 0.1;
        match start {
            Some(st) if still_now && (a - ref_norm).abs() < 0.3 => {
                sum_norm += a;
                let _ = st;
            }
            Some(st) => {
                close(st, i - 1, sum_norm, &mut out);
                start = still_now.then_some(i);
                sum_norm = a;
                ref_norm = a;
            }
            None if still_now => {
                start = Some(i);
                sum_norm = a;
                ref_norm = a;
            }
            None => {}
        }
    }
    if let Some(st) = start {
        close(st, samples.len() - 1, sum_norm, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(t: f64) -> ImuSample {
        ImuSample::new(t, [0.0, 0.0, 9.81], [0.001, 0.0, 0.0])
    }

    #[test]
    fn rate_duration_gaps_and_still_periods() {
        let mut samples: Vec<ImuSample> = (0..300).map(|i| still(i as f64 * 0.01)).collect();
        // a 0.5 s gap, then movement
        for i in 0..100 {
            let t = 3.5 + i as f64 * 0.01;
            samples.push(ImuSample::new(t, [3.0, 0.0, 12.0], [0.0, 2.0, 0.0]));
        }
        let r = inspect(&samples, 2, 0);
        assert_eq!(r.samples, 400);
        assert!((r.rate_hz - 100.0).abs() < 1e-6);
        assert_eq!(r.gap_count, 1);
        assert!((r.gaps[0].length_s - 0.51).abs() < 1e-9);
        assert_eq!(r.still_periods.len(), 1);
        assert!(r.still_periods[0].to_s >= 2.98);
        assert_eq!(r.dropped_timestamps, 2);
        assert!(r.warnings.iter().any(|w| w.contains("gaps")));
    }

    #[test]
    fn unit_hints() {
        let samples: Vec<ImuSample> = (0..300)
            .map(|i| ImuSample::new(i as f64 * 0.01, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]))
            .collect();
        let r = inspect(&samples, 0, 0);
        assert!(
            r.warnings.iter().any(|w| w.contains("--accel-unit g")),
            "{:?}",
            r.warnings
        );
    }

    #[test]
    fn clipping_is_counted() {
        let mut samples: Vec<ImuSample> = (0..100).map(|i| still(i as f64 * 0.01)).collect();
        for s in samples.iter_mut().skip(50).take(5) {
            s.gyro_rad_s[1] = 34.9;
        }
        let r = inspect(&samples, 0, 0);
        assert_eq!(r.saturation.gyro_samples, 5);
    }

    #[test]
    fn empty_recording_warns() {
        let r = inspect(&[], 0, 0);
        assert_eq!(r.samples, 0);
        assert!(!r.warnings.is_empty());
    }
}
