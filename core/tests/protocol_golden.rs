//! Golden byte-level tests: the worked examples of docs/protocol.md, spelled out in hex.

use hex_literal::hex;
use plasys_core::protocol::{
    decode_all, encode_frame, frame_crc, Decoder, DeviceInfo, DeviceInfoError, Frame, FrameError,
    RawSample, SampleConverter, DATA_CHAR_UUID_STR, DEVICE_INFO_CHAR_UUID_STR,
    MAX_SAMPLES_PER_FRAME, PROTOCOL_VERSION, SERVICE_UUID, SERVICE_UUID_STR,
};
use plasys_core::types::STANDARD_GRAVITY_MPS2;

/// The worked example of docs/protocol.md: seq 0x1234, t0 = 1 000 000 us, two samples.
const GOLDEN_FRAME: [u8; 45] = hex!(
    "a5 5a 01 00 34 12 40 42 0f 00 02"
    "00 00 00 00 00 01 0a 00 f6 ff 00 00 00 02 03 00"
    "ff ff 02 00 ff 00 00 00 00 00 e8 03 ff 03 00 00"
    "87 6d"
);

/// The thesis module's device info with device id 01..08, as in docs/protocol.md.
const GOLDEN_DEVICE_INFO: [u8; 51] = hex!(
    "01 01 02 03 04 05 06 07 08 01 00 00 ff 0a"
    "00 00 80 41  24 97 7f 3b  00 00 fa 44  29 5c 8f 3d  00 00 c8 42"
    "07 41 44 58 4c 33 34 35"
    "08 4c 33 47 34 32 30 30 44"
);

fn golden_samples() -> [RawSample; 2] {
    [
        RawSample {
            accel: [0, 0, 256],
            gyro: [10, -10, 0],
            fsr_heel: 512,
            fsr_toe: 3,
        },
        RawSample {
            accel: [-1, 2, 255],
            gyro: [0, 0, 1000],
            fsr_heel: 1023,
            fsr_toe: 0,
        },
    ]
}

#[test]
fn crc_is_ibm_3740_with_its_check_value() {
    assert_eq!(frame_crc(b"123456789"), 0x29B1);
    assert_eq!(frame_crc(&GOLDEN_FRAME[..43]), 0x6D87);
}

#[test]
fn golden_frame_encodes_byte_for_byte() {
    let bytes = encode_frame(0x1234, 1_000_000, 0, &golden_samples()).expect("encodable");
    assert_eq!(bytes, GOLDEN_FRAME);
}

#[test]
fn golden_frame_decodes() {
    let mut d = Decoder::new();
    let out = decode_all(&mut d, &GOLDEN_FRAME);
    assert_eq!(
        out,
        vec![Ok(Frame {
            version: PROTOCOL_VERSION,
            flags: 0,
            seq: 0x1234,
            t0_us_raw: 1_000_000,
            t0_us: 1_000_000,
            samples: golden_samples().to_vec(),
        })]
    );
    let st = d.stats();
    assert_eq!((st.frames, st.samples, st.bytes_in), (1, 2, 45));
    assert_eq!(st.bytes_skipped, 0);
}

#[test]
fn golden_frame_with_a_flipped_crc_bit_is_rejected_with_evidence() {
    let mut bad = GOLDEN_FRAME;
    bad[44] ^= 0x01;
    let mut d = Decoder::new();
    d.push(&[0x00, 0x11, 0x22]); // three bytes of garbage first: offset 3
    d.push(&bad);
    assert_eq!(
        d.poll(),
        Some(Err(FrameError::CrcMismatch {
            expected: 0x6D87,
            got: 0x6C87,
            offset: 3,
        }))
    );
    assert_eq!(d.stats().crc_errors, 1);
}

#[test]
fn golden_device_info_round_trips() {
    let info = DeviceInfo::thesis_module(hex!("01 02 03 04 05 06 07 08"));
    assert_eq!(info.encode(), GOLDEN_DEVICE_INFO);
    assert_eq!(DeviceInfo::decode(&GOLDEN_DEVICE_INFO), Ok(info.clone()));
    assert_eq!(info.device_id_hex(), "0102030405060708");
    // Bytes appended by a later firmware of the same version are ignored.
    let mut longer = GOLDEN_DEVICE_INFO.to_vec();
    longer.extend_from_slice(&[0xEE; 5]);
    assert_eq!(DeviceInfo::decode(&longer), Ok(info));
}

#[test]
fn device_info_of_another_version_is_rejected() {
    let mut v2 = GOLDEN_DEVICE_INFO;
    v2[0] = 2;
    assert_eq!(
        DeviceInfo::decode(&v2),
        Err(DeviceInfoError::UnsupportedVersion {
            got: 2,
            supported: 1
        })
    );
}

