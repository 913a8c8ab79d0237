//! The plain records and enums that cross the FFI, with `From` conversions from the core and
//! storage types they mirror.
//!
//! Why mirrors (matrix-rust-sdk's way) and not `cfg_attr(feature = "uniffi", derive(..))` on
//! the core types (ferrostar's way): the core types carry fixed arrays (`[f64; 3]`), `usize`
//! and paths that UniFFI cannot lift, and `core` is kept free of FFI code by the project's
//! layering rule. A mirror names each axis with its unit (`east_m`, `sigma_north_m`), which is
//! what an app reads anyway; the conversions are one `From` each, here.

use plasys_core::link::FoundModule;
use plasys_core::nav::{Method, NavSummary, StrideRecord};
use plasys_core::GpsFix;
use plasys_storage::{DecoderEvent, TrackInfo, TripRow};

/// A navigation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum NavMethod {
    /// Error-state Kalman filter with ZUPT/ZARU (the default, used live).
    Ekf,
    /// The EKF followed by a smoother over the finished trip (offline only).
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
    /// Step counting with Zhao's step-length table.
    StepsZhao,
    /// Step counting with the thesis's step-length table.
    StepsThesis,
    /// Step counting with the user's calibrated step-length model.
    StepsCalibrated,
}

impl From<NavMethod> for Method {
    fn from(m: NavMethod) -> Self {
        match m {
            NavMethod::Ekf => Method::Ekf,
            NavMethod::EkfSmoothed => Method::EkfSmoothed,
            NavMethod::InsZupt => Method::InsZupt,
            NavMethod::InsZuptZaru => Method::InsZuptZaru,
            NavMethod::InsZuptZaupt => Method::InsZuptZaupt,
            NavMethod::InsZuptZauptInit => Method::InsZuptZauptInit,
            NavMethod::InsZuptAupt => Method::InsZuptAupt,
            NavMethod::KalmanZuptAupt => Method::KalmanZuptAupt,
            NavMethod::StepsZhao => Method::StepsZhao,
            NavMethod::StepsThesis => Method::StepsThesis,
            NavMethod::StepsCalibrated => Method::StepsCalibrated,
        }
    }
}

impl From<Method> for NavMethod {
    fn from(m: Method) -> Self {
        match m {
            Method::Ekf => NavMethod::Ekf,
            Method::EkfSmoothed => NavMethod::EkfSmoothed,
            Method::InsZupt => NavMethod::InsZupt,
            Method::InsZuptZaru => NavMethod::InsZuptZaru,
            Method::InsZuptZaupt => NavMethod::InsZuptZaupt,
            Method::InsZuptZauptInit => NavMethod::InsZuptZauptInit,
            Method::InsZuptAupt => NavMethod::InsZuptAupt,
            Method::KalmanZuptAupt => NavMethod::KalmanZuptAupt,
            Method::StepsZhao => NavMethod::StepsZhao,
            Method::StepsThesis => NavMethod::StepsThesis,
            Method::StepsCalibrated => NavMethod::StepsCalibrated,
        }
    }
}

/// The method name stored with a trip, as a [`NavMethod`] (none for a name this build does
/// not know).
pub(crate) fn method_of_name(name: &str) -> Option<NavMethod> {
    name.parse::<Method>().ok().map(NavMethod::from)
}

/// A GPS fix from the phone.
#[derive(Clone, Copy, Debug, PartialEq, uniffi::Record)]
pub struct GpsFixRecord {
    /// Time of the fix on the trip's time base (s since the trip started; see
    /// `LiveTrip.elapsedS`).
    pub t_s: f64,
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees (WGS84).
    pub lon_deg: f64,
    /// Altitude above the ellipsoid, m.
    pub alt_m: f64,
    /// Horizontal accuracy (1 sigma), m.
    pub h_acc_m: f64,
    /// The receiver's Doppler speed over ground, m/s (Android: `getSpeed()` when
    /// `hasSpeed()`); `None` when it reports none. The fusion uses the course below as a heading
    /// measurement when the walker goes straight and fast enough (`docs/learning.md`).
    #[uniffi(default = None)]
    pub speed_mps: Option<f64>,
    /// Speed accuracy (68 %), m/s (`getSpeedAccuracyMetersPerSecond()`).
    #[uniffi(default = None)]
    pub speed_acc_mps: Option<f64>,
    /// Course over ground, degrees clockwise from north (`getBearing()` when `hasBearing()`);
    /// only used with a speed.
    #[uniffi(default = None)]
    pub bearing_deg: Option<f64>,
    /// Course accuracy (68 %), degrees (`getBearingAccuracyDegrees()`).
    #[uniffi(default = None)]
    pub bearing_acc_deg: Option<f64>,
}

