//! The live trip session: transport -> decoder -> navigator -> trip writer, with a listener.
//!
//! ```text
//!  Link (tokio task: connect, reconnect)            writer thread (TripWriter, SQLite)
//!     | LinkEvent::Chunk                                 ^ every notification, every event,
//!     v                                                  | every GPS fix (never lost; held in
//!                                                        | memory, bounded, while the disk
//!                                                        | refuses writes)
//!  pipeline task: Decoder -> SampleConverter -> Navigator
//!     | positions (coalesced), steps, link status
//!     v
//!  Outbox -> dispatcher thread -> TripListener (the app)
//! ```
//!
//! A disconnect does not end the trip: the drop and the return are recorded as events, the
//! decoder reports the missing samples, the navigator holds its state across the gap (no
//! distance is invented) and adds it to [`NavSummary::gap_s`]; navigation resumes at the next
//! stance phase. [`LiveSession::stop`] finalises the trip atomically. If the process dies, the
//! storage layer shows the trip as `interrupted` at the next open.
//!
//! When the database refuses writes (disk full, a lock held by another process), the trip
//! writer holds the data and retries (see `plasys_storage::writer`); the recording goes on. Only
//! when what it holds reaches its bound does the recording stop: the session ends itself and
//! [`LiveSession::storage_failed`] resolves with the reason.

use crate::error::PlasysError as ApiError;
use crate::listener::{
    LinkState, LinkStatus, ListenerStats, Outbox, PositionUpdate, Rare, StepUpdate, TripListener,
};
use crate::recorder::lock;
use plasys_core::learn::{
    fused_summary, module_key, FusedPoint, LiveFusion, LiveFusionConfig, LiveFusionEvent,
    LiveFusionStatus, Priors,
};
use plasys_core::link::{Link, LinkEvent, ModuleInfo, ReconnectPolicy, Transport};
use plasys_core::nav::{NavConfig, NavEvent, NavSummary, Navigator};
use plasys_core::protocol::{Decoder, DecoderStats, DeviceInfo, FrameError, SampleConverter};
use plasys_core::{GpsFix, ImuSample};
use plasys_storage::{Database, DecoderEvent, DecoderEventKind, NewTrip, TripWriter};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// How a live session runs.
#[derive(Clone, Debug)]
pub struct SessionConfig {
    /// The trip database.
    pub db_path: PathBuf,
    /// Navigation settings (the method used live, thresholds).
    pub nav: NavConfig,
    /// Reconnection after drops.
    pub reconnect: ReconnectPolicy,
    /// The user's database id, if any.
    pub user: Option<i64>,
    /// Remember the module as paired (store it) when the session starts.
    pub pair_module: bool,
    /// Trip seconds per wall second: 1 for a real module; the pace of a simulated module, so
    /// that stored arrival times are on the module's clock.
    pub time_scale: f64,
    /// Bound on the data held in memory while the database refuses writes (disk full, a lock
    /// never released), bytes; reaching it stops the recording
    /// ([`LiveSession::storage_failed`]). Default
    /// [`plasys_storage::writer::DEFAULT_MEMORY_LIMIT_BYTES`] (64 MiB, about 5 hours).
    pub storage_memory_limit_bytes: usize,
    /// The user whose learned profile for this module the live GPS fusion starts from
    /// (default [`plasys_storage::profile::DEFAULT_USER`]; `None`, or a user or module with
    /// no profile: nothing is applied).
    pub profile_user: Option<String>,
    /// The live GPS fusion's tuning.
    pub fusion: LiveFusionConfig,
}

impl SessionConfig {
    /// Defaults for a trip stored in `db_path`.
    pub fn new(db_path: impl Into<PathBuf>) -> Self {
        Self {
            db_path: db_path.into(),
            nav: NavConfig::default(),
            reconnect: ReconnectPolicy::default(),
            user: None,
            pair_module: true,
            time_scale: 1.0,
            storage_memory_limit_bytes: plasys_storage::writer::DEFAULT_MEMORY_LIMIT_BYTES,
            profile_user: Some(plasys_storage::profile::DEFAULT_USER.to_owned()),
            fusion: LiveFusionConfig::default(),
        }
    }
}

/// Link quality over a trip.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    /// Notifications received.
    pub notifications: u64,
    /// Bytes received.
    pub bytes: u64,
    /// Frames decoded.
    pub frames: u64,
    /// Samples decoded.
    pub samples: u64,
    /// Samples known lost (sequence gaps).
    pub lost_samples: u64,
    /// Sequence gaps.
    pub gaps: u64,
    /// Frames rejected as corrupt (CRC or header).
    pub corrupt_frames: u64,
    /// Duplicate frames dropped.
    pub duplicate_frames: u64,
    /// Bytes skipped to resynchronise.
    pub bytes_skipped: u64,
    /// Times the link dropped.
    pub disconnects: u32,
    /// Times it came back.
    pub reconnects: u32,
    /// Total time the link was down, s.
    pub downtime_s: f64,
    /// True when the link was given up before the trip was stopped.
    pub lost: bool,
}