#[test]
fn device_info_with_bad_fields_is_rejected() {
    // sample rate 0 Hz
    let mut b = GOLDEN_DEVICE_INFO;
    b[30..34].copy_from_slice(&0f32.to_le_bytes());
    assert!(matches!(
        DeviceInfo::decode(&b),
        Err(DeviceInfoError::InvalidValue {
            field: "sample_rate_hz",
            ..
        })
    ));
    // NaN gyro scale
    let mut b = GOLDEN_DEVICE_INFO;
    b[26..30].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(matches!(
        DeviceInfo::decode(&b),
        Err(DeviceInfoError::InvalidValue {
            field: "gyro_scale_dps_per_lsb",
            ..
        })
    ));
    // invalid UTF-8 in the accelerometer model
    let mut b = GOLDEN_DEVICE_INFO;
    b[35] = 0xFF;
    assert_eq!(
        DeviceInfo::decode(&b),
        Err(DeviceInfoError::BadUtf8 {
            field: "accel_model",
            offset: 35
        })
    );
    // model length beyond the limit
    let mut b = GOLDEN_DEVICE_INFO;
    b[34] = 33;
    assert!(matches!(
        DeviceInfo::decode(&b),
        Err(DeviceInfoError::StringTooLong { len: 33, .. })
    ));
}

#[test]
fn golden_frame_converts_to_si() {
    let info = DeviceInfo::decode(&GOLDEN_DEVICE_INFO).expect("valid");
    let mut conv = SampleConverter::new(&info).expect("usable");
    let mut d = Decoder::for_device(&info);
    let frame = decode_all(&mut d, &GOLDEN_FRAME)
        .pop()
        .expect("one")
        .expect("ok");
    let mut out = Vec::new();
    conv.convert(&frame, &mut out);
    assert_eq!(out.len(), 2);
    assert_eq!(out[0].t_s, 0.0);
    assert!((out[1].t_s - 0.01).abs() < 1e-12);
    let g = STANDARD_GRAVITY_MPS2;
    assert!((out[0].accel_mps2[2] - 256.0 * 0.0039 * g).abs() < 1e-5);
    assert!((out[1].accel_mps2[0] + 0.0039 * g).abs() < 1e-6);
    assert!((out[0].gyro_rad_s[1] - (-0.7f64).to_radians()).abs() < 1e-7);
    assert!((out[1].gyro_rad_s[2] - 70f64.to_radians()).abs() < 1e-6);
    // The numbers quoted in docs/protocol.md section 5.
    let a = out[1].accel_mps2;
    assert!((a[0] + 0.0382).abs() < 1e-4 && (a[1] - 0.0765).abs() < 1e-4);
    assert!((a[2] - 9.7527).abs() < 1e-4, "{a:?}");
    assert!((out[1].gyro_rad_s[2] - 1.2217).abs() < 1e-4);
    assert_eq!(out[1].fsr_heel, Some(1023.0));
    assert_eq!(out[1].fsr_toe, Some(0.0));
    assert_eq!(conv.origin_us(), Some(1_000_000));
    // Saturation: the heel sensor at 10-bit full scale.
    let sat = conv.limits().check(&frame.samples[1]);
    assert!(sat.fsr_heel && !sat.any_inertial());
}

#[test]
fn uuids_are_fixed() {
    assert_eq!(SERVICE_UUID, 0x2d460001_50f7_427a_b066_c9d14ba5cecb);
    assert_eq!(SERVICE_UUID_STR, "2d460001-50f7-427a-b066-c9d14ba5cecb");
    assert_eq!(DATA_CHAR_UUID_STR, "2d460002-50f7-427a-b066-c9d14ba5cecb");
    assert_eq!(
        DEVICE_INFO_CHAR_UUID_STR,
        "2d460003-50f7-427a-b066-c9d14ba5cecb"
    );
    assert_eq!(MAX_SAMPLES_PER_FRAME, 32);
}

#[test]
fn golden_frame_in_20_byte_notifications() {
    use plasys_core::protocol::notify_chunks;
    let notes = notify_chunks(&GOLDEN_FRAME, 20);
    assert_eq!(
        notes,
        vec![
            hex!("a55a0100341240420f00020000000000010a00f6").to_vec(),
            hex!("ff000000020300ffff0200ff0000000000e803ff").to_vec(),
            hex!("030000876d").to_vec(),
        ]
    );
    let mut d = Decoder::new();
    let mut frames = Vec::new();
    for n in &notes {
        d.push(n);
        while let Some(ev) = d.poll() {
            frames.push(ev.expect("good frame"));
        }
        assert!(d.buffered_len() <= 40, "only the incomplete frame is held");
    }
    assert_eq!(d.buffered_len(), 0);
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].samples, golden_samples());
}
