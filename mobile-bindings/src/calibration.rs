//! Calibration walks and the user's profile, as the app sees them.
//!
//! The records and the progress listener are the API's shape; the walk itself is the learning
//! layer's sans-IO state machine (`plasys_core::learn`), driven by a live trip's samples and
//! GPS fixes, and the profile is stored by the storage layer.

/// Where a guided calibration walk is.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum CalibrationPhase {
    /// Stand still: the set-up calibration measures the sensors.
    StandStill,
    /// Waiting for good GPS (guided walk) before walking.
    WaitingForGps,
    /// Walk (straight, at a normal pace).
    Walking,
    /// Enough collected: stop walking.
    Done,
}

/// Progress of a calibration walk, for the guided UI.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct CalibrationProgress {
    /// The phase.
    pub phase: CalibrationPhase,
    /// Distance walked so far (foot navigation), m.
    pub distance_m: f64,
    /// Strides so far.
    pub strides: u32,
    /// 0..1 of what the walk needs.
    pub fraction: f64,
    /// What the user should do now, for people.
    pub instruction: String,
}

/// Why a calibration walk was refused.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum CalibrationRefusal {
    /// Too short to calibrate from.
    TooShort {
        /// Walked, m.
        walked_m: f64,
        /// Needed, m.
        needed_m: f64,
    },
    /// GPS was too poor during the walk.
    GpsTooPoor {
        /// Median horizontal accuracy, m.
        median_h_acc_m: f64,
    },
    /// The walk was not steady enough (turns, stops).
    NotSteady {
        /// What was wrong, for people.
        reason: String,
    },
}

/// The outcome of a calibration walk.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum CalibrationOutcome {
    /// The profile was updated.
    Calibrated {
        /// The new profile.
        profile: Profile,
        /// The walk's trip.
        trip_id: i64,
    },
    /// The walk was refused; the profile is unchanged.
    Refused {
        /// Why.
        refusal: CalibrationRefusal,
        /// The walk's trip (kept).
        trip_id: i64,
    },
}

/// The user's calibration profile.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct Profile {
    /// Calibrated: false until a walk succeeded (the defaults are used).
    pub calibrated: bool,
    /// Distance scale applied to foot navigation (1 = none).
    pub distance_scale: f64,
    /// Calibration walks behind it.
    pub walks: u32,
    /// Last calibration, Unix time, s.
    pub calibrated_at_unix_s: Option<f64>,
    /// The body height used by step-length methods, m.
    pub height_m: Option<f64>,
}
