//! What a user checks before trusting a recording: rate, duration, gaps, ranges, saturation,
//! still periods, and hints when the units look wrong. [`Inspector`] computes it over a stream
//! in bounded memory; [`inspect`] over a slice.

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
    /// Mean gyroscope magnitude in it, rad/s (the gyro's noise and bias; a few mrad/s).
    pub gyro_norm_rad_s: f64,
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
    /// Rows the importer dropped for physically impossible values.
    pub dropped_impossible: usize,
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
    /// Number of still periods (all of them).
    pub still_period_count: usize,
    /// Periods of at least 1 s in which the accelerometer alone rests (the gyroscope
    /// ignored), at most 100 listed: where the foot rests whatever the gyroscope's unit.
    pub accel_still_periods: Vec<StillPeriod>,
    /// Accelerometer magnitude at rest, m/s^2: the first still period's, else the first
    /// accelerometer-only still period's, else the first sample's.
    pub rest_accel_norm_mps2: f64,
    /// True when the recording has force sensor values.
    pub has_force_sensors: bool,
    /// Plain-language warnings: what looks wrong and what to do.
    pub warnings: Vec<String>,
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Most distinct interval values [`IntervalHistogram`] keeps before it coarsens.
const HISTOGRAM_BINS: usize = 4096;

/// The sample intervals of a whole recording in bounded memory: counts per interval value,
/// quantised to 1 ps at first and coarsened (by doubling the quantum) whenever more than
/// [`HISTOGRAM_BINS`] distinct values appear. Regularly sampled files keep the exact median;
/// jittery ones keep it to within the quantum.
#[derive(Clone, Debug)]
struct IntervalHistogram {
    quantum_s: f64,
    counts: std::collections::BTreeMap<u64, u64>,
    total: u64,
}

impl IntervalHistogram {
    fn new() -> Self {
        Self {
            quantum_s: 1e-12,
            counts: std::collections::BTreeMap::new(),
            total: 0,
        }
    }

    fn key(&self, dt_s: f64) -> u64 {
        // `as` saturates: intervals beyond u64::MAX quanta share the last key.
        (dt_s / self.quantum_s).round() as u64
    }

    fn add(&mut self, dt_s: f64) {
        let k = self.key(dt_s);
        *self.counts.entry(k).or_insert(0) += 1;
        self.total += 1;
        while self.counts.len() > HISTOGRAM_BINS {
            self.quantum_s *= 2.0;
            let old = std::mem::take(&mut self.counts);
            for (k, n) in old {
                *self.counts.entry(k.div_ceil(2)).or_insert(0) += n;
            }
        }
    }

    fn median_s(&self) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let mid = self.total / 2;
        let mut seen = 0;
        for (&k, &n) in &self.counts {
            seen += n;
            if seen > mid {
                return k as f64 * self.quantum_s;
            }
        }
        0.0
    }

    /// Intervals longer than `limit_s`.
    fn count_above(&self, limit_s: f64) -> usize {
        let k = self.key(limit_s);
        let n: u64 = self
            .counts
            .range(k.saturating_add(1)..)
            .map(|(_, n)| n)
            .sum();
        usize::try_from(n).unwrap_or(usize::MAX)
    }
}

/// Clipping on one axis, followed as the samples stream by: the largest magnitude so far, and
/// the samples in runs of at least 3 exactly at it.
#[derive(Clone, Copy, Debug, Default)]
struct ClipTracker {
    extreme: f64,
    counted: usize,
    run: usize,
}

impl ClipTracker {
    const RUN: usize = 3;

    fn add(&mut self, v: f64) {
        let a = v.abs();
        if a > self.extreme * (1.0 + 1e-9) {
            self.extreme = a;
            self.counted = 0;
            self.run = 1;
        } else if (a - self.extreme).abs() <= self.extreme * 1e-9 && self.extreme > 0.0 {
            self.run += 1;
        } else {
            self.close_run();
        }
    }

