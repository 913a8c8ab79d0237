//! The shoe module's BLE wire protocol (normative description: `docs/protocol.md`).
//!
//! - [`frame`]: the data frame layout, CRC, [`Frame`], [`Encoder`] and [`encode_frame`].
//! - [`decoder`]: the push [`Decoder`] (any chunking in, frames and typed errors out).
//! - device info: [`DeviceInfo::encode`] / [`DeviceInfo::decode`].
//! - [`convert`]: raw counts to SI ([`SampleConverter`]) and the saturation check.
//! - [`framelog`]: the raw frame log (notifications as received, replayable).
//! - [`notify`]: splitting frames into BLE notification payloads.
//! - [`backfill`]: the module's ring buffer and the control request that replays it after a
//!   disconnect.
//!
//! Everything here is sans-IO and deterministic; no `uuid` crate is needed (the UUIDs are
//! plain `u128` and `&str` constants).

pub mod backfill;
pub mod convert;
pub mod decoder;
mod device_info;
pub mod frame;
pub mod framelog;
pub mod notify;
mod types;

pub use convert::{SampleConverter, Saturation, SaturationCounts, SaturationLimits};
pub use decoder::{decode_all, Decoder, DecoderStats, FrameError, DUPLICATE_WINDOW};
pub use device_info::{DeviceInfoError, DEVICE_INFO_FIXED_LEN, MAX_MODEL_LEN, MAX_SAMPLE_RATE_HZ};
pub use frame::{
    encode_frame, encode_frame_into, frame_crc, frame_len, EncodeError, Encoder, Frame,
    FLAG_BATTERY_LOW, FLAG_STREAM_START, MAX_FRAME_LEN, MAX_SAMPLES_PER_FRAME, MIN_FRAME_LEN,
};
pub use framelog::{
    is_frame_log, replay, FrameLogError, FrameLogReader, FrameLogStats, FrameLogWriter, LogRecord,
};
pub use notify::{notify_chunks, notify_chunks_per_frame, DEFAULT_MTU_PAYLOAD};
pub use types::{DeviceInfo, RawSample, L3G4200D_LPF2_CUTOFF_AT_100_HZ};

/// Wire protocol version of this implementation (frames and device info).
pub const PROTOCOL_VERSION: u8 = 1;

/// The module's primary GATT service, 128-bit UUID.
pub const SERVICE_UUID: u128 = 0x2d46_0001_50f7_427a_b066_c9d1_4ba5_cecb;
/// [`SERVICE_UUID`] in the canonical string form.
pub const SERVICE_UUID_STR: &str = "2d460001-50f7-427a-b066-c9d14ba5cecb";
/// The *data* characteristic (notify): carries the frame stream.
pub const DATA_CHAR_UUID: u128 = 0x2d46_0002_50f7_427a_b066_c9d1_4ba5_cecb;
/// [`DATA_CHAR_UUID`] in the canonical string form.
pub const DATA_CHAR_UUID_STR: &str = "2d460002-50f7-427a-b066-c9d14ba5cecb";
/// The *device info* characteristic (read): [`DeviceInfo::encode`] layout.
pub const DEVICE_INFO_CHAR_UUID: u128 = 0x2d46_0003_50f7_427a_b066_c9d1_4ba5_cecb;
/// [`DEVICE_INFO_CHAR_UUID`] in the canonical string form.
pub const DEVICE_INFO_CHAR_UUID_STR: &str = "2d460003-50f7-427a-b066-c9d14ba5cecb";

/// The control characteristic (write with response; optional, present on modules that
/// backfill, `docs/protocol.md` section 12), 128-bit UUID.
pub const CONTROL_CHAR_UUID: u128 = 0x2d46_0004_50f7_427a_b066_c9d1_4ba5_cecb;
/// [`CONTROL_CHAR_UUID`] in the canonical string form.
pub const CONTROL_CHAR_UUID_STR: &str = "2d460004-50f7-427a-b066-c9d14ba5cecb";

/// Formats a 128-bit UUID in the canonical 8-4-4-4-12 lowercase form.
pub fn uuid_to_string(uuid: u128) -> String {
    let h = format!("{uuid:032x}");
    format!(
        "{}-{}-{}-{}-{}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uuid_strings_match() {
        assert_eq!(uuid_to_string(SERVICE_UUID), SERVICE_UUID_STR);
        assert_eq!(uuid_to_string(DATA_CHAR_UUID), DATA_CHAR_UUID_STR);
        assert_eq!(uuid_to_string(CONTROL_CHAR_UUID), CONTROL_CHAR_UUID_STR);
        assert_eq!(
            uuid_to_string(DEVICE_INFO_CHAR_UUID),
            DEVICE_INFO_CHAR_UUID_STR
        );
    }
}
