//! What the app hears during a live trip, and how it hears it without slowing recording.
//!
//! The pipeline never waits for the app: it puts updates into an [`Outbox`] (a short mutex
//! section, no I/O) and a dispatcher thread calls the [`TripListener`]. Position updates are
//! coalesced (a slow listener gets the newest one, the ones in between are counted in
//! [`ListenerStats::positions_coalesced`]); steps and link states are rare and all delivered,
//! in order. The trip writer is fed separately and never loses anything.

use plasys_core::GpsFix;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Instant;

/// A position of the walker.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PositionUpdate {
    /// Trip time of the position, s (sample time, from the first sample).
    pub t_s: f64,
    /// Position [east, north, up] from the start, m.
    pub position_m: [f64; 3],
    /// 1-sigma uncertainty [east, north, up], m.
    pub sigma_m: [f64; 3],
    /// Walked distance so far, m: the navigator's (sum of horizontal stride displacements),
    /// or, once the live GPS fusion is active, the fused (corrected) one; either way the
    /// trip's stored distance equals the last one published.
    pub distance_m: f64,
    /// On Earth, once the live GPS fusion has anchored the trip on GPS.
    pub geo: Option<plasys_core::geo::GeoPoint>,
}

/// A body step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepUpdate {
    /// Trip time, s.
    pub t_s: f64,
    /// Body steps so far.
    pub steps: u32,
}

/// The state of the link to the module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum LinkState {
    /// Connected and receiving.
    Connected {
        /// The module's id.
        module_id: String,
        /// Its name, if it advertises one.
        name: Option<String>,
    },
    /// The link dropped; the trip goes on and reconnection is under way.
    Reconnecting {
        /// 1-based attempt since the drop.
        attempt: u32,
        /// Why the link is down (or why the last attempt failed), for people.
        reason: String,
    },
    /// The link is given up (the trip is still recorded up to here; stop it to finalise).
    Lost {
        /// Why, for people.
        reason: String,
    },
}

/// Link state with the data quality counters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkStatus {
    /// Connection state.
    pub state: LinkState,
    /// Samples known lost so far (sequence gaps), count.
    pub lost_samples: u64,
    /// Frames rejected as corrupt so far (CRC, header), count.
    pub corrupt_frames: u64,
    /// Time without samples so far (disconnects and large gaps), s.
    pub gap_s: f64,
}

/// Receives a live trip's updates. Called from one dispatcher thread, never from the
/// recording pipeline; a slow implementation only delays (and coalesces) its own updates.
pub trait TripListener: Send + Sync + 'static {
    /// A new position (coalesced when the listener is slower than the updates).
    fn on_position(&self, update: PositionUpdate);
    /// A body step.
    fn on_step(&self, step: StepUpdate);
    /// The link changed state or lost samples.
    fn on_link_status(&self, status: LinkStatus);
    /// A GPS fix the app passed in, as it goes to the trip writer (in order; default: ignored).
    fn on_gps_fix(&self, fix: GpsFix) {
        let _ = fix;
    }
    /// A stride with its record, as the navigator published it (every one, in order; for
    /// consumers that learn from strides, e.g. the calibration walk; default: ignored).
    fn on_stride(&self, stride: plasys_core::nav::StrideRecord) {
        let _ = stride;
    }
    /// The live GPS fusion's phase or gate counts changed (in order; default: ignored).
    fn on_fusion_status(&self, status: plasys_core::learn::LiveFusionStatus) {
        let _ = status;
    }
}

/// A listener that ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoListener;

impl TripListener for NoListener {
    fn on_position(&self, _update: PositionUpdate) {}
    fn on_step(&self, _step: StepUpdate) {}
    fn on_link_status(&self, _status: LinkStatus) {}
}