/// What a finished live trip gives back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TripResult {
    /// The stored trip's id.
    pub trip_id: i64,
    /// The navigation summary as stored (distance, steps, gap_s, track).
    pub summary: NavSummary,
    /// Which module.
    pub module: ModuleInfo,
    /// Its device info at the start.
    pub device_info: DeviceInfo,
    /// Trip duration on the trip clock (first notification to stop), s.
    pub duration_s: f64,
    /// Link quality.
    pub link: LinkReport,
    /// Listener delivery (including the notification -> listener latency percentiles).
    pub listener: ListenerStats,
    /// The live GPS fusion at the end (phase, gate counts, whether a profile was applied).
    pub fusion: LiveFusionStatus,
    /// True when the stored track and distance are the fused ones (a fix arrived or a
    /// profile was applied); else they are the navigator's.
    pub fused: bool,
}

#[derive(Debug)]
enum Cmd {
    Gps(GpsFix),
    Stop,
}

enum WriterMsg {
    Frame(f64, Vec<u8>),
    Event(DecoderEvent),
    Gps(GpsFix),
    Finish(Box<NavSummary>, f64, Option<serde_json::Value>),
}

/// The fused track of a live trip so far, one position per stride as the listener got them
/// (relative to the start), rebuilt whenever the fusion revises positions already handed out
/// ([`plasys_core::learn::LiveFusionEvent::Revised`]: at anchoring and at a re-anchoring).
/// Shared between the pipeline (writes) and the app's queries (reads).
pub(crate) type FusedTrack = Arc<std::sync::Mutex<Vec<PositionUpdate>>>;

/// A live trip in progress. Created by [`LiveSession::start`]; ends with
/// [`LiveSession::stop`] (dropping it without stopping leaves the trip `interrupted`).
pub struct LiveSession {
    cmd: mpsc::UnboundedSender<Cmd>,
    task: tokio::task::JoinHandle<Result<TripResult, ApiError>>,
    trip_id: i64,
    module: ModuleInfo,
    device_info: DeviceInfo,
    start: Instant,
    time_scale: f64,
    received: Arc<AtomicU64>,
    fused_track: FusedTrack,
    /// Set by the writer thread when the recording had to stop (the reason). (An `Arc` keeps
    /// the session small.)
    storage_failure: Arc<tokio::sync::watch::Receiver<Option<String>>>,
    /// Dropped with the session: tells the pipeline that nobody will call `stop`.
    _alive: tokio::sync::oneshot::Sender<()>,
}

impl std::fmt::Debug for LiveSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveSession")
            .field("trip_id", &self.trip_id)
            .field("module", &self.module)
            .finish_non_exhaustive()
    }
}

fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl LiveSession {
    /// Connects through `transport` (errors come back typed, nothing is stored), opens a
    /// trip in the database and starts recording on the current tokio runtime.
    ///
    /// # Errors
    /// link errors ([`ApiError::BluetoothOff`], ...) when the first connection fails; storage, navigation and device info
    /// errors when the trip cannot be set up.
    pub async fn start(
        transport: Box<dyn Transport>,
        config: SessionConfig,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, ApiError> {
        // The configuration is checked before connecting; the navigator is made for the
        // module's sensors once its device info is read.
        config.nav.validate().map_err(ApiError::nav)?;
        let link = Link::start(transport, config.reconnect.clone()).await?;
        let module = link.module().clone();
        let device_info = link.device_info().clone();
        let nav = match Navigator::new(config.nav.clone().aligned_to(&device_info)) {
            Ok(n) => n,
            Err(e) => {
                link.stop().await;
                return Err(ApiError::nav(e));
            }
        };
        let converter = match SampleConverter::new(&device_info) {
            Ok(c) => c,
            Err(e) => {
                link.stop().await;
                return Err(ApiError::WrongDevice {
                    reason: format!("its device info is unusable: {e}"),
                });
            }
        };
        let opened = (|| -> Result<(Database, TripWriter, Priors), ApiError> {
            let mut db = Database::open(&config.db_path).map_err(ApiError::storage)?;
            let priors = match &config.profile_user {
                Some(name) => module_priors(&mut db, name, &device_info)?,
                None => Priors::default(),
            };
            if config.pair_module {
                let name = module.name.clone().unwrap_or_else(|| module.id.clone());
                db.upsert_device(&device_info, &name, unix_now_s())
                    .map_err(ApiError::storage)?;
            }
            let mut writer = db
                .start_trip(&NewTrip {
                    started_at_unix_s: unix_now_s(),
                    device: Some(device_info.clone()),
                    user: config.user,
                    method: config.nav.method,
                })
                .map_err(ApiError::storage)?;
            writer.set_memory_limit_bytes(config.storage_memory_limit_bytes);
            Ok((db, writer, priors))
        })();
        let (db, writer, priors) = match opened {
            Ok(x) => x,
            Err(e) => {
                link.stop().await;
                return Err(e);
            }
        };
        drop(db);
        let fusion = match LiveFusion::new(config.fusion.clone(), priors) {
            Ok(f) => f,
            Err(e) => {
                link.stop().await;
                let _ = writer.interrupt();
                return Err(ApiError::invalid(format!("live GPS fusion: {e}")));
            }
        };
        let trip_id = writer.trip_id();
        let db_path = config.db_path.clone();
        let (writer_tx, writer_rx) = std::sync::mpsc::channel();
        let (failure_tx, failure_rx) = tokio::sync::watch::channel(None);
        let writer_thread = std::thread::Builder::new()
            .name("plasys-trip-writer".to_owned())
            .spawn(move || run_writer(writer, writer_rx, failure_tx, db_path))
            .map_err(|e| ApiError::Internal {
                reason: format!("could not start the writer thread: {e}"),
            })?;
        let (outbox, dispatcher) = Outbox::start(listener);
        let start = Instant::now();
        let time_scale = if config.time_scale.is_finite() && config.time_scale > 0.0 {
            config.time_scale
        } else {
            1.0
        };
        let received = Arc::new(AtomicU64::new(0));
        let fused_track = FusedTrack::default();
        let (cmd_tx, cmd_rx) = mpsc::unbounded_channel();
        let pipeline = Pipeline {
            trip_id,
            time_scale,
            received: Arc::clone(&received),
            fused_track: Arc::clone(&fused_track),
            decoder: Decoder::for_device(&device_info),
            converter,
            nav: Some(nav),
            fusion: Some(fusion),
            fusion_events: Vec::with_capacity(8),
            fused_origin: None,
            last_fused_geo: None,
            last_stride_t_s: f64::NEG_INFINITY,
            last_sigma_up_m: 0.0,
            last_position_t_s: f64::NEG_INFINITY,
            last_distance_m: 0.0,
            samples: Vec::with_capacity(64),
            nav_events: Vec::with_capacity(16),
            writer: writer_tx,
            outbox: outbox.clone(),
            start,
            last_stats: DecoderStats::default(),
            report: LinkReport::default(),
            down_since: None,
            state: LinkState::Connected {
                module_id: module.id.clone(),
                name: module.name.clone(),
            },
            last_t_s: 0.0,
            last_steps: 0,
            first_arrival: None,
            last_arrival: None,
        };
        let (alive_tx, alive_rx) = tokio::sync::oneshot::channel();
        let task = tokio::spawn(pipeline.run(
            link,
            cmd_rx,
            alive_rx,
            failure_rx.clone(),
            writer_thread,
            outbox,
            dispatcher,
            module.clone(),
            device_info.clone(),
        ));
        Ok(Self {
            cmd: cmd_tx,
            task,
            trip_id,
            module,
            device_info,
            start,
            time_scale,
            received,
            fused_track,
            storage_failure: Arc::new(failure_rx),
            _alive: alive_tx,
        })
    }

    /// Resolves when the recording had to stop because the database refused writes for too
    /// long (disk full: the data held in memory reached its bound), with the reason. The
    /// session has then ended itself; call [`Self::stop`] to get the error and release it.
    /// Never resolves while the storage works (or recovers in time).
    /// The future does not borrow the session.
    pub fn storage_failed(&self) -> impl std::future::Future<Output = String> + Send + 'static {
        let mut rx = (*self.storage_failure).clone();
        async move {
            loop {
                if let Some(reason) = rx.borrow_and_update().clone() {
                    return reason;
                }
                if rx.changed().await.is_err() {
                    // The writer is gone without a failure: nothing will come.
                    std::future::pending::<()>().await;
                }
            }
        }
    }

    /// The session's clock (trip seconds since the start), to carry to another thread.
    pub fn clock(&self) -> SessionClock {
        SessionClock {
            start: self.start,
            time_scale: self.time_scale,
        }
    }

    /// The counter behind [`Self::notifications_received`].
    pub(crate) fn received_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.received)
    }

    /// The fused track so far (see [`FusedTrack`]).
    pub(crate) fn fused_track_handle(&self) -> FusedTrack {
        Arc::clone(&self.fused_track)
    }

    /// Notifications received and processed so far.
    pub fn notifications_received(&self) -> u64 {
        self.received.load(Ordering::Acquire)
    }

    /// The stored trip's id.
    pub fn trip_id(&self) -> i64 {
        self.trip_id
    }

    /// The module.
    pub fn module(&self) -> &ModuleInfo {
        &self.module
    }

    /// Its device info.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.device_info
    }

    /// Trip seconds since the session started (the time base of stored arrival times and of
    /// [`Self::push_gps_now`]; about the IMU sample time, which starts at the first frame).
    pub fn elapsed_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.time_scale
    }

    /// Stores a GPS fix from the phone; `fix.t_s` is on the IMU samples' time base (for a live
    /// module that is [`Self::elapsed_s`] at the fix). Non-finite fixes are ignored.
    pub fn push_gps(&self, fix: GpsFix) {
        let finite = [fix.t_s, fix.lat_deg, fix.lon_deg, fix.alt_m, fix.h_acc_m]
            .iter()
            .all(|v| v.is_finite());
        if finite {
            let _ = self.cmd.send(Cmd::Gps(fix));
        } else {
            tracing::warn!("non-finite GPS fix ignored");
        }
    }

    /// A cheap handle that pushes GPS fixes into this session from another task.
    pub fn gps_feeder(&self) -> GpsFeeder {
        GpsFeeder {
            cmd: self.cmd.clone(),
        }
    }

    /// Stores a GPS fix measured now.
    pub fn push_gps_now(&self, lat_deg: f64, lon_deg: f64, alt_m: f64, h_acc_m: f64) {
        self.push_gps(GpsFix {
            t_s: self.elapsed_s(),
            lat_deg,
            lon_deg,
            alt_m,
            h_acc_m,
            velocity: None,
        });
    }

    /// Stops: disconnects, navigates what is buffered, stores the summary and track, marks
    /// the trip finished (one transaction), waits for the listener to get its last updates.
    ///
    /// # Errors
    /// Storage or navigation errors at the end (the trip is then `interrupted`, its data kept).
    pub async fn stop(self) -> Result<TripResult, ApiError> {
        let _ = self.cmd.send(Cmd::Stop);
        match self.task.await {
            Ok(r) => r,
            Err(e) => Err(ApiError::Internal {
                reason: format!("the session task failed: {e}"),
            }),
        }
    }
}

