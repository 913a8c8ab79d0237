//! Calibration walks and the user's profile, as the app sees them.
//!
//! - The **guided walk** ([`Plasys::start_calibration_walk`]): a live trip whose strides and
//!   GPS fixes go, as they come, into the learning layer's sans-IO state machine
//!   ([`plasys_core::learn::CalibrationWalk`]); its progress reaches a
//!   [`CalibrationListener`]; [`CalibrationWalkSession::finish`] stops the trip and either
//!   teaches the profile or says why the walk does not count.
//! - The **known-distance walk** ([`Plasys::calibrate_known_distance`]): a stored trip walked
//!   on a track of known length ([`plasys_core::learn::known_distance_calibration`]).
//! - The **profile** ([`Plasys::profile`], [`Plasys::reset_profile`]): the learning layer's
//!   [`plasys_core::learn::Profile`] of one shoe module (keyed by its device id; the paired
//!   module's unless another is named), stored in the model of the database's user (one user
//!   on a phone, [`PROFILE_USER`], the CLI's default user too: created on first use).
//!
//! The facade only moves data between the trip, the state machine and storage.

use crate::app::Plasys;
use crate::error::PlasysError;
use crate::listener::{LinkStatus, PositionUpdate, StepUpdate, TripListener};
use crate::live::LiveTrip;
use crate::records::ModuleSource;
use plasys_core::learn::{
    self, CalibrationConfig, CalibrationMessage, CalibrationWalk, Merged, Profile as CoreProfile,
    ProfileSource, TimeMerge, UserModel,
};
use plasys_core::nav::StrideRecord;
use plasys_core::GpsFix;
use plasys_storage::Database;
use std::sync::{Arc, Mutex};

/// The name of the phone's one user, whose model holds the profiles (the CLI's default user).
pub const PROFILE_USER: &str = plasys_storage::profile::DEFAULT_USER;

/// Where a guided calibration walk is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum CalibrationPhase {
    /// Waiting for good GPS before walking (stand in the open).
    CheckingGps,
    /// Walking, learning.
    Walking,
    /// Known well enough: the walker may stop.
    Converged,
}

/// Progress of a guided calibration walk.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct CalibrationProgress {
    /// The phase.
    pub phase: CalibrationPhase,
    /// Time since the first input, s.
    pub elapsed_s: f64,
    /// Metres walked with good GPS.
    pub gps_distance_m: f64,
    /// 1-sigma of the distance scale now (0.003 = 0.3 %).
    pub scale_sigma: f64,
    /// 1-sigma of the heading drift rate now, rad/s.
    pub drift_sigma_rad_s: f64,
    /// 1-sigma of the turn gain now (heading error per radian turned; 0.003 = 0.3 %).
    pub turn_gain_sigma: f64,
    /// Degrees turned to the left with good GPS so far.
    pub turned_left_deg: f64,
    /// Degrees turned to the right with good GPS so far.
    pub turned_right_deg: f64,
    /// GPS fixes used.
    pub gps_used: u32,
    /// GPS fixes rejected.
    pub gps_rejected: u32,
    /// What to tell the walker now, sentences.
    pub messages: Vec<String>,
}

fn sentence(m: &CalibrationMessage) -> String {
    match m {
        CalibrationMessage::GpsPoor { median_h_acc_m } => format!(
            "GPS is poor ({median_h_acc_m:.0} m): wait in the open, away from buildings and trees"
        ),
        CalibrationMessage::GpsRateLow { rate_hz } => {
            format!("too few GPS fixes ({rate_hz:.1} per second)")
        }
        CalibrationMessage::StartWalking => "GPS is good: start walking".to_owned(),
        CalibrationMessage::KeepWalking { remaining_m } => {
            format!("keep walking (at least {remaining_m:.0} m more)")
        }
        CalibrationMessage::Refining {
            scale_sigma,
            target,
        } => format!(
            "keep walking: distance scale known to {:.2} %, {:.2} % needed",
            100.0 * scale_sigma,
            100.0 * target
        ),
        CalibrationMessage::WalkStraight { needed_m } => {
            format!("walk straight for {needed_m:.0} m")
        }
        CalibrationMessage::TurnBothWays {
            left_deg,
            right_deg,
            needed_deg,
        } => format!(
            "turn both ways: walk a loop to the left and one to the right ({left_deg:.0}° left and {right_deg:.0}° right so far, {needed_deg:.0}° each needed)"
        ),
        CalibrationMessage::ManyRejected { fraction } => {
            format!("many GPS fixes are rejected ({:.0} %)", 100.0 * fraction)
        }
        CalibrationMessage::Converged => "done: you can stop".to_owned(),
    }
}

