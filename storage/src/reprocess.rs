//! Reprocessing: a stored trip's raw frames through the decoder and a navigator again.
//!
//! The frames are stored exactly as they arrived, so a trip recorded with one method (or
//! interrupted before it had a track) can be navigated later with another: the result is stored
//! as a new track and the earlier tracks are kept.

use crate::db::Database;
use crate::error::{Error, StorageResult};
use crate::model::DecoderEvent;
use crate::model::TripId;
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
