//! The live trip as the app sees it: [`LiveTrip`] (an `Arc` object around the blocking
//! [`Recorder`]) and the [`LiveTripListener`] callback interface.
//!
//! Threading: the listener is called from one Rust thread (`plasys-listener`), never from the
//! recording pipeline; a slow listener only delays (and coalesces) its own position updates,
//! never recording (see [`crate::listener`]). Every [`LiveTrip`] method may be called from any
//! thread; [`LiveTrip::stop`] and [`LiveTrip::wait_walk_finished`] block (call them off the
//! UI thread: the Kotlin layer's `suspend` wrappers run them on `Dispatchers.IO`).

use crate::error::PlasysError;
use crate::listener::{LinkStatus, PositionUpdate, StepUpdate, TripListener};
use crate::recorder::Recorder;
use crate::records::{
    GpsFixRecord, GpsQuality, LinkPhase, LinkStatusRecord, LivePosition, LiveStep, TripSummary,
};
use plasys_core::GpsFix;
use std::sync::{Arc, Mutex, Weak};

/// The state of GPS use in a live trip.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct GpsStatus {
    /// How good the phone's fixes are.
    pub quality: GpsQuality,
    /// Fixes received so far.
    pub fixes: u32,
    /// Horizontal accuracy of the newest fix (1 sigma), m.
    pub last_h_acc_m: Option<f64>,
    /// What the fusion of GPS and foot navigation is doing.
    pub fusion: FusionState,
    /// Fixes the fusion's gate accepted so far.
    pub accepted: u32,
    /// Fixes it rejected so far (poor accuracy, impossible speed, inconsistent with the
    /// track, out of order, invalid).
    pub rejected: u32,
    /// True when the module's learned profile corrects the trip (scale, heading drift).
    pub profile_applied: bool,
    /// How many times positions already delivered were revised (the fusion laid the track on
    /// GPS, or put it back on GPS after an outage): when it changes, redraw the trip so far
    /// from [`LiveTrip::fused_track`].
    pub track_revision: u64,
}

/// What the GPS / foot-navigation fusion is doing during a live trip.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum FusionState {
    /// No GPS fix yet: positions are foot navigation only (corrected by the module's profile
    /// when `GpsStatus.profile_applied`).
    Off,
    /// Fixes arrive; waiting for enough good ones over enough walking to place the trip.
    Waiting,
    /// GPS and foot navigation are fused.
    Fusing {
        /// How far the newest accepted fix moved the position, m.
        last_correction_m: f64,
    },
    /// GPS lost (no accepted fix for a while): coasting on the errors learned from this
    /// trip's GPS and the profile.
    Coasting {
        /// Trip time of the last accepted fix, s.
        since_t_s: f64,
    },
}

impl From<plasys_core::learn::FusionPhase> for FusionState {
    fn from(p: plasys_core::learn::FusionPhase) -> Self {
        use plasys_core::learn::FusionPhase as P;
        match p {
            P::Off => FusionState::Off,
            P::Waiting => FusionState::Waiting,
            P::Fusing { last_correction_m } => FusionState::Fusing { last_correction_m },
            P::Coasting { since_t_s } => FusionState::Coasting { since_t_s },
        }
    }
}

/// Receives a live trip's updates (implemented by the app).
///
/// Called from one Rust thread, in order: link statuses, steps and GPS are all delivered;
/// positions are coalesced when the listener is slower than they come (the newest wins). An
/// implementation must return quickly and must not throw (post to the UI and return).
#[uniffi::export(callback_interface)]
pub trait LiveTripListener: Send + Sync {
    /// A new position with its 1-sigma uncertainty and the running distance.
    fn on_position(&self, position: LivePosition);
    /// A body step.
    fn on_step(&self, step: LiveStep);
    /// The link changed phase or lost samples.
    fn on_link_status(&self, status: LinkStatusRecord);
    /// A GPS fix the app pushed, as stored.
    fn on_gps_fix(&self, fix: GpsFixRecord);
    /// GPS quality or the fusion state changed.
    fn on_gps_status(&self, status: GpsStatus);
}

/// The h_acc above which a fix is too poor to place or correct a trip, m (the storage layer's
/// "good fix" limit, so the live quality matches what export will use).
const GOOD_FIX_H_ACC_M: f64 = plasys_storage::export::GOOD_FIX_H_ACC_M;

/// Adapts the app's listener to the session's [`TripListener`].
pub(crate) struct ListenerBridge {
    app: Box<dyn LiveTripListener>,
    gps: Mutex<GpsSeen>,
}

#[derive(Default)]
struct GpsSeen {
    fixes: u32,
    quality: Option<GpsQuality>,
    last_h_acc_m: Option<f64>,
    fusion: plasys_core::learn::LiveFusionStatus,
}

