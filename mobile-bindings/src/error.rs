//! The facade's one error type, [`PlasysError`]: typed variants a UI can act on, each with a
//! message a person can read (no coordinates, no personal data beyond a path the user gave).
//!
//! It crosses the FFI as a *flat* UniFFI error: Kotlin gets one exception class per variant
//! (`PlasysException.TripNotFound`, ...) whose `message` is the text below, Python one
//! exception class per variant whose `str()` is that text. The evidence (ids, expected vs got)
//! is in the message; the variant is what code branches on. (UniFFI's non-flat errors would
//! carry the fields but make the message `reason=...`, which is not for people.)
//!
//! The conversions from the link's and the storage layer's errors are here and nowhere else.

use plasys_core::link::LinkError;
use plasys_storage::StorageError;

/// What can go wrong in a facade call.
#[derive(Clone, Debug, PartialEq, thiserror::Error, uniffi::Error)]
#[uniffi(flat_error)]
pub enum PlasysError {
    /// Bluetooth is switched off. Action: ask the user to switch it on.
    #[error("Bluetooth is switched off")]
    BluetoothOff,
    /// Bluetooth cannot be used here (no adapter, no Bluetooth service); the platform's words
    /// are kept.
    #[error("Bluetooth is unavailable: {reason}")]
    BluetoothUnavailable {
        /// The platform's reason.
        reason: String,
    },
    /// The app lacks the Bluetooth permission. Action: request it.
    #[error("permission to use Bluetooth was denied")]
    PermissionDenied,
    /// The module asked for is not in range (or switched off).
    #[error("module {id} not found (is it switched on and in range?)")]
    ModuleNotFound {
        /// The id asked for.
        id: String,
    },
    /// The device that answered is not a usable PLASYS module, or not the expected one.
    #[error("wrong device: {reason}")]
    WrongDevice {
        /// What was wrong (missing service, other device id, ...).
        reason: String,
    },
    /// The link failed during set-up (timeout, disconnect, platform error).
    #[error("the link to the module failed: {reason}")]
    LinkFailed {
        /// The link layer's message.
        reason: String,
    },
    /// No module is paired yet and none was chosen. Action: scan and pick one.
    #[error("no shoe module is paired: scan and choose one")]
    NotPaired,
    /// The paired module did not answer a scan.
    #[error("the paired module {device_id} is not in range (found {found} other module(s))")]
    PairedModuleNotFound {
        /// Device id (16 hex digits) of the paired module.
        device_id: String,
        /// How many other PLASYS modules answered.
        found: u32,
    },
    /// A live trip is already being recorded (one at a time). Action: stop it first.
    #[error(
        "a live trip is already being recorded{}: stop it before starting another",
        trip_id.map(|id| format!(" (trip {id})")).unwrap_or_default()
    )]
    AlreadyRecording {
        /// The trip being recorded (none while it is still connecting).
        trip_id: Option<i64>,
    },
    /// The trip does not exist (deleted, or a wrong id).
    #[error("trip {trip_id} not found")]
    TripNotFound {
        /// The id asked for.
        trip_id: i64,
    },
    /// Another stored thing (track, device, user, profile) does not exist.
    #[error("{what} {id} not found")]
    NotFound {
        /// "track", "device", "user", ...
        what: String,
        /// The id asked for.
        id: i64,
    },
    /// The database stayed locked by another writer longer than the wait. Action: retry.
    #[error("{reason}; try again")]
    DatabaseBusy {
        /// Which file and how long it was waited for.
        reason: String,
    },
    /// The disk is full: the database cannot take more. Action: free space.
    #[error("{reason}")]
    DiskFull {
        /// The storage layer's message (names the file).
        reason: String,
    },
    /// The database file is damaged. Action: restore a backup or start a new database.
    #[error("the trip database is damaged: {reason}")]
    DatabaseDamaged {
        /// What the check found.
        reason: String,
    },
    /// The file is not a PLASYS database (left untouched).
    #[error("not a PLASYS database: {reason}")]
    NotAPlasysDatabase {
        /// Why.
        reason: String,
    },
    /// The database was written by a newer PLASYS (left untouched). Action: update the app.
    #[error(
        "the trip database is from a newer PLASYS (schema {found}, this build reads up to {supported}): update the app"
    )]
    NewerSchema {
        /// Schema version in the file.
        found: u32,
        /// Newest version this build knows.
        supported: u32,
    },
    /// An argument was out of range or a request does not fit the state (the evidence is in
    /// the message: what, expected, got).
    #[error("invalid input: {reason}")]
    InvalidInput {
        /// Which argument, what was expected, what was given.
        reason: String,
    },
    /// The stored or given data could not be processed (no still period at the start, no
    /// decodable frames...). Action: try another method.
    #[error("the data could not be processed: {reason}")]
    Unprocessable {
        /// Why.
        reason: String,
    },
    /// A file could not be read or written (also: the database is read-only or missing).
    #[error("{}{reason}", path.as_ref().map(|p| format!("{p}: ")).unwrap_or_default())]
    Io {
        /// The file, when the message does not already name it.
        path: Option<String>,
        /// The system's reason.
        reason: String,
    },
    /// The calibration walk was refused (too short, too few strides, GPS too poor, ...).
    #[error("calibration refused: {reason}")]
    CalibrationRefused {
        /// Why, for the user.
        reason: String,
    },
    /// The object was closed (or the live trip already stopped); it cannot be used any more.
    #[error("{what} is closed")]
    Closed {
        /// "PLASYS" or "live trip".
        what: String,
    },
    /// Finishing a live trip was given up ([`crate::Recorder::abort`], e.g. a second Ctrl-C):
    /// what was stored is kept, and the trip shows as `interrupted` unless its finish still
    /// completes in the background.
    #[error(
        "trip {trip_id} was stopped without finishing: what was stored is kept and it shows as interrupted"
    )]
    Aborted {
        /// The live trip's id.
        trip_id: i64,
    },
    /// An internal failure (a bug; details in the log). Recorded data is kept.
    #[error("internal error: {reason}")]
    Internal {
        /// What.
        reason: String,
    },
}