    fn close_run(&mut self) {
        if self.run >= Self::RUN {
            self.counted += self.run;
        }
        self.run = 0;
    }

    /// Clipped samples, counted only when the extreme is beyond `floor`.
    fn clipped(mut self, floor: f64) -> usize {
        self.close_run();
        if self.extreme > floor {
            self.counted
        } else {
            0
        }
    }
}

/// Still-period detector over a stream: the gyroscope magnitude below a limit (or ignored) and
/// the accelerometer magnitude within 0.3 m/s^2 of the period's first sample.
#[derive(Clone, Debug)]
struct StillTracker {
    /// Gyroscope magnitude limit, rad/s; `None` = accelerometer only.
    gyro_limit_rad_s: Option<f64>,
    min_s: f64,
    current: Option<OpenPeriod>,
    periods: Vec<StillPeriod>,
    count: usize,
}

#[derive(Clone, Copy, Debug)]
struct OpenPeriod {
    from_s: f64,
    to_s: f64,
    ref_norm: f64,
    sum_norm: f64,
    sum_gyro: f64,
    n: usize,
}

impl StillTracker {
    fn new(gyro_limit_rad_s: Option<f64>, min_s: f64) -> Self {
        Self {
            gyro_limit_rad_s,
            min_s,
            current: None,
            periods: Vec::new(),
            count: 0,
        }
    }

    fn add(&mut self, s: &ImuSample) {
        let a = norm(&s.accel_mps2);
        let g = norm(&s.gyro_rad_s);
        let still_now = self.gyro_limit_rad_s.is_none_or(|lim| g < lim);
        match &mut self.current {
            Some(p) if still_now && (a - p.ref_norm).abs() < 0.3 => {
                p.to_s = s.t_s;
                p.sum_norm += a;
                p.sum_gyro += g;
                p.n += 1;
            }
            _ => {
                self.close();
                self.current = still_now.then_some(OpenPeriod {
                    from_s: s.t_s,
                    to_s: s.t_s,
                    ref_norm: a,
                    sum_norm: a,
                    sum_gyro: g,
                    n: 1,
                });
            }
        }
    }

    fn close(&mut self) {
        if let Some(p) = self.current.take() {
            if p.to_s - p.from_s >= self.min_s {
                self.count += 1;
                if self.periods.len() < MAX_LISTED {
                    self.periods.push(StillPeriod {
                        from_s: p.from_s,
                        to_s: p.to_s,
                        accel_norm_mps2: p.sum_norm / p.n as f64,
                        gyro_norm_rad_s: p.sum_gyro / p.n as f64,
                    });
                }
            }
        }
    }
}

/// Most gaps and still periods listed in a report (all are counted).
pub const MAX_LISTED: usize = 100;

/// Intervals kept as gap candidates before the median is known.
const MAX_GAP_CANDIDATES: usize = 10_000;

/// Intervals used to estimate the nominal period before the whole file is seen.
const PROVISIONAL_INTERVALS: usize = 1000;

/// [`inspect`] over a stream: push every sample (in SI), then [`Inspector::finish`]. Memory
/// stays bounded whatever the recording's length: intervals go into a coarsening histogram,
/// ranges and clipping are running values, still periods are detected as they pass, and at
/// most [`MAX_LISTED`] gaps and still periods are listed.
#[derive(Clone, Debug)]
pub struct Inspector {
    samples: usize,
    first: Option<ImuSample>,
    last_t_s: f64,
    intervals: IntervalHistogram,
    max_dt_s: f64,
    provisional: Vec<f64>,
    provisional_median_s: Option<f64>,
    gap_candidates: Vec<Gap>,
    accel_range: [AxisRange; 3],
    gyro_range: [AxisRange; 3],
    accel_norm_max: f64,
    gyro_norm_max: f64,
    accel_clip: [ClipTracker; 3],
    gyro_clip: [ClipTracker; 3],
    still: StillTracker,
    /// Accelerometer-only still periods: where the foot rests whatever the gyro's unit.
    still_accel: StillTracker,
    has_force_sensors: bool,
}

