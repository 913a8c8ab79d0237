//! Export of a stored trip: GPX 1.1, GeoJSON, CSV (per stride, per sample).
//!
//! ## Placing a track on the map
//!
//! A track is in metres from the trip's start, in navigation's own frame (+x is the initial
//! heading of the foot, not true east). To give it latitudes and longitudes we need an anchor
//! (where the frame is on Earth) and a rotation (where +x points):
//!
//! 1. **Anchor**: the trip's first *good* GPS fix (finite, horizontal accuracy at most
//!    [`GOOD_FIX_H_ACC_M`]); the track position at that fix's time (interpolated between
//!    strides) is placed on the fix. Without one, the user-given origin
//!    ([`ExportOptions::origin`]) is the trip's start. Without either, GPX and GeoJSON export
//!    fail with a request for an origin; CSV then has empty latitude/longitude columns.
//! 2. **Rotation**: a compass bearing given by the user ([`ExportOptions::initial_bearing_deg`],
//!    the direction of the initial heading, degrees clockwise from north) wins; else, with a GPS
//!    anchor and good fixes at least [`MIN_ALIGN_DISTANCE_M`] from it, the least-squares
//!    rotation that best lays the track on those fixes; else none (+x is east).
//!
//! 3. **Fusion**: with good GPS fixes, the learning layer's fusion (`plasys_core::learn`, the
//!    smoother over the whole trip, default priors) places every stride on Earth instead of
//!    the one rigid rotation: heading drift, distance scale and GPS multipath are estimated
//!    along the trip. A point between strides (or the start) takes the nearest stride's fused
//!    position plus its track offset, rotated by that stride's fused heading correction. When
//!    the fusion cannot anchor (track too short, too few fixes), the rigid placement is used.
//!
//! Metres become degrees through `plasys_core::geo` (WGS84, local east/north/up at the anchor).
//!
//! Times: a record's `t_s` is seconds after the trip's `started_at`.

use crate::db::{self, Database};
use crate::error::{Error, Result, StorageResult};
use crate::model::{Track, TrackId, TripId, TripRow};
use plasys_core::geo::{GeoPoint, LocalFrame};
use plasys_core::learn::{fuse_trip, FusionConfig, FusionResult, Priors};
use plasys_core::nav::{Activity, StrideRecord};
use plasys_core::{GpsFix, ImuSample};
use std::io::Write;
use std::str::FromStr;

/// A GPS fix with a horizontal accuracy (1 sigma) at most this is good enough to anchor, m.
pub const GOOD_FIX_H_ACC_M: f64 = 20.0;
/// GPS fixes closer than this to the anchor do not vote on the rotation, m.
pub const MIN_ALIGN_DISTANCE_M: f64 = 15.0;

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// GPX 1.1: the track with times (and the GPS fixes as a second track).
    Gpx,
    /// GeoJSON FeatureCollection: a LineString of the path plus one Point per stride.
    GeoJson,
    /// CSV, one row per stride.
    Csv,
    /// CSV, one row per decoded IMU sample (SI units).
    CsvSamples,
}

impl FromStr for ExportFormat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "gpx" => Ok(ExportFormat::Gpx),
            "geojson" => Ok(ExportFormat::GeoJson),
            "csv" => Ok(ExportFormat::Csv),
            "csv-samples" => Ok(ExportFormat::CsvSamples),
            other => Err(format!(
                "unknown export format {other:?}; expected gpx, geojson, csv or csv-samples"
            )),
        }
    }
}

/// Where a trip starts on Earth, when it has no GPS fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoOrigin {
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees (WGS84).
    pub lon_deg: f64,
    /// Altitude, m.
    pub alt_m: f64,
}

/// Options of an export.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportOptions {
    /// Which track (default: the trip's newest).
    pub track: Option<TrackId>,
    /// The trip's start on Earth, used when the trip has no good GPS fix.
    pub origin: Option<GeoOrigin>,
    /// Compass bearing of the initial heading (track +x), degrees clockwise from north.
    pub initial_bearing_deg: Option<f64>,
}