/// The old name of [`PlasysError`].
pub type ApiError = PlasysError;

impl PlasysError {
    pub(crate) fn storage(e: impl Into<StorageError>) -> Self {
        e.into().into()
    }
    pub(crate) fn nav(e: impl std::fmt::Display) -> Self {
        PlasysError::Unprocessable {
            reason: e.to_string(),
        }
    }
    pub(crate) fn invalid(reason: impl Into<String>) -> Self {
        PlasysError::InvalidInput {
            reason: reason.into(),
        }
    }
    pub(crate) fn internal(reason: impl Into<String>) -> Self {
        PlasysError::Internal {
            reason: reason.into(),
        }
    }
    pub(crate) fn io(path: &std::path::Path, e: &std::io::Error) -> Self {
        PlasysError::Io {
            path: Some(path.display().to_string()),
            reason: e.to_string(),
        }
    }
}

impl From<LinkError> for PlasysError {
    fn from(e: LinkError) -> Self {
        match e {
            LinkError::BluetoothOff => PlasysError::BluetoothOff,
            LinkError::PermissionDenied => PlasysError::PermissionDenied,
            LinkError::Unavailable { reason } => PlasysError::BluetoothUnavailable { reason },
            LinkError::NoAdapter => PlasysError::BluetoothUnavailable {
                reason: "no Bluetooth adapter found".to_owned(),
            },
            LinkError::DeviceNotFound { id } => PlasysError::ModuleNotFound { id },
            e @ (LinkError::NotAPlasysModule { .. } | LinkError::DifferentModule { .. }) => {
                PlasysError::WrongDevice {
                    reason: e.to_string(),
                }
            }
            other => PlasysError::LinkFailed {
                reason: other.to_string(),
            },
        }
    }
}

impl From<StorageError> for PlasysError {
    fn from(e: StorageError) -> Self {
        match e {
            StorageError::NotFound { what: "trip", id } => {
                PlasysError::TripNotFound { trip_id: id }
            }
            StorageError::NotFound { what, id } => PlasysError::NotFound {
                what: what.to_owned(),
                id,
            },
            StorageError::Busy(reason) => PlasysError::DatabaseBusy { reason },
            StorageError::DiskFull(reason) => PlasysError::DiskFull { reason },
            StorageError::NoDatabase(reason)
            | StorageError::ReadOnly(reason)
            | StorageError::WriterStopped(reason) => PlasysError::Io { path: None, reason },
            StorageError::Corrupt(reason) => PlasysError::DatabaseDamaged { reason },
            StorageError::NotAPlasysDatabase(reason) => PlasysError::NotAPlasysDatabase { reason },
            StorageError::NewerSchema { found, supported } => {
                PlasysError::NewerSchema { found, supported }
            }
            StorageError::InvalidRequest(reason) => PlasysError::InvalidInput { reason },
            StorageError::Unprocessable(reason) => PlasysError::Unprocessable { reason },
            StorageError::Io(reason) => PlasysError::Io { path: None, reason },
            other => PlasysError::Internal {
                reason: other.to_string(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_and_link_errors_map_to_the_variants_a_ui_acts_on() {
        let e: PlasysError = StorageError::NotFound {
            what: "trip",
            id: 7,
        }
        .into();
        assert_eq!(e, PlasysError::TripNotFound { trip_id: 7 });
        assert_eq!(e.to_string(), "trip 7 not found");
        let e: PlasysError = StorageError::Busy("plasys.db is locked (waited 5 s)".into()).into();
        assert_eq!(e.to_string(), "plasys.db is locked (waited 5 s); try again");
        assert!(matches!(e, PlasysError::DatabaseBusy { .. }));
        let e: PlasysError = StorageError::NewerSchema {
            found: 9,
            supported: 3,
        }
        .into();
        assert!(e.to_string().contains("schema 9"), "{e}");
        let e: PlasysError = LinkError::BluetoothOff.into();
        assert_eq!(e, PlasysError::BluetoothOff);
        let e: PlasysError = LinkError::DifferentModule {
            expected: "a".into(),
            got: "b".into(),
        }
        .into();
        assert!(matches!(e, PlasysError::WrongDevice { .. }));
        assert!(e.to_string().contains("expected device id a, got b"), "{e}");
    }
}
