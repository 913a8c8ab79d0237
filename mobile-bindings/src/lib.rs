//! # plasys-mobile
//!
//! The app facade: what the Kotlin app, the Python package and the `plasys` CLI call. It wraps
//! the core and the storage layer; it does not re-implement them. Exported with UniFFI 0.33
//! proc-macros (no UDL); bindings are generated in library mode by the `uniffi-bindgen` member
//! crate. See `docs/mobile.md`.
//!
//! The exported API (one object the app holds, opened on its data directory):
//! - [`Plasys`] ([`app`]): devices, the live trip, trip history ([`history`]), calibration
//!   walks and profiles ([`calibration`]).
//! - [`LiveTrip`] and its [`LiveTripListener`] callback interface ([`live`]).
//! - [`replay_recording`] ([`replay`]): a recording file through a method (research use).
//! - [`PlasysError`] ([`error`]): one error enum with typed variants and readable messages.
//! - [`records`]: the plain records that cross the FFI, mirrored from core with `From`.
//!
//! The Rust-side building blocks (used by the CLI and the exported objects):
//! - [`session`]: the live trip ([`LiveSession`]): transport -> decoder -> navigator -> trip
//!   writer, with a [`TripListener`] for positions, steps and link status.
//! - [`simulated`]: the same on the simulated shoe module ([`run_simulated_trip`]).
//! - [`recorder`]: [`Recorder`], a blocking `&self` handle on a live trip with its own runtime.
//! - [`devices`]: scanning, pairing, finding the paired module.
//! - [`listener`]: the listener trait and how updates reach it without slowing recording.

#[cfg(not(feature = "ble"))]
compile_error!(
    "plasys-mobile needs its `ble` feature (plasys-core's link: the live session, the simulated \
     module and the btleplug transport)"
);

uniffi::setup_scaffolding!("plasys");

#[cfg(target_os = "android")]
pub mod android;
pub mod app;
pub mod calibration;
pub mod devices;
pub mod error;
pub mod history;
pub mod listener;
pub mod live;
pub mod recorder;
pub mod records;
pub mod replay;
pub mod session;
pub mod simulated;

pub use app::Plasys;
pub use devices::{
    paired_modules, paired_transport, scan_modules, scan_modules_blocking, scan_modules_each,
    start_scan, ModuleSeen, PairedModule, ScanEnd, ScanHandle, ScanListener,
};
pub use error::{ApiError, PlasysError};
pub use listener::{
    LinkState, LinkStatus, ListenerStats, NoListener, PositionUpdate, StepUpdate, TripListener,
};
pub use live::{FusionState, GpsStatus, LiveTrip, LiveTripListener};
pub use recorder::{ModuleChoice, Recorder, RecordingEnd};
pub use replay::{recording_presets, replay_recording, replay_recording_with, ReplayOptions};
pub use session::{GpsFeeder, LinkReport, LiveSession, SessionClock, SessionConfig, TripResult};
pub use simulated::{
    run_simulated_trip, run_simulated_trip_async, SimulatedSession, SimulatedTripOptions,
    WalkWaiter,
};

/// Wall-clock now, Unix time, s.
pub(crate) fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The library's version (the crate's).
#[uniffi::export]
pub fn plasys_version() -> String {
    env!("CARGO_PKG_VERSION").to_owned()
}