/// The fused track of a trip (see the module docs, 3.).
#[derive(Clone, Debug, PartialEq)]
pub struct FusedPlacement {
    /// The fusion's local frame.
    pub frame: LocalFrame,
    /// Stride times, s.
    pub t_s: Vec<f64>,
    /// Track positions at those times (track frame), m.
    pub track_m: Vec<[f64; 2]>,
    /// Fused east/north in `frame`, m.
    pub enu_m: Vec<[f64; 2]>,
    /// Rotation track frame -> east/north at each stride, rad.
    pub rotation_rad: Vec<f64>,
}

impl FusedPlacement {
    fn from_fusion(points: &[StrideRecord], r: &FusionResult) -> Option<Self> {
        let frame = r.frame?;
        let mut out = FusedPlacement {
            frame,
            t_s: Vec::new(),
            track_m: Vec::new(),
            enu_m: Vec::new(),
            rotation_rad: Vec::new(),
        };
        for fp in &r.points {
            let Some(i) = points.iter().position(|p| p.t_s == fp.t_s) else {
                continue;
            };
            fp.geo?;
            out.t_s.push(fp.t_s);
            out.track_m
                .push([points[i].position_m[0], points[i].position_m[1]]);
            out.enu_m.push(fp.position_m);
            out.rotation_rad
                .push(fp.heading_rad - points[i].heading_rad);
        }
        (!out.t_s.is_empty()).then_some(out)
    }

    fn to_geo(&self, t_s: f64, p: [f64; 3]) -> (f64, f64, f64) {
        let i = self.t_s.partition_point(|&t| t <= t_s);
        let j = match i {
            0 => 0,
            i if i >= self.t_s.len() => self.t_s.len() - 1,
            i if (t_s - self.t_s[i - 1]) <= (self.t_s[i] - t_s) => i - 1,
            i => i,
        };
        let d = [p[0] - self.track_m[j][0], p[1] - self.track_m[j][1]];
        let (s, c) = self.rotation_rad[j].sin_cos();
        let q = [
            self.enu_m[j][0] + c * d[0] - s * d[1],
            self.enu_m[j][1] + s * d[0] + c * d[1],
        ];
        let g = self.frame.to_geo([q[0], q[1], p[2]]);
        (g.lat_deg, g.lon_deg, g.alt_m)
    }
}

/// How track metres are put on the map.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The point on Earth of track position `anchor_track_m`.
    pub anchor: GeoOrigin,
    /// Track position (east, north) that sits on the anchor, m.
    pub anchor_track_m: [f64; 2],
    /// Rotation from track frame to map east/north, rad, counter-clockwise.
    pub rotation_rad: f64,
    /// Where the anchor came from.
    pub anchor_source: AnchorSource,
    /// The fused track, when the fusion could anchor on the trip's GPS.
    pub fused: Option<FusedPlacement>,
}

/// Where a placement's anchor came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnchorSource {
    /// The trip's first good GPS fix.
    Gps,
    /// The user-given origin.
    UserOrigin,
}

fn is_good_fix(f: &GpsFix) -> bool {
    [f.t_s, f.lat_deg, f.lon_deg, f.alt_m, f.h_acc_m]
        .iter()
        .all(|v| v.is_finite())
        && f.h_acc_m >= 0.0
        && f.h_acc_m <= GOOD_FIX_H_ACC_M
        && f.lat_deg.abs() <= 89.0
        && f.lon_deg.abs() <= 180.0
}

fn frame_of(origin: &GeoOrigin) -> LocalFrame {
    LocalFrame::new(GeoPoint {
        lat_deg: origin.lat_deg,
        lon_deg: origin.lon_deg,
        alt_m: origin.alt_m,
    })
}

/// Local east/north metres of `p` from `origin` (at the origin's altitude).
fn geo_to_local(origin: &GeoOrigin, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
    let e = frame_of(origin).to_enu(GeoPoint {
        lat_deg,
        lon_deg,
        alt_m: origin.alt_m,
    });
    [e[0], e[1]]
}