/// Delivery statistics of the listener path.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ListenerStats {
    /// Position updates delivered.
    pub positions_delivered: u64,
    /// Position updates replaced by a newer one before the listener took them.
    pub positions_coalesced: u64,
    /// Latency from the notification's arrival to the listener's `on_position` call, µs,
    /// median (0 when no position was delivered).
    pub latency_p50_us: u64,
    /// The same, 99th percentile.
    pub latency_p99_us: u64,
    /// The same, maximum.
    pub latency_max_us: u64,
    /// Latency from the notification's arrival to the update being queued for the listener
    /// (decoding and navigation only, without the wake-up of the listener's thread), µs, p50.
    pub pipeline_p50_us: u64,
    /// The same, 99th percentile.
    pub pipeline_p99_us: u64,
}

pub(crate) enum Rare {
    Step(StepUpdate),
    Link(LinkStatus),
    Gps(GpsFix),
    Stride(plasys_core::nav::StrideRecord),
    Fusion(plasys_core::learn::LiveFusionStatus),
}

#[derive(Default)]
struct Inner {
    rare: VecDeque<Rare>,
    position: Option<(PositionUpdate, Instant)>,
    closed: bool,
    coalesced: u64,
    pipeline_us: Vec<u32>,
}

/// The pipeline's side of the listener path.
#[derive(Clone)]
pub(crate) struct Outbox {
    inner: Arc<(Mutex<Inner>, Condvar)>,
}

fn lock(m: &Mutex<Inner>) -> MutexGuard<'_, Inner> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Outbox {
    /// Starts the dispatcher thread for `listener`.
    pub(crate) fn start(listener: Arc<dyn TripListener>) -> (Outbox, Dispatcher) {
        let inner = Arc::new((Mutex::new(Inner::default()), Condvar::new()));
        let outbox = Outbox {
            inner: Arc::clone(&inner),
        };
        let thread = std::thread::Builder::new()
            .name("plasys-listener".to_owned())
            .spawn(move || dispatch(&inner, listener.as_ref()));
        let thread = match thread {
            Ok(t) => Some(t),
            Err(e) => {
                tracing::error!(error = %e, "could not start the listener thread; updates dropped");
                None
            }
        };
        (outbox, Dispatcher { thread })
    }

    /// A position; replaces one the listener has not taken yet. `arrived`: when the
    /// notification that completed it arrived.
    pub(crate) fn position(&self, update: PositionUpdate, arrived: Instant) {
        let queued_us = u32::try_from(arrived.elapsed().as_micros()).unwrap_or(u32::MAX);
        let (m, cv) = &*self.inner;
        let mut g = lock(m);
        g.pipeline_us.push(queued_us);
        if g.position.replace((update, arrived)).is_some() {
            g.coalesced += 1;
        }
        drop(g);
        cv.notify_one();
    }

    /// A step or link status (kept, in order).
    pub(crate) fn rare(&self, ev: Rare) {
        let (m, cv) = &*self.inner;
        lock(m).rare.push_back(ev);
        cv.notify_one();
    }

    /// No more updates: the dispatcher delivers what is queued and ends.
    pub(crate) fn close(&self) {
        let (m, cv) = &*self.inner;
        lock(m).closed = true;
        cv.notify_one();
    }
}

/// What the dispatcher saw: delivery latencies (µs), positions coalesced, pipeline latencies (µs).
type Delivered = (Vec<u32>, u64, Vec<u32>);

/// The dispatcher thread; [`Dispatcher::join`] returns its statistics.
pub(crate) struct Dispatcher {
    thread: Option<std::thread::JoinHandle<Delivered>>,
}

impl Dispatcher {
    /// Waits for the dispatcher to deliver what is queued (after [`Outbox::close`]).
    pub(crate) fn join(self, outbox: &Outbox) -> ListenerStats {
        outbox.close();
        let (mut latencies, coalesced, mut pipeline) =
            match self.thread.map(std::thread::JoinHandle::join) {
                Some(Ok(r)) => r,
                Some(Err(_)) => {
                    tracing::error!("the trip listener panicked; its updates stopped");
                    (Vec::new(), 0, Vec::new())
                }
                None => (Vec::new(), 0, Vec::new()),
            };
        latencies.sort_unstable();
        pipeline.sort_unstable();
        ListenerStats {
            positions_delivered: latencies.len() as u64,
            positions_coalesced: coalesced,
            latency_p50_us: percentile(&latencies, 0.5),
            latency_p99_us: percentile(&latencies, 0.99),
            latency_max_us: latencies.last().copied().map_or(0, u64::from),
            pipeline_p50_us: percentile(&pipeline, 0.5),
            pipeline_p99_us: percentile(&pipeline, 0.99),
        }
    }
}

