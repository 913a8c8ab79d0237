//! Wire encoding of the *device info* characteristic (normative table in `docs/protocol.md`).
//!
//! | offset | size | field                         |
//! |--------|------|-------------------------------|
//! | 0      | 1    | protocol version              |
//! | 1      | 8    | device id                     |
//! | 9      | 3    | firmware major, minor, patch  |
//! | 12     | 1    | battery percent (255 unknown) |
//! | 13     | 1    | force ADC bits (0 = none)     |
//! | 14     | 4    | accel range, g, f32           |
//! | 18     | 4    | accel scale, g/LSB, f32       |
//! | 22     | 4    | gyro range, dps, f32          |
//! | 26     | 4    | gyro scale, dps/LSB, f32      |
//! | 30     | 4    | sample rate, Hz, f32          |
//! | 34     | 1    | accel model length L1 (<= 32) |
//! | 35     | L1   | accel model, UTF-8            |
//! | 35+L1  | 1    | gyro model length L2 (<= 32)  |
//! | 36+L1  | L2   | gyro model, UTF-8             |
//!
//! Bytes after the gyro model are ignored (room for fields appended within version 1).

use super::types::DeviceInfo;
use super::PROTOCOL_VERSION;

/// Length of the fixed part of the device info, before the model strings.
pub const DEVICE_INFO_FIXED_LEN: usize = 34;
/// Longest sensor model name, bytes of UTF-8.
pub const MAX_MODEL_LEN: usize = 32;
/// Highest sample rate a device info may announce, Hz.
pub const MAX_SAMPLE_RATE_HZ: f32 = 10_000.0;

/// Why a device info value could not be decoded (or is unusable).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DeviceInfoError {
    /// The module speaks another protocol version.
    #[error("device speaks protocol version {got}, this receiver supports {supported}")]
    UnsupportedVersion {
        /// Version byte found.
        got: u8,
        /// Version supported ([`PROTOCOL_VERSION`]).
        supported: u8,
    },
    /// The value ends before a field.
    #[error("device info truncated: needed {expected} bytes, got {got}")]
    Truncated {
        /// Bytes needed to reach the end of the field being read.
        expected: usize,
        /// Bytes available.
        got: usize,
    },
    /// A model name is not UTF-8.
    #[error("device info field {field} at byte {offset} is not valid UTF-8")]
    BadUtf8 {
        /// Field name.
        field: &'static str,
        /// Byte offset of the string's first byte in the value.
        offset: usize,
    },
    /// A model name is longer than [`MAX_MODEL_LEN`].
    #[error("device info field {field} is {len} bytes long, at most {max} allowed")]
    StringTooLong {
        /// Field name.
        field: &'static str,
        /// Length found (or given, when encoding).
        len: usize,
        /// Largest allowed.
        max: usize,
    },
    /// A number is outside what the field allows (non-finite, zero, negative, too large).
    #[error("device info field {field} = {value} is invalid: {why}")]
    InvalidValue {
        /// Field name.
        field: &'static str,
        /// Value found.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DeviceInfoError> {
        let end = self.pos + n;
        let s = self
            .b
            .get(self.pos..end)
            .ok_or(DeviceInfoError::Truncated {
                expected: end,
                got: self.b.len(),
            })?;
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, DeviceInfoError> {
        Ok(self.take(1)?[0])
    }
    fn f32(&mut self) -> Result<f32, DeviceInfoError> {
        let s = self.take(4)?;
        Ok(f32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn string(&mut self, field: &'static str) -> Result<String, DeviceInfoError> {
        let len = usize::from(self.u8()?);
        if len > MAX_MODEL_LEN {
            return Err(DeviceInfoError::StringTooLong {
                field,
                len,
                max: MAX_MODEL_LEN,
            });
        }
        let offset = self.pos;
        let s = self.take(len)?;
        std::str::from_utf8(s)
            .map(str::to_owned)
            .map_err(|_| DeviceInfoError::BadUtf8 { field, offset })
    }
}

fn positive(field: &'static str, v: f32) -> Result<(), DeviceInfoError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DeviceInfoError::InvalidValue {
            field,
            value: f64::from(v),
            why: "must be finite and > 0",
        })
    }
}