impl From<learn::CalibrationProgress> for CalibrationProgress {
    fn from(p: learn::CalibrationProgress) -> Self {
        Self {
            phase: match p.phase {
                learn::CalibrationPhase::CheckingGps => CalibrationPhase::CheckingGps,
                learn::CalibrationPhase::Walking => CalibrationPhase::Walking,
                learn::CalibrationPhase::Converged => CalibrationPhase::Converged,
            },
            elapsed_s: p.elapsed_s,
            gps_distance_m: p.gps_distance_m,
            scale_sigma: p.scale_sigma,
            drift_sigma_rad_s: p.drift_sigma_rad_s,
            turn_gain_sigma: p.turn_gain_sigma,
            turned_left_deg: p.turned_deg[0],
            turned_right_deg: p.turned_deg[1],
            gps_used: p.gps_used,
            gps_rejected: p.gps_rejected,
            messages: p.messages.iter().map(sentence).collect(),
        }
    }
}

/// The learned distance scale for one cadence band.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct BandScale {
    /// The cadence band ("slow", "normal", "fast", ...).
    pub band: String,
    /// Distance scale correction: true distance = (1 + scale) x measured.
    pub scale: f64,
    /// Its 1-sigma.
    pub sigma: f64,
}

/// A shoe module's calibration profile.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct Profile {
    /// The module it belongs to: its device id (16 hex digits), or "default" for the profile
    /// learned before profiles were kept per module.
    pub module: String,
    /// False until a walk taught it (the defaults are used).
    pub calibrated: bool,
    /// True when the module has no profile of its own yet and this is the user's earlier
    /// profile (from before profiles were kept per module), which it starts from.
    pub inherited: bool,
    /// Walks that taught it.
    pub walks: u32,
    /// Metres that taught it.
    pub metres: f64,
    /// GPS walks offered that did not teach.
    pub walks_refused: u32,
    /// Distance scale per cadence band.
    pub scales: Vec<BandScale>,
    /// Heading drift rate, rad/s.
    pub drift_rad_s: f64,
    /// Its 1-sigma, rad/s.
    pub drift_sigma_rad_s: f64,
    /// Turn gain: the heading correction per radian turned (0.004 = the module's INS turns
    /// 0.4 % short).
    pub turn_gain: f64,
    /// Its 1-sigma.
    pub turn_gain_sigma: f64,
}

impl Profile {
    fn of(module: &str, p: &CoreProfile, source: ProfileSource) -> Self {
        Self {
            module: module.to_owned(),
            calibrated: !p.is_empty(),
            inherited: source == ProfileSource::Default,
            walks: p.walks,
            metres: p.metres,
            walks_refused: p.walks_refused,
            scales: p
                .scale_by_band
                .iter()
                .map(|(band, v)| BandScale {
                    band: band.as_str().to_owned(),
                    scale: v.value,
                    sigma: v.sigma,
                })
                .collect(),
            drift_rad_s: p.drift_rad_s.value,
            drift_sigma_rad_s: p.drift_rad_s.sigma,
            turn_gain: p.turn_gain.value,
            turn_gain_sigma: p.turn_gain.sigma,
        }
    }
}

/// How a calibration walk ended.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum CalibrationOutcome {
    /// The walk taught the profile.
    Calibrated {
        /// The new profile.
        profile: Profile,
        /// The walk's trip.
        trip_id: i64,
    },
    /// The walk does not count; the profile is unchanged (except its refused-walks count).
    Refused {
        /// Why, a sentence for the user.
        reason: String,
        /// The walk's trip (kept).
        trip_id: i64,
    },
}

