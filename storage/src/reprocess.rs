//! Reprocessing: a stored trip's raw frames through the decoder and a navigator again.
//!
//! The frames are stored exactly as they arrived, so a trip recorded with one method (or
//! interrupted before it had a track) can be navigated later with another: the result is stored
//! as a new track and the earlier tracks are kept.

use crate::db::Database;
use crate::error::{Error, Result, StorageResult};
use crate::model::DecoderEvent;
use crate::model::{Track, TrackId, TrackInfo, TripId};
use plasys_core::nav::{self, NavConfig, NavSummary};
use plasys_core::protocol::{Decoder, DeviceInfo, SampleConverter};
use plasys_core::ImuSample;

/// A trip's frames decoded to SI samples.
#[derive(Clone, Debug)]
pub struct DecodedTrip {
    /// The module's info as stored with the trip (its scale factors were used).
    pub device_info: DeviceInfo,
    /// Samples in order.
    pub samples: Vec<ImuSample>,
    /// Stored frames (BLE notifications) read.
    pub frames: usize,
    /// Frames the decoder refused (bad CRC, malformed); skipped.
    pub frame_errors: usize,
    /// What the decoder noticed (corrupt frames, sequence gaps, restarts), with the arrival
    /// time of the stored frame that revealed it.
    pub events: Vec<DecoderEvent>,
}

/// The result of [`reprocess`].
#[derive(Clone, Debug)]
pub struct Reprocessed {
    /// The new track.
    pub track_id: TrackId,
    /// Its summary.
    pub summary: NavSummary,
    /// Samples navigated.
    pub samples: usize,
    /// Stored frames read.
    pub frames: usize,
    /// Frames the decoder refused.
    pub frame_errors: usize,
}

/// Decodes a stored trip's raw frames with the device info stored with it.
pub fn decode_trip(db: &mut Database, trip: TripId) -> StorageResult<DecodedTrip> {
    let detail = db.trip(trip)?;
    let device_info = detail.device_info.ok_or(Error::WrongState {
        id: trip,
        state: detail.trip.state.name(),
        needed: "but has no stored device info to decode its frames with",
    })?;
    let mut converter = SampleConverter::new(&device_info)
        .map_err(|e| Error::Reprocess(format!("stored device info unusable: {e}")))?;
    let mut decoder = Decoder::for_device(&device_info);
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let (mut frames, mut frame_errors) = (0usize, 0usize);
    db.for_each_frame(trip, |f| {
        frames += 1;
        decoder.push(&f.data);
        while let Some(r) = decoder.poll() {
            match r {
                Ok(frame) => converter.convert(&frame, &mut samples),
                Err(e) => {
                    if e.is_corruption() {
                        frame_errors += 1;
                    }
                    events.push(DecoderEvent::from_frame_error(f.arrival_s, &e));
                }
            }
        }
        Ok(())
    })?;
    Ok(DecodedTrip {
        device_info,
        samples,
        frames,
        frame_errors,
        events,
    })
}

/// Navigates `samples` of the module `device` with `cfg` aligned to its sensors
/// ([`NavConfig::aligned_to`]: the same alignment as the live trip had).
fn navigate(cfg: &NavConfig, device: &DeviceInfo, samples: &[ImuSample]) -> Result<NavSummary> {
    let cfg = cfg.clone().aligned_to(device);
    let cfg = &cfg;
    if samples.is_empty() {
        return Err(Error::Reprocess(
            "the trip has no decodable samples".to_owned(),
        ));
    }
    nav::navigate(cfg, samples).map_err(|e| match e {
        // The request can be fixed (another method, another configuration).
        nav::NavError::InvalidConfig { .. } => Error::InvalidInput(e.to_string()),
        _ => Error::Reprocess(e.to_string()),
    })
}

/// Navigates a stored trip again with `cfg` and stores the result as a new track.
pub fn reprocess(
    db: &mut Database,
    trip: TripId,
    cfg: &NavConfig,
    created_at_unix_s: f64,
) -> StorageResult<Reprocessed> {
    let decoded = decode_trip(db, trip)?;
    let summary = navigate(cfg, &decoded.device_info, &decoded.samples)?;
    let track_id = db.add_track(trip, &summary, created_at_unix_s)?;
    tracing::info!(trip, track_id, method = %cfg.method, "trip reprocessed");
    Ok(Reprocessed {
        track_id,
        summary,
        samples: decoded.samples.len(),
        frames: decoded.frames,
        frame_errors: decoded.frame_errors,
    })
}

/// Navigates a stored trip with `cfg` without storing anything (for exporting or plotting a
/// trip that has no track, e.g. an interrupted one). The track's id is 0, its source `unsaved`.
pub fn navigate_unsaved(db: &mut Database, trip: TripId, cfg: &NavConfig) -> StorageResult<Track> {
    let decoded = decode_trip(db, trip)?;
    let summary = navigate(cfg, &decoded.device_info, &decoded.samples)?;
    Ok(Track {
        info: TrackInfo {
            id: 0,
            trip_id: trip,
            method: summary.method.name().to_owned(),
            source: "unsaved".to_owned(),
            created_at: 0.0,
            distance_m: summary.distance_m,
            strides: summary.strides,
            steps: summary.steps,
            duration_s: summary.duration_s,
            final_position_m: summary.final_position_m,
            gap_s: summary.gap_s,
            skipped_samples: summary.skipped_samples,
        },
        points: summary.track,
    })
}

/// What export and plot need: the chosen or newest stored track; for a trip without one (an
/// interrupted recording) its frames navigated now with the trip's live method (not stored).
pub fn load_input_or_navigate(
    db: &mut Database,
    trip: TripId,
    opts: &crate::export::ExportOptions,
) -> StorageResult<crate::export::ExportInput> {
    if opts.track.is_some() || !db.tracks(trip)?.is_empty() {
        return crate::export::load_input(db, trip, opts.track);
    }
    let row = db.trip_row(trip)?;
    let method = row.method.parse().map_err(|_| Error::BadStoredValue {
        table: "trips",
        column: "method",
        row: trip,
        detail: format!("unknown method {:?}", row.method),
    })?;
    let cfg = config_for_trip(db, trip, method)?;
    let track = navigate_unsaved(db, trip, &cfg)?;
    let gps = db.gps_fixes(trip)?;
    Ok(crate::export::ExportInput {
        trip: row,
        track,
        gps,
    })
}

/// The navigation configuration for reprocessing a trip with `method`: the defaults, with the
/// height of the trip's user when the trip has one with a known height.
pub fn config_for_trip(
    db: &mut Database,
    trip: TripId,
    method: nav::Method,
) -> StorageResult<NavConfig> {
    let row = db.trip_row(trip)?;
    let mut cfg = NavConfig {
        method,
        ..Default::default()
    };
    if let Some(user) = row.user {
        if let Some(h) = db
            .users()?
            .into_iter()
            .find(|u| u.id == user)
            .and_then(|u| u.height_m)
        {
            cfg.height_m = h;
        }
    }
    Ok(cfg)
}