impl From<GpsFix> for GpsFixRecord {
    fn from(f: GpsFix) -> Self {
        let v = f.velocity;
        Self {
            t_s: f.t_s,
            lat_deg: f.lat_deg,
            lon_deg: f.lon_deg,
            alt_m: f.alt_m,
            h_acc_m: f.h_acc_m,
            speed_mps: v.map(|v| v.speed_mps),
            speed_acc_mps: v.and_then(|v| v.speed_acc_mps),
            bearing_deg: v.and_then(|v| v.bearing_deg),
            bearing_acc_deg: v.and_then(|v| v.bearing_acc_deg),
        }
    }
}

impl From<GpsFixRecord> for GpsFix {
    fn from(f: GpsFixRecord) -> Self {
        Self {
            t_s: f.t_s,
            lat_deg: f.lat_deg,
            lon_deg: f.lon_deg,
            alt_m: f.alt_m,
            h_acc_m: f.h_acc_m,
            velocity: f.speed_mps.map(|speed_mps| plasys_core::GpsVelocity {
                speed_mps,
                speed_acc_mps: f.speed_acc_mps,
                bearing_deg: f.bearing_deg,
                bearing_acc_deg: f.bearing_acc_deg,
            }),
        }
    }
}

/// The walker's position during a live trip.
#[derive(Clone, Copy, Debug, PartialEq, uniffi::Record)]
pub struct LivePosition {
    /// Trip time (sample time from the first sample), s.
    pub t_s: f64,
    /// East of the start, m (the first stride's direction when the trip is not placed: until
    /// the live GPS fusion anchors it, east/north are the foot navigation's own frame; from
    /// then on, true east and north).
    pub east_m: f64,
    /// North of the start, m.
    pub north_m: f64,
    /// Up from the start, m.
    pub up_m: f64,
    /// 1-sigma uncertainty east, m.
    pub sigma_east_m: f64,
    /// 1-sigma uncertainty north, m.
    pub sigma_north_m: f64,
    /// 1-sigma uncertainty up, m.
    pub sigma_up_m: f64,
    /// Distance walked so far, m: the navigator's running distance, or the fused (corrected)
    /// one once the live GPS fusion is active (a fix arrived or a profile is applied); the
    /// stored distance of the trip equals the last one published.
    pub distance_m: f64,
    /// Latitude, degrees (WGS84), once the live GPS fusion has placed the trip on Earth.
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (WGS84), once placed.
    pub lon_deg: Option<f64>,
}

impl From<crate::PositionUpdate> for LivePosition {
    fn from(u: crate::PositionUpdate) -> Self {
        let [east_m, north_m, up_m] = u.position_m;
        let [sigma_east_m, sigma_north_m, sigma_up_m] = u.sigma_m;
        Self {
            t_s: u.t_s,
            east_m,
            north_m,
            up_m,
            sigma_east_m,
            sigma_north_m,
            sigma_up_m,
            distance_m: u.distance_m,
            lat_deg: u.geo.map(|g| g.lat_deg),
            lon_deg: u.geo.map(|g| g.lon_deg),
        }
    }
}

/// A body step during a live trip.
#[derive(Clone, Copy, Debug, PartialEq, uniffi::Record)]
pub struct LiveStep {
    /// Trip time, s.
    pub t_s: f64,
    /// Body steps so far.
    pub steps: u32,
}

/// The phase of the link to the module.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum LinkPhase {
    /// Looking for the module and connecting (before the trip starts).
    Connecting,
    /// Connected; notifications are streaming in.
    Streaming {
        /// The module's id.
        module_id: String,
        /// Its advertised name, if any.
        name: Option<String>,
    },
    /// The link dropped; the trip goes on and reconnection is under way.
    Reconnecting {
        /// Attempt since the drop (0: just dropped).
        attempt: u32,
        /// Why it is down, for people.
        reason: String,
    },
    /// The link was given up (the trip is recorded up to here; stop it to finalise).
    Lost {
        /// Why, for people.
        reason: String,
    },
}

