//! A whole live trip on the simulated shoe module: what `plasys demo`, `plasys record
//! --simulate` and the tests run, with no hardware.

use crate::error::PlasysError as ApiError;
use crate::listener::{NoListener, TripListener};
use crate::session::{LiveSession, SessionConfig, TripResult};
use plasys_core::link::simulated::{Faults, SimOptions, SimulatedModule, SimulatedTransport};
use plasys_core::link::ReconnectPolicy;
use plasys_core::nav::NavConfig;
use plasys_core::protocol::DEFAULT_MTU_PAYLOAD;
use plasys_core::sim::{self, Gait, Scenario, SimWalk, WalkSpec};
use plasys_core::GpsFix;
use std::path::Path;
use std::sync::Arc;
use tokio::time::{Duration, Instant};

/// What to simulate and how to deliver it.
#[derive(Clone, Debug)]
pub struct SimulatedTripOptions {
    /// The walk.
    pub scenario: Scenario,
    /// Its length, m.
    pub distance_m: f64,
    /// Gait.
    pub gait: Gait,
    /// Seed of the walk (and, unless set in `faults`, of nothing else).
    pub seed: u64,
    /// Module seconds per real second (1 = real time).
    pub pace: f64,
    /// Faults on the link.
    pub faults: Faults,
    /// Samples per frame the module sends (1..=32).
    pub samples_per_frame: usize,
    /// Notification payload size, bytes (20 with the default ATT MTU).
    pub mtu_payload: usize,
    /// Feed the walk's simulated phone GPS fixes into the trip.
    pub feed_gps: bool,
    /// Feed them only up to this walk time, s (a GPS outage from then on); `None`: all.
    pub gps_until_s: Option<f64>,
    /// The simulated shoe module (its persistent errors and its device id, see
    /// [`plasys_core::sim::WalkSpec::module_seed`]); `None`: a new module from the walk seed.
    pub module_seed: Option<u64>,
    /// Navigation settings.
    pub nav: NavConfig,
}

impl SimulatedTripOptions {
    /// A clean walk of `distance_m` (straight, normal gait) at real pace.
    pub fn new(distance_m: f64, seed: u64) -> Self {
        Self {
            scenario: Scenario::Straight,
            distance_m,
            gait: Gait::Normal,
            seed,
            pace: 1.0,
            faults: Faults::default(),
            samples_per_frame: 4,
            mtu_payload: DEFAULT_MTU_PAYLOAD,
            feed_gps: true,
            gps_until_s: None,
            module_seed: None,
            // The live session aligns the accelerometer to the module's gyroscope lag from
            // its device info (the simulated module is the thesis module: 13.5 ms).
            nav: NavConfig::default(),
        }
    }
}

/// Simulates the walk of `opts` and builds the module that sends it.
///
/// # Errors
/// [`ApiError::InvalidInput`] when the simulator refuses the walk.
pub fn simulated_module(
    opts: &SimulatedTripOptions,
) -> Result<(SimulatedModule, SimWalk), ApiError> {
    let mut spec = WalkSpec::new(opts.scenario, opts.distance_m, opts.gait, opts.seed);
    spec.module_seed = opts.module_seed;
    let walk = sim::simulate(&spec).map_err(|e| ApiError::InvalidInput {
        reason: format!("the simulator refused the walk: {e}"),
    })?;
    let frames = walk.frames(opts.samples_per_frame);
    let module = SimulatedModule::from_frames(
        walk.device_info.clone(),
        &frames,
        opts.samples_per_frame
            .clamp(1, plasys_core::protocol::MAX_SAMPLES_PER_FRAME),
        opts.mtu_payload,
    );
    Ok((module, walk))
}

fn pace_of(opts: &SimulatedTripOptions) -> Result<f64, ApiError> {
    if opts.pace.is_finite() && opts.pace > 0.0 && opts.pace <= 10_000.0 {
        Ok(opts.pace)
    } else {
        Err(ApiError::InvalidInput {
            reason: format!("pace must be in (0, 10000], got {}", opts.pace),
        })
    }
}

/// The reconnect policy in module time (the default policy, scaled by the pace).
pub fn simulated_reconnect_policy(pace: f64) -> ReconnectPolicy {
    let p = ReconnectPolicy::default();
    ReconnectPolicy {
        initial_delay_s: p.initial_delay_s / pace,
        max_delay_s: p.max_delay_s / pace,
        ..p
    }
}

