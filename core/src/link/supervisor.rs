//! Driving a transport through a live trip: connect, forward, detect drops, reconnect.

use super::{Chunk, Connection, ConnectionEvent, LinkError, ModuleInfo, Transport};
use crate::protocol::{Decoder, DeviceInfo};
use futures::StreamExt;
use serde::{Deserialize, Serialize};
use tokio::sync::{mpsc, oneshot};
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// How to reconnect after the link dropped: exponential backoff, optionally giving up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReconnectPolicy {
    /// Wait before the first attempt, s.
    pub initial_delay_s: f64,
    /// Each further wait is this many times the previous one.
    pub factor: f64,
    /// Longest wait between attempts, s.
    pub max_delay_s: f64,
    /// Give up when the link has been down this long, s (`None`: try while the trip is live).
    pub give_up_after_s: Option<f64>,
}

impl Default for ReconnectPolicy {
    /// 0.1 s, doubling, at most 0.5 s apart, never giving up while the trip is live: every
    /// second without the link is a second of walk that cannot be navigated, so a live trip
    /// retries often (each attempt is cheap next to the trip's radio use).
    fn default() -> Self {
        Self {
            initial_delay_s: 0.1,
            factor: 2.0,
            max_delay_s: 0.5,
            give_up_after_s: None,
        }
    }
}

impl ReconnectPolicy {
    /// The wait before attempt `attempt` (1-based), s. Non-finite or negative settings are
    /// treated as 0 (retry at once), never as a panic.
    pub fn delay_s(&self, attempt: u32) -> f64 {
        let exp = i32::try_from(attempt.saturating_sub(1)).unwrap_or(i32::MAX);
        let d = self.initial_delay_s * self.factor.powi(exp);
        let d = d.min(self.max_delay_s);
        if d.is_finite() && d > 0.0 {
            d
        } else if self.max_delay_s.is_finite() && self.max_delay_s > 0.0 && d.is_infinite() {
            self.max_delay_s
        } else {
            0.0
        }
    }
}

/// What a live link reports, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkEvent {
    /// (Re)connected to the trip's module.
    Connected {
        /// Which module.
        module: ModuleInfo,
        /// Its device info as read now.
        device_info: DeviceInfo,
        /// True for a reconnection after a drop.
        reconnect: bool,
    },
    /// A notification of the data characteristic.
    Chunk(Chunk),
    /// The link dropped; reconnection starts.
    Disconnected {
        /// Why, as far as the platform says.
        reason: String,
        /// When the drop was noticed.
        at: Instant,
    },
    /// A reconnection attempt is about to be made after `delay_s`.
    Reconnecting {
        /// 1-based attempt number since the drop.
        attempt: u32,
        /// Wait before this attempt, s.
        delay_s: f64,
        /// Why the previous attempt failed, if there was one.
        last_error: Option<LinkError>,
    },
    /// The link is given up for good (the policy's limit, or the module is no longer
    /// acceptable); no further events follow.
    Lost {
        /// The last error.
        error: LinkError,
    },
}

/// A transport driven through a live trip. Events come from [`Link::next_event`]; the link
/// keeps reconnecting until [`Link::stop`] (or the policy gives up).
pub struct Link {
    events: mpsc::Receiver<LinkEvent>,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<()>,
    module: ModuleInfo,
    device_info: DeviceInfo,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("module", &self.module)
            .finish_non_exhaustive()
    }
}

/// Capacity of the event channel. The consumer (the session's pipeline task) is fast; when it
/// lags, the forwarder waits and the platform buffers: chunks are never dropped here.
const EVENT_CAPACITY: usize = 4096;

impl Link {
    /// Connects once (errors are returned as they are, for the UI to show) and then keeps the
    /// link up in a background task on the current tokio runtime.
    ///
    /// # Errors
    /// The first connection attempt's [`LinkError`].
    pub async fn start(
        mut transport: Box<dyn Transport>,
        policy: ReconnectPolicy,
    ) -> Result<Self, LinkError> {
        let conn = transport.connect().await?;
        let module = conn.module.clone();
        let device_info = conn.device_info.clone();
        let (tx, rx) = mpsc::channel(EVENT_CAPACITY);
        let (stop_tx, stop_rx) = oneshot::channel();
        // The first Connected event goes in before the task starts, so it is always first.
        let _ = tx.try_send(LinkEvent::Connected {
            module: module.clone(),
            device_info: device_info.clone(),
            reconnect: false,
        });
        let task = tokio::spawn(run(transport, conn, policy, tx, stop_rx));
        Ok(Self {
            events: rx,
            stop: Some(stop_tx),
            task,
            module,
            device_info,
        })
    }

    /// The module the trip is with.
    pub fn module(&self) -> &ModuleInfo {
        &self.module
    }

    /// Its device info as read at the first connection.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.device_info
    }

    /// The next event; `None` once the link is stopped or lost.
    pub async fn next_event(&mut self) -> Option<LinkEvent> {
        self.events.recv().await
    }

    /// Stops reconnecting, disconnects and waits for the background task to end.
    pub async fn stop(mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        self.events.close();
        if let Err(e) = (&mut self.task).await {
            tracing::warn!(error = %e, "link task ended abnormally");
        }
    }
}

enum Outcome {
    Stopped,
    Dropped(String),
}

/// The sequence number of the last good frame forwarded: what a reconnection asks the module
/// to resume after.
struct SeqTracker {
    decoder: Decoder,
    last_seq: Option<u16>,
}

impl SeqTracker {
    fn new(info: &DeviceInfo) -> Self {
        Self {
            decoder: Decoder::for_device(info),
            last_seq: None,
        }
    }

