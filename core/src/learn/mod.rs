//! The learning layer: GPS teaches the INS its errors.
//!
//! Sans-IO and deterministic like [`crate::nav`]: the navigator's strides and the phone's GPS
//! fixes go in (time comes with them), fused positions on Earth and learned parameters come out.
//! No clock, no threads, no files.
//!
//! - [`Fusion`]: the live filter, stride by stride. States: position on Earth (east/north in a
//!   local frame anchored at the first good fix), the INS frame's heading with respect to north,
//!   a distance scale correction, a heading drift rate (residual gyro bias about vertical), a
//!   heading error per radian turned (the gyro's effective yaw scale factor) and the GPS's
//!   correlated (multipath) error. [`Fusion::smooth`] runs the Rauch-Tung-Striebel smoother over
//!   a finished trip for review.
//! - [`gate`]: every fix is checked (validity, accuracy, time order, walking-speed plausibility,
//!   chi-square on the 2-D innovation), every decision counted ([`GateCounts`]); a run of
//!   mutually consistent rejected fixes after an outage re-anchors the filter (never a lock-out).
//! - [`Profile`]: what a user and shoe module teach across trips (distance scale per cadence
//!   band, heading drift rate, turn gain, step-length model), each value with its sigma and the
//!   walks and metres behind it, updated recursively with forgetting; versioned JSON.
//! - [`CalibrationWalk`]: the guided calibration walk as a state machine (checks, progress,
//!   messages, result or refusal); [`known_distance_calibration`] for a measured track without GPS.
//! - [`LiveFusion`]: the same filter in a live trip, fed in arrival order ([`TimeMerge`] puts
//!   strides and fixes in the filter's order), with the fusion's phase (off, waiting, fusing,
//!   coasting on the learned errors) and the gate's counts.
//! - [`gps_csv`]: the GPS file format of `plasys simulate` and `replay --gps`.
//!
//! Models, gates and the measured accuracy: `docs/learning.md`.

pub mod calibration;
pub mod error;
pub mod fusion;
pub mod gate;
pub mod gps_csv;
pub mod live;
pub mod merge;
pub mod profile;

pub use calibration::{
    known_distance_calibration, CalibrationConfig, CalibrationMessage, CalibrationOutcome,
    CalibrationPhase, CalibrationProgress, CalibrationResult, CalibrationWalk, KnownDistanceResult,
    RefusalReason,
};
pub use error::LearnError;
pub use fusion::{
    fuse_trip, ErrorEstimate, Estimate, FusedPoint, Fusion, FusionConfig, FusionResult, Priors,
    StepSample,
};
pub use gate::{DopplerCounts, GateConfig, GateCounts, GateDecision, RejectReason};
pub use live::{
    fused_summary, FusionPhase, LiveFusion, LiveFusionConfig, LiveFusionEvent, LiveFusionStatus,
    LivePoint,
};
pub use merge::{Merged, TimeMerge};
pub use profile::{
    module_key, walk_own_sigmas, CadenceBand, LearnOutcome, LearnedValue, Profile, ProfileError,
    ProfileSource, StepModel, UserModel, PROFILE_VERSION, TURN_GAIN_WALK_SIGMA,
};