impl DeviceInfo {
    /// The characteristic value for this device info (layout in the module docs).
    ///
    /// Model names longer than [`MAX_MODEL_LEN`] bytes are cut at a character boundary.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(DEVICE_INFO_FIXED_LEN + 2 + 2 * MAX_MODEL_LEN);
        out.push(self.protocol_version);
        out.extend_from_slice(&self.device_id);
        out.extend_from_slice(&self.firmware_version);
        out.push(self.battery_pct);
        out.push(self.force_adc_bits);
        for v in [
            self.accel_range_g,
            self.accel_scale_g_per_lsb,
            self.gyro_range_dps,
            self.gyro_scale_dps_per_lsb,
            self.sample_rate_hz,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for s in [&self.accel_model, &self.gyro_model] {
            let mut end = s.len().min(MAX_MODEL_LEN);
            while !s.is_char_boundary(end) {
                end -= 1;
            }
            // end <= MAX_MODEL_LEN = 32 fits in a byte.
            out.push(end as u8);
            out.extend_from_slice(&s.as_bytes()[..end]);
        }
        out
    }

    /// Parses a device info characteristic value and checks it ([`DeviceInfo::validate`]).
    pub fn decode(bytes: &[u8]) -> Result<DeviceInfo, DeviceInfoError> {
        let mut r = Reader { b: bytes, pos: 0 };
        let protocol_version = r.u8()?;
        if protocol_version != PROTOCOL_VERSION {
            return Err(DeviceInfoError::UnsupportedVersion {
                got: protocol_version,
                supported: PROTOCOL_VERSION,
            });
        }
        let mut device_id = [0u8; 8];
        device_id.copy_from_slice(r.take(8)?);
        let mut firmware_version = [0u8; 3];
        firmware_version.copy_from_slice(r.take(3)?);
        let battery_pct = r.u8()?;
        let force_adc_bits = r.u8()?;
        let accel_range_g = r.f32()?;
        let accel_scale_g_per_lsb = r.f32()?;
        let gyro_range_dps = r.f32()?;
        let gyro_scale_dps_per_lsb = r.f32()?;
        let sample_rate_hz = r.f32()?;
        let accel_model = r.string("accel_model")?;
        let gyro_model = r.string("gyro_model")?;
        let info = DeviceInfo {
            protocol_version,
            device_id,
            accel_model,
            gyro_model,
            accel_range_g,
            accel_scale_g_per_lsb,
            gyro_range_dps,
            gyro_scale_dps_per_lsb,
            force_adc_bits,
            sample_rate_hz,
            firmware_version,
            battery_pct,
        };
        info.validate()?;
        Ok(info)
    }

