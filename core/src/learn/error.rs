//! Errors of the learning layer.

/// What can go wrong in [`crate::learn`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LearnError {
    /// A configuration value is out of its range.
    #[error("invalid learning configuration: {field} = {got}, expected {expected}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// The value given.
        got: f64,
        /// The accepted range.
        expected: &'static str,
    },
    /// A line of a GPS file cannot be read.
    #[error("GPS file line {line}: {reason}")]
    GpsFile {
        /// 1-based line number (the header is line 1).
        line: u64,
        /// What is wrong, with the value found.
        reason: String,
    },
    /// The GPS file's times do not overlap the recording's (another clock?).
    #[error(
        "GPS times {gps_start_s:.1}..{gps_end_s:.1} s do not overlap the recording's \
         {rec_start_s:.1}..{rec_end_s:.1} s (t_s must be on the recording's clock)"
    )]
    NoTimeOverlap {
        /// First fix, s.
        gps_start_s: f64,
        /// Last fix, s.
        gps_end_s: f64,
        /// First sample, s.
        rec_start_s: f64,
        /// Last sample, s.
        rec_end_s: f64,
    },
    /// The filter's covariance stopped being usable (reported rather than producing garbage).
    #[error("fusion filter numerical failure: {what}")]
    Numerical {
        /// Where.
        what: &'static str,
    },
}