impl GpsSeen {
    fn status(&self) -> GpsStatus {
        GpsStatus {
            quality: self.quality.unwrap_or(GpsQuality::NoFix),
            fixes: self.fixes,
            last_h_acc_m: self.last_h_acc_m,
            fusion: self.fusion.phase.into(),
            accepted: self.fusion.counts.accepted,
            rejected: self.fusion.counts.rejected(),
            profile_applied: self.fusion.profile_applied,
            track_revision: self.fusion.track_revision,
        }
    }
}

impl ListenerBridge {
    pub(crate) fn new(app: Box<dyn LiveTripListener>) -> Self {
        Self {
            app,
            gps: Mutex::new(GpsSeen::default()),
        }
    }

    fn seen(&self) -> std::sync::MutexGuard<'_, GpsSeen> {
        self.gps
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    pub(crate) fn connecting(&self) {
        self.app.on_link_status(LinkStatusRecord {
            phase: LinkPhase::Connecting,
            lost_samples: 0,
            corrupt_frames: 0,
            gap_s: 0.0,
        });
    }
}

impl TripListener for ListenerBridge {
    fn on_position(&self, update: PositionUpdate) {
        self.app.on_position(update.into());
    }
    fn on_step(&self, step: StepUpdate) {
        self.app.on_step(LiveStep {
            t_s: step.t_s,
            steps: step.steps,
        });
    }
    fn on_link_status(&self, status: LinkStatus) {
        self.app.on_link_status(status.into());
    }
    fn on_gps_fix(&self, fix: GpsFix) {
        self.app.on_gps_fix(fix.into());
        let quality = if fix.h_acc_m >= 0.0 && fix.h_acc_m <= GOOD_FIX_H_ACC_M {
            GpsQuality::Good
        } else {
            GpsQuality::Poor
        };
        let status = {
            let mut g = self.seen();
            g.fixes += 1;
            g.last_h_acc_m = Some(fix.h_acc_m);
            let changed = g.quality != Some(quality);
            g.quality = Some(quality);
            changed.then(|| g.status())
        };
        if let Some(s) = status {
            self.app.on_gps_status(s);
        }
    }
    fn on_fusion_status(&self, status: plasys_core::learn::LiveFusionStatus) {
        let s = {
            let mut g = self.seen();
            g.fusion = status;
            g.status()
        };
        self.app.on_gps_status(s);
    }
}

/// What [`crate::Plasys`] keeps about its live trip: at most one at a time.
#[derive(Default)]
pub(crate) enum LiveSlot {
    /// No live trip.
    #[default]
    Idle,
    /// A start is connecting.
    Starting,
    /// Recording.
    Live(Arc<LiveTrip>),
}

pub(crate) type SharedSlot = Arc<Mutex<LiveSlot>>;

pub(crate) fn lock_slot(slot: &Mutex<LiveSlot>) -> std::sync::MutexGuard<'_, LiveSlot> {
    slot.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A live trip being recorded. Obtained from `Plasys.startLiveTrip`; ends with
/// [`LiveTrip::stop`]. Dropping it without stopping leaves the trip `interrupted` (its data is
/// kept) when the app's `Plasys` is closed.
#[derive(uniffi::Object)]
pub struct LiveTrip {
    recorder: Recorder,
    simulated: bool,
    slot: Weak<Mutex<LiveSlot>>,
}

impl std::fmt::Debug for LiveTrip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveTrip")
            .field("trip_id", &self.recorder.trip_id())
            .finish_non_exhaustive()
    }
}

impl LiveTrip {
    pub(crate) fn new(recorder: Recorder, simulated: bool, slot: &SharedSlot) -> Self {
        Self {
            recorder,
            simulated,
            slot: Arc::downgrade(slot),
        }
    }

    fn release_slot(&self) {
        if let Some(slot) = self.slot.upgrade() {
            let mut g = lock_slot(&slot);
            if matches!(&*g, LiveSlot::Live(t) if t.trip_id() == self.trip_id()) {
                *g = LiveSlot::Idle;
            }
        }
    }

    /// The recorder (for the CLI, which waits on it itself).
    pub fn recorder(&self) -> &Recorder {
        &self.recorder
    }
}

#[uniffi::export]
impl LiveTrip {
    /// The stored trip's id.
    pub fn trip_id(&self) -> i64 {
        self.recorder.trip_id()
    }

    /// The module's id (`sim:...` for the simulated module).
    pub fn module_id(&self) -> String {
        self.recorder.module().id.clone()
    }

    /// True for a trip on the simulated module.
    pub fn is_simulated(&self) -> bool {
        self.simulated
    }

    /// True until [`Self::stop`] was called.
    pub fn is_recording(&self) -> bool {
        self.recorder.is_recording()
    }

