//! Typed link errors a UI can show and act on.

use serde::{Deserialize, Serialize};

/// Why a connected device is not accepted as a PLASYS module.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
pub enum NotPlasysReason {
    /// It does not expose the PLASYS GATT service.
    #[error("it does not expose the PLASYS service {expected_service}")]
    MissingService {
        /// The service UUID we need.
        expected_service: String,
    },
    /// It exposes the service but not a characteristic we need.
    #[error("the PLASYS service lacks the characteristic {missing}")]
    MissingCharacteristic {
        /// The characteristic UUID that is missing.
        missing: String,
    },
    /// Its device info could not be decoded.
    #[error("its device info ({len} bytes) does not decode: {reason}")]
    BadDeviceInfo {
        /// Length of the value read.
        len: usize,
        /// The decoder's reason.
        reason: String,
    },
    /// It speaks a protocol version this build does not.
    #[error("it speaks protocol version {got}, this app supports {supported:?}")]
    UnsupportedProtocol {
        /// The module's version.
        got: u8,
        /// The versions this build supports.
        supported: Vec<u8>,
    },
}

/// What can go wrong on the link. Every variant is one thing a user can be told (and most of
/// them one thing they can do about it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum LinkError {
    /// Bluetooth cannot be used at all here: no system D-Bus, no BlueZ daemon, a platform
    /// error below btleplug. `reason` keeps the platform's words (e.g. the D-Bus error name).
    #[error("Bluetooth is unavailable: {reason}")]
    Unavailable {
        /// The platform's reason.
        reason: String,
    },
    /// There is no Bluetooth adapter.
    #[error("no Bluetooth adapter found")]
    NoAdapter,
    /// The adapter is switched off.
    #[error("Bluetooth is switched off")]
    BluetoothOff,
    /// The app may not use Bluetooth (missing permission).
    #[error("permission to use Bluetooth was denied")]
    PermissionDenied,
    /// No device with that id is known or in range.
    #[error("module {id} not found (is it switched on and in range?)")]
    DeviceNotFound {
        /// The id asked for.
        id: String,
    },
    /// The device is there but is not a PLASYS module we can use.
    #[error("device {id} is not a usable PLASYS module: {reason}")]
    NotAPlasysModule {
        /// The device's id.
        id: String,
        /// Why.
        reason: NotPlasysReason,
    },
    /// The module that answered is not the one the trip started with.
    #[error("a different module answered (expected device id {expected}, got {got})")]
    DifferentModule {
        /// Device id (hex) of the trip's module.
        expected: String,
        /// Device id (hex) that answered.
        got: String,
    },
    /// An operation did not complete in time.
    #[error("{operation} timed out after {after_s:.1} s")]
    TimedOut {
        /// What was being done (`connect`, `discover services`, `read device info`, ...).
        operation: String,
        /// The time limit, s.
        after_s: f64,
    },
    /// The module dropped the connection during set-up.
    #[error("the module disconnected during {operation}")]
    Disconnected {
        /// What was being done.
        operation: String,
    },
    /// Another Bluetooth failure during an operation (the platform's words kept).
    #[error("Bluetooth {operation} failed: {reason}")]
    Failed {
        /// What was being done.
        operation: String,
        /// The platform's reason.
        reason: String,
    },
}