/// Receives a guided walk's progress (from a Rust thread; return quickly, do not throw).
#[uniffi::export(callback_interface)]
pub trait CalibrationListener: Send + Sync {
    /// Progress after a stride or a GPS fix.
    fn on_progress(&self, progress: CalibrationProgress);
}

/// Feeds the trip's strides and fixes into the state machine in time order: a fix waits until
/// the navigator has published the strides up to its time (the phone's fixes arrive ahead of
/// the module's samples, which come through the link's buffers).
struct WalkFeeder {
    state: Mutex<Option<Feed>>,
    app: Box<dyn CalibrationListener>,
}

struct Feed {
    walk: CalibrationWalk,
    /// Fixes and strides in the order the walk needs (the same step as the live fusion's).
    merge: TimeMerge,
}

impl Feed {
    /// Pushes what may go now (everything with `finishing`); the newest progress.
    fn run(&mut self, finishing: bool) -> Option<learn::CalibrationProgress> {
        let mut last = None;
        loop {
            let item = if finishing {
                self.merge.finish()
            } else {
                self.merge.pop()
            };
            match item {
                Some(Merged::Fix(f)) => last = Some(self.walk.push_fix(&f)),
                Some(Merged::Stride(s)) => last = Some(self.walk.push_stride(&s)),
                None => return last,
            }
        }
    }
}

impl WalkFeeder {
    fn with_feed(&self, f: impl FnOnce(&mut Feed) -> Option<learn::CalibrationProgress>) {
        let progress = {
            let mut g = self
                .state
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            match g.as_mut() {
                Some(feed) => f(feed),
                None => return,
            }
        };
        if let Some(p) = progress {
            self.app.on_progress(p.into());
        }
    }

    /// The walk with every queued fix pushed (at the end of the trip).
    fn take(&self) -> Option<CalibrationWalk> {
        let mut g = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        g.take().map(|mut feed| {
            feed.run(true);
            feed.walk
        })
    }
}

impl TripListener for WalkFeeder {
    fn on_position(&self, _update: PositionUpdate) {}
    fn on_step(&self, _step: StepUpdate) {}
    fn on_link_status(&self, _status: LinkStatus) {}
    fn on_gps_fix(&self, fix: GpsFix) {
        self.with_feed(|feed| {
            feed.merge.push_fix(fix);
            feed.run(false)
        });
    }
    fn on_stride(&self, stride: StrideRecord) {
        self.with_feed(|feed| {
            feed.merge.push_stride(stride);
            feed.run(false)
        });
    }
}

/// A guided calibration walk in progress (a live trip underneath).
#[derive(uniffi::Object)]
pub struct CalibrationWalkSession {
    trip: Arc<LiveTrip>,
    feeder: Arc<WalkFeeder>,
    owner: std::sync::Weak<Plasys>,
}

impl std::fmt::Debug for CalibrationWalkSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CalibrationWalkSession")
            .field("trip_id", &self.trip.trip_id())
            .finish_non_exhaustive()
    }
}

fn learn_error(e: &learn::LearnError) -> PlasysError {
    PlasysError::invalid(e.to_string())
}

/// The phone user's model: (user id, 0 when the user does not exist yet; the model). A
/// stored model that does not read is kept aside and reset by storage (logged).
fn load_model(db: &mut Database) -> Result<(i64, UserModel), PlasysError> {
    match db.user_id(PROFILE_USER)? {
        Some(id) => Ok((id, db.load_user_model(id, crate::unix_now_s())?.model)),
        None => Ok((0, UserModel::new())),
    }
}

fn store_model(db: &mut Database, user: i64, m: &UserModel) -> Result<i64, PlasysError> {
    let user = if user == 0 {
        db.ensure_user(PROFILE_USER, crate::unix_now_s())?
    } else {
        user
    };
    db.save_user_model(user, m)?;
    Ok(user)
}