    fn push(&mut self, bytes: &[u8]) {
        self.decoder.push(bytes);
        while let Some(r) = self.decoder.poll() {
            if let Ok(frame) = r {
                self.last_seq = Some(frame.seq);
            }
        }
    }
}

async fn forward(
    conn: &mut Connection,
    tx: &mpsc::Sender<LinkEvent>,
    stop_rx: &mut oneshot::Receiver<()>,
    seq: &mut SeqTracker,
) -> Outcome {
    loop {
        tokio::select! {
            _ = &mut *stop_rx => return Outcome::Stopped,
            ev = conn.events.next() => match ev {
                Some(ConnectionEvent::Chunk(c)) => {
                    seq.push(&c.bytes);
                    if tx.send(LinkEvent::Chunk(c)).await.is_err() {
                        return Outcome::Stopped;
                    }
                }
                Some(ConnectionEvent::Disconnected { reason }) => return Outcome::Dropped(reason),
                None => return Outcome::Dropped("the connection's event stream ended".to_owned()),
            }
        }
    }
}

fn is_permanent(e: &LinkError) -> bool {
    matches!(
        e,
        LinkError::NotAPlasysModule { .. } | LinkError::DifferentModule { .. }
    )
}

async fn run(
    mut transport: Box<dyn Transport>,
    mut conn: Connection,
    policy: ReconnectPolicy,
    tx: mpsc::Sender<LinkEvent>,
    mut stop_rx: oneshot::Receiver<()>,
) {
    let trip_device = conn.device_info.device_id;
    let mut seq = SeqTracker::new(&conn.device_info);
    loop {
        let reason = match forward(&mut conn, &tx, &mut stop_rx, &mut seq).await {
            Outcome::Stopped => {
                transport.disconnect().await;
                return;
            }
            Outcome::Dropped(reason) => reason,
        };
        let down_since = Instant::now();
        tracing::info!(%reason, "link dropped; reconnecting");
        if tx
            .send(LinkEvent::Disconnected {
                reason,
                at: down_since,
            })
            .await
            .is_err()
        {
            transport.disconnect().await;
            return;
        }
        let mut last_error: Option<LinkError> = None;
        let mut attempt = 0u32;
        conn = loop {
            attempt = attempt.saturating_add(1);
            let delay_s = policy.delay_s(attempt);
            if let Some(limit) = policy.give_up_after_s {
                if down_since.elapsed().as_secs_f64() + delay_s > limit {
                    let error = last_error.unwrap_or(LinkError::Disconnected {
                        operation: "the trip".to_owned(),
                    });
                    let _ = tx.send(LinkEvent::Lost { error }).await;
                    transport.disconnect().await;
                    return;
                }
            }
            let ev = LinkEvent::Reconnecting {
                attempt,
                delay_s,
                last_error: last_error.clone(),
            };
            if tx.send(ev).await.is_err() {
                return;
            }
            tokio::select! {
                _ = &mut stop_rx => { transport.disconnect().await; return; }
                _ = tokio::time::sleep(super::wait_duration(delay_s)) => {}
            }
            transport.resume_after(seq.last_seq);
            let result = tokio::select! {
                _ = &mut stop_rx => None,
                r = transport.connect() => Some(r),
            };
            let Some(result) = result else {
                transport.disconnect().await;
                return;
            };
            match result {
                Ok(c) if c.device_info.device_id != trip_device => {
                    let error = LinkError::DifferentModule {
                        expected: hex(&trip_device),
                        got: c.device_info.device_id_hex(),
                    };
                    transport.disconnect().await;
                    let _ = tx.send(LinkEvent::Lost { error }).await;
                    return;
                }
                Ok(c) => break c,
                Err(e) if is_permanent(&e) => {
                    let _ = tx.send(LinkEvent::Lost { error: e }).await;
                    transport.disconnect().await;
                    return;
                }
                Err(e) => {
                    tracing::debug!(attempt, error = %e, "reconnection attempt failed");
                    last_error = Some(e);
                }
            }
        };
        tracing::info!(attempt, "link back");
        let ev = LinkEvent::Connected {
            module: conn.module.clone(),
            device_info: conn.device_info.clone(),
            reconnect: true,
        };
        if tx.send(ev).await.is_err() {
            transport.disconnect().await;
            return;
        }
    }
}

fn hex(id: &[u8; 8]) -> String {
    id.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let p = ReconnectPolicy::default();
        let d: Vec<f64> = (1..=7).map(|a| p.delay_s(a)).collect();
        assert_eq!(d, vec![0.1, 0.2, 0.4, 0.5, 0.5, 0.5, 0.5]);
        assert_eq!(p.delay_s(u32::MAX), 0.5);
    }

    #[test]
    fn nonsense_policy_does_not_panic() {
        let p = ReconnectPolicy {
            initial_delay_s: f64::NAN,
            factor: -3.0,
            max_delay_s: f64::INFINITY,
            give_up_after_s: None,
        };
        for a in [0, 1, 2, 1000, u32::MAX] {
            let d = p.delay_s(a);
            assert!(d.is_finite() && d >= 0.0, "attempt {a}: {d}");
            let _ = crate::link::wait_duration(d);
        }
        let huge = ReconnectPolicy {
            initial_delay_s: 1e300,
            factor: 1e300,
            max_delay_s: 1e308,
            give_up_after_s: None,
        };
        assert_eq!(
            crate::link::wait_duration(huge.delay_s(3)).as_secs_f64(),
            crate::link::MAX_WAIT_S
        );
        assert_eq!(crate::link::wait_duration(f64::NAN).as_secs_f64(), 0.0);
        assert_eq!(crate::link::wait_duration(-1.0).as_secs_f64(), 0.0);
    }
}
