//! The live link to the shoe module (feature `ble`): the only I/O in this crate.
//!
//! Everything above the link (the live session in the facade, the CLI) sees only the
//! [`Transport`] abstraction:
//!
//! - [`Transport::connect`] makes one connection attempt and hands back a [`Connection`]:
//!   which module it is ([`ModuleInfo`]), what it says about itself ([`DeviceInfo`]) and a
//!   stream of [`ConnectionEvent`]s (notification [`Chunk`]s, then one `Disconnected`).
//! - [`Link::start`] drives a transport for a live trip: it connects, forwards chunks, detects
//!   disconnects and reconnects with exponential backoff ([`ReconnectPolicy`]) until stopped,
//!   reporting [`LinkEvent`]s. It follows the sequence numbers of the frames it forwards, and
//!   on every reconnection asks the module to resend what it holds after the last one
//!   ([`Transport::resume_after`], backfill).
//!
//! Two transports implement it: [`ble::BleTransport`] (btleplug; BlueZ on Linux, CoreBluetooth,
//! WinRT, Android) and [`simulated::SimulatedTransport`] (the simulator's frames at real or
//! accelerated pace with injectable faults). Only modules that expose the PLASYS service and a
//! supported protocol version are accepted ([`LinkError::NotAPlasysModule`]).

pub mod ble;
mod error;
pub mod ids;
pub mod simulated;
mod supervisor;

pub use error::{LinkError, NotPlasysReason};
pub use supervisor::{Link, LinkEvent, ReconnectPolicy};

use crate::protocol::DeviceInfo;
use futures::future::BoxFuture;
use futures::stream::BoxStream;
use serde::{Deserialize, Serialize};
use tokio::time::Instant;

/// Which module a connection is with.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModuleInfo {
    /// The id the app remembers a paired module by: the BLE address on Linux and Android
    /// (`AA:BB:CC:DD:EE:FF`), the platform's peripheral id elsewhere, `sim:<hex>` for the
    /// simulated module.
    pub id: String,
    /// The advertised name, if any.
    pub name: Option<String>,
}

/// One module found by a scan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FoundModule {
    /// The id to connect to (see [`ModuleInfo::id`]).
    pub id: String,
    /// The advertised name, if any.
    pub name: Option<String>,
    /// Received signal strength, dBm, if the platform reports it.
    pub rssi_dbm: Option<i16>,
}

/// One BLE notification as it arrived.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    /// The notification's payload, as received.
    pub bytes: Vec<u8>,
    /// When it arrived (tokio's monotonic clock; used for latency and gap measurement).
    pub arrived: Instant,
}

/// What a live connection reports.
#[derive(Clone, Debug, PartialEq)]
pub enum ConnectionEvent {
    /// A notification of the data characteristic.
    Chunk(Chunk),
    /// The link dropped; the stream ends after this.
    Disconnected {
        /// Why, as far as the platform says (no personal data).
        reason: String,
    },
}

/// A live connection with a verified PLASYS module.
pub struct Connection {
    /// Which module.
    pub module: ModuleInfo,
    /// The module's device info, read and decoded at connect.
    pub device_info: DeviceInfo,
    /// Notifications, then one [`ConnectionEvent::Disconnected`]; the stream ends when the link
    /// is gone (also without a `Disconnected` if the platform vanished).
    pub events: BoxStream<'static, ConnectionEvent>,
}

impl std::fmt::Debug for Connection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Connection")
            .field("module", &self.module)
            .field("device_info", &self.device_info)
            .finish_non_exhaustive()
    }
}

/// A way to reach one shoe module. Implementations: [`ble::BleTransport`],
/// [`simulated::SimulatedTransport`].
pub trait Transport: Send + 'static {
    /// One connection attempt: connect, discover, check it is a PLASYS module with a supported
    /// protocol version, read its device info, subscribe to the data characteristic.
    fn connect(&mut self) -> BoxFuture<'_, Result<Connection, LinkError>>;

    /// Closes the current connection, if any (best effort; errors are logged, not returned).
    fn disconnect(&mut self) -> BoxFuture<'_, ()>;

    /// What the next [`Transport::connect`] asks of the module (backfill,
    /// `docs/protocol.md` section 12): `Some(seq)` to resend the frames it still holds after
    /// sequence number `seq` (the last frame the receiver accepted) before live ones, `None`
    /// for live frames only. [`Link`] sets it before every reconnection. Transports whose
    /// module cannot backfill ignore it (the default).
    fn resume_after(&mut self, seq: Option<u16>) {
        let _ = seq;
    }
}

/// Longest wait the link ever schedules, s (a day): larger settings are clamped to it.
pub const MAX_WAIT_S: f64 = 86_400.0;

/// A wait of `s` seconds as a [`std::time::Duration`], never panicking: NaN and negative
/// values are 0, values above [`MAX_WAIT_S`] (and infinity) are [`MAX_WAIT_S`].
pub fn wait_duration(s: f64) -> std::time::Duration {
    let s = if s.is_nan() {
        0.0
    } else {
        s.clamp(0.0, MAX_WAIT_S)
    };
    std::time::Duration::from_secs_f64(s)
}

/// Checks what a module says about itself against what this build supports.
///
/// # Errors
/// [`NotPlasysReason::UnsupportedProtocol`] when the module speaks another protocol version.
pub fn check_device_info(info: &DeviceInfo) -> Result<(), NotPlasysReason> {
    if ids::SUPPORTED_PROTOCOL_VERSIONS.contains(&info.protocol_version) {
        Ok(())
    } else {
        Err(NotPlasysReason::UnsupportedProtocol {
            got: info.protocol_version,
            supported: ids::SUPPORTED_PROTOCOL_VERSIONS.to_vec(),
        })
    }
}