/// The link's phase with its data-quality counters.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct LinkStatusRecord {
    /// The phase.
    pub phase: LinkPhase,
    /// Samples known lost so far (sequence gaps).
    pub lost_samples: u64,
    /// Frames rejected as corrupt so far (CRC, header).
    pub corrupt_frames: u64,
    /// Time without samples so far, s.
    pub gap_s: f64,
}

impl From<crate::LinkStatus> for LinkStatusRecord {
    fn from(s: crate::LinkStatus) -> Self {
        use crate::LinkState as L;
        let phase = match s.state {
            L::Connected { module_id, name } => LinkPhase::Streaming { module_id, name },
            L::Reconnecting { attempt, reason } => LinkPhase::Reconnecting { attempt, reason },
            L::Lost { reason } => LinkPhase::Lost { reason },
        };
        Self {
            phase,
            lost_samples: s.lost_samples,
            corrupt_frames: s.corrupt_frames,
            gap_s: s.gap_s,
        }
    }
}

/// How good the phone's GPS is for placing and correcting the trip, judged from the fixes
/// pushed so far.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum GpsQuality {
    /// No fix yet.
    NoFix,
    /// Fixes arrive but are too inaccurate to use (horizontal accuracy worse than the limit).
    Poor,
    /// Usable fixes.
    Good,
}

/// One stride of a stored or replayed track.
#[derive(Clone, Copy, Debug, PartialEq, uniffi::Record)]
pub struct TrackPoint {
    /// Trip time, s.
    pub t_s: f64,
    /// East of the start, m.
    pub east_m: f64,
    /// North of the start, m.
    pub north_m: f64,
    /// Up from the start, m.
    pub up_m: f64,
    /// Heading of the foot, rad, counter-clockwise from +east.
    pub heading_rad: f64,
    /// 1-sigma uncertainty east, m.
    pub sigma_east_m: f64,
    /// 1-sigma uncertainty north, m.
    pub sigma_north_m: f64,
    /// 1-sigma uncertainty up, m.
    pub sigma_up_m: f64,
    /// Latitude, degrees, when the trip is placed on the map (GPS or a given origin).
    pub lat_deg: Option<f64>,
    /// Longitude, degrees, when placed.
    pub lon_deg: Option<f64>,
}

impl From<&StrideRecord> for TrackPoint {
    fn from(r: &StrideRecord) -> Self {
        let [east_m, north_m, up_m] = r.position_m;
        let [sigma_east_m, sigma_north_m, sigma_up_m] = r.sigma_m;
        Self {
            t_s: r.t_s,
            east_m,
            north_m,
            up_m,
            heading_rad: r.heading_rad,
            sigma_east_m,
            sigma_north_m,
            sigma_up_m,
            lat_deg: None,
            lon_deg: None,
        }
    }
}

/// What a navigation run gave (a live trip's stop, a reprocessing, a replay).
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct NavResult {
    /// The method.
    pub method: NavMethod,
    /// Walked distance, m.
    pub distance_m: f64,
    /// Strides of the instrumented foot.
    pub strides: u32,
    /// Body steps.
    pub steps: u32,
    /// Duration, s.
    pub duration_s: f64,
    /// Final position east of the start, m.
    pub final_east_m: f64,
    /// Final position north of the start, m.
    pub final_north_m: f64,
    /// Final position up, m.
    pub final_up_m: f64,
    /// Time with no samples that was not integrated across, s.
    pub gap_s: f64,
    /// Samples skipped (non-finite, time not advancing).
    pub skipped_samples: u32,
}

impl From<&NavSummary> for NavResult {
    fn from(s: &NavSummary) -> Self {
        let [final_east_m, final_north_m, final_up_m] = s.final_position_m;
        Self {
            method: s.method.into(),
            distance_m: s.distance_m,
            strides: s.strides,
            steps: s.steps,
            duration_s: s.duration_s,
            final_east_m,
            final_north_m,
            final_up_m,
            gap_s: s.gap_s,
            skipped_samples: s.skipped_samples,
        }
    }
}

