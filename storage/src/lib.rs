//! # plasys-storage
//!
//! Every trip kept in SQLite: reviewable, exportable, never lost to a crash.
//!
//! - [`schema`]: the schema in one place, its [`schema::VERSION`] and forward migrations.
//! - [`db`]: [`Database::open`] (refuses foreign, damaged and newer files without touching
//!   them; WAL mode, foreign keys on), `write(|tx| ..)`, review queries, delete, tracks.
//! - [`writer`]: [`TripWriter`], the crash-safe live recorder (commits at least once a second;
//!   holds its data in memory, bounded, while the disk is full or another process holds a lock).
//! - `lock`: the writer's lock file; `sql`: connection settings and insert helpers shared by
//!   [`db`] and [`writer`] (which build on them without importing each other).
//! - [`files`]: private modes (`0600` files, `0700` directories) for everything created.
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
pub mod extra;
pub mod files;
mod lock;
pub mod model;
pub mod plot;
pub mod reprocess;
pub mod schema;
mod sql;
pub mod writer;

pub use db::Database;
pub use error::{Error, StorageError, StorageResult};
pub use model::*;
pub use writer::TripWriter;