impl Default for Inspector {
    fn default() -> Self {
        Self::new()
    }
}

impl Inspector {
    /// An inspector that has seen nothing.
    pub fn new() -> Self {
        let empty = AxisRange {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        };
        Self {
            samples: 0,
            first: None,
            last_t_s: 0.0,
            intervals: IntervalHistogram::new(),
            max_dt_s: 0.0,
            provisional: Vec::with_capacity(PROVISIONAL_INTERVALS),
            provisional_median_s: None,
            gap_candidates: Vec::new(),
            accel_range: [empty; 3],
            gyro_range: [empty; 3],
            accel_norm_max: 0.0,
            gyro_norm_max: 0.0,
            accel_clip: [ClipTracker::default(); 3],
            gyro_clip: [ClipTracker::default(); 3],
            still: StillTracker::new(Some(STILL_GYRO_RAD_S), 1.0),
            still_accel: StillTracker::new(None, 1.0),
            has_force_sensors: false,
        }
    }

    /// Takes one sample (times strictly increasing, as the importers deliver them).
    pub fn push(&mut self, s: &ImuSample) {
        self.samples += 1;
        if self.first.is_none() {
            self.first = Some(*s);
        } else {
            let dt = s.t_s - self.last_t_s;
            self.intervals.add(dt);
            self.max_dt_s = self.max_dt_s.max(dt);
            match self.provisional_median_s {
                None => {
                    self.provisional.push(dt);
                    self.gap_candidates.push(Gap {
                        after_t_s: self.last_t_s,
                        length_s: dt,
                    });
                    if self.provisional.len() >= PROVISIONAL_INTERVALS {
                        let m = median(&mut self.provisional);
                        self.provisional_median_s = Some(m);
                        self.provisional = Vec::new();
                        self.gap_candidates.retain(|g| g.length_s > 2.0 * m);
                    }
                }
                Some(m) => {
                    if dt > 2.0 * m && self.gap_candidates.len() < MAX_GAP_CANDIDATES {
                        self.gap_candidates.push(Gap {
                            after_t_s: self.last_t_s,
                            length_s: dt,
                        });
                    }
                }
            }
        }
        self.last_t_s = s.t_s;
        self.has_force_sensors |= s.fsr_heel.is_some() || s.fsr_toe.is_some();
        for i in 0..3 {
            let (a, g) = (s.accel_mps2[i], s.gyro_rad_s[i]);
            self.accel_range[i].min = self.accel_range[i].min.min(a);
            self.accel_range[i].max = self.accel_range[i].max.max(a);
            self.gyro_range[i].min = self.gyro_range[i].min.min(g);
            self.gyro_range[i].max = self.gyro_range[i].max.max(g);
            self.accel_clip[i].add(a);
            self.gyro_clip[i].add(g);
        }
        self.accel_norm_max = self.accel_norm_max.max(norm(&s.accel_mps2));
        self.gyro_norm_max = self.gyro_norm_max.max(norm(&s.gyro_rad_s));
        self.still.add(s);
        self.still_accel.add(s);
    }

