//! # plasys-mobile
//!
//! The app facade (the live session lands once storage and navigation are on main).

#![allow(dead_code)] // temporary: the session modules are wired in once storage and nav land

pub mod error;
pub mod listener;
pub use error::ApiError;
