//! Typed navigation errors.

/// What can go wrong while navigating.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// A configuration value is out of its valid range.
    #[error("invalid navigation config: {field} = {value} ({reason})")]
    InvalidConfig {
        /// The field name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected (the valid range).
        reason: &'static str,
    },
    /// The Kalman filter's innovation covariance was not positive definite
    /// (numerical failure); the filter state is left as it was before the update.
    #[error("numerical failure in the {stage} of the error-state filter at t = {t_s} s")]
    Numerical {
        /// Which step failed (e.g. "zero-velocity update").
        stage: &'static str,
        /// Time of the sample, s.
        t_s: f64,
    },
    /// The trip is too long for the smoother's log (use `ekf`, or smooth shorter trips).
    #[error("the trip is too long to smooth: more than {max_samples} samples")]
    SmootherCapacity {
        /// The limit, samples.
        max_samples: usize,
    },
    /// The recording ended without any still period, so nothing could be calibrated.
    #[error("no still period found to calibrate on ({samples} samples, {duration_s} s); the foot must rest for {needed_s} s")]
    NoStillPeriod {
        /// Samples seen.
        samples: usize,
        /// Duration seen, s.
        duration_s: f64,
        /// Still time needed, s.
        needed_s: f64,
    },
}