    /// Trip seconds since the trip started: the time base of [`GpsFixRecord::t_s`].
    pub fn elapsed_s(&self) -> f64 {
        self.recorder.elapsed_s()
    }

    /// The fused track so far, one position per fused stride, as revised: the positions
    /// delivered before the fusion laid the trip on GPS (or before it put it back after an
    /// outage) are here where they are now known to be. Empty while the GPS fusion is not
    /// active. Call it when [`GpsStatus::track_revision`] changes.
    pub fn fused_track(&self) -> Vec<LivePosition> {
        self.recorder
            .fused_track()
            .into_iter()
            .map(Into::into)
            .collect()
    }

    /// Stores a GPS fix from the phone (time on the trip's time base). Never blocks.
    ///
    /// # Errors
    /// [`PlasysError::InvalidInput`] for a non-finite number or an impossible coordinate;
    /// [`PlasysError::Closed`] after [`Self::stop`].
    pub fn push_gps(&self, fix: GpsFixRecord) -> Result<(), PlasysError> {
        let values = [fix.t_s, fix.lat_deg, fix.lon_deg, fix.alt_m, fix.h_acc_m];
        if !values.iter().all(|v| v.is_finite())
            || fix.lat_deg.abs() > 90.0
            || fix.lon_deg.abs() > 180.0
            || fix.h_acc_m < 0.0
        {
            return Err(PlasysError::invalid(format!(
                "GPS fix needs finite values, |lat| <= 90, |lon| <= 180, h_acc >= 0; got t {} s, h_acc {} m{}",
                fix.t_s,
                fix.h_acc_m,
                if fix.lat_deg.abs() > 90.0 || fix.lon_deg.abs() > 180.0 {
                    ", coordinates out of range"
                } else {
                    ""
                }
            )));
        }
        let optional = [
            ("speed_mps", fix.speed_mps),
            ("speed_acc_mps", fix.speed_acc_mps),
            ("bearing_deg", fix.bearing_deg),
            ("bearing_acc_deg", fix.bearing_acc_deg),
        ];
        if let Some((name, v)) = optional
            .iter()
            .find_map(|(n, v)| v.filter(|x| !x.is_finite() || *x < 0.0).map(|x| (n, x)))
        {
            return Err(PlasysError::invalid(format!(
                "GPS fix at t {} s: {name} must be finite and >= 0 (or absent), got {v}",
                fix.t_s
            )));
        }
        if self.recorder.push_gps(fix.into()) {
            Ok(())
        } else {
            Err(PlasysError::Closed {
                what: "live trip".to_owned(),
            })
        }
    }

    /// Stores a GPS fix measured now (its time is [`Self::elapsed_s`]).
    ///
    /// # Errors
    /// See [`Self::push_gps`].
    pub fn push_gps_now(
        &self,
        lat_deg: f64,
        lon_deg: f64,
        alt_m: f64,
        h_acc_m: f64,
    ) -> Result<(), PlasysError> {
        self.push_gps(GpsFixRecord {
            t_s: self.elapsed_s(),
            lat_deg,
            lon_deg,
            alt_m,
            h_acc_m,
            speed_mps: None,
            speed_acc_mps: None,
            bearing_deg: None,
            bearing_acc_deg: None,
        })
    }

    /// Blocking: for a simulated trip, waits until the simulated walk has been delivered and
    /// processed, at most `timeout_s`; true when it was. False at once for a real module.
    pub fn wait_walk_finished(&self, timeout_s: f64) -> bool {
        self.recorder.wait_walk_finished(timeout_s)
    }

    /// Set when the recording stopped itself because the database refused writes until the
    /// data held in memory reached its bound (disk full): the reason, for people. Then call
    /// [`Self::stop`] (it returns the storage error; the trip is kept as interrupted).
    pub fn storage_failure(&self) -> Option<String> {
        self.recorder.storage_failure()
    }

    /// Gives up the trip's finish and returns at once (the app must quit now): a
    /// [`Self::stop`] blocked in another thread returns [`PlasysError::Aborted`]. What was
    /// stored is kept; the trip shows as `interrupted`. False when there was nothing to abort.
    pub fn abort(&self) -> bool {
        let r = self.recorder.abort();
        self.release_slot();
        r
    }

    /// Blocking: stops recording, navigates what is buffered, stores the summary and track
    /// (one transaction) and waits until the listener had its last update. The stored
    /// distance equals the last distance the listener saw.
    ///
    /// # Errors
    /// [`PlasysError::Closed`] when already stopped; storage errors (the trip is then
    /// `interrupted`, its data kept).
    pub fn stop(&self) -> Result<TripSummary, PlasysError> {
        let r = self.recorder.stop();
        self.release_slot();
        r.map(|r| TripSummary::from(&r))
    }
}