/// The module a profile call is about: `module` when given (16 hex digits), else the paired
/// module (the most recently seen), else "default".
fn module_or_paired(db: &Database, module: Option<String>) -> Result<String, PlasysError> {
    if let Some(m) = module {
        let m = m.trim().to_ascii_lowercase();
        let ok = m == UserModel::DEFAULT_MODULE
            || (m.len() == 16 && m.chars().all(|c| c.is_ascii_hexdigit()));
        if !ok {
            return Err(PlasysError::invalid(format!(
                "a module is named by its device id, 16 hex digits (or \"default\"); got {m:?}"
            )));
        }
        return Ok(m);
    }
    Ok(db
        .devices()?
        .into_iter()
        .next()
        .map_or_else(|| UserModel::DEFAULT_MODULE.to_owned(), |d| d.device_id))
}

#[uniffi::export]
impl CalibrationWalkSession {
    /// The walk's trip id.
    pub fn trip_id(&self) -> i64 {
        self.trip.trip_id()
    }

    /// The walk's live trip (push GPS fixes into it; its listener is not used).
    pub fn trip(&self) -> Arc<LiveTrip> {
        Arc::clone(&self.trip)
    }

    /// Blocking: for a simulated module, waits until its walk was delivered (true) or
    /// `timeout_s` passed.
    pub fn wait_walk_finished(&self, timeout_s: f64) -> bool {
        self.trip.wait_walk_finished(timeout_s)
    }

    /// Blocking: stops the walk's trip, ends the walk and, when it counts, teaches the
    /// profile and stores it with the walk.
    ///
    /// # Errors
    /// [`PlasysError::Closed`] when already finished; the trip's stop errors; storage errors.
    pub fn finish(&self) -> Result<CalibrationOutcome, PlasysError> {
        let summary = self.trip.stop()?;
        let walk = self.feeder.take().ok_or_else(|| PlasysError::Closed {
            what: "calibration walk".to_owned(),
        })?;
        let plasys = self.owner.upgrade().ok_or_else(|| PlasysError::Closed {
            what: "PLASYS".to_owned(),
        })?;
        let trip_id = summary.trip_id;
        let outcome = walk.finish();
        let module = summary.device_id.clone();
        plasys.with_db(|db| {
            let (user, mut model) = load_model(db)?;
            // The walk teaches the module's profile (its own, or the user's earlier one it
            // starts from).
            let (mut profile, _) = model.profile_for(&module);
            let (result, out) = match &outcome {
                learn::CalibrationOutcome::Accepted(r) => {
                    let taught = profile.learn(&r.fusion);
                    match taught {
                        learn::LearnOutcome::Learned => (
                            serde_json::to_value(&outcome).ok(),
                            CalibrationOutcome::Calibrated {
                                profile: Profile::of(&module, &profile, ProfileSource::Module),
                                trip_id,
                            },
                        ),
                        learn::LearnOutcome::NotEnoughGps {
                            gps_distance_m,
                            needed_m,
                        } => (
                            serde_json::to_value(&outcome).ok(),
                            CalibrationOutcome::Refused {
                                reason: format!(
                                    "too short: {gps_distance_m:.0} m walked with good GPS, {needed_m:.0} m needed"
                                ),
                                trip_id,
                            },
                        ),
                    }
                }
                learn::CalibrationOutcome::Refused { reason, .. } => {
                    profile.walks_refused += 1;
                    (
                        serde_json::to_value(reason).ok(),
                        CalibrationOutcome::Refused {
                            reason: reason.describe(),
                            trip_id,
                        },
                    )
                }
            };
            model.set_profile(&module, profile);
            let user = store_model(db, user, &model)?;
            db.add_calibration_walk(
                user,
                Some(trip_id),
                crate::unix_now_s(),
                summary.nav.distance_m,
                Some(summary.nav.distance_m),
                result.as_ref(),
            )?;
            Ok(out)
        })
    }
}

