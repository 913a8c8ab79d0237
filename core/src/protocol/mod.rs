//! The shoe module's BLE wire protocol (normative description: `docs/protocol.md`).
//!
//! The types here are shared by the decoder, the encoder, the simulator and storage.

mod types;
pub use types::{DeviceInfo, RawSample};
