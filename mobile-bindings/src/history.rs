//! Trip history on [`Plasys`]: list with paging, one trip, its track, GPS fixes and link
//! events, export, plot, delete, reprocess. Each call is one short database query except
//! those marked blocking (export, plot and reprocess decode or navigate a whole trip).

use crate::app::Plasys;
use crate::error::PlasysError;
use crate::records::{
    ExportFormat, ExportOptions, GpsFixRecord, LinkEvent, NavMethod, TrackPoint, TrackSummary,
    TripDetails, TripListItem, TripTrack,
};
use plasys_storage::export::{self, GeoOrigin, Placement};
use plasys_storage::{reprocess, Database};
use std::path::PathBuf;

/// The most trips one page may hold.
pub const MAX_PAGE: u32 = 10_000;

fn storage_options(o: &ExportOptions) -> Result<export::ExportOptions, PlasysError> {
    let origin = match (o.origin_lat_deg, o.origin_lon_deg) {
        (Some(lat_deg), Some(lon_deg)) => {
            if !(lat_deg.is_finite() && lon_deg.is_finite())
                || lat_deg.abs() > 90.0
                || lon_deg.abs() > 180.0
            {
                return Err(PlasysError::invalid(
                    "origin must be a latitude in [-90, 90] and a longitude in [-180, 180] degrees",
                ));
            }
            Some(GeoOrigin {
                lat_deg,
                lon_deg,
                alt_m: 0.0,
            })
        }
        (None, None) => None,
        _ => {
            return Err(PlasysError::invalid(
                "origin needs both a latitude and a longitude",
            ))
        }
    };
    if let Some(b) = o.initial_bearing_deg {
        if !b.is_finite() {
            return Err(PlasysError::invalid(format!(
                "initial bearing must be finite, got {b}"
            )));
        }
    }
    Ok(export::ExportOptions {
        track: o.track_id,
        origin,
        initial_bearing_deg: o.initial_bearing_deg,
    })
}

fn export_bytes(
    db: &mut Database,
    trip_id: i64,
    format: ExportFormat,
    options: &ExportOptions,
) -> Result<Vec<u8>, PlasysError> {
    let opts = storage_options(options)?;
    let mut buf = Vec::new();
    match format {
        ExportFormat::CsvSamples => {
            let decoded = reprocess::decode_trip(db, trip_id)?;
            export::write_csv_samples(&decoded.samples, &mut buf)?;
        }
        ExportFormat::Gpx | ExportFormat::GeoJson | ExportFormat::Csv => {
            let input = reprocess::load_input_or_navigate(db, trip_id, &opts)?;
            match format {
                ExportFormat::Gpx => export::write_gpx(&input, &opts, &mut buf)?,
                ExportFormat::GeoJson => export::write_geojson(&input, &opts, &mut buf)?,
                _ => export::write_csv_strides(&input, &opts, &mut buf)?,
            }
        }
    }
    Ok(buf)
}

#[uniffi::export]
impl Plasys {
    /// Trips, newest first: at most `limit` (1..=10000) after skipping `offset`.
    ///
    /// # Errors
    /// [`PlasysError::InvalidInput`] for a limit out of range; storage errors.
    pub fn list_trips(&self, offset: u64, limit: u32) -> Result<Vec<TripListItem>, PlasysError> {
        if limit == 0 || limit > MAX_PAGE {
            return Err(PlasysError::invalid(format!(
                "page size must be 1..={MAX_PAGE}, got {limit}"
            )));
        }
        self.with_db(|db| {
            Ok(db
                .list_trips(limit, offset)?
                .into_iter()
                .map(TripListItem::from)
                .collect())
        })
    }

    /// How many trips are stored.
    ///
    /// # Errors
    /// Storage errors.
    pub fn trip_count(&self) -> Result<u64, PlasysError> {
        self.with_db(|db| Ok(db.count_trips()?))
    }

    /// One trip with its runs and counts.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; storage errors.
    pub fn trip(&self, trip_id: i64) -> Result<TripDetails, PlasysError> {
        self.with_db(|db| Ok(db.trip(trip_id)?.into()))
    }

