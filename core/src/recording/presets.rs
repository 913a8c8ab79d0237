//! Import presets for the CSV exports of common foot IMUs, so that their files load with one
//! name instead of a column map. Each preset is nothing but [`ImportOptions`]: the same as
//! spelling out the flags (see README.md for the equivalent flags).

use std::fmt;
use std::str::FromStr;

use super::csv_import::{AccelUnit, ColumnMap, GyroUnit, ImportOptions, TimeUnit};

/// A known CSV layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// PLASYS's own layout (`t_s,ax,ay,az,gx,gy,gz[,fsr_heel,fsr_toe]`; s, m/s^2, rad/s).
    Plasys,
    /// x-io NGIMU / x-IMU3 CSV: `Time (s)`, `Gyroscope X (deg/s)`..., `Accelerometer X (g)`...
    Ngimu,
    /// LORD MicroStrain SensorConnect export of the scaled outputs (`...:scaledAccelX` in g,
    /// `...:scaledGyroX` in rad/s, `Time` in s).
    SensorconnectScaled,
    /// LORD MicroStrain SensorConnect export of the filter's estimated outputs
    /// (`...:estCompensatedAccelX` in m/s^2, `...:estAngularRateX` in rad/s).
    SensorconnectEstimated,
    /// gaitmap's two-row-header export (sensor / axis), left foot, at 204.8 Hz (NilsPod), m/s^2 and deg/s.
    GaitmapLeft,
    /// The same, right foot.
    GaitmapRight,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 6] = [
        Preset::Plasys,
        Preset::Ngimu,
        Preset::SensorconnectScaled,
        Preset::SensorconnectEstimated,
        Preset::GaitmapLeft,
        Preset::GaitmapRight,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Plasys => "plasys",
            Preset::Ngimu => "ngimu",
            Preset::SensorconnectScaled => "sensorconnect-scaled",
            Preset::SensorconnectEstimated => "sensorconnect-estimated",
            Preset::GaitmapLeft => "gaitmap-left",
            Preset::GaitmapRight => "gaitmap-right",
        }
    }

    /// The import options this preset stands for.
    pub fn options(self) -> ImportOptions {
        let cols = |t: Option<&str>, names: [&str; 6]| ColumnMap {
            t: t.map(str::to_owned),
            accel: [names[0], names[1], names[2]].map(str::to_owned),
            gyro: [names[3], names[4], names[5]].map(str::to_owned),
            fsr_heel: None,
            fsr_toe: None,
        };
        let gaitmap = |foot: &str| ImportOptions {
            gyro_unit: GyroUnit::Dps,
            rate_hz: Some(204.8),
            columns: Some(cols(
                None,
                ["acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"]
                    .map(|a| format!("{foot}/{a}"))
                    .each_ref()
                    .map(String::as_str),
            )),
            ..ImportOptions::default()
        };
        match self {
            Preset::Plasys => ImportOptions::default(),
            Preset::Ngimu => ImportOptions {
                accel_unit: AccelUnit::G,
                gyro_unit: GyroUnit::Dps,
                time_unit: TimeUnit::S,
                rate_hz: None,
                columns: Some(cols(
                    Some("Time (s)"),
                    [
                        "Accelerometer X (g)",
                        "Accelerometer Y (g)",
                        "Accelerometer Z (g)",
                        "Gyroscope X (deg/s)",
                        "Gyroscope Y (deg/s)",
                        "Gyroscope Z (deg/s)",
                    ],
                )),
            },
            Preset::SensorconnectScaled => ImportOptions {
                accel_unit: AccelUnit::G,
                columns: Some(cols(
                    Some("Time"),
                    [
                        "scaledAccelX",
                        "scaledAccelY",
                        "scaledAccelZ",
                        "scaledGyroX",
                        "scaledGyroY",
                        "scaledGyroZ",
                    ],
                )),
                ..ImportOptions::default()
            },
            Preset::SensorconnectEstimated => ImportOptions {
                columns: Some(cols(
                    Some("Time"),
                    [
                        "estCompensatedAccelX",
                        "estCompensatedAccelY",
                        "estCompensatedAccelZ",
                        "estAngularRateX",
                        "estAngularRateY",
                        "estAngularRateZ",
                    ],
                )),
                ..ImportOptions::default()
            },
            Preset::GaitmapLeft => gaitmap("left_sensor"),
            Preset::GaitmapRight => gaitmap("right_sensor"),
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A preset name that is not known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown import preset {got:?}; expected one of: {expected}")]
pub struct UnknownPreset {
    /// What was given.
    pub got: String,
    /// The known names.
    pub expected: String,
}

impl FromStr for Preset {
    type Err = UnknownPreset;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownPreset {
                got: s.to_owned(),
                expected: Preset::ALL.map(Preset::name).join(", "),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::import_csv;

    #[test]
    fn names_round_trip() {
        for p in Preset::ALL {
            assert_eq!(p.name().parse::<Preset>(), Ok(p));
        }
        assert!("nope".parse::<Preset>().is_err());
    }

    #[test]
    fn ngimu_header_loads() {
        let text = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n\
                    0,180,0,0,0,0,1\n0.0025,0,0,0,0,0,1\n";
        let rec = import_csv(text.as_bytes(), "x.csv", &Preset::Ngimu.options()).expect("loads");
        assert!((rec.samples[0].gyro_rad_s[0] - std::f64::consts::PI).abs() < 1e-12);
        assert!((rec.samples[0].accel_mps2[2] - 9.80665).abs() < 1e-12);
    }

    #[test]
    fn gaitmap_two_row_header_loads() {
        let text =
            "sensor,left_sensor,left_sensor,left_sensor,left_sensor,left_sensor,left_sensor\n\
                    axis,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,9.8,90,0,0\n1,0,0,9.8,0,0,0\n";
        let rec =
            import_csv(text.as_bytes(), "g.csv", &Preset::GaitmapLeft.options()).expect("loads");
        assert!((rec.samples[1].t_s - 1.0 / 204.8).abs() < 1e-12);
        assert!((rec.samples[0].gyro_rad_s[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
