//! The GATT identity of a PLASYS module, as the link uses it.
//!
//! PLACEHOLDER until `protocol::{SERVICE_UUID, DATA_CHAR_UUID, DEVICE_INFO_CHAR_UUID,
//! PROTOCOL_VERSION, DeviceInfo::encode/decode}` land on main; then this file re-exports them.

use crate::protocol::DeviceInfo;
use uuid::Uuid;

/// The PLASYS service UUID (placeholder).
pub const SERVICE_UUID: u128 = 0x5a1e_0001_8c6a_4d3e_9b2f_0c1d_2e3f_4a5b;
/// The data characteristic (notify) UUID (placeholder).
pub const DATA_CHAR_UUID: u128 = 0x5a1e_0002_8c6a_4d3e_9b2f_0c1d_2e3f_4a5b;
/// The device info characteristic (read) UUID (placeholder).
pub const DEVICE_INFO_CHAR_UUID: u128 = 0x5a1e_0003_8c6a_4d3e_9b2f_0c1d_2e3f_4a5b;
/// Protocol versions this build decodes.
pub const SUPPORTED_PROTOCOL_VERSIONS: &[u8] = &[1];

/// The service UUID as a [`Uuid`].
pub fn service_uuid() -> Uuid {
    Uuid::from_u128(SERVICE_UUID)
}
/// The data characteristic UUID as a [`Uuid`].
pub fn data_char_uuid() -> Uuid {
    Uuid::from_u128(DATA_CHAR_UUID)
}
/// The device info characteristic UUID as a [`Uuid`].
pub fn device_info_char_uuid() -> Uuid {
    Uuid::from_u128(DEVICE_INFO_CHAR_UUID)
}

/// Decodes the device info characteristic's value (placeholder encoding: JSON).
///
/// # Errors
/// A description of why the bytes are not a device info.
pub fn decode_device_info(bytes: &[u8]) -> Result<DeviceInfo, String> {
    serde_json::from_slice(bytes).map_err(|e| e.to_string())
}

/// Encodes a device info as the module sends it (placeholder encoding: JSON).
pub fn encode_device_info(info: &DeviceInfo) -> Vec<u8> {
    serde_json::to_vec(info).unwrap_or_default()
}