/// Link quality over a finished live trip.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct LinkReportRecord {
    /// Notifications received.
    pub notifications: u64,
    /// Samples decoded.
    pub samples: u64,
    /// Samples known lost (sequence gaps).
    pub lost_samples: u64,
    /// Frames rejected as corrupt.
    pub corrupt_frames: u64,
    /// Times the link dropped.
    pub disconnects: u32,
    /// Times it came back.
    pub reconnects: u32,
    /// Time the link was down, s.
    pub downtime_s: f64,
    /// True when the link was given up before the stop.
    pub lost: bool,
}

impl From<&crate::LinkReport> for LinkReportRecord {
    fn from(r: &crate::LinkReport) -> Self {
        Self {
            notifications: r.notifications,
            samples: r.samples,
            lost_samples: r.lost_samples,
            corrupt_frames: r.corrupt_frames,
            disconnects: r.disconnects,
            reconnects: r.reconnects,
            downtime_s: r.downtime_s,
            lost: r.lost,
        }
    }
}

/// What a stopped live trip gives back.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct TripSummary {
    /// The stored trip's id.
    pub trip_id: i64,
    /// Navigation (the stored numbers).
    pub nav: NavResult,
    /// The module's id.
    pub module_id: String,
    /// The module's device id, 16 hex digits.
    pub device_id: String,
    /// Duration on the trip clock (first notification to stop), s.
    pub duration_s: f64,
    /// Link quality.
    pub link: LinkReportRecord,
    /// Positions delivered to the listener.
    pub positions_delivered: u64,
    /// Notification -> listener latency, median, µs.
    pub listener_latency_p50_us: u64,
    /// Notification -> listener latency, 99th percentile, µs.
    pub listener_latency_p99_us: u64,
    /// True when the stored track and distance are the live GPS fusion's (a fix arrived or
    /// the module's profile was applied); else the foot navigation's.
    pub fused: bool,
    /// GPS fixes the fusion's gate accepted.
    pub gps_accepted: u32,
    /// GPS fixes it rejected.
    pub gps_rejected: u32,
    /// True when the module's learned profile corrected the trip.
    pub profile_applied: bool,
}

impl From<&crate::TripResult> for TripSummary {
    fn from(r: &crate::TripResult) -> Self {
        Self {
            trip_id: r.trip_id,
            nav: (&r.summary).into(),
            module_id: r.module.id.clone(),
            device_id: r.device_info.device_id_hex(),
            duration_s: r.duration_s,
            link: (&r.link).into(),
            positions_delivered: r.listener.positions_delivered,
            listener_latency_p50_us: r.listener.latency_p50_us,
            listener_latency_p99_us: r.listener.latency_p99_us,
            fused: r.fused,
            gps_accepted: r.fusion.counts.accepted,
            gps_rejected: r.fusion.counts.rejected(),
            profile_applied: r.fusion.profile_applied,
        }
    }
}

/// The state of a stored trip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum TripStatus {
    /// Being recorded (or its recorder died: it shows as interrupted at the next open).
    Recording,
    /// Finished normally.
    Finished,
    /// Stopped without finishing; its frames are kept (reprocess it for a track).
    Interrupted,
}

impl From<plasys_storage::TripState> for TripStatus {
    fn from(s: plasys_storage::TripState) -> Self {
        match s {
            plasys_storage::TripState::Recording => TripStatus::Recording,
            plasys_storage::TripState::Finished => TripStatus::Finished,
            plasys_storage::TripState::Interrupted => TripStatus::Interrupted,
        }
    }
}

/// A trip as listed in the history.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct TripListItem {
    /// Trip id.
    pub trip_id: i64,
    /// State.
    pub status: TripStatus,
    /// Wall-clock start, Unix time, s.
    pub started_at_unix_s: f64,
    /// Wall-clock end, Unix time, s (none while recording or when interrupted).
    pub ended_at_unix_s: Option<f64>,
    /// The method used live (none when the stored name is unknown to this build).
    pub method: Option<NavMethod>,
    /// Walked distance, m (none until finished).
    pub distance_m: Option<f64>,
    /// Body steps (none until finished).
    pub steps: Option<u32>,
    /// Duration, s (none until finished).
    pub duration_s: Option<f64>,
    /// Time not integrated across (link gaps), s.
    pub gap_s: Option<f64>,
    /// The module's device id, if known.
    pub device_id: Option<String>,
}

