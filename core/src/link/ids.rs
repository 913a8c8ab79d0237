//! The GATT identity of a PLASYS module, as the link uses it (the protocol's constants as
//! [`Uuid`]s), and the device info check.

use super::NotPlasysReason;
use crate::protocol::{self, DeviceInfo, DeviceInfoError};
use uuid::Uuid;

pub use crate::protocol::{CONTROL_CHAR_UUID, DATA_CHAR_UUID, DEVICE_INFO_CHAR_UUID, SERVICE_UUID};

/// Protocol versions this build decodes.
pub const SUPPORTED_PROTOCOL_VERSIONS: &[u8] = &[protocol::PROTOCOL_VERSION];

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

/// The control characteristic UUID (backfill requests) as a [`Uuid`].
pub fn control_char_uuid() -> Uuid {
    Uuid::from_u128(CONTROL_CHAR_UUID)
}

/// Decodes and checks the device info characteristic's value ([`DeviceInfo::decode`]).
///
/// # Errors
/// [`NotPlasysReason::UnsupportedProtocol`] for another protocol version,
/// [`NotPlasysReason::BadDeviceInfo`] for a value that does not decode or makes no sense.
pub fn decode_device_info(bytes: &[u8]) -> Result<DeviceInfo, NotPlasysReason> {
    match DeviceInfo::decode(bytes) {
        Ok(info) => Ok(info),
        Err(DeviceInfoError::UnsupportedVersion { got, .. }) => {
            Err(NotPlasysReason::UnsupportedProtocol {
                got,
                supported: SUPPORTED_PROTOCOL_VERSIONS.to_vec(),
            })
        }
        Err(e) => Err(NotPlasysReason::BadDeviceInfo {
            len: bytes.len(),
            reason: e.to_string(),
        }),
    }
}
