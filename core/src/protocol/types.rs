//! Wire-level value types: one raw sample and the module's device info.

use serde::{Deserialize, Serialize};

/// One sample as the module measures it, in raw counts (see [`DeviceInfo`] for the scale).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RawSample {
    /// Accelerometer x, y, z, counts (multiply by `accel_scale_g_per_lsb` for g).
    pub accel: [i16; 3],
    /// Gyroscope x, y, z, counts (multiply by `gyro_scale_dps_per_lsb` for deg/s).
    pub gyro: [i16; 3],
    /// Force sensor under the heel (sensor A), ADC counts.
    pub fsr_heel: u16,
    /// Force sensor under the toe/forefoot (sensor B), ADC counts.
    pub fsr_toe: u16,
}

/// What the module says about itself (the *device info* characteristic).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceInfo {
    /// Wire protocol version the module speaks.
    pub protocol_version: u8,
    /// Stable device id (e.g. derived from the BLE MAC), 8 bytes, shown as hex.
    pub device_id: [u8; 8],
    /// Accelerometer part name, e.g. "ADXL345".
    pub accel_model: String,
    /// Gyroscope part name, e.g. "L3G4200D".
    pub gyro_model: String,
    /// Accelerometer full-scale range, +- g.
    pub accel_range_g: f32,
    /// Accelerometer scale factor, g per LSB.
    pub accel_scale_g_per_lsb: f32,
    /// Gyroscope full-scale range, +- deg/s.
    pub gyro_range_dps: f32,
    /// Gyroscope scale factor, deg/s per LSB.
    pub gyro_scale_dps_per_lsb: f32,
    /// Force sensor ADC resolution, bits.
    pub force_adc_bits: u8,
    /// Sample rate, Hz.
    pub sample_rate_hz: f32,
    /// Firmware version (major, minor, patch).
    pub firmware_version: [u8; 3],
    /// Battery charge, percent (0-100), 255 if unknown.
    pub battery_pct: u8,
}

/// The gyroscope low-pass cut-off the PLASYS firmware sets on an L3G4200D at 100 Hz output
/// rate (its LPF2 at 12.5 Hz, the thesis's setting; `docs/protocol.md` section 3), Hz.
pub const L3G4200D_LPF2_CUTOFF_AT_100_HZ: f64 = 12.5;

impl DeviceInfo {
    /// The low-pass filters of the module's parts, from the parts and rate it reports (the
    /// normative table in docs/protocol.md "Sensor filters"). Known: an L3G4200D at 100 Hz
    /// (LPF2 12.5 Hz, as the PLASYS firmware sets it) beside an ADXL345 (bandwidth half its
    /// rate). `None` for any other combination (not aligned, as recordings of unknown sensors).
    pub fn sensor_filters(&self) -> Option<crate::types::SensorFilters> {
        let rate_hz = f64::from(self.sample_rate_hz);
        let gyro_cutoff_hz = match self.gyro_model.as_str() {
            "L3G4200D" if (rate_hz - 100.0).abs() < 0.5 => L3G4200D_LPF2_CUTOFF_AT_100_HZ,
            _ => return None,
        };
        let accel_cutoff_hz = match self.accel_model.as_str() {
            "ADXL345" => 0.5 * rate_hz,
            _ => return None,
        };
        Some(crate::types::SensorFilters {
            gyro_cutoff_hz,
            accel_cutoff_hz,
            rate_hz,
        })
    }

    /// How much the module's gyroscope output lags its accelerometer output, s (see
    /// [`SensorFilters::gyro_lag_s`]; 13.5 ms for the thesis module, 0 for unknown parts).
    ///
    /// [`SensorFilters::gyro_lag_s`]: crate::types::SensorFilters::gyro_lag_s
    pub fn gyro_lag_s(&self) -> f64 {
        self.sensor_filters().map_or(0.0, |f| f.gyro_lag_s())
    }

    /// The thesis's foot BSU: ADXL345 (full resolution 3.9 mg/LSB, +-16 g), L3G4200D
    /// (70 mdps/LSB, +-2000 dps), 10-bit force ADC, 100 Hz.
    pub fn thesis_module(device_id: [u8; 8]) -> Self {
        Self {
            protocol_version: 1,
            device_id,
            accel_model: "ADXL345".to_owned(),
            gyro_model: "L3G4200D".to_owned(),
            accel_range_g: 16.0,
            accel_scale_g_per_lsb: 0.0039,
            gyro_range_dps: 2000.0,
            gyro_scale_dps_per_lsb: 0.070,
            force_adc_bits: 10,
            sample_rate_hz: 100.0,
            firmware_version: [1, 0, 0],
            battery_pct: 255,
        }
    }

    /// The device id as 16 lowercase hex digits.
    pub fn device_id_hex(&self) -> String {
        self.device_id.iter().map(|b| format!("{b:02x}")).collect()
    }
}
