//! # plasys-storage
//!
//! Trips in SQLite.