/// A live session's clock: trip seconds since it started (see [`LiveSession::elapsed_s`]).
#[derive(Clone, Copy, Debug)]
pub struct SessionClock {
    start: Instant,
    time_scale: f64,
}

impl SessionClock {
    /// Trip seconds since the session started.
    pub fn elapsed_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.time_scale
    }
}

/// Pushes GPS fixes into a live session (see [`LiveSession::gps_feeder`]).
#[derive(Clone, Debug)]
pub struct GpsFeeder {
    cmd: mpsc::UnboundedSender<Cmd>,
}

impl GpsFeeder {
    /// Stores a fix (time on the IMU samples' time base); false once the session ended.
    pub fn push(&self, fix: GpsFix) -> bool {
        let finite = [fix.t_s, fix.lat_deg, fix.lon_deg, fix.alt_m, fix.h_acc_m]
            .iter()
            .all(|v| v.is_finite());
        !finite || self.cmd.send(Cmd::Gps(fix)).is_ok()
    }
}

/// The priors of the live fusion: the learned profile of `user` for this module (its own, or
/// the user's profile from before profiles were kept per module), or none.
fn module_priors(db: &mut Database, user: &str, info: &DeviceInfo) -> Result<Priors, ApiError> {
    let Some(id) = db.user_id(user).map_err(ApiError::storage)? else {
        return Ok(Priors::default());
    };
    let loaded = db
        .load_user_model(id, unix_now_s())
        .map_err(ApiError::storage)?;
    let (profile, source) = loaded.model.profile_for(&module_key(&info.device_id));
    tracing::debug!(?source, walks = profile.walks, "live trip profile");
    Ok(profile.priors())
}

fn run_writer(
    mut writer: TripWriter,
    rx: std::sync::mpsc::Receiver<WriterMsg>,
    failure: tokio::sync::watch::Sender<Option<String>>,
    db_path: PathBuf,
) -> Result<Option<NavSummary>, ApiError> {
    // The writer holds data through storage failures and reports them itself (once); an error
    // from a push means the recording has to stop (bound reached). Refused single items
    // (invalid input) are dropped with a warning.
    let mut stopped: Option<ApiError> = None;
    while let Ok(msg) = rx.recv() {
        let r = match msg {
            WriterMsg::Finish(summary, ended, learning) => {
                if let Some(e) = stopped {
                    let _ = writer.interrupt();
                    return Err(e);
                }
                let track = writer.finish(&summary, ended).map_err(ApiError::storage)?;
                if let Some(l) = learning {
                    // What the live fusion applied, with the track (a failure here loses no
                    // data: the track is stored).
                    let r = Database::open(&db_path)
                        .and_then(|mut db| db.set_track_learning(track, &l));
                    if let Err(e) = r {
                        tracing::warn!(error = %e, "could not record what the live fusion applied");
                    }
                }
                return Ok(Some(*summary));
            }
            _ if stopped.is_some() => continue,
            WriterMsg::Frame(t, bytes) => writer.push_frame(t, &bytes),
            WriterMsg::Event(e) => writer.push_event(e),
            WriterMsg::Gps(f) => writer.push_gps(f),
        };
        match r {
            Ok(()) => {}
            Err(e @ plasys_storage::StorageError::InvalidRequest(_)) => {
                tracing::warn!(error = %e, "trip writer refused an item");
            }
            Err(e) => {
                let _ = failure.send(Some(e.to_string()));
                stopped = Some(ApiError::storage(e));
            }
        }
    }
    // The session went away without stopping: keep what we have, as interrupted.
    writer.interrupt().map_err(ApiError::storage)?;
    Ok(None)
}

struct Pipeline {
    trip_id: i64,
    time_scale: f64,
    received: Arc<AtomicU64>,
    fused_track: FusedTrack,
    decoder: Decoder,
    converter: SampleConverter,
    nav: Option<Navigator>,
    /// The live GPS fusion (every stride and fix goes through it; its positions are published
    /// once it is active).
    fusion: Option<LiveFusion>,
    fusion_events: Vec<LiveFusionEvent>,
    /// The first fused point (the start, in the fusion's current frame).
    fused_origin: Option<[f64; 2]>,
    last_fused_geo: Option<plasys_core::geo::GeoPoint>,
    /// Time of the newest stride given to the fusion, s.
    last_stride_t_s: f64,
    /// The navigator's vertical 1-sigma at that stride, m (the fusion is horizontal).
    last_sigma_up_m: f64,
    /// Time of the newest position published, s.
    last_position_t_s: f64,
    /// Distance of the newest position published, m.
    last_distance_m: f64,
    samples: Vec<ImuSample>,
    nav_events: Vec<NavEvent>,
    writer: std::sync::mpsc::Sender<WriterMsg>,
    outbox: Outbox,
    start: Instant,
    last_stats: DecoderStats,
    report: LinkReport,
    down_since: Option<Instant>,
    state: LinkState,
    last_t_s: f64,
    /// Body steps last published to the listener.
    last_steps: u32,
    first_arrival: Option<Instant>,
    last_arrival: Option<Instant>,
}