impl From<TripRow> for TripListItem {
    fn from(r: TripRow) -> Self {
        Self {
            trip_id: r.id,
            status: r.state.into(),
            started_at_unix_s: r.started_at,
            ended_at_unix_s: r.ended_at,
            method: method_of_name(&r.method),
            distance_m: r.distance_m,
            steps: r.steps,
            duration_s: r.duration_s,
            gap_s: r.gap_s,
            device_id: r.device_id,
        }
    }
}

/// One navigation run stored for a trip (live or reprocessed).
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct TrackSummary {
    /// Track id.
    pub track_id: i64,
    /// The method (none when unknown to this build).
    pub method: Option<NavMethod>,
    /// "live" or "reprocess".
    pub source: String,
    /// Stored at, Unix time, s.
    pub created_at_unix_s: f64,
    /// Walked distance, m.
    pub distance_m: f64,
    /// Strides.
    pub strides: u32,
    /// Body steps.
    pub steps: u32,
    /// Duration, s.
    pub duration_s: f64,
}

impl From<&TrackInfo> for TrackSummary {
    fn from(t: &TrackInfo) -> Self {
        Self {
            track_id: t.id,
            method: method_of_name(&t.method),
            source: t.source.clone(),
            created_at_unix_s: t.created_at,
            distance_m: t.distance_m,
            strides: t.strides,
            steps: t.steps,
            duration_s: t.duration_s,
        }
    }
}

/// Everything about one trip except its bulk rows.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct TripDetails {
    /// The listed row.
    pub trip: TripListItem,
    /// Raw frames stored.
    pub frames: u64,
    /// Bytes of raw frames stored.
    pub frame_bytes: u64,
    /// GPS fixes stored.
    pub gps_fixes: u64,
    /// Link and decoder events stored.
    pub link_events: u64,
    /// Navigation runs, oldest first.
    pub tracks: Vec<TrackSummary>,
}

impl From<plasys_storage::TripDetail> for TripDetails {
    fn from(d: plasys_storage::TripDetail) -> Self {
        Self {
            link_events: d.events.iter().map(|(_, n)| n).sum(),
            tracks: d.tracks.iter().map(TrackSummary::from).collect(),
            trip: d.trip.into(),
            frames: d.frames,
            frame_bytes: d.frame_bytes,
            gps_fixes: d.gps_fixes,
        }
    }
}

/// A trip's track: its run and one point per stride.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct TripTrack {
    /// The run.
    pub track: TrackSummary,
    /// True when the points carry latitude/longitude.
    pub placed: bool,
    /// The strides in order.
    pub points: Vec<TrackPoint>,
}

/// What happened on the link or in the decoder during a trip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum LinkEventKind {
    /// Missing samples (sequence jump).
    Gap,
    /// A frame with a bad checksum.
    CrcError,
    /// Bytes skipped to find the next frame.
    Resync,
    /// The link dropped.
    Disconnect,
    /// The link came back.
    Reconnect,
    /// The module restarted its stream.
    Restart,
    /// Anything else (e.g. the link given up).
    Other,
}

/// One stored link or decoder event.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct LinkEvent {
    /// Trip time, s.
    pub t_s: f64,
    /// What.
    pub kind: LinkEventKind,
    /// The number that goes with it (lost samples, down time s, bytes skipped), if any.
    pub value: Option<f64>,
    /// For people.
    pub detail: String,
}

impl From<DecoderEvent> for LinkEvent {
    fn from(e: DecoderEvent) -> Self {
        use plasys_storage::DecoderEventKind as K;
        Self {
            t_s: e.t_s,
            kind: match e.kind {
                K::Gap => LinkEventKind::Gap,
                K::CrcError => LinkEventKind::CrcError,
                K::Resync => LinkEventKind::Resync,
                K::Disconnect => LinkEventKind::Disconnect,
                K::Reconnect => LinkEventKind::Reconnect,
                K::Restart => LinkEventKind::Restart,
                K::Other => LinkEventKind::Other,
            },
            value: e.value,
            detail: e.detail,
        }
    }
}

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, uniffi::Enum)]
pub enum ExportFormat {
    /// GPX 1.1 (the track with times; the GPS fixes as a second track).
    Gpx,
    /// GeoJSON FeatureCollection (the path and one point per stride).
    GeoJson,
    /// CSV, one row per stride.
    Csv,
    /// CSV, one row per decoded IMU sample (SI units).
    CsvSamples,
}

