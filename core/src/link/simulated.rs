//! The simulated shoe module: notifications at real or accelerated pace, with faults.
//!
//! A [`SimulatedModule`] is a device info and a list of notifications, each with the module
//! time it is sent at (built from the simulator with [`SimulatedModule::from_frames`]). The
//! [`SimulatedTransport`] plays it through the [`Transport`] abstraction as a real module would:
//! the module's clock starts at the first connection and runs at `pace` times real time (tokio's
//! clock, so tests with paused time run instantly); faults are injected from a seeded RNG
//! ([`Faults`]): lost, corrupted and duplicated notifications, jitter, and disconnects during
//! which the module cannot be reached. Like a real module (`docs/protocol.md`, section 12) it
//! keeps the frames of its last [`SimOptions::backfill_s`] seconds: after a reconnection on
//! which the receiver asks to resume after its last frame ([`Transport::resume_after`]), it
//! replays the frames it still holds, faster than real time, before live frames continue;
//! only what the buffer could not hold is lost.

use super::{Chunk, Connection, ConnectionEvent, LinkError, ModuleInfo, Transport};
use crate::protocol::DeviceInfo;
use futures::future::BoxFuture;
use futures::{FutureExt, StreamExt};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::watch;
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// One notification the module sends, at module time `t_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedNotification {
    /// Module time it is sent at, s from the module's start.
    pub t_s: f64,
    /// The payload.
    pub bytes: Vec<u8>,
}

/// What the simulated module sends.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedModule {
    /// Its device info.
    pub device_info: DeviceInfo,
    /// Its notifications, in the order sent (non-decreasing `t_s`).
    pub notifications: Vec<TimedNotification>,
}

impl SimulatedModule {
    /// A module that sends `frames` (encoded data frames, consecutive, `samples_per_frame`
    /// samples each except maybe the last) at the device info's sample rate: each frame as
    /// soon as its last sample is measured, cut into notifications of at most `mtu_payload`
    /// bytes.
    pub fn from_frames(
        device_info: DeviceInfo,
        frames: &[Vec<u8>],
        samples_per_frame: usize,
        mtu_payload: usize,
    ) -> Self {
        let rate = f64::from(device_info.sample_rate_hz);
        let period_s = if rate.is_finite() && rate > 0.0 {
            1.0 / rate
        } else {
            0.01
        };
        let spf = samples_per_frame.max(1) as f64;
        let mut notifications = Vec::new();
        for (k, frame) in frames.iter().enumerate() {
            let t_s = ((k as f64 + 1.0) * spf - 1.0) * period_s;
            for bytes in frame.chunks(mtu_payload.max(1)) {
                notifications.push(TimedNotification {
                    t_s,
                    bytes: bytes.to_vec(),
                });
            }
        }
        Self {
            device_info,
            notifications,
        }
    }

    /// Module time of the last notification, s (0 when there is none).
    pub fn duration_s(&self) -> f64 {
        self.notifications.last().map_or(0.0, |n| n.t_s)
    }

    /// The id this module is known by: `sim:` and its device id in hex.
    pub fn id(&self) -> String {
        format!("sim:{}", self.device_info.device_id_hex())
    }
}

/// A period during which the module is unreachable.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outage {
    /// Module time the link drops, s.
    pub at_s: f64,
    /// How long the module stays unreachable, s.
    pub for_s: f64,
}

/// Faults to inject. Probabilities are percent per notification.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Faults {
    /// Notifications lost, %.
    pub loss_pct: f64,
    /// Notifications with one byte flipped, %.
    pub corrupt_pct: f64,
    /// Notifications delivered twice, %.
    pub duplicate_pct: f64,
    /// Extra delay of each notification, uniform in 0..=`jitter_s`, s (order is kept, as BLE
    /// keeps it).
    pub jitter_s: f64,
    /// Disconnects.
    pub outages: Vec<Outage>,
    /// Seed of the fault RNG.
    pub seed: u64,
}