/// Track position (east, north) at time `t_s`: linear between stride records, the start (0, 0)
/// before the first, the last record after the end.
pub fn track_position_at(points: &[StrideRecord], t_s: f64) -> [f64; 2] {
    let Some(first) = points.first() else {
        return [0.0, 0.0];
    };
    if t_s <= first.t_s {
        // Between the start (t = 0 at the origin) and the first stance.
        if first.t_s <= 0.0 || t_s <= 0.0 {
            return [0.0, 0.0];
        }
        let a = t_s / first.t_s;
        return [a * first.position_m[0], a * first.position_m[1]];
    }
    let i = points.partition_point(|p| p.t_s <= t_s);
    if i >= points.len() {
        let p = points[points.len() - 1].position_m;
        return [p[0], p[1]];
    }
    let (p0, p1) = (&points[i - 1], &points[i]);
    let dt = p1.t_s - p0.t_s;
    let a = if dt > 0.0 { (t_s - p0.t_s) / dt } else { 1.0 };
    [
        p0.position_m[0] + a * (p1.position_m[0] - p0.position_m[0]),
        p0.position_m[1] + a * (p1.position_m[1] - p0.position_m[1]),
    ]
}

impl Placement {
    /// Works out the placement of `points` from the trip's GPS fixes and the options (see the
    /// module docs). `None` when there is neither a good fix nor an origin.
    pub fn resolve(points: &[StrideRecord], gps: &[GpsFix], opts: &ExportOptions) -> Option<Self> {
        let user_rotation = opts
            .initial_bearing_deg
            .filter(|b| b.is_finite())
            .map(|b| (90.0 - b).to_radians());
        let good: Vec<&GpsFix> = gps.iter().filter(|f| is_good_fix(f)).collect();
        if let Some(first) = good.first() {
            let anchor = GeoOrigin {
                lat_deg: first.lat_deg,
                lon_deg: first.lon_deg,
                alt_m: first.alt_m,
            };
            let anchor_track_m = track_position_at(points, first.t_s);
            let rotation_rad = user_rotation.unwrap_or_else(|| {
                // Least-squares rotation (2-D Procrustes) of track offsets onto GPS offsets.
                let (mut dot, mut cross) = (0.0, 0.0);
                for f in &good[1..] {
                    let g = geo_to_local(&anchor, f.lat_deg, f.lon_deg);
                    if g[0].hypot(g[1]) < MIN_ALIGN_DISTANCE_M {
                        continue;
                    }
                    let p = track_position_at(points, f.t_s);
                    let x = [p[0] - anchor_track_m[0], p[1] - anchor_track_m[1]];
                    let w = 1.0 / (1.0 + f.h_acc_m * f.h_acc_m);
                    dot += w * (x[0] * g[0] + x[1] * g[1]);
                    cross += w * (x[0] * g[1] - x[1] * g[0]);
                }
                if dot == 0.0 && cross == 0.0 {
                    0.0
                } else {
                    cross.atan2(dot)
                }
            });
            let fused = if user_rotation.is_none() {
                fuse_trip(
                    &FusionConfig::default(),
                    Priors::default(),
                    points,
                    gps,
                    true,
                )
                .ok()
                .and_then(|r| FusedPlacement::from_fusion(points, &r))
            } else {
                None
            };
            return Some(Placement {
                anchor,
                anchor_track_m,
                rotation_rad,
                anchor_source: AnchorSource::Gps,
                fused,
            });
        }
        let origin = opts.origin.filter(|o| {
            o.lat_deg.is_finite()
                && o.lon_deg.is_finite()
                && o.alt_m.is_finite()
                && o.lat_deg.abs() <= 89.0
                && o.lon_deg.abs() <= 180.0
        })?;
        Some(Placement {
            anchor: origin,
            anchor_track_m: [0.0, 0.0],
            rotation_rad: user_rotation.unwrap_or(0.0),
            anchor_source: AnchorSource::UserOrigin,
            fused: None,
        })
    }