    /// A trip's track (`track_id`: one of its runs; none: the newest), one point per stride
    /// with its 1-sigma, with latitude/longitude when the trip can be placed (a good GPS fix,
    /// or the origin in `options`).
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`], [`PlasysError::NotFound`] (track),
    /// [`PlasysError::InvalidInput`] when the trip has no track yet (reprocess it).
    pub fn track(&self, trip_id: i64, options: ExportOptions) -> Result<TripTrack, PlasysError> {
        let opts = storage_options(&options)?;
        self.with_db(|db| {
            let input = export::load_input(db, trip_id, opts.track)?;
            let placement = Placement::resolve(&input.track.points, &input.gps, &opts);
            let points = input
                .track
                .points
                .iter()
                .map(|r| {
                    let mut p = TrackPoint::from(r);
                    if let Some(pl) = &placement {
                        let (lat, lon, _) = pl.to_geo(r.position_m);
                        p.lat_deg = Some(lat);
                        p.lon_deg = Some(lon);
                    }
                    p
                })
                .collect();
            Ok(TripTrack {
                track: TrackSummary::from(&input.track.info),
                placed: placement.is_some(),
                points,
            })
        })
    }

    /// The GPS fixes stored with a trip, in time order.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; storage errors.
    pub fn gps_fixes(&self, trip_id: i64) -> Result<Vec<GpsFixRecord>, PlasysError> {
        self.with_db(|db| {
            db.trip_row(trip_id)?;
            Ok(db
                .gps_fixes(trip_id)?
                .into_iter()
                .map(GpsFixRecord::from)
                .collect())
        })
    }

    /// The link and decoder events of a trip (disconnects, reconnects, gaps, corrupt frames),
    /// in time order.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; storage errors.
    pub fn link_events(&self, trip_id: i64) -> Result<Vec<LinkEvent>, PlasysError> {
        self.with_db(|db| {
            db.trip_row(trip_id)?;
            Ok(db
                .decoder_events(trip_id)?
                .into_iter()
                .map(LinkEvent::from)
                .collect())
        })
    }

    /// Blocking (an interrupted trip is navigated first): the trip exported as text.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; [`PlasysError::InvalidInput`] when a map format needs
    /// an origin and the trip has no good GPS fix; storage errors.
    pub fn export_trip(
        &self,
        trip_id: i64,
        format: ExportFormat,
        options: ExportOptions,
    ) -> Result<String, PlasysError> {
        let bytes = self.with_db(|db| export_bytes(db, trip_id, format, &options))?;
        String::from_utf8(bytes).map_err(|e| PlasysError::internal(format!("export: {e}")))
    }

    /// Blocking: the trip exported into the file `path` (replaced if it exists; written to
    /// a temporary file beside it first, so a failed export leaves no half file).
    ///
    /// # Errors
    /// See [`Self::export_trip`]; [`PlasysError::Io`] with the path.
    pub fn export_trip_to_file(
        &self,
        trip_id: i64,
        format: ExportFormat,
        path: String,
        options: ExportOptions,
    ) -> Result<(), PlasysError> {
        let bytes = self.with_db(|db| export_bytes(db, trip_id, format, &options))?;
        let path = PathBuf::from(path);
        let tmp = path.with_extension("plasys-tmp");
        std::fs::write(&tmp, &bytes).map_err(|e| PlasysError::io(&tmp, &e))?;
        std::fs::rename(&tmp, &path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            PlasysError::io(&path, &e)
        })
    }

    /// Blocking: the trip's track drawn as a PNG image (1000 x 800 px).
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; storage errors.
    pub fn plot_png(&self, trip_id: i64, track_id: Option<i64>) -> Result<Vec<u8>, PlasysError> {
        self.with_db(|db| {
            let opts = export::ExportOptions {
                track: track_id,
                ..Default::default()
            };
            let input = reprocess::load_input_or_navigate(db, trip_id, &opts)?;
            Ok(plasys_storage::extra::plot_png_bytes(&input.track)?)
        })
    }

    /// Deletes a trip with everything stored for it.
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; [`PlasysError::InvalidInput`] for the trip being
    /// recorded; storage errors.
    pub fn delete_trip(&self, trip_id: i64) -> Result<(), PlasysError> {
        if let Some(live) = self.live_trip() {
            if live.trip_id() == trip_id {
                return Err(PlasysError::invalid(format!(
                    "trip {trip_id} is being recorded: stop it before deleting it"
                )));
            }
        }
        self.with_db(|db| Ok(db.delete_trip(trip_id)?))
    }

    /// Blocking (navigates the whole trip): navigates a stored trip's raw frames again with
    /// `method` (none: the method it was recorded with) and the trip user's profile, and
    /// stores the result as a new track (older tracks are kept).
    ///
    /// # Errors
    /// [`PlasysError::TripNotFound`]; [`PlasysError::Unprocessable`] when its frames cannot
    /// be navigated; storage errors.
    pub fn reprocess_trip(
        &self,
        trip_id: i64,
        method: Option<NavMethod>,
    ) -> Result<TrackSummary, PlasysError> {
        self.with_db(|db| {
            let method = match method {
                Some(m) => m.into(),
                None => {
                    let row = db.trip_row(trip_id)?;
                    row.method.parse().map_err(|_| PlasysError::Unprocessable {
                        reason: format!(
                            "trip {trip_id} was recorded with the unknown method {:?}: choose one",
                            row.method
                        ),
                    })?
                }
            };
            let cfg = reprocess::config_for_trip(db, trip_id, method)?;
            let r = reprocess::reprocess(db, trip_id, &cfg, crate::unix_now_s())?;
            let info = db
                .tracks(trip_id)?
                .into_iter()
                .find(|t| t.id == r.track_id)
                .ok_or_else(|| PlasysError::internal("the new track was not stored"))?;
            Ok(TrackSummary::from(&info))
        })
    }
}
