//! What navigation hands out: events while walking, a summary at the end.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A navigation method, selectable with `--method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Error-state Kalman filter with ZUPT/ZARU (the default).
    Ekf,
    /// The EKF followed by a Rauch-Tung-Striebel smoother over the finished trip.
    EkfSmoothed,
    /// Thesis method 1: integration with zero-velocity updates.
    InsZupt,
    /// Thesis method 2: + zero angular rate updates.
    InsZuptZaru,
    /// Thesis method 3: + zero angle updates of the drifting angles.
    InsZuptZaupt,
    /// Thesis method 4: method 3 with initial angles from the accelerometer.
    InsZuptZauptInit,
    /// Thesis method 5: ZUPT + angle reset to the initial tilt.
    InsZuptAupt,
    /// Thesis method 6: Kalman filter (white-noise jerk) with ZUPT + AUPT.
    KalmanZuptAupt,
    /// Step counting with Zhao's step-length table (thesis Table 2).
    StepsZhao,
    /// Step counting with the thesis's step-length table (Table 14).
    StepsThesis,
    /// Step counting with a calibrated per-user step-length model.
    StepsCalibrated,
}

impl Method {
    /// Every method, in the order of the thesis's ladder, then the steps methods.
    pub const ALL: [Method; 11] = [
        Method::InsZupt,
        Method::InsZuptZaru,
        Method::InsZuptZaupt,
        Method::InsZuptZauptInit,
        Method::InsZuptAupt,
        Method::KalmanZuptAupt,
        Method::StepsZhao,
        Method::StepsThesis,
        Method::StepsCalibrated,
        Method::Ekf,
        Method::EkfSmoothed,
    ];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ekf => "ekf",
            Method::EkfSmoothed => "ekf-smoothed",
            Method::InsZupt => "ins-zupt",
            Method::InsZuptZaru => "ins-zupt-zaru",
            Method::InsZuptZaupt => "ins-zupt-zaupt",
            Method::InsZuptZauptInit => "ins-zupt-zaupt-init",
            Method::InsZuptAupt => "ins-zupt-aupt",
            Method::KalmanZuptAupt => "kalman-zupt-aupt",
            Method::StepsZhao => "steps-zhao",
            Method::StepsThesis => "steps-thesis",
            Method::StepsCalibrated => "steps-calibrated",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name given is not a known method.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown navigation method {got:?}; expected one of: {expected}")]
pub struct UnknownMethod {
    /// What was given.
    pub got: String,
    /// The accepted names, comma separated.
    pub expected: String,
}

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod {
                got: s.to_owned(),
                expected: Method::ALL.map(Method::name).join(", "),
            })
    }
}

/// The foot's state at the end of one stance phase (one stride of the instrumented foot).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrideRecord {
    /// Time of the stance phase (its middle or the moment the position was fixed), s.
    pub t_s: f64,
    /// Position [east, north, up] from the start, m; initial heading along +east.
    pub position_m: [f64; 3],
    /// Heading of the foot, rad, counter-clockwise from +east.
    pub heading_rad: f64,
    /// 1-sigma uncertainty of the position [east, north, up], m.
    pub sigma_m: [f64; 3],
}

/// One stride of the instrumented foot, as every method publishes it (one event per stride,
/// whatever the method: the EKF, the thesis's INS methods and the step counters alike).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrideEvent {
    /// When the stride was counted (the end of its stance phase for the EKF, the stance
    /// onset for the thesis methods, the detected stride for the step counters), s.
    pub t_s: f64,
    /// Strides of the instrumented foot so far, this one included.
    pub strides: u32,
    /// Body steps so far (two per stride of the instrumented foot).
    pub steps: u32,
    /// The trip's running distance so far, m: the same number that [`NavSummary::distance_m`]
    /// reports when the trip ends here (the step counters count complete 2 s windows).
    pub distance_m: f64,
    /// Where the stride ended, for methods that track a position (`None` for `steps-*`).
    pub record: Option<StrideRecord>,
}

/// Something navigation noticed while samples went in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum NavEvent {
    /// The still period at the start was measured.
    Calibrated(crate::nav::calib::SetupCalibration),
    /// The foot came to rest (zero velocity begins), s.
    StanceStart {
        /// Time, s.
        t_s: f64,
    },
    /// The foot left the ground, s.
    StanceEnd {
        /// Time, s.
        t_s: f64,
    },
    /// A stride of the instrumented foot was counted (exactly one event per stride for every
    /// method), with the running step count and distance.
    Stride(StrideEvent),
    /// A position update with its uncertainty (not every sample; implementations choose).
    Position {
        /// Time, s.
        t_s: f64,
        /// Position [east, north, up] from the start, m.
        position_m: [f64; 3],
        /// 1-sigma uncertainty [east, north, up], m.
        sigma_m: [f64; 3],
        /// The trip's running distance at this time, m (as in [`StrideEvent::distance_m`]).
        distance_m: f64,
    },
}

/// The result of navigating a whole trip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavSummary {
    /// The method that produced it.
    pub method: Method,
    /// Walked distance: sum of horizontal stride displacements (or step lengths), m.
    pub distance_m: f64,
    /// Strides of the instrumented foot (stance phases after the first).
    pub strides: u32,
    /// Body steps (2 per stride unless the method counts steps itself).
    pub steps: u32,
    /// Duration of the trip, s.
    pub duration_s: f64,
    /// Final position [east, north, up] from the start, m.
    pub final_position_m: [f64; 3],
    /// Total time with no samples (link gaps, disconnects) that was not integrated across, s.
    #[serde(default)]
    pub gap_s: f64,
    /// Samples skipped because a number was NaN/infinite or the time did not advance.
    #[serde(default)]
    pub skipped_samples: u32,
    /// One record per stance phase.
    pub track: Vec<StrideRecord>,
}