/// Options of the simulated transport.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimOptions {
    /// Module time per real second: 1 = real time, 10 = ten times faster. Clamped to
    /// 0.01..=10000.
    pub pace: f64,
    /// Faults to inject.
    pub faults: Faults,
    /// Time a connection attempt takes, module s.
    pub connect_s: f64,
    /// Seconds of frames the module's ring buffer holds for backfill (0: no backfill, what was
    /// sent during a disconnect is lost).
    #[serde(default = "default_backfill_s")]
    pub backfill_s: f64,
}

fn default_backfill_s() -> f64 {
    crate::protocol::backfill::REFERENCE_BUFFER_S
}

/// Module time between two replayed notifications, s: the catch-up after a reconnection runs
/// at 500 notifications/s (a BLE link at a 7.5 ms connection interval carries 4 or more per
/// interval).
pub const REPLAY_NOTIFICATION_S: f64 = 0.002;

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            pace: 1.0,
            faults: Faults::default(),
            connect_s: 0.05,
            backfill_s: default_backfill_s(),
        }
    }
}

/// What the simulated module did (for tests and the demo's report).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimStats {
    /// Notifications delivered (duplicates counted once more each).
    pub delivered: u64,
    /// Lost by the loss fault.
    pub lost: u64,
    /// Lost because the link was down when they were sent.
    pub lost_in_outage: u64,
    /// Delivered with a flipped byte.
    pub corrupted: u64,
    /// Delivered twice.
    pub duplicated: u64,
    /// Disconnects that happened.
    pub disconnects: u32,
    /// Connection attempts refused because the module was unreachable.
    pub refused_connects: u32,
    /// Notifications sent again from the ring buffer after a reconnection (backfill).
    pub backfilled: u64,
}

#[derive(Debug)]
struct State {
    next: usize,
    outage_done: Vec<bool>,
    rng: ChaCha8Rng,
    stats: SimStats,
    last_arrival_s: f64,
    /// Notifications before this index are a replay, paced from `replay_clock_s`.
    replay_end: usize,
    replay_clock_s: f64,
}

/// The frames among a module's notifications: the index of each frame's first notification
/// and its sequence number (read from the frame header; notifications that do not start a
/// frame belong to the one before).
#[derive(Debug, Default)]
struct FrameIndex {
    first_notification: Vec<usize>,
    seq: Vec<u16>,
}

impl FrameIndex {
    fn of(module: &SimulatedModule) -> Self {
        use crate::protocol::frame::SYNC;
        let mut idx = FrameIndex::default();
        for (i, n) in module.notifications.iter().enumerate() {
            let b = &n.bytes;
            if b.len() >= 6 && b[..2] == SYNC {
                idx.first_notification.push(i);
                idx.seq.push(u16::from_le_bytes([b[4], b[5]]));
            }
        }
        idx
    }
}

/// The simulated module behind the [`Transport`] abstraction.
pub struct SimulatedTransport {
    module: Arc<SimulatedModule>,
    frames: FrameIndex,
    resume: Option<u16>,
    opts: SimOptions,
    start: Option<Instant>,
    state: Arc<Mutex<State>>,
    finished_tx: Arc<watch::Sender<bool>>,
    task: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for SimulatedTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimulatedTransport")
            .field("id", &self.module.id())
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    state
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Watches whether the simulated module has sent everything.
#[derive(Clone, Debug)]
pub struct SimProgress {
    finished: watch::Receiver<bool>,
    state: Arc<Mutex<State>>,
}

impl SimProgress {
    /// Resolves once the module has sent its last notification (or the transport is gone).
    pub async fn finished(&mut self) {
        let _ = self.finished.wait_for(|done| *done).await;
    }

