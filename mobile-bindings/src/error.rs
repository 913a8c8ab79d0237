//! The facade's public error: small, typed, safe to show (no coordinates, no paths of
//! personal files beyond what the user gave).

use plasys_core::link::LinkError;
use serde::{Deserialize, Serialize};

/// What can go wrong in a facade call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum ApiError {
    /// The link to the module (no adapter, Bluetooth off, permission, not found, not a PLASYS
    /// module, timed out, Bluetooth unavailable...).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// No module is paired yet and none was chosen.
    #[error("no shoe module is paired: scan and choose one")]
    NoPairedModule,
    /// A paired module was not found among the modules in range.
    #[error("the paired module {device_id} is not in range (found {found} other module(s))")]
    PairedModuleNotFound {
        /// Device id (hex) of the paired module.
        device_id: String,
        /// How many other PLASYS modules answered.
        found: usize,
    },
    /// The trip database failed.
    #[error("trip storage failed: {reason}")]
    Storage {
        /// The storage layer's message.
        reason: String,
    },
    /// Navigation could not be set up or finished.
    #[error("navigation failed: {reason}")]
    Navigation {
        /// The navigation layer's message.
        reason: String,
    },
    /// The module's device info cannot be used to convert samples.
    #[error("the module's device info is unusable: {reason}")]
    DeviceInfo {
        /// Why.
        reason: String,
    },
    /// An argument was out of range.
    #[error("invalid input: {reason}")]
    InvalidInput {
        /// Which and why.
        reason: String,
    },
    /// The simulator refused the walk.
    #[error("simulation failed: {reason}")]
    Simulation {
        /// Why.
        reason: String,
    },
    /// An internal task ended abnormally (a bug; the trip is kept as `interrupted`).
    #[error("internal error: {reason}")]
    Internal {
        /// What.
        reason: String,
    },
}

impl ApiError {
    pub(crate) fn storage(e: impl std::fmt::Display) -> Self {
        ApiError::Storage {
            reason: e.to_string(),
        }
    }
    pub(crate) fn nav(e: impl std::fmt::Display) -> Self {
        ApiError::Navigation {
            reason: e.to_string(),
        }
    }
}