    /// Map (east, north) metres from the anchor of a track position.
    pub fn to_map_m(&self, p: [f64; 3]) -> [f64; 2] {
        let x = p[0] - self.anchor_track_m[0];
        let y = p[1] - self.anchor_track_m[1];
        let (s, c) = self.rotation_rad.sin_cos();
        [c * x - s * y, s * x + c * y]
    }

    /// Latitude, longitude (degrees) and altitude (m) of a track position, by the rigid
    /// placement (anchor and rotation).
    pub fn to_geo(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let [e, n] = self.to_map_m(p);
        let g = frame_of(&self.anchor).to_geo([e, n, p[2]]);
        (g.lat_deg, g.lon_deg, g.alt_m)
    }

    /// Latitude, longitude (degrees) and altitude (m) of the track position `p` at time
    /// `t_s`: by the fusion when there is one, else [`Placement::to_geo`].
    pub fn to_geo_at(&self, t_s: f64, p: [f64; 3]) -> (f64, f64, f64) {
        match &self.fused {
            Some(f) => f.to_geo(t_s, p),
            None => self.to_geo(p),
        }
    }
}

/// The points of a path: the start (t = 0, origin) followed by the stride records.
pub fn path_points(track: &Track) -> Vec<StrideRecord> {
    let mut out = Vec::with_capacity(track.points.len() + 1);
    let starts_at_origin = track
        .points
        .first()
        .is_some_and(|p| p.position_m[0].hypot(p.position_m[1]) < 0.01 && p.t_s <= 0.0);
    if !starts_at_origin {
        out.push(StrideRecord {
            t_s: 0.0,
            position_m: [0.0; 3],
            heading_rad: track.points.first().map_or(0.0, |p| p.heading_rad),
            sigma_m: [0.0; 3],
            activity: Activity::default(),
            floor: 0,
        });
    }
    out.extend_from_slice(&track.points);
    out
}

fn time_of(started_at: f64, t_s: f64) -> Result<time::OffsetDateTime> {
    let ns = ((started_at + t_s) * 1e9).round();
    if !ns.is_finite() {
        return Err(Error::Export("time is not finite".to_owned()));
    }
    time::OffsetDateTime::from_unix_timestamp_nanos(ns as i128)
        .map_err(|e| Error::Export(format!("time out of range: {e}")))
}

/// A Unix time (s) as RFC 3339 in UTC with seconds, e.g. `2026-12-12T07:02:56Z`
/// (`-` when out of range).
pub fn utc_rfc3339(unix_s: f64) -> String {
    let Ok(t) = time_of(unix_s.round(), 0.0) else {
        return "-".to_owned();
    };
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second()
    )
}

/// What an export needs: the trip row, the chosen track and the GPS fixes.
pub struct ExportInput {
    /// The trip.
    pub trip: TripRow,
    /// The track.
    pub track: Track,
    /// The trip's GPS fixes.
    pub gps: Vec<GpsFix>,
}

/// Loads the trip, the chosen track (default the newest) and GPS fixes.
pub fn load_input(
    db: &mut Database,
    trip: TripId,
    track: Option<TrackId>,
) -> StorageResult<ExportInput> {
    let row = db.trip_row(trip)?;
    let track = match track {
        Some(t) => {
            let t = db.track(t)?;
            if t.info.trip_id != trip {
                return Err(Error::InvalidInput(format!(
                    "track {} belongs to trip {}, not {trip}",
                    t.info.id, t.info.trip_id
                ))
                .into());
            }
            t
        }
        None => db.latest_track(trip)?.ok_or(Error::WrongState {
            id: trip,
            state: row.state.name(),
            needed: "and has no track yet: reprocess it first",
        })?,
    };
    let gps = db::gps_fixes_conn(db.conn(), trip)?;
    Ok(ExportInput {
        trip: row,
        track,
        gps,
    })
}

fn no_anchor(trip: TripId) -> Error {
    Error::InvalidInput(format!(
        "trip {trip} has no good GPS fix to place it on the map; give an origin (latitude, longitude)"
    ))
}

/// Writes GPX 1.1.
pub fn write_gpx(input: &ExportInput, opts: &ExportOptions, out: impl Write) -> StorageResult<()> {
    Ok(write_gpx_inner(input, opts, out)?)
}