    /// What the module did so far.
    pub fn stats(&self) -> SimStats {
        lock(&self.state).stats.clone()
    }
}

impl SimulatedTransport {
    /// A transport playing `module` with `opts`.
    pub fn new(module: SimulatedModule, opts: SimOptions) -> Self {
        let outages = opts.faults.outages.len();
        let state = State {
            next: 0,
            outage_done: vec![false; outages],
            rng: ChaCha8Rng::seed_from_u64(opts.faults.seed),
            stats: SimStats::default(),
            last_arrival_s: 0.0,
            replay_end: 0,
            replay_clock_s: 0.0,
        };
        let (finished_tx, _) = watch::channel(false);
        Self {
            frames: FrameIndex::of(&module),
            resume: None,
            module: Arc::new(module),
            opts,
            start: None,
            state: Arc::new(Mutex::new(state)),
            finished_tx: Arc::new(finished_tx),
            task: None,
        }
    }

    /// A handle to watch progress and statistics.
    pub fn progress(&self) -> SimProgress {
        SimProgress {
            finished: self.finished_tx.subscribe(),
            state: Arc::clone(&self.state),
        }
    }

    fn pace(&self) -> f64 {
        let p = self.opts.pace;
        if p.is_nan() {
            1.0
        } else {
            p.clamp(0.01, 10_000.0)
        }
    }

    async fn connect_once(&mut self) -> Result<Connection, LinkError> {
        self.stop_task();
        let pace = self.pace();
        let connect_s = self.opts.connect_s.max(0.0);
        tokio::time::sleep(super::wait_duration(connect_s / pace)).await;
        let start = *self.start.get_or_insert_with(Instant::now);
        let now_s = start.elapsed().as_secs_f64() * pace;
        let id = self.module.id();
        {
            let mut st = lock(&self.state);
            let unreachable = self
                .opts
                .faults
                .outages
                .iter()
                .any(|o| o.at_s <= now_s && now_s < o.at_s + o.for_s.max(0.0));
            if unreachable {
                st.stats.refused_connects += 1;
                return Err(LinkError::DeviceNotFound { id });
            }
            // Backfill: the frames the ring buffer still holds after the receiver's last one
            // are sent again first (docs/protocol.md, section 12).
            let notes = &self.module.notifications;
            let live_from = notes.partition_point(|n| n.t_s < now_s);
            let mut resume_at = live_from;
            if let (Some(after), true) = (self.resume, self.opts.backfill_s > 0.0) {
                let produced = self
                    .frames
                    .first_notification
                    .partition_point(|&i| i < live_from);
                let held = self.frames.first_notification[..produced]
                    .iter()
                    .rev()
                    .take_while(|&&i| notes[i].t_s > now_s - self.opts.backfill_s)
                    .count();
                let newest = produced.checked_sub(1).map(|k| self.frames.seq[k]);
                let plan = crate::protocol::backfill::plan_resume(newest, held, after);
                if plan.replay > 0 {
                    resume_at = self.frames.first_notification[produced - plan.replay];
                }
                tracing::debug!(
                    after,
                    replay_frames = plan.replay,
                    lost_frames = plan.lost,
                    "simulated module: resume request"
                );
            }
            // What was sent while nobody listened, and is not held, is gone. (A replay may
            // also start before `next`: frames the receiver did not get although they were
            // sent, e.g. lost by the loss fault, are sent again.)
            if resume_at > st.next {
                st.stats.lost_in_outage += (resume_at - st.next) as u64;
            }
            st.next = resume_at;
            st.replay_end = live_from;
            st.replay_clock_s = now_s;
            // Outages already over (e.g. the first connection came late) do not happen.
            for (done, o) in st.outage_done.iter_mut().zip(&self.opts.faults.outages) {
                if o.at_s < now_s {
                    *done = true;
                }
            }
        }
        let (tx, rx) = futures::channel::mpsc::unbounded();
        let task = tokio::spawn(deliver(
            Arc::clone(&self.module),
            self.opts.faults.clone(),
            pace,
            start,
            Arc::clone(&self.state),
            Arc::clone(&self.finished_tx),
            tx,
        ));
        self.task = Some(task);
        Ok(Connection {
            module: ModuleInfo {
                id,
                name: Some("PLASYS simulated module".to_owned()),
            },
            device_info: self.module.device_info.clone(),
            events: rx.boxed(),
        })
    }