#[uniffi::export]
impl Plasys {
    /// Blocking (connects, like [`Plasys::start_live_trip`]): starts a guided calibration
    /// walk: a live trip whose strides and the GPS fixes pushed into it (or the simulated
    /// module's own) teach the profile. Walk in the open until the progress says `Converged`,
    /// then [`CalibrationWalkSession::finish`].
    ///
    /// # Errors
    /// As [`Plasys::start_live_trip`] ([`PlasysError::AlreadyRecording`], link errors...).
    pub fn start_calibration_walk(
        self: Arc<Self>,
        source: ModuleSource,
        listener: Box<dyn CalibrationListener>,
    ) -> Result<Arc<CalibrationWalkSession>, PlasysError> {
        // The walk measures the module from the default priors (the learning layer's rule),
        // so the stored profile is not read here.
        self.ensure_open()?;
        let walk =
            CalibrationWalk::new(CalibrationConfig::default()).map_err(|e| learn_error(&e))?;
        let feeder = Arc::new(WalkFeeder {
            state: Mutex::new(Some(Feed {
                walk,
                merge: TimeMerge::default(),
            })),
            app: listener,
        });
        let trip = self.start_trip_with(source, feeder.clone(), || {})?;
        Ok(Arc::new(CalibrationWalkSession {
            trip,
            feeder,
            owner: Arc::downgrade(&self),
        }))
    }

    /// Known-distance calibration: the stored trip `trip_id` was walked on a track of
    /// `true_distance_m` (measured to `track_sigma_m`, 1 sigma); teaches the profile's
    /// distance scale and stores the walk.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; [`PlasysError::InvalidInput`] when the trip has no
    /// track yet or the numbers do not fit (with what was expected).
    pub fn calibrate_known_distance(
        &self,
        trip_id: i64,
        true_distance_m: f64,
        track_sigma_m: f64,
    ) -> Result<Profile, PlasysError> {
        self.with_db(|db| {
            let row = db.trip_row(trip_id)?;
            let (Some(measured), Some(steps), Some(duration)) =
                (row.distance_m, row.steps, row.duration_s)
            else {
                return Err(PlasysError::invalid(format!(
                    "trip {trip_id} is {} and has no measured distance: finish or reprocess it first",
                    row.state
                )));
            };
            let r = learn::known_distance_calibration(
                true_distance_m,
                track_sigma_m,
                measured,
                steps,
                duration,
            )
            .map_err(|e| learn_error(&e))?;
            // The trip's module (a trip without a known module teaches "default").
            let module = row
                .device_id
                .clone()
                .unwrap_or_else(|| UserModel::DEFAULT_MODULE.to_owned());
            let (user, mut model) = load_model(db)?;
            let (mut profile, _) = model.profile_for(&module);
            profile.learn_known_distance(&r);
            model.set_profile(&module, profile.clone());
            let user = store_model(db, user, &model)?;
            let result = serde_json::to_value(&r).ok();
            db.add_calibration_walk(
                user,
                Some(trip_id),
                crate::unix_now_s(),
                true_distance_m,
                Some(measured),
                result.as_ref(),
            )?;
            Ok(Profile::of(&module, &profile, ProfileSource::Module))
        })
    }

    /// A module's profile (not calibrated until a walk taught it): `module` (its device id,
    /// 16 hex digits), or the paired module's when `None` (with no paired module, the
    /// user's profile from before profiles were kept per module, "default"). A stored model
    /// that does not read is kept aside in the database and reset (never an error).
    ///
    /// # Errors
    /// Storage errors; [`PlasysError::InvalidInput`] for a module id that is not 16 hex digits.
    #[uniffi::method(default(module = None))]
    pub fn profile(&self, module: Option<String>) -> Result<Profile, PlasysError> {
        self.with_db(|db| {
            let module = module_or_paired(db, module)?;
            let (_, model) = load_model(db)?;
            let (p, source) = model.profile_for(&module);
            Ok(Profile::of(&module, &p, source))
        })
    }

    /// Forgets everything a module's profile learned (`module` as in [`Self::profile`]; the
    /// calibration walks stay in the history, and so do other modules' profiles).
    ///
    /// # Errors
    /// As [`Self::profile`].
    #[uniffi::method(default(module = None))]
    pub fn reset_profile(&self, module: Option<String>) -> Result<Profile, PlasysError> {
        self.with_db(|db| {
            let module = module_or_paired(db, module)?;
            let (user, mut model) = load_model(db)?;
            let fresh = CoreProfile::new();
            model.set_profile(&module, fresh.clone());
            store_model(db, user, &model)?;
            Ok(Profile::of(&module, &fresh, ProfileSource::Module))
        })
    }
}