fn write_gpx_inner(input: &ExportInput, opts: &ExportOptions, out: impl Write) -> Result<()> {
    let place = Placement::resolve(&input.track.points, &input.gps, opts)
        .ok_or_else(|| no_anchor(input.trip.id))?;
    let started = input.trip.started_at;
    let mut seg = gpx::TrackSegment::new();
    for p in path_points(&input.track) {
        let (lat, lon, alt) = place.to_geo_at(p.t_s, p.position_m);
        let mut wp = gpx::Waypoint::new(geo_types::Point::new(lon, lat));
        wp.elevation = Some(alt);
        wp.time = Some(time_of(started, p.t_s)?.into());
        seg.points.push(wp);
    }
    let mut trk = gpx::Track::new();
    trk.name = Some(format!("PLASYS trip {}", input.trip.id));
    trk.description = Some(format!(
        "method {}, {:.1} m, {} strides",
        input.track.info.method, input.track.info.distance_m, input.track.info.strides
    ));
    trk.source = Some("plasys".to_owned());
    trk.segments.push(seg);
    let mut doc = gpx::Gpx {
        version: gpx::GpxVersion::Gpx11,
        creator: Some("plasys".to_owned()),
        ..Default::default()
    };
    doc.metadata = Some(gpx::Metadata {
        name: Some(format!("PLASYS trip {}", input.trip.id)),
        time: Some(time_of(started, 0.0)?.into()),
        ..Default::default()
    });
    doc.tracks.push(trk);
    let good: Vec<&GpsFix> = input.gps.iter().filter(|f| is_good_fix(f)).collect();
    if !good.is_empty() {
        let mut seg = gpx::TrackSegment::new();
        for f in good {
            let mut wp = gpx::Waypoint::new(geo_types::Point::new(f.lon_deg, f.lat_deg));
            wp.elevation = Some(f.alt_m);
            wp.time = Some(time_of(started, f.t_s)?.into());
            seg.points.push(wp);
        }
        let mut trk = gpx::Track::new();
        trk.name = Some("GPS fixes".to_owned());
        trk.segments.push(seg);
        doc.tracks.push(trk);
    }
    gpx::write(&doc, out).map_err(|e| Error::Export(format!("gpx: {e}")))
}

fn props(pairs: Vec<(&str, serde_json::Value)>) -> geojson::JsonObject {
    pairs.into_iter().map(|(k, v)| (k.to_owned(), v)).collect()
}

/// Writes a GeoJSON FeatureCollection: the path as a LineString (with the trip summary as
/// properties), then one Point per stride (time, local position, heading, 1-sigma).
pub fn write_geojson(
    input: &ExportInput,
    opts: &ExportOptions,
    mut out: impl Write,
) -> StorageResult<()> {
    let run = || -> Result<String> {
        use serde_json::json;
        let place = Placement::resolve(&input.track.points, &input.gps, opts)
            .ok_or_else(|| no_anchor(input.trip.id))?;
        let pos = |t_s: f64, p: [f64; 3]| {
            let (lat, lon, alt) = place.to_geo_at(t_s, p);
            vec![lon, lat, alt]
        };
        let info = &input.track.info;
        let mut features = vec![geojson::Feature {
            geometry: Some(geojson::Geometry::new(geojson::Value::LineString(
                path_points(&input.track)
                    .iter()
                    .map(|p| pos(p.t_s, p.position_m))
                    .collect(),
            ))),
            properties: Some(props(vec![
                ("kind", json!("path")),
                ("trip_id", json!(input.trip.id)),
                ("track_id", json!(info.id)),
                ("method", json!(info.method)),
                ("started_at", json!(input.trip.started_at)),
                ("distance_m", json!(info.distance_m)),
                ("strides", json!(info.strides)),
                ("steps", json!(info.steps)),
                ("duration_s", json!(info.duration_s)),
                ("gap_s", json!(info.gap_s)),
                (
                    "anchor",
                    json!(match place.anchor_source {
                        AnchorSource::Gps => "gps",
                        AnchorSource::UserOrigin => "origin",
                    }),
                ),
                (
                    "placement",
                    json!(if place.fused.is_some() {
                        "fusion"
                    } else {
                        "rigid"
                    }),
                ),
            ])),
            ..Default::default()
        }];
        for (i, p) in input.track.points.iter().enumerate() {
            features.push(geojson::Feature {
                geometry: Some(geojson::Geometry::new(geojson::Value::Point(pos(
                    p.t_s,
                    p.position_m,
                )))),
                properties: Some(props(vec![
                    ("kind", json!("stride")),
                    ("index", json!(i)),
                    ("t_s", json!(p.t_s)),
                    ("e_m", json!(p.position_m[0])),
                    ("n_m", json!(p.position_m[1])),
                    ("u_m", json!(p.position_m[2])),
                    ("heading_rad", json!(p.heading_rad)),
                    ("sigma_e_m", json!(p.sigma_m[0])),
                    ("sigma_n_m", json!(p.sigma_m[1])),
                    ("sigma_u_m", json!(p.sigma_m[2])),
                ])),
                ..Default::default()
            });
        }
        let fc = geojson::FeatureCollection {
            bbox: None,
            features,
            foreign_members: None,
        };
        Ok(geojson::GeoJson::from(fc).to_string())
    };
    let text = run()?;
    out.write_all(text.as_bytes())
        .and_then(|_| out.write_all(b"\n"))
        .map_err(|e| Error::Export(format!("write: {e}")))?;
    Ok(())
}

