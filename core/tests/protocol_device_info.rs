//! Device info characteristic: round trip of any valid value, hostile bytes never panic.

use plasys_core::protocol::{DeviceInfo, DeviceInfoError, MAX_MODEL_LEN, PROTOCOL_VERSION};
use proptest::prelude::*;

fn arb_info() -> impl Strategy<Value = DeviceInfo> {
    (
        any::<[u8; 8]>(),
        "[A-Za-z0-9 µ°-]{0,10}",
        "[A-Za-z0-9_.-]{0,32}",
        (0.5f32..64.0, 1e-5f32..0.1, 100f32..5000.0, 1e-3f32..1.0),
        0u8..=16,
        1f32..10_000.0,
        any::<[u8; 3]>(),
        prop_oneof![0u8..=100, Just(255u8)],
    )
        .prop_map(
            |(id, am, gm, (ar, as_, gr, gs), bits, rate, fw, bat)| DeviceInfo {
                protocol_version: PROTOCOL_VERSION,
                device_id: id,
                accel_model: am,
                gyro_model: gm,
                accel_range_g: ar,
                accel_scale_g_per_lsb: as_,
                gyro_range_dps: gr,
                gyro_scale_dps_per_lsb: gs,
                force_adc_bits: bits,
                sample_rate_hz: rate,
                firmware_version: fw,
                battery_pct: bat,
            },
        )
}

proptest! {
    #[test]
    fn any_valid_device_info_round_trips(info in arb_info()) {
        prop_assume!(info.accel_model.len() <= MAX_MODEL_LEN);
        let bytes = info.encode();
        prop_assert_eq!(bytes.len(), 36 + info.accel_model.len() + info.gyro_model.len());
        prop_assert_eq!(DeviceInfo::decode(&bytes), Ok(info));
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..120)) {
        match DeviceInfo::decode(&bytes) {
            Ok(info) => prop_assert!(info.validate().is_ok()),
            Err(DeviceInfoError::Truncated { expected, got }) => {
                prop_assert_eq!(got, bytes.len());
                prop_assert!(expected > got);
            }
            Err(_) => {}
        }
    }

    #[test]
    fn any_other_version_is_rejected(info in arb_info(), v in any::<u8>()) {
        prop_assume!(v != PROTOCOL_VERSION && info.accel_model.len() <= MAX_MODEL_LEN);
        let mut bytes = info.encode();
        bytes[0] = v;
        prop_assert_eq!(
            DeviceInfo::decode(&bytes),
            Err(DeviceInfoError::UnsupportedVersion { got: v, supported: PROTOCOL_VERSION })
        );
    }
}

#[test]
fn too_long_model_is_rejected_by_validate_and_cut_by_encode() {
    let mut info = DeviceInfo::thesis_module([0; 8]);
    info.gyro_model = "é".repeat(20); // 40 bytes of UTF-8
    assert!(matches!(
        info.validate(),
        Err(DeviceInfoError::StringTooLong {
            len: 40,
            max: 32,
            ..
        })
    ));
    let back = DeviceInfo::decode(&info.encode()).expect("encode cuts to a valid value");
    assert_eq!(back.gyro_model, "é".repeat(16));
}