    /// The report. `dropped_timestamps`/`dropped_non_finite`/`dropped_impossible` come from the
    /// importer's report and are only copied into it.
    pub fn finish(
        mut self,
        dropped_timestamps: usize,
        dropped_non_finite: usize,
        dropped_impossible: usize,
    ) -> InspectReport {
        let mut report = InspectReport {
            samples: self.samples,
            dropped_timestamps,
            dropped_non_finite,
            dropped_impossible,
            ..InspectReport::default()
        };
        let Some(first) = self.first else {
            report
                .warnings
                .push("the recording has no samples".to_owned());
            return report;
        };
        report.duration_s = self.last_t_s - first.t_s;
        report.has_force_sensors = self.has_force_sensors;
        report.max_dt_s = self.max_dt_s;
        let med = self.intervals.median_s();
        report.median_dt_s = med;
        report.rate_hz = if med > 0.0 { 1.0 / med } else { 0.0 };
        if med > 0.0 {
            report.gap_count = self.intervals.count_above(3.0 * med);
            report.gaps = self
                .gap_candidates
                .iter()
                .filter(|g| g.length_s > 3.0 * med)
                .take(MAX_LISTED)
                .copied()
                .collect();
        }
        report.accel_range_mps2 = self.accel_range;
        report.gyro_range_rad_s = self.gyro_range;
        report.accel_norm_max_mps2 = self.accel_norm_max;
        report.gyro_norm_max_rad_s = self.gyro_norm_max;
        // Clipping: a run of >= 3 samples exactly at the axis's largest magnitude, where that
        // magnitude is beyond what a foot at rest or walking slowly produces (2 g, 5 rad/s):
        // every sensor clips somewhere, and a flat top there is the sign of it.
        for i in 0..3 {
            report.saturation.accel_samples +=
                self.accel_clip[i].clipped(2.0 * STANDARD_GRAVITY_MPS2);
            report.saturation.gyro_samples += self.gyro_clip[i].clipped(5.0);
        }
        self.still.close();
        self.still_accel.close();
        report.still_periods = std::mem::take(&mut self.still.periods);
        report.still_period_count = self.still.count;
        report.accel_still_periods = std::mem::take(&mut self.still_accel.periods);
        report.rest_accel_norm_mps2 = report
            .still_periods
            .first()
            .or(report.accel_still_periods.first())
            .map_or_else(|| norm(&first.accel_mps2), |p| p.accel_norm_mps2);
        warn(&mut report, first.t_s);
        report
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Gyroscope magnitude below which the foot counts as still, rad/s.
const STILL_GYRO_RAD_S: f64 = 0.1;

/// Inspects samples (already in SI) held in memory: [`Inspector`] over the slice.
/// `dropped_timestamps`/`dropped_non_finite` come from the importer's report and are only
/// copied into the result.
pub fn inspect(
    samples: &[ImuSample],
    dropped_timestamps: usize,
    dropped_non_finite: usize,
) -> InspectReport {
    let mut ins = Inspector::new();
    for s in samples {
        ins.push(s);
    }
    ins.finish(dropped_timestamps, dropped_non_finite, 0)
}

/// The plain-language warnings of a finished report.
fn warn(report: &mut InspectReport, first_t_s: f64) {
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
    if report.dropped_impossible > 0 {
        report.warnings.push(format!(
            "{} rows with physically impossible values were dropped",
            report.dropped_impossible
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
    let rest_norm = report.rest_accel_norm_mps2;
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
        let deg_still = report
            .accel_still_periods
            .first()
            .filter(|p| p.gyro_norm_rad_s.to_radians() < STILL_GYRO_RAD_S);
        match deg_still {
            Some(p) => report.warnings.push(format!(
                "no still period by the gyroscope, but the accelerometer rests from {:.2} s to {:.2} s with the gyroscope at {:.3} rad/s: that is the noise of a gyroscope read in deg/s; use --gyro-unit dps",
                p.from_s, p.to_s, p.gyro_norm_rad_s
            )),
            None => report.warnings.push(
                "no still period of 1 s or more: set-up calibration needs the foot still at the start"
                    .to_owned(),
            ),
        }
    } else if report.still_periods[0].from_s - first_t_s > 2.0 {
        report.warnings.push(format!(
            "the first still period starts at {:.1} s, not at the start",
            report.still_periods[0].from_s
        ));
    }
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
        assert!((r.rate_hz - 100.0).abs() < 1e-6, "{}", r.rate_hz);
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
