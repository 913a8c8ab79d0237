//! # plasys-mobile
//!
//! The app facade: what the Kotlin app and the `plasys` CLI call. It wraps the core and the
//! storage layer; it does not re-implement them.
//!
//! - [`session`]: the live trip ([`LiveSession`]): transport -> decoder -> navigator -> trip
//!   writer, with a [`TripListener`] for positions, steps and link status.
//! - [`simulated`]: the same on the simulated shoe module ([`run_simulated_trip`]).
//! - [`recorder`]: [`Recorder`], a blocking handle on a live trip with its own runtime (for
//!   callers without tokio, e.g. the Kotlin app).
//! - [`devices`]: scanning, pairing, finding the paired module.
//! - [`listener`]: the listener trait and how updates reach it without slowing recording.
//! - [`error`]: [`ApiError`], the one error type of the facade.

#[cfg(not(feature = "ble"))]
compile_error!(
    "plasys-mobile needs its `ble` feature (plasys-core's link: the live session, the simulated \
     module and the btleplug transport)"
);

pub mod devices;
pub mod error;
pub mod listener;
pub mod recorder;
pub mod session;
pub mod simulated;

pub use devices::{
    paired_modules, paired_transport, scan_modules, scan_modules_blocking, PairedModule,
};
pub use error::ApiError;
pub use listener::{
    LinkState, LinkStatus, ListenerStats, NoListener, PositionUpdate, StepUpdate, TripListener,
};
pub use recorder::{ModuleChoice, Recorder};
pub use session::{GpsFeeder, LinkReport, LiveSession, SessionConfig, TripResult};
pub use simulated::{
    run_simulated_trip, run_simulated_trip_async, SimulatedSession, SimulatedTripOptions,
};