/// A running simulated trip: the session plus the module's progress.
#[derive(Debug)]
pub struct SimulatedSession {
    /// The live session (stop it to finalise).
    pub session: LiveSession,
    progress: plasys_core::link::simulated::SimProgress,
    gps_task: Option<tokio::task::JoinHandle<()>>,
    /// The walk that is being played (ground truth for reports).
    pub walk: SimWalk,
}

impl SimulatedSession {
    /// Starts a simulated trip stored in `db_path`.
    ///
    /// # Errors
    /// Invalid options, simulation, storage or navigation set-up errors.
    pub async fn start(
        db_path: &Path,
        opts: &SimulatedTripOptions,
        listener: Arc<dyn TripListener>,
    ) -> Result<Self, ApiError> {
        let pace = pace_of(opts)?;
        let (module, walk) = simulated_module(opts)?;
        let transport = SimulatedTransport::new(
            module,
            SimOptions {
                pace,
                faults: opts.faults.clone(),
                ..SimOptions::default()
            },
        );
        let progress = transport.progress();
        let mut config = SessionConfig::new(db_path);
        config.nav = opts.nav.clone();
        config.reconnect = simulated_reconnect_policy(pace);
        config.time_scale = pace;
        let session = LiveSession::start(Box::new(transport), config, listener).await?;
        let gps_task = opts.feed_gps.then(|| {
            let until = opts.gps_until_s.unwrap_or(f64::INFINITY);
            let fixes: Vec<GpsFix> = walk
                .gps
                .iter()
                .filter(|f| f.t_s <= until)
                .copied()
                .collect();
            let cmd = session.gps_feeder();
            let start = Instant::now();
            tokio::spawn(async move {
                for fix in fixes {
                    let at = start + plasys_core::link::wait_duration(fix.t_s / pace);
                    tokio::time::sleep_until(at).await;
                    if !cmd.push(fix) {
                        return;
                    }
                }
            })
        });
        Ok(Self {
            session,
            progress,
            gps_task,
            walk,
        })
    }

    /// Resolves when the module has sent its whole walk and the session has processed it.
    pub async fn walk_finished(&mut self) {
        self.walk_waiter().wait().await;
    }

    /// A handle that waits for the end of the walk from another task or thread.
    pub fn walk_waiter(&self) -> WalkWaiter {
        WalkWaiter {
            progress: self.progress.clone(),
            received: self.session.received_counter(),
        }
    }

    /// What the simulated module did (faults applied).
    pub fn module_stats(&self) -> plasys_core::link::simulated::SimStats {
        self.progress.stats()
    }

    /// Stops and finalises the trip.
    ///
    /// # Errors
    /// See [`LiveSession::stop`].
    pub async fn stop(self) -> Result<TripResult, ApiError> {
        if let Some(t) = self.gps_task {
            t.abort();
        }
        self.session.stop().await
    }
}

/// Waits for a simulated walk to be delivered and processed (see
/// [`SimulatedSession::walk_waiter`]).
#[derive(Clone, Debug)]
pub struct WalkWaiter {
    progress: plasys_core::link::simulated::SimProgress,
    received: Arc<std::sync::atomic::AtomicU64>,
}

impl WalkWaiter {
    /// Resolves when the module has sent its whole walk and the session has processed it.
    pub async fn wait(mut self) {
        self.progress.finished().await;
        let delivered = self.progress.stats().delivered;
        // The last notifications may still be on their way through the link task.
        let deadline = Instant::now() + Duration::from_secs(5);
        while self.received.load(std::sync::atomic::Ordering::Acquire) < delivered
            && Instant::now() < deadline
        {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
}

/// Runs a whole simulated trip to its end on the current tokio runtime and stores it.
///
/// # Errors
/// See [`SimulatedSession::start`] and [`LiveSession::stop`].
pub async fn run_simulated_trip_async(
    db_path: &Path,
    opts: &SimulatedTripOptions,
    listener: Arc<dyn TripListener>,
) -> Result<TripResult, ApiError> {
    let mut s = SimulatedSession::start(db_path, opts, listener).await?;
    s.walk_finished().await;
    s.stop().await
}

/// Runs a whole simulated trip (blocking; its own tokio runtime) and stores it in `db_path`.
/// For `plasys demo` and the app's demo mode.
///
/// # Errors
/// See [`run_simulated_trip_async`].
pub fn run_simulated_trip(
    db_path: &Path,
    opts: &SimulatedTripOptions,
) -> Result<TripResult, ApiError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| ApiError::Internal {
            reason: format!("tokio runtime: {e}"),
        })?;
    rt.block_on(run_simulated_trip_async(
        db_path,
        opts,
        Arc::new(NoListener),
    ))
}
