//! # plasys-storage
//!
//! Every trip kept in SQLite: reviewable, exportable, never lost to a crash.
//!
//! - [`schema`]: the schema in one place, its [`schema::VERSION`] and forward migrations.
//! - [`db`]: [`Database::open`] (refuses foreign, damaged and newer files without touching
//!   them; WAL mode, foreign keys on), `write(|tx| ..)`, review queries, delete, tracks.
//! - [`writer`]: [`TripWriter`], the crash-safe live recorder (commits at least once a second).
//! - [`reprocess`]: stored raw frames through the decoder (and a navigator) again.
//! - [`export`]: GPX 1.1, GeoJSON and CSV.
//! - [`plot`]: the track as SVG or PNG.
//! - [`error`]: the internal [`Error`] and the public [`StorageError`].
//!
//! Units: metres, seconds; wall-clock times are Unix seconds (`*_at`), data times are seconds
//! on the trip's own time base (`t_s`, `arrival_s`).

pub mod db;
pub mod error;
pub mod export;
pub mod model;
pub mod plot;
pub mod profile;
pub mod reprocess;
pub mod schema;
pub mod writer;

pub use db::Database;
pub use error::{Error, StorageError, StorageResult};
pub use model::*;
pub use writer::TripWriter;