/// The `p` quantile (nearest rank) of sorted values, 0 when empty.
fn percentile(sorted: &[u32], p: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted.get(i).copied().map_or(0, u64::from)
}

fn dispatch(inner: &(Mutex<Inner>, Condvar), listener: &dyn TripListener) -> Delivered {
    let (m, cv) = inner;
    let mut latencies: Vec<u32> = Vec::new();
    loop {
        let (rare, position, closed) = {
            let mut g = lock(m);
            while g.rare.is_empty() && g.position.is_none() && !g.closed {
                g = cv
                    .wait(g)
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
            }
            (std::mem::take(&mut g.rare), g.position.take(), g.closed)
        };
        // The newest position first: it is what the map shows and what the latency target is
        // about, and a batch of rare updates (a step, a stride, a fusion status) would
        // otherwise delay it by their listener calls (through JNA, up to a few hundred µs
        // each). The rare updates keep their own order.
        if let Some((p, arrived)) = position {
            let us = arrived.elapsed().as_micros();
            latencies.push(u32::try_from(us).unwrap_or(u32::MAX));
            listener.on_position(p);
        }
        for ev in rare {
            match ev {
                Rare::Step(s) => listener.on_step(s),
                Rare::Link(l) => listener.on_link_status(l),
                Rare::Gps(f) => listener.on_gps_fix(f),
                Rare::Stride(r) => listener.on_stride(r),
                Rare::Fusion(f) => listener.on_fusion_status(f),
            }
        }
        if closed {
            let g = lock(m);
            if g.rare.is_empty() && g.position.is_none() {
                let mut g = g;
                let pipeline = std::mem::take(&mut g.pipeline_us);
                return (latencies, g.coalesced, pipeline);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::time::Duration;

    #[derive(Default)]
    struct Slow {
        positions: Mutex<Vec<f64>>,
        steps: AtomicU32,
    }
    impl TripListener for Slow {
        fn on_position(&self, u: PositionUpdate) {
            std::thread::sleep(Duration::from_millis(20));
            lock_vec(&self.positions).push(u.t_s);
        }
        fn on_step(&self, _s: StepUpdate) {
            self.steps.fetch_add(1, Ordering::SeqCst);
        }
        fn on_link_status(&self, _l: LinkStatus) {}
    }
    fn lock_vec(m: &Mutex<Vec<f64>>) -> MutexGuard<'_, Vec<f64>> {
        m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    #[test]
    fn slow_listener_gets_coalesced_positions_and_every_step_without_blocking_the_producer() {
        let slow = Arc::new(Slow::default());
        let (outbox, dispatcher) = Outbox::start(slow.clone());
        let t0 = Instant::now();
        for i in 0..500 {
            let p = PositionUpdate {
                t_s: f64::from(i),
                position_m: [0.0; 3],
                sigma_m: [0.0; 3],
                distance_m: 0.0,
                geo: None,
            };
            outbox.position(p, Instant::now());
            if i % 10 == 0 {
                outbox.rare(Rare::Step(StepUpdate {
                    t_s: f64::from(i),
                    steps: i / 10,
                }));
            }
        }
        // 500 updates into a 20 ms/update listener: the producer did not wait for it.
        assert!(
            t0.elapsed() < Duration::from_millis(500),
            "{:?}",
            t0.elapsed()
        );
        let stats = dispatcher.join(&outbox);
        let got = lock_vec(&slow.positions).clone();
        assert_eq!(slow.steps.load(Ordering::SeqCst), 50);
        assert_eq!(
            got.last(),
            Some(&499.0),
            "the newest position is always delivered"
        );
        assert!(got.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(stats.positions_delivered + stats.positions_coalesced, 500);
        assert!(stats.positions_coalesced > 400, "{stats:?}");
    }
}