/// Writes one CSV row per stride: index, time, local position (m, track frame), heading,
/// 1-sigma, and latitude/longitude when the trip can be placed (else empty).
pub fn write_csv_strides(
    input: &ExportInput,
    opts: &ExportOptions,
    out: impl Write,
) -> StorageResult<()> {
    let run = || -> Result<()> {
        let place = Placement::resolve(&input.track.points, &input.gps, opts);
        let mut w = csv::Writer::from_writer(out);
        let err = |e: csv::Error| Error::Export(format!("csv: {e}"));
        w.write_record([
            "index",
            "t_s",
            "e_m",
            "n_m",
            "u_m",
            "heading_rad",
            "sigma_e_m",
            "sigma_n_m",
            "sigma_u_m",
            "lat_deg",
            "lon_deg",
            "alt_m",
        ])
        .map_err(err)?;
        for (i, p) in input.track.points.iter().enumerate() {
            let geo = place.as_ref().map(|pl| pl.to_geo_at(p.t_s, p.position_m));
            let mut rec = vec![
                i.to_string(),
                format!("{:.3}", p.t_s),
                format!("{:.4}", p.position_m[0]),
                format!("{:.4}", p.position_m[1]),
                format!("{:.4}", p.position_m[2]),
                format!("{:.5}", p.heading_rad),
                format!("{:.4}", p.sigma_m[0]),
                format!("{:.4}", p.sigma_m[1]),
                format!("{:.4}", p.sigma_m[2]),
            ];
            match geo {
                Some((lat, lon, alt)) => {
                    rec.push(format!("{lat:.8}"));
                    rec.push(format!("{lon:.8}"));
                    rec.push(format!("{alt:.3}"));
                }
                None => rec.extend([String::new(), String::new(), String::new()]),
            }
            w.write_record(&rec).map_err(err)?;
        }
        w.flush()
            .map_err(|e| Error::Export(format!("write: {e}")))?;
        Ok(())
    };
    Ok(run()?)
}