impl From<ExportFormat> for plasys_storage::export::ExportFormat {
    fn from(f: ExportFormat) -> Self {
        use plasys_storage::export::ExportFormat as F;
        match f {
            ExportFormat::Gpx => F::Gpx,
            ExportFormat::GeoJson => F::GeoJson,
            ExportFormat::Csv => F::Csv,
            ExportFormat::CsvSamples => F::CsvSamples,
        }
    }
}

/// Where to put a trip on the map when it has no good GPS fix, and which track to export.
#[derive(Clone, Debug, Default, PartialEq, uniffi::Record)]
pub struct ExportOptions {
    /// Which track (default: the trip's newest).
    #[uniffi(default = None)]
    pub track_id: Option<i64>,
    /// The trip's start latitude, degrees (used when the trip has no good GPS fix).
    #[uniffi(default = None)]
    pub origin_lat_deg: Option<f64>,
    /// The trip's start longitude, degrees.
    #[uniffi(default = None)]
    pub origin_lon_deg: Option<f64>,
    /// Compass bearing of the initial heading, degrees clockwise from north.
    #[uniffi(default = None)]
    pub initial_bearing_deg: Option<f64>,
}

/// A module found by a scan.
#[derive(Clone, Debug, PartialEq, Eq, uniffi::Record)]
pub struct FoundModuleRecord {
    /// The id to connect to (BLE address on Android and Linux).
    pub id: String,
    /// The advertised name, if any.
    pub name: Option<String>,
    /// Signal strength, dBm, if the platform reports it.
    pub rssi_dbm: Option<i16>,
}

impl From<FoundModule> for FoundModuleRecord {
    fn from(m: FoundModule) -> Self {
        Self {
            id: m.id,
            name: m.name,
            rssi_dbm: m.rssi_dbm,
        }
    }
}

/// Faults the simulated module puts on its link (for demos of a bad link, and tests).
#[derive(Clone, Debug, Default, PartialEq, uniffi::Record)]
pub struct SimulatedFaults {
    /// Notifications lost, %.
    #[uniffi(default = 0.0)]
    pub loss_pct: f64,
    /// Disconnects: module time at which each starts, s.
    #[uniffi(default = [])]
    pub disconnect_at_s: Vec<f64>,
    /// How long each disconnect lasts, s (same length as `disconnect_at_s`).
    #[uniffi(default = [])]
    pub disconnect_for_s: Vec<f64>,
}

/// A walk on the simulated shoe module (demo mode: no hardware).
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct SimulatedWalk {
    /// Length of the walk, m.
    #[uniffi(default = 30.0)]
    pub distance_m: f64,
    /// Seed of the walk (and of the faults).
    #[uniffi(default = 1)]
    pub seed: u64,
    /// Module seconds per real second (1 = real time; tests use 20-100).
    #[uniffi(default = 1.0)]
    pub pace: f64,
    /// Feed the walk's simulated phone GPS into the trip.
    #[uniffi(default = true)]
    pub feed_gps: bool,
    /// Link faults.
    pub faults: SimulatedFaults,
    /// Feed the simulated GPS only up to this trip time, s: a GPS outage after it (`None`:
    /// GPS throughout).
    #[uniffi(default = None)]
    pub gps_until_s: Option<f64>,
    /// The simulated shoe module: the same seed is the same module (its persistent sensor
    /// errors, its device id, its profile) on every walk.
    #[uniffi(default = 7)]
    pub module_seed: u64,
}

/// Where a live trip's data comes from.
#[derive(Clone, Debug, PartialEq, uniffi::Enum)]
pub enum ModuleSource {
    /// The paired module, and only that one (scanning for it up to `scan_timeout_s`).
    Paired {
        /// Scan time, s.
        scan_timeout_s: f64,
    },
    /// This module (an id from a scan); it becomes the paired module.
    Device {
        /// The module's id.
        id: String,
    },
    /// The simulated module (demo mode).
    Simulated {
        /// The walk.
        walk: SimulatedWalk,
    },
}

/// A recording file replayed through a navigation method.
#[derive(Clone, Debug, PartialEq, uniffi::Record)]
pub struct ReplayResult {
    /// Samples navigated.
    pub samples: u64,
    /// The result.
    pub nav: NavResult,
    /// One point per stride.
    pub strides: Vec<TrackPoint>,
}
