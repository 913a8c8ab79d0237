//! The GPS file of `plasys simulate` and `plasys replay --gps`:
//! `t_s,lat_deg,lon_deg,alt_m,h_acc_m[,speed_mps,bearing_deg[,speed_acc_mps,bearing_acc_deg]]`,
//! `t_s` on the recording's clock, `h_acc_m` the 68 % horizontal accuracy radius (Android's
//! `getAccuracy()`); the Doppler speed (m/s), course (degrees clockwise from north) and their
//! 68 % accuracies (Android's `getSpeedAccuracyMetersPerSecond()`, `getBearingAccuracyDegrees()`)
//! are optional columns, and an optional field may be empty (no course when standing).
//!
//! A foreign header or a field that is not a number is an error naming the line; numbers that
//! cannot be a fix (NaN, out of range, non-positive accuracy) are read as they are and rejected,
//! counted, by the gate; a speed or course that cannot be one is ignored and counted by the
//! fusion ([`super::DopplerCounts`]).

use std::io::Read;

use super::error::LearnError;
use crate::types::{GpsFix, GpsVelocity};

/// The columns, in order.
pub const COLUMNS: [&str; 5] = ["t_s", "lat_deg", "lon_deg", "alt_m", "h_acc_m"];
/// Optional trailing columns.
pub const OPTIONAL_COLUMNS: [&str; 4] = [
    "speed_mps",
    "bearing_deg",
    "speed_acc_mps",
    "bearing_acc_deg",
];

/// Reads a GPS file.
pub fn read_gps_csv(reader: impl Read) -> Result<Vec<GpsFix>, LearnError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let header = r
        .headers()
        .map_err(|e| LearnError::GpsFile {
            line: 1,
            reason: format!("cannot read the header: {e}"),
        })?
        .clone();
    let names: Vec<&str> = header.iter().collect();
    let expected = COLUMNS.len();
    let ok = names.len() >= expected
        && names.len() <= expected + OPTIONAL_COLUMNS.len()
        && names[..expected] == COLUMNS
        && names[expected..] == OPTIONAL_COLUMNS[..names.len() - expected];
    if !ok {
        return Err(LearnError::GpsFile {
            line: 1,
            reason: format!(
                "header {:?}, expected \"{}[,{}]\"",
                names.join(","),
                COLUMNS.join(","),
                OPTIONAL_COLUMNS.join(",")
            ),
        });
    }
    let mut out = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let line = i as u64 + 2;
        let rec = rec.map_err(|e| LearnError::GpsFile {
            line,
            reason: e.to_string(),
        })?;
        let mut v = [None::<f64>; COLUMNS.len() + OPTIONAL_COLUMNS.len()];
        for (j, field) in rec.iter().enumerate().take(v.len()) {
            if j >= expected && field.is_empty() {
                continue;
            }
            v[j] = Some(field.parse::<f64>().map_err(|_| LearnError::GpsFile {
                line,
                reason: format!("{} = {field:?} is not a number", names[j]),
            })?);
        }
        let required = |j: usize| {
            v[j].ok_or_else(|| LearnError::GpsFile {
                line,
                reason: format!("{} is empty", names[j]),
            })
        };
        out.push(GpsFix {
            t_s: required(0)?,
            lat_deg: required(1)?,
            lon_deg: required(2)?,
            alt_m: required(3)?,
            h_acc_m: required(4)?,
            velocity: v[5].map(|speed_mps| GpsVelocity {
                speed_mps,
                bearing_deg: v[6],
                speed_acc_mps: v[7],
                bearing_acc_deg: v[8],
            }),
        });
    }
    Ok(out)
}

/// Checks that the fixes' times overlap the recording's `[start_s, end_s]` (a GPS file from
/// another clock would otherwise be silently useless).
pub fn check_overlap(fixes: &[GpsFix], start_s: f64, end_s: f64) -> Result<(), LearnError> {
    let times: Vec<f64> = fixes
        .iter()
        .map(|f| f.t_s)
        .filter(|t| t.is_finite())
        .collect();
    let (lo, hi) = times
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if times.is_empty() || hi < start_s || lo > end_s {
        return Err(LearnError::NoTimeOverlap {
            gps_start_s: if times.is_empty() { f64::NAN } else { lo },
            gps_end_s: if times.is_empty() { f64::NAN } else { hi },
            rec_start_s: start_s,
            rec_end_s: end_s,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_simulator_format_with_and_without_speed() {
        let a = "t_s,lat_deg,lon_deg,alt_m,h_acc_m\n0.5,41.1,-8.6,100.0,3.2\n";
        let f = read_gps_csv(a.as_bytes()).expect("test value");
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].h_acc_m, 3.2);
        let b =
            "t_s,lat_deg,lon_deg,alt_m,h_acc_m,speed_mps,bearing_deg\n1,41.1,-8.6,100,3,1.3,90\n";
        let f = read_gps_csv(b.as_bytes()).expect("test value");
        let v = f[0].velocity.expect("speed read");
        assert_eq!(
            (v.speed_mps, v.bearing_deg, v.speed_acc_mps),
            (1.3, Some(90.0), None)
        );
        let c = "t_s,lat_deg,lon_deg,alt_m,h_acc_m,speed_mps,bearing_deg,speed_acc_mps,bearing_acc_deg\n\
                 1,41.1,-8.6,100,3,1.3,90,0.1,4.5\n2,41.1,-8.6,100,3,0.1,,0.1,\n";
        let f = read_gps_csv(c.as_bytes()).expect("test value");
        let v = f[0].velocity.expect("speed read");
        assert_eq!((v.speed_acc_mps, v.bearing_acc_deg), (Some(0.1), Some(4.5)));
        let v = f[1].velocity.expect("speed read");
        assert_eq!((v.bearing_deg, v.bearing_acc_deg), (None, None));
        // A required field may not be empty.
        let d = "t_s,lat_deg,lon_deg,alt_m,h_acc_m\n1,,-8.6,100,3\n";
        assert!(read_gps_csv(d.as_bytes()).is_err());
    }

    #[test]
    fn foreign_header_and_bad_fields_name_the_line() {
        let e = read_gps_csv("time,lat,lon\n1,2,3\n".as_bytes()).expect_err("must fail");
        assert!(
            e.to_string().contains("line 1") && e.to_string().contains("expected"),
            "{e}"
        );
        let e = read_gps_csv(
            "t_s,lat_deg,lon_deg,alt_m,h_acc_m\n1,41,8,0,3\n2,north,8,0,3\n".as_bytes(),
        )
        .expect_err("must fail");
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("lat_deg"),
            "{e}"
        );
        // NaN parses (the gate rejects and counts it).
        let f = read_gps_csv("t_s,lat_deg,lon_deg,alt_m,h_acc_m\n1,NaN,8,0,3\n".as_bytes())
            .expect("test value");
        assert!(f[0].lat_deg.is_nan());
    }

    #[test]
    fn times_from_another_clock_are_an_error() {
        let f = vec![GpsFix {
            t_s: 1.7e9,
            lat_deg: 41.0,
            lon_deg: 8.0,
            alt_m: 0.0,
            h_acc_m: 3.0,
            velocity: None,
        }];
        let e = check_overlap(&f, 0.0, 600.0).expect_err("must fail");
        assert!(matches!(e, LearnError::NoTimeOverlap { .. }), "{e}");
        assert!(check_overlap(&f, 1.7e9 - 10.0, 1.7e9 + 10.0).is_ok());
    }
}
