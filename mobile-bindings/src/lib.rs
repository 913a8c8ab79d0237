//! # plasys-mobile
//!
//! The app facade.
