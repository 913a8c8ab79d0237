//! The live link to the shoe module (feature `ble`): the only I/O in this crate.