    /// Checks that the numbers make sense: version supported, ranges, scales and rate finite
    /// and positive, rate at most [`MAX_SAMPLE_RATE_HZ`], force ADC at most 16 bits, battery
    /// 0-100 or 255, model names at most [`MAX_MODEL_LEN`] bytes.
    pub fn validate(&self) -> Result<(), DeviceInfoError> {
        if self.protocol_version != PROTOCOL_VERSION {
            return Err(DeviceInfoError::UnsupportedVersion {
                got: self.protocol_version,
                supported: PROTOCOL_VERSION,
            });
        }
        positive("accel_range_g", self.accel_range_g)?;
        positive("accel_scale_g_per_lsb", self.accel_scale_g_per_lsb)?;
        positive("gyro_range_dps", self.gyro_range_dps)?;
        positive("gyro_scale_dps_per_lsb", self.gyro_scale_dps_per_lsb)?;
        positive("sample_rate_hz", self.sample_rate_hz)?;
        if self.sample_rate_hz > MAX_SAMPLE_RATE_HZ {
            return Err(DeviceInfoError::InvalidValue {
                field: "sample_rate_hz",
                value: f64::from(self.sample_rate_hz),
                why: "must be at most 10000 Hz",
            });
        }
        if self.force_adc_bits > 16 {
            return Err(DeviceInfoError::InvalidValue {
                field: "force_adc_bits",
                value: f64::from(self.force_adc_bits),
                why: "must be 0 (no force sensors) to 16",
            });
        }
        if self.battery_pct > 100 && self.battery_pct != 255 {
            return Err(DeviceInfoError::InvalidValue {
                field: "battery_pct",
                value: f64::from(self.battery_pct),
                why: "must be 0-100 or 255 (unknown)",
            });
        }
        for (field, s) in [
            ("accel_model", &self.accel_model),
            ("gyro_model", &self.gyro_model),
        ] {
            if s.len() > MAX_MODEL_LEN {
                return Err(DeviceInfoError::StringTooLong {
                    field,
                    len: s.len(),
                    max: MAX_MODEL_LEN,
                });
            }
        }
        Ok(())
    }

    /// Nominal time between samples, microseconds (`1e6 / sample_rate_hz`; 0 if the rate is
    /// not positive).
    pub fn sample_period_us(&self) -> f64 {
        if self.sample_rate_hz > 0.0 && self.sample_rate_hz.is_finite() {
            1e6 / f64::from(self.sample_rate_hz)
        } else {
            0.0
        }
    }

    /// Nominal time between samples, seconds.
    pub fn sample_period_s(&self) -> f64 {
        self.sample_period_us() * 1e-6
    }

    /// Accelerometer scale, m/s^2 per LSB.
    pub fn accel_scale_mps2_per_lsb(&self) -> f64 {
        f64::from(self.accel_scale_g_per_lsb) * crate::types::STANDARD_GRAVITY_MPS2
    }

    /// Gyroscope scale, rad/s per LSB.
    pub fn gyro_scale_rad_s_per_lsb(&self) -> f64 {
        f64::from(self.gyro_scale_dps_per_lsb).to_radians()
    }

    /// True when the module has force sensors (`force_adc_bits > 0`).
    pub fn has_force_sensors(&self) -> bool {
        self.force_adc_bits > 0
    }

    /// Largest force ADC reading, counts (`2^bits - 1`; 0 without force sensors).
    pub fn force_full_scale_counts(&self) -> u16 {
        match self.force_adc_bits {
            0 => 0,
            b @ 1..=15 => (1u16 << b) - 1,
            _ => u16::MAX,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_module_round_trip() {
        let info = DeviceInfo::thesis_module([1, 2, 3, 4, 5, 6, 7, 8]);
        let bytes = info.encode();
        assert_eq!(bytes.len(), DEVICE_INFO_FIXED_LEN + 2 + 7 + 8);
        assert_eq!(DeviceInfo::decode(&bytes), Ok(info));
    }

    #[test]
    fn every_truncation_is_typed() {
        let bytes = DeviceInfo::thesis_module([9; 8]).encode();
        for cut in 0..bytes.len() {
            match DeviceInfo::decode(&bytes[..cut]) {
                Err(DeviceInfoError::Truncated { expected, got }) => {
                    assert_eq!(got, cut);
                    assert!(expected > cut);
                }
                other => panic!("cut {cut}: {other:?}"),
            }
        }
    }

    #[test]
    fn scales() {
        let info = DeviceInfo::thesis_module([0; 8]);
        assert!((info.sample_period_us() - 10_000.0).abs() < 1e-9);
        assert_eq!(info.force_full_scale_counts(), 1023);
        assert!((info.gyro_scale_rad_s_per_lsb() - 0.070f64.to_radians()).abs() < 1e-9);
    }
}