    fn stop_task(&mut self) {
        if let Some(t) = self.task.take() {
            t.abort();
        }
    }
}

impl Drop for SimulatedTransport {
    fn drop(&mut self) {
        self.stop_task();
    }
}

async fn sleep_until_module_time(start: Instant, pace: f64, t_s: f64) {
    let wall = super::wait_duration(t_s / pace);
    tokio::time::sleep_until(start + wall).await;
}

fn percent_hit(rng: &mut ChaCha8Rng, pct: f64) -> bool {
    pct > 0.0 && rng.random::<f64>() * 100.0 < pct
}

async fn deliver(
    module: Arc<SimulatedModule>,
    faults: Faults,
    pace: f64,
    start: Instant,
    state: Arc<Mutex<State>>,
    finished: Arc<watch::Sender<bool>>,
    tx: futures::channel::mpsc::UnboundedSender<ConnectionEvent>,
) {
    loop {
        // Decide what happens next without holding the lock across an await.
        let next = {
            let mut st = lock(&state);
            let Some(n) = module.notifications.get(st.next) else {
                break;
            };
            let jitter = if faults.jitter_s > 0.0 {
                st.rng.random::<f64>() * faults.jitter_s
            } else {
                0.0
            };
            let arrival_s = if st.next < st.replay_end {
                st.replay_clock_s += REPLAY_NOTIFICATION_S;
                st.replay_clock_s + jitter
            } else {
                n.t_s + jitter
            }
            .max(st.last_arrival_s);
            let outage = faults
                .outages
                .iter()
                .enumerate()
                .filter(|(i, o)| {
                    !st.outage_done.get(*i).copied().unwrap_or(true) && o.at_s <= arrival_s
                })
                .map(|(i, o)| (i, o.at_s))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, at_s)) = outage {
                if let Some(done) = st.outage_done.get_mut(i) {
                    *done = true;
                }
                Err(at_s)
            } else {
                st.last_arrival_s = arrival_s;
                Ok((arrival_s, n.bytes.clone()))
            }
        };

        match next {
            Err(at_s) => {
                sleep_until_module_time(start, pace, at_s).await;
                lock(&state).stats.disconnects += 1;
                let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
                    reason: format!("simulated disconnect at {at_s:.2} s"),
                });
                return;
            }
            Ok((arrival_s, mut bytes)) => {
                sleep_until_module_time(start, pace, arrival_s).await;
                let mut st = lock(&state);
                if st.next < st.replay_end {
                    st.stats.backfilled += 1;
                }
                st.next += 1;
                if percent_hit(&mut st.rng, faults.loss_pct) {
                    st.stats.lost += 1;
                    continue;
                }
                if !bytes.is_empty() && percent_hit(&mut st.rng, faults.corrupt_pct) {
                    let i = st.rng.random_range(0..bytes.len());
                    let bit = st.rng.random_range(0..8u32);
                    if let Some(b) = bytes.get_mut(i) {
                        *b ^= 1 << bit;
                    }
                    st.stats.corrupted += 1;
                }
                let dup = percent_hit(&mut st.rng, faults.duplicate_pct);
                let arrived = Instant::now();
                st.stats.delivered += 1;
                if dup {
                    st.stats.duplicated += 1;
                    st.stats.delivered += 1;
                }
                drop(st);
                let chunk = Chunk { bytes, arrived };
                if dup
                    && tx
                        .unbounded_send(ConnectionEvent::Chunk(chunk.clone()))
                        .is_err()
                {
                    return;
                }
                if tx.unbounded_send(ConnectionEvent::Chunk(chunk)).is_err() {
                    return;
                }
            }
        }
    }
    finished.send_replace(true);
    // The module idles, connected, until the link is closed.
    std::future::pending::<()>().await;
}