/// Writes one CSV row per IMU sample (SI units; force sensors in raw counts, empty if absent).
pub fn write_csv_samples(samples: &[ImuSample], out: impl Write) -> StorageResult<()> {
    let run = || -> Result<()> {
        let mut w = csv::Writer::from_writer(out);
        let err = |e: csv::Error| Error::Export(format!("csv: {e}"));
        w.write_record([
            "t_s",
            "accel_x_mps2",
            "accel_y_mps2",
            "accel_z_mps2",
            "gyro_x_rad_s",
            "gyro_y_rad_s",
            "gyro_z_rad_s",
            "fsr_heel",
            "fsr_toe",
        ])
        .map_err(err)?;
        let opt = |v: Option<f64>| v.map(|v| format!("{v}")).unwrap_or_default();
        for s in samples {
            w.write_record([
                format!("{:.6}", s.t_s),
                format!("{:.6}", s.accel_mps2[0]),
                format!("{:.6}", s.accel_mps2[1]),
                format!("{:.6}", s.accel_mps2[2]),
                format!("{:.7}", s.gyro_rad_s[0]),
                format!("{:.7}", s.gyro_rad_s[1]),
                format!("{:.7}", s.gyro_rad_s[2]),
                opt(s.fsr_heel),
                opt(s.fsr_toe),
            ])
            .map_err(err)?;
        }
        w.flush()
            .map_err(|e| Error::Export(format!("write: {e}")))?;
        Ok(())
    };
    Ok(run()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, e: f64, n: f64) -> StrideRecord {
        StrideRecord {
            t_s: t,
            position_m: [e, n, 0.0],
            heading_rad: 0.0,
            sigma_m: [0.1; 3],
            activity: Activity::default(),
            floor: 0,
        }
    }

    #[test]
    fn interpolates_track_position() {
        let pts = [rec(1.0, 1.0, 0.0), rec(2.0, 3.0, 2.0)];
        assert_eq!(track_position_at(&pts, 0.5), [0.5, 0.0]);
        assert_eq!(track_position_at(&pts, 1.5), [2.0, 1.0]);
        assert_eq!(track_position_at(&pts, 9.0), [3.0, 2.0]);
        assert_eq!(track_position_at(&[], 9.0), [0.0, 0.0]);
    }

    #[test]
    fn origin_placement_maps_metres_to_degrees() {
        let opts = ExportOptions {
            origin: Some(GeoOrigin {
                lat_deg: 45.0,
                lon_deg: 7.0,
                alt_m: 100.0,
            }),
            initial_bearing_deg: Some(0.0), // initial heading points north
            ..Default::default()
        };
        let p = Placement::resolve(&[], &[], &opts).expect("placed");
        assert_eq!(p.anchor_source, AnchorSource::UserOrigin);
        // 100 m along the initial heading = 100 m north.
        let (lat, lon, alt) = p.to_geo([100.0, 0.0, 2.0]);
        let back = geo_to_local(&p.anchor, lat, lon);
        assert!(
            // Exact geodesy: the tangent-plane point is not on the anchor's altitude surface,
            // which moves it by well under a millimetre.
            (back[0]).abs() < 1e-3 && (back[1] - 100.0).abs() < 1e-3,
            "{back:?}"
        );
        assert!((lat - 45.0 - 100.0 / 111_132.0).abs() < 1e-6);
        assert!((alt - 102.0).abs() < 0.01, "{alt}");
    }

    #[test]
    fn gps_anchor_and_rotation_are_recovered() {
        // The true path goes north-west (bearing 315) at 1.2 m/s; the track frame has +x along
        // the initial heading, so track positions are along +x.
        let anchor = GeoOrigin {
            lat_deg: 52.0,
            lon_deg: 13.0,
            alt_m: 40.0,
        };
        let truth_rot = (90.0_f64 - 315.0).to_radians();
        let pts: Vec<StrideRecord> = (1..=60)
            .map(|i| rec(i as f64, 1.2 * i as f64, 0.0))
            .collect();
        let place_true = Placement {
            anchor,
            anchor_track_m: [0.0, 0.0],
            rotation_rad: truth_rot,
            anchor_source: AnchorSource::Gps,
            fused: None,
        };
        let mut gps = vec![GpsFix {
            t_s: 0.0,
            lat_deg: 52.0,
            lon_deg: 13.0,
            alt_m: 40.0,
            h_acc_m: 4.0,
            velocity: None,
        }];
        for t in [20.0, 40.0, 60.0] {
            let (lat, lon, _) = place_true.to_geo([1.2 * t, 0.0, 0.0]);
            gps.push(GpsFix {
                t_s: t,
                lat_deg: lat,
                lon_deg: lon,
                alt_m: 40.0,
                h_acc_m: 5.0,
                velocity: None,
            });
        }
        // A bad fix (accuracy 80 m) first must not become the anchor.
        gps.insert(
            0,
            GpsFix {
                t_s: 0.0,
                lat_deg: 10.0,
                lon_deg: 10.0,
                alt_m: 0.0,
                h_acc_m: 80.0,
                velocity: None,
            },
        );
        let p = Placement::resolve(&pts, &gps, &ExportOptions::default()).expect("placed");
        assert_eq!(p.anchor_source, AnchorSource::Gps);
        let d =
            (p.rotation_rad - truth_rot).sin().abs() + (1.0 - (p.rotation_rad - truth_rot).cos());
        assert!(d < 1e-9, "{} vs {truth_rot}", p.rotation_rad);
        let (lat, lon, _) = p.to_geo(pts[39].position_m);
        let err = geo_to_local(&anchor, lat, lon);
        let want = geo_to_local(&anchor, gps[3].lat_deg, gps[3].lon_deg);
        assert!((err[0] - want[0]).abs() < 1e-3 && (err[1] - want[1]).abs() < 1e-3);
    }

    #[test]
    fn fusion_follows_a_drifting_track_that_no_rigid_rotation_fits() {
        // Truth: straight east at 1.3 m/s, a stride every 1.1 s. The INS heading drifts by
        // 1 mrad/s, so its track curves; GPS (exact here, 3 m reported) sees the truth.
        let anchor = GeoOrigin {
            lat_deg: 41.0,
            lon_deg: -8.0,
            alt_m: 50.0,
        };
        let truth_frame = frame_of(&anchor);
        let (mut pts, mut gps) = (Vec::new(), Vec::new());
        let (mut pos, mut heading) = ([0.0f64, 0.0f64], 0.0f64);
        for k in 0..300 {
            let t = 1.1 * k as f64;
            pts.push(StrideRecord {
                t_s: t,
                position_m: [pos[0], pos[1], 0.0],
                heading_rad: heading,
                sigma_m: [0.1; 3],
                activity: Activity::Walk,
                floor: 0,
            });
            // The next stride: 1.43 m along the INS's (drifting) heading.
            heading += 1e-3 * 1.1;
            pos = [pos[0] + 1.43 * heading.cos(), pos[1] + 1.43 * heading.sin()];
        }
        for k in 0..330 {
            let t = k as f64;
            let g = truth_frame.to_geo([1.3 * t, 0.0, 0.0]);
            gps.push(GpsFix {
                t_s: t,
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                alt_m: 50.0,
                h_acc_m: 3.0,
                velocity: None,
            });
        }
        let p = Placement::resolve(&pts, &gps, &ExportOptions::default()).expect("placed");
        assert!(p.fused.is_some(), "the fusion anchored");
        let last = pts[pts.len() - 1];
        let truth_end = [1.3 * last.t_s, 0.0];
        let err = |(lat, lon, _): (f64, f64, f64)| {
            let q = geo_to_local(&anchor, lat, lon);
            (q[0] - truth_end[0]).hypot(q[1] - truth_end[1])
        };
        let fused = err(p.to_geo_at(last.t_s, last.position_m));
        let rigid = err(p.to_geo(last.position_m));
        // Within about the fixes' reported accuracy (3 m; 3.02 m since the fusion places each
        // fix on the stride after it, docs/learning.md 18 Dec evening), and far better than
        // the rigid rotation (17.6 m).
        assert!(
            fused < 3.3 && fused < 0.25 * rigid,
            "fused {fused:.2} m, rigid {rigid:.2} m"
        );
    }

    #[test]
    fn no_anchor_no_placement() {
        assert!(Placement::resolve(&[], &[], &ExportOptions::default()).is_none());
    }

    #[test]
    fn formats_utc() {
        assert_eq!(utc_rfc3339(1_700_000_000.0), "2023-11-14T22:13:20Z");
        assert_eq!(utc_rfc3339(f64::NAN), "-");
    }
}