impl Pipeline {
    fn t_of(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.start).as_secs_f64() * self.time_scale
    }

    fn write(&self, msg: WriterMsg) {
        if self.writer.send(msg).is_err() {
            tracing::error!("the trip writer is gone; data not stored");
        }
    }

    fn event(&self, t_s: f64, kind: DecoderEventKind, value: Option<f64>, detail: String) {
        self.write(WriterMsg::Event(DecoderEvent {
            t_s,
            kind,
            value,
            detail,
        }));
    }

    fn status(&self) -> LinkStatus {
        LinkStatus {
            state: self.state.clone(),
            lost_samples: self.last_stats.lost_samples,
            corrupt_frames: self.last_stats.crc_errors + self.last_stats.header_errors,
            gap_s: self.report.downtime_s,
        }
    }

    fn publish_status(&self) {
        self.outbox.rare(Rare::Link(self.status()));
    }

    #[allow(clippy::too_many_arguments)]
    async fn run(
        mut self,
        mut link: Link,
        mut cmd_rx: mpsc::UnboundedReceiver<Cmd>,
        mut alive: tokio::sync::oneshot::Receiver<()>,
        mut storage_failure: tokio::sync::watch::Receiver<Option<String>>,
        writer_thread: std::thread::JoinHandle<Result<Option<NavSummary>, ApiError>>,
        outbox: Outbox,
        dispatcher: crate::listener::Dispatcher,
        module: ModuleInfo,
        device_info: DeviceInfo,
    ) -> Result<TripResult, ApiError> {
        self.publish_status();
        let mut link_open = true;
        loop {
            // Commands first: GPS fixes are rare and cheap, and a link that is always ready
            // (a backlog of notifications) must not hold them back (the fusion needs them in
            // time). A stop first records whatever the link has already delivered.
            tokio::select! {
                biased;
                cmd = cmd_rx.recv() => match cmd {
                    Some(Cmd::Gps(fix)) => self.on_gps(fix),
                    Some(Cmd::Stop) | None => {
                        while link_open {
                            match tokio::time::timeout(
                                std::time::Duration::ZERO,
                                link.next_event(),
                            )
                            .await
                            {
                                Ok(Some(ev)) => self.on_link_event(ev),
                                Ok(None) => link_open = false,
                                Err(_) => break,
                            }
                        }
                        break;
                    }
                },
                ev = link.next_event(), if link_open => match ev {
                    Some(ev) => self.on_link_event(ev),
                    None => link_open = false,
                },
                Ok(()) = storage_failure.changed() => {
                    // The writer had to stop (its bound reached): end the trip now; `stop`
                    // returns the reason.
                    tracing::debug!("the trip writer stopped: ending the trip");
                    break;
                },
                _ = &mut alive => {
                    // The session handle was dropped without `stop`: keep the data, mark the
                    // trip interrupted (the writer does when its channel closes).
                    tracing::warn!("live session dropped without stop: trip interrupted");
                    link.stop().await;
                    drop(self.writer);
                    let _ = tokio::task::spawn_blocking(move || writer_thread.join()).await;
                    let _ = tokio::task::spawn_blocking(move || dispatcher.join(&outbox)).await;
                    return Err(ApiError::Internal {
                        reason: "the session was dropped without stop".to_owned(),
                    });
                }
            }
        }
        link.stop().await;
        // Whatever is still buffered in the decoder (a complete last frame) is used.
        self.drain_decoder(self.last_arrival.unwrap_or_else(Instant::now));
        let nav = self.nav.take();
        let summary = match nav.map(Navigator::finish) {
            Some(Ok(s)) => Ok(s),
            Some(Err(e)) => Err(ApiError::nav(e)),
            None => Err(ApiError::Internal {
                reason: "navigator missing".to_owned(),
            }),
        };
        let summary = match summary {
            Ok(s) => s,
            Err(e) => {
                drop(self.writer);
                let _ = tokio::task::spawn_blocking(move || writer_thread.join()).await;
                let _ = tokio::task::spawn_blocking(move || dispatcher.join(&outbox)).await;
                return Err(e);
            }
        };
        // The strides the navigator closed at finish go through the fusion too; with the
        // fusion active, the stored track and distance are the fused ones.
        let (summary, learning, fusion_status, fused) = self.finish_fusion(summary);
        // The navigator may close the last stance phase at finish: the listener's last
        // step count and position are the summary's (what is stored).
        if summary.steps != self.last_steps {
            self.outbox.rare(Rare::Step(StepUpdate {
                t_s: summary
                    .track
                    .last()
                    .map_or(self.last_t_s, |l| l.t_s.max(self.last_t_s)),
                steps: summary.steps,
            }));
        }
        if let Some(last) = summary.track.last() {
            self.publish_final_position(
                PositionUpdate {
                    // Never skipped: the stored values are the last the listener sees.
                    t_s: last.t_s.max(self.last_t_s).max(self.last_position_t_s),
                    position_m: summary.final_position_m,
                    sigma_m: last.sigma_m,
                    distance_m: summary.distance_m,
                    geo: if fused { self.last_fused_geo } else { None },
                },
                std::time::Instant::now(),
            );
        }
        let ended = unix_now_s();
        let duration_s = match (self.first_arrival, self.last_arrival) {
            (Some(a), Some(b)) => b.saturating_duration_since(a).as_secs_f64() * self.time_scale,
            _ => 0.0,
        };
        self.write(WriterMsg::Finish(
            Box::new(summary.clone()),
            ended,
            learning,
        ));
        drop(self.writer);
        let stored = tokio::task::spawn_blocking(move || writer_thread.join())
            .await
            .map_err(|e| ApiError::Internal {
                reason: format!("writer join failed: {e}"),
            })?
            .map_err(|_| ApiError::Internal {
                reason: "the trip writer panicked".to_owned(),
            })??;
        let listener = tokio::task::spawn_blocking(move || dispatcher.join(&outbox))
            .await
            .map_err(|e| ApiError::Internal {
                reason: format!("listener join failed: {e}"),
            })?;
        let summary = stored.unwrap_or(summary);
        let mut report = self.report;
        let s = self.last_stats;
        report.frames = s.frames;
        report.samples = s.samples;
        report.lost_samples = s.lost_samples;
        report.gaps = s.gaps;
        report.corrupt_frames = s.crc_errors + s.header_errors;
        report.duplicate_frames = s.duplicates;
        report.bytes_skipped = s.bytes_skipped;
        Ok(TripResult {
            trip_id: self.trip_id,
            summary,
            module,
            device_info,
            duration_s,
            link: report,
            listener,
            fusion: fusion_status,
            fused,
        })
    }

    /// The navigator's position at `t_s` on the fused track (see
    /// [`LiveFusion::project`]), published.
    fn publish_projected(
        &mut self,
        t_s: f64,
        ins_position_m: [f64; 3],
        sigma_up_m: f64,
        arrived: Instant,
    ) {
        let Some((lp, origin)) = self
            .fusion
            .as_ref()
            .and_then(|f| Some((f.project(t_s, ins_position_m)?, f.start_position_m())))
        else {
            return;
        };
        self.fused_origin = origin;
        let o = origin.unwrap_or(lp.point.position_m);
        self.last_fused_geo = lp.point.geo.or(self.last_fused_geo);
        self.publish_position(
            PositionUpdate {
                t_s,
                ..fused_update(&lp.point, o, sigma_up_m, lp.distance_m)
            },
            arrived.into_std(),
        );
    }

    /// A position for the listener; never one older than the last published (at the switch
    /// to fused positions, the strides the fusion still held are older than the navigator's
    /// last position).
    /// While the trip goes on the distance shown never decreases (a fused stride may end a
    /// little short of the projection before it); the final update is the stored distance.
    fn publish_position(&mut self, mut u: PositionUpdate, arrived: std::time::Instant) {
        if u.t_s < self.last_position_t_s {
            return;
        }
        u.distance_m = u.distance_m.max(self.last_distance_m);
        self.last_position_t_s = u.t_s;
        self.last_distance_m = u.distance_m;
        self.outbox.position(u, arrived);
    }

    /// The final position: the stored values exactly.
    fn publish_final_position(&mut self, u: PositionUpdate, arrived: std::time::Instant) {
        self.last_position_t_s = self.last_position_t_s.max(u.t_s);
        self.last_distance_m = u.distance_m;
        self.outbox.position(u, arrived);
    }

    /// The data time moved on: strides that waited long enough for a fix are fused.
    fn advance_fusion(&mut self, arrived: Instant) {
        let t = self.last_t_s;
        if let Some(f) = self.fusion.as_mut() {
            let mut ev = std::mem::take(&mut self.fusion_events);
            f.advance(t, &mut ev);
            if !ev.is_empty() {
                self.publish_fusion(&mut ev, Some(arrived));
            }
            self.fusion_events = ev;
        }
    }

    /// A fix from the phone: stored, echoed to the listener, fused.
    fn on_gps(&mut self, fix: GpsFix) {
        self.write(WriterMsg::Gps(fix));
        self.outbox.rare(Rare::Gps(fix));
        if let Some(f) = self.fusion.as_mut() {
            let mut ev = std::mem::take(&mut self.fusion_events);
            f.push_fix(&fix, &mut ev);
            self.publish_fusion(&mut ev, None);
            self.fusion_events = ev;
        }
    }

    /// Hands the fusion's events to the listener: statuses always, positions once the
    /// fusion is active (until then the navigator's positions are published).
    fn publish_fusion(&mut self, events: &mut Vec<LiveFusionEvent>, arrived: Option<Instant>) {
        let (active, origin) = match self.fusion.as_ref() {
            Some(f) => (f.is_active(), f.start_position_m()),
            None => (false, None),
        };
        self.fused_origin = origin;
        for ev in events.drain(..) {
            match ev {
                LiveFusionEvent::Status(st) => self.outbox.rare(Rare::Fusion(st)),
                LiveFusionEvent::Position(lp) if active => {
                    let o = origin.unwrap_or(lp.point.position_m);
                    self.last_fused_geo = lp.point.geo;
                    let u = fused_update(&lp.point, o, self.last_sigma_up_m, lp.distance_m);
                    lock(&self.fused_track).push(u);
                    self.publish_position(
                        u,
                        arrived.map_or_else(std::time::Instant::now, Instant::into_std),
                    );
                }
                LiveFusionEvent::Position(_) => {}
                LiveFusionEvent::Revised(_) => self.rebuild_fused_track(),
            }
        }
    }

    /// Positions handed out were revised: the shared track becomes the fusion's, relative
    /// to its start, with the distances the listener got (the distance is not revised).
    fn rebuild_fused_track(&mut self) {
        let Some(f) = self.fusion.as_ref() else {
            return;
        };
        let Some(o) = f.start_position_m() else {
            return;
        };
        let mut track = lock(&self.fused_track);
        // Both are in time order: one pass keeps each stride's delivered distance.
        let mut delivered = track.iter().peekable();
        let mut last_distance_m = 0.0;
        let rebuilt: Vec<PositionUpdate> = f
            .track()
            .iter()
            .map(|p| {
                while let Some(u) = delivered.next_if(|u| u.t_s <= p.t_s) {
                    if u.t_s == p.t_s {
                        last_distance_m = u.distance_m;
                    }
                }
                fused_update(p, o, self.last_sigma_up_m, last_distance_m)
            })
            .collect();
        *track = rebuilt;
    }

    /// The end of the fusion: the strides the navigator closed at finish go in, what is held
    /// comes out (published), and with the fusion active the summary to store is the fused
    /// one. Returns (summary, what was applied, the fusion's status, fused?).
    fn finish_fusion(
        &mut self,
        summary: NavSummary,
    ) -> (
        NavSummary,
        Option<serde_json::Value>,
        LiveFusionStatus,
        bool,
    ) {
        let Some(mut f) = self.fusion.take() else {
            return (summary, None, LiveFusionStatus::default(), false);
        };
        let mut ev = std::mem::take(&mut self.fusion_events);
        for s in summary
            .track
            .iter()
            .filter(|s| s.t_s > self.last_stride_t_s)
        {
            f.push_stride(s, &mut ev);
        }
        let active = f.is_active();
        let (result, status) = f.finish(&mut ev);
        for e in ev.drain(..) {
            match e {
                LiveFusionEvent::Status(st) => self.outbox.rare(Rare::Fusion(st)),
                LiveFusionEvent::Position(lp) => {
                    self.last_fused_geo = lp.point.geo.or(self.last_fused_geo);
                }
                LiveFusionEvent::Revised(_) => {}
            }
        }
        self.fusion_events = ev;
        if !active {
            return (summary, None, status, false);
        }
        let fused = fused_summary(&summary, &result);
        let learning = serde_json::json!({
            "live_fusion": true,
            "profile_applied": result.profile_applied,
            "gate": result.counts,
            "estimate": result.estimate,
            "anchored": result.frame.is_some(),
            "origin": result.frame.map(|fr| fr.origin),
            "frame": if result.frame.is_some() { "east_north_from_start" } else { "ins_corrected" },
            "ins_distance_m": summary.distance_m,
            "gps_distance_m": result.gps_distance_m,
        });
        (fused, Some(learning), status, true)
    }

    fn on_link_event(&mut self, ev: LinkEvent) {
        match ev {
            LinkEvent::Chunk(c) => {
                let t = self.t_of(c.arrived);
                self.first_arrival.get_or_insert(c.arrived);
                self.last_arrival = Some(c.arrived);
                self.report.notifications += 1;
                self.report.bytes += c.bytes.len() as u64;
                self.decoder.push(&c.bytes);
                self.write(WriterMsg::Frame(t, c.bytes));
                self.drain_decoder(c.arrived);
                self.received.fetch_add(1, Ordering::Release);
            }
            LinkEvent::Connected {
                module, reconnect, ..
            } => {
                if reconnect {
                    let now = Instant::now();
                    let down = self
                        .down_since
                        .take()
                        .map_or(0.0, |d| now.saturating_duration_since(d).as_secs_f64());
                    self.report.reconnects += 1;
                    let down = down * self.time_scale;
                    self.report.downtime_s += down;
                    self.event(
                        self.t_of(now),
                        DecoderEventKind::Reconnect,
                        Some(down),
                        format!("link back after {down:.2} s"),
                    );
                }
                self.state = LinkState::Connected {
                    module_id: module.id,
                    name: module.name,
                };
                self.publish_status();
            }
            LinkEvent::Disconnected { reason, at } => {
                self.report.disconnects += 1;
                self.down_since = Some(at);
                self.event(
                    self.t_of(at),
                    DecoderEventKind::Disconnect,
                    None,
                    reason.clone(),
                );
                self.state = LinkState::Reconnecting { attempt: 0, reason };
                self.publish_status();
            }
            LinkEvent::Reconnecting {
                attempt,
                last_error,
                ..
            } => {
                let reason = match (&self.state, last_error) {
                    (_, Some(e)) => e.to_string(),
                    (LinkState::Reconnecting { reason, .. }, None) => reason.clone(),
                    _ => "link down".to_owned(),
                };
                self.state = LinkState::Reconnecting { attempt, reason };
                self.publish_status();
            }
            LinkEvent::Lost { error } => {
                let now = Instant::now();
                if let Some(d) = self.down_since.take() {
                    self.report.downtime_s +=
                        now.saturating_duration_since(d).as_secs_f64() * self.time_scale;
                }
                self.report.lost = true;
                self.event(
                    self.t_of(now),
                    DecoderEventKind::Other,
                    None,
                    format!("link given up: {error}"),
                );
                self.state = LinkState::Lost {
                    reason: error.to_string(),
                };
                self.publish_status();
            }
        }
    }

    fn drain_decoder(&mut self, arrived: Instant) {
        let t = self.t_of(arrived);
        let mut status_changed = false;
        while let Some(r) = self.decoder.poll() {
            match r {
                Ok(frame) => {
                    self.samples.clear();
                    self.converter.convert(&frame, &mut self.samples);
                    let samples = std::mem::take(&mut self.samples);
                    for s in &samples {
                        self.navigate(s, arrived);
                    }
                    self.samples = samples;
                    self.advance_fusion(arrived);
                }
                Err(e) => {
                    status_changed = true;
                    self.frame_error(t, &e);
                }
            }
        }
        let stats = self.decoder.stats();
        let skipped = stats
            .bytes_skipped
            .saturating_sub(self.last_stats.bytes_skipped);
        if skipped > 0 {
            self.event(
                t,
                DecoderEventKind::Resync,
                Some(skipped as f64),
                format!("{skipped} bytes skipped to resynchronise"),
            );
        }
        self.last_stats = stats;
        if status_changed {
            self.publish_status();
        }
    }

    fn frame_error(&mut self, t: f64, e: &FrameError) {
        tracing::debug!(error = %e, "frame error");
        self.write(WriterMsg::Event(DecoderEvent::from_frame_error(t, e)));
    }

    fn navigate(&mut self, s: &ImuSample, arrived: Instant) {
        let Some(nav) = self.nav.as_mut() else {
            return;
        };
        self.nav_events.clear();
        if let Err(e) = nav.push(s, &mut self.nav_events) {
            tracing::warn!(error = %e, "navigation rejected a sample");
            return;
        }
        self.last_t_s = s.t_s;
        let fusing = self.fusion.as_ref().is_some_and(LiveFusion::is_active);
        let events = std::mem::take(&mut self.nav_events);
        let mut fev = std::mem::take(&mut self.fusion_events);
        for ev in &events {
            match ev {
                NavEvent::Position {
                    t_s,
                    position_m,
                    sigma_m,
                    distance_m,
                } => {
                    if fusing {
                        // Between fused strides: the navigator's motion carried onto the
                        // fused track (core's projection), at the navigator's rate.
                        self.publish_projected(*t_s, *position_m, sigma_m[2], arrived);
                    } else {
                        self.publish_position(
                            PositionUpdate {
                                t_s: *t_s,
                                position_m: *position_m,
                                sigma_m: *sigma_m,
                                distance_m: *distance_m,
                                geo: None,
                            },
                            arrived.into_std(),
                        );
                    }
                }
                NavEvent::Stride(st) => {
                    if let Some(r) = st.record {
                        self.outbox.rare(Rare::Stride(r));
                        if let Some(f) = self.fusion.as_mut() {
                            f.push_stride(&r, &mut fev);
                            self.last_stride_t_s = self.last_stride_t_s.max(r.t_s);
                            self.last_sigma_up_m = r.sigma_m[2];
                        }
                        if fusing {
                            self.publish_projected(r.t_s, r.position_m, r.sigma_m[2], arrived);
                        } else {
                            self.publish_position(
                                PositionUpdate {
                                    t_s: r.t_s,
                                    position_m: r.position_m,
                                    sigma_m: r.sigma_m,
                                    distance_m: st.distance_m,
                                    geo: None,
                                },
                                arrived.into_std(),
                            );
                        }
                    }
                    self.last_steps = st.steps;
                    self.outbox.rare(Rare::Step(StepUpdate {
                        t_s: st.t_s,
                        steps: st.steps,
                    }));
                }
                _ => {}
            }
        }
        if !fev.is_empty() {
            self.publish_fusion(&mut fev, Some(arrived));
        }
        self.fusion_events = fev;
        self.nav_events = events;
    }
}

/// The listener's update for a fused stride, relative to the fused track's start `origin_m`.
fn fused_update(
    p: &FusedPoint,
    origin_m: [f64; 2],
    sigma_up_m: f64,
    distance_m: f64,
) -> PositionUpdate {
    PositionUpdate {
        t_s: p.t_s,
        position_m: [
            p.position_m[0] - origin_m[0],
            p.position_m[1] - origin_m[1],
            p.up_m,
        ],
        sigma_m: [p.sigma_m, p.sigma_m, sigma_up_m],
        distance_m,
        geo: p.geo,
    }
}