impl Transport for SimulatedTransport {
    fn connect(&mut self) -> BoxFuture<'_, Result<Connection, LinkError>> {
        self.connect_once().boxed()
    }

    fn disconnect(&mut self) -> BoxFuture<'_, ()> {
        self.stop_task();
        futures::future::ready(()).boxed()
    }

    fn resume_after(&mut self, seq: Option<u16>) {
        self.resume = seq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{Link, LinkEvent, ReconnectPolicy};
    use tokio::time::Duration;

    /// 200 notifications, 100 per second, each carrying its index.
    fn module() -> SimulatedModule {
        SimulatedModule {
            device_info: DeviceInfo::thesis_module([7; 8]),
            notifications: (0..200u32)
                .map(|i| TimedNotification {
                    t_s: f64::from(i) * 0.01,
                    bytes: i.to_le_bytes().to_vec(),
                })
                .collect(),
        }
    }

    fn index(bytes: &[u8]) -> u32 {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[..4]);
        u32::from_le_bytes(b)
    }

    struct Run {
        chunks: Vec<(Vec<u8>, Instant)>,
        events: Vec<LinkEvent>,
        stats: SimStats,
        start: Instant,
    }

    async fn run(opts: SimOptions) -> Run {
        let transport = SimulatedTransport::new(module(), opts);
        let mut progress = transport.progress();
        let start = Instant::now();
        let mut link = Link::start(Box::new(transport), ReconnectPolicy::default())
            .await
            .expect("connect");
        let mut chunks = Vec::new();
        let mut events = Vec::new();
        let mut finished = false;
        loop {
            tokio::select! {
                ev = link.next_event() => match ev {
                    Some(LinkEvent::Chunk(c)) => chunks.push((c.bytes, c.arrived)),
                    Some(other) => events.push(other),
                    None => break,
                },
                _ = progress.finished(), if !finished => finished = true,
                // Once everything is sent, what is still queued arrives at once.
                _ = tokio::time::sleep(Duration::from_millis(50)), if finished => break,
            }
        }
        link.stop().await;
        Run {
            chunks,
            events,
            stats: progress.stats(),
            start,
        }
    }

    #[tokio::test(start_paused = true)]
    async fn clean_link_delivers_everything_in_order_at_real_pace() {
        let r = run(SimOptions::default()).await;
        let idx: Vec<u32> = r.chunks.iter().map(|(b, _)| index(b)).collect();
        assert_eq!(idx, (0..200).collect::<Vec<_>>());
        // Real pace: the last one (module time 1.99 s) arrives about 2 s after the start.
        let last = r.chunks.last().map(|c| c.1 - r.start).unwrap_or_default();
        assert!((last.as_secs_f64() - 2.04).abs() < 0.02, "{last:?}");
        assert_eq!(r.stats.delivered, 200);
    }

    #[tokio::test(start_paused = true)]
    async fn accelerated_pace_is_faster() {
        let r = run(SimOptions {
            pace: 10.0,
            ..SimOptions::default()
        })
        .await;
        let last = r.chunks.last().map(|c| c.1 - r.start).unwrap_or_default();
        assert!((last.as_secs_f64() - 0.204).abs() < 0.01, "{last:?}");
    }

    #[tokio::test(start_paused = true)]
    async fn outage_drops_the_link_loses_its_notifications_and_recovers() {
        let r = run(SimOptions {
            faults: Faults {
                outages: vec![Outage {
                    at_s: 0.5,
                    for_s: 0.6,
                }],
                ..Faults::default()
            },
            ..SimOptions::default()
        })
        .await;
        let idx: Vec<u32> = r.chunks.iter().map(|(b, _)| index(b)).collect();
        // Nothing sent during the outage (module time 0.50..1.10 s) arrives; the rest does,
        // in order.
        assert!(idx.iter().all(|&i| !(50..110).contains(&i)), "{idx:?}");
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(idx.first(), Some(&0));
        assert_eq!(idx.last(), Some(&199));
        assert_eq!(r.stats.disconnects, 1);
        assert!(r.stats.refused_connects >= 1, "{:?}", r.stats);
        assert_eq!(r.stats.delivered + r.stats.lost_in_outage, 200);
        // Backoff 0.25, 0.5: the link is back within about one backoff step of the outage end.
        assert!(
            r.stats.lost_in_outage >= 60 && r.stats.lost_in_outage <= 90,
            "{:?}",
            r.stats
        );
        assert!(matches!(
            r.events.first(),
            Some(LinkEvent::Connected {
                reconnect: false,
                ..
            })
        ));
        assert!(r
            .events
            .iter()
            .any(|e| matches!(e, LinkEvent::Disconnected { .. })));
        assert!(r.events.iter().any(|e| matches!(
            e,
            LinkEvent::Connected {
                reconnect: true,
                ..
            }
        )));
    }

    /// 50 frames of 10 samples at 100 Hz (5 s), one notification each.
    fn framed_module() -> SimulatedModule {
        use crate::protocol::{Encoder, RawSample};
        let mut enc = Encoder::new(100.0).with_samples_per_frame(10);
        let frames: Vec<Vec<u8>> = (0..50u64)
            .map(|k| {
                let samples: Vec<RawSample> = (0..10)
                    .map(|i| RawSample {
                        accel: [0, 0, 256],
                        gyro: [(k * 10 + i) as i16, 0, 0],
                        fsr_heel: 0,
                        fsr_toe: 0,
                    })
                    .collect();
                enc.encode(k * 100_000, &samples)
            })
            .collect();
        SimulatedModule::from_frames(DeviceInfo::thesis_module([7; 8]), &frames, 10, 244)
    }

    async fn run_framed(opts: SimOptions) -> (Vec<u16>, crate::protocol::DecoderStats, SimStats) {
        let transport = SimulatedTransport::new(framed_module(), opts);
        let mut progress = transport.progress();
        let mut link = Link::start(Box::new(transport), ReconnectPolicy::default())
            .await
            .expect("connect");
        let mut dec = crate::protocol::Decoder::with_sample_rate(100.0);
        let mut seqs = Vec::new();
        let mut finished = false;
        loop {
            tokio::select! {
                ev = link.next_event() => match ev {
                    Some(LinkEvent::Chunk(c)) => {
                        dec.push(&c.bytes);
                        while let Some(r) = dec.poll() {
                            if let Ok(f) = r {
                                seqs.push(f.seq);
                            }
                        }
                    }
                    Some(_) => {}
                    None => break,
                },
                _ = progress.finished(), if !finished => finished = true,
                _ = tokio::time::sleep(Duration::from_millis(50)), if finished => break,
            }
        }
        link.stop().await;
        (seqs, dec.stats(), progress.stats())
    }

    #[tokio::test(start_paused = true)]
    async fn a_disconnect_shorter_than_the_buffer_loses_nothing() {
        let outage = Faults {
            outages: vec![Outage {
                at_s: 1.5,
                for_s: 1.0,
            }],
            ..Faults::default()
        };
        let (seqs, dec, stats) = run_framed(SimOptions {
            faults: outage.clone(),
            ..SimOptions::default()
        })
        .await;
        assert_eq!(seqs, (0..50).collect::<Vec<u16>>(), "{stats:?}");
        assert_eq!(dec.gaps, 0);
        assert_eq!(stats.disconnects, 1);
        assert_eq!(stats.lost_in_outage, 0, "{stats:?}");
        assert!(stats.backfilled >= 10, "{stats:?}");
        // Without backfill the same outage loses its frames, reported as a gap.
        let (seqs, dec, stats) = run_framed(SimOptions {
            faults: outage,
            backfill_s: 0.0,
            ..SimOptions::default()
        })
        .await;
        assert!(seqs.len() <= 40, "{}", seqs.len());
        assert_eq!(dec.gaps, 1);
        assert_eq!(stats.backfilled, 0);
    }

    #[tokio::test(start_paused = true)]
    async fn a_disconnect_longer_than_the_buffer_loses_only_what_it_could_not_hold() {
        let (seqs, dec, stats) = run_framed(SimOptions {
            faults: Faults {
                outages: vec![Outage {
                    at_s: 1.0,
                    for_s: 2.0,
                }],
                ..Faults::default()
            },
            backfill_s: 0.5,
            ..SimOptions::default()
        })
        .await;
        // Down from 1.0 s to at least 3.0 s (back within a backoff step): about 20-25 frames
        // produced meanwhile, 5 of them (0.5 s) held and replayed.
        let lost = 50 - seqs.len() as u64;
        assert_eq!(dec.gaps, 1);
        assert_eq!(dec.lost_samples, lost * 10);
        assert!((14..=22).contains(&lost), "{lost} frames lost, {stats:?}");
        assert!((5..=6).contains(&stats.backfilled), "{stats:?}");
        assert!(seqs.windows(2).all(|w| w[1] > w[0]));
    }

    #[tokio::test(start_paused = true)]
    async fn a_policy_limit_gives_the_link_up_with_the_last_error() {
        let transport = SimulatedTransport::new(
            module(),
            SimOptions {
                faults: Faults {
                    outages: vec![Outage {
                        at_s: 0.5,
                        for_s: 10.0,
                    }],
                    ..Faults::default()
                },
                ..SimOptions::default()
            },
        );
        let policy = ReconnectPolicy {
            give_up_after_s: Some(1.0),
            ..ReconnectPolicy::default()
        };
        let mut link = Link::start(Box::new(transport), policy)
            .await
            .expect("connect");
        let mut events = Vec::new();
        while let Some(ev) = link.next_event().await {
            if !matches!(ev, LinkEvent::Chunk(_)) {
                events.push(ev);
            }
        }
        // Connected, Disconnected, some attempts, then Lost with the module's absence.
        assert!(matches!(events.first(), Some(LinkEvent::Connected { .. })));
        assert!(
            matches!(
                events.last(),
                Some(LinkEvent::Lost {
                    error: LinkError::DeviceNotFound { .. }
                })
            ),
            "{events:?}"
        );
        let attempts = events
            .iter()
            .filter(|e| matches!(e, LinkEvent::Reconnecting { .. }))
            .count();
        assert!((2..=5).contains(&attempts), "{attempts} attempts");
        link.stop().await;
    }

    #[tokio::test(start_paused = true)]
    async fn loss_corruption_duplicates_and_jitter_are_applied_and_counted() {
        let r = run(SimOptions {
            faults: Faults {
                loss_pct: 10.0,
                corrupt_pct: 10.0,
                duplicate_pct: 10.0,
                jitter_s: 0.03,
                seed: 42,
                ..Faults::default()
            },
            ..SimOptions::default()
        })
        .await;
        let s = &r.stats;
        assert!(s.lost >= 8 && s.lost <= 35, "{s:?}");
        assert!(s.corrupted >= 5 && s.duplicated >= 5, "{s:?}");
        assert_eq!(r.chunks.len() as u64, s.delivered);
        assert_eq!(s.delivered, 200 - s.lost + s.duplicated);
        // Arrival order is kept despite jitter.
        assert!(r.chunks.windows(2).all(|w| w[0].1 <= w[1].1));
        // Same seed, same faults.
        let again = run(SimOptions {
            faults: Faults {
                loss_pct: 10.0,
                corrupt_pct: 10.0,
                duplicate_pct: 10.0,
                jitter_s: 0.03,
                seed: 42,
                ..Faults::default()
            },
            ..SimOptions::default()
        })
        .await;
        assert_eq!(&again.stats, s);
    }
}
