//! Raw frame logs (the simulator's `frames.bin`, a recorded live session) decoded into SI
//! samples: frame log reader -> push decoder -> sample converter, exactly as the live link does.

use std::io::Read;

use serde::Serialize;

use crate::protocol::Decoder;
use crate::protocol::{
    DecoderStats, DeviceInfo, FrameError, FrameLogError, FrameLogReader, SampleConverter,
    SaturationCounts,
};
use crate::types::ImuSample;

/// Something the decoder reported while a log was replayed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogEvent {
    /// Arrival time of the notification that completed it, receiver microseconds.
    pub arrival_us: u64,
    /// What happened, as the decoder says it.
    pub message: String,
    /// True for corrupt bytes (CRC, version, count), false for sequence events (gaps, restarts).
    pub corruption: bool,
    /// Samples lost, for a sequence gap (0 otherwise).
    pub lost_samples: u64,
}

/// A frame log decoded into samples.
#[derive(Clone, Debug)]
pub struct DecodedLog {
    /// The module's device info from the log header.
    pub device_info: DeviceInfo,
    /// Samples in SI units; `t_s` from the first sample of the first frame.
    pub samples: Vec<ImuSample>,
    /// The decoder's counters at the end.
    pub stats: DecoderStats,
    /// Gaps, restarts and corrupt frames, in order (at most [`MAX_EVENTS`] kept; all counted in `stats`).
    pub events: Vec<LogEvent>,
    /// Saturated channels counted over every sample.
    pub saturation: SaturationCounts,
    /// Set when the log ends inside a record (e.g. the recording process was killed): every
    /// complete record before it was decoded.
    pub truncated: Option<String>,
}

/// Most decoder events kept in [`DecodedLog::events`].
pub const MAX_EVENTS: usize = 10_000;

/// Reads a whole frame log and decodes it. A log that is cut short still yields everything
/// before the cut, with [`DecodedLog::truncated`] saying where; a log whose header is unusable
/// (not a frame log, unknown version, invalid device info) is an error.
pub fn decode_frame_log<R: Read>(reader: R) -> Result<DecodedLog, FrameLogError> {
    let mut log = FrameLogReader::new(reader)?;
    let device_info = log.device_info().clone();
    let mut converter = SampleConverter::new(&device_info)?;
    let mut decoder = Decoder::for_device(&device_info);
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let mut saturation = SaturationCounts::default();
    let mut truncated = None;
    loop {
        let record = match log.next_record() {
            Ok(Some(r)) => r,
            Ok(None) => break,
            Err(e @ FrameLogError::Truncated { .. }) => {
                truncated = Some(e.to_string());
                break;
            }
            Err(e) => return Err(e),
        };
        decoder.push(&record.bytes);
        while let Some(out) = decoder.poll() {
            match out {
                Ok(frame) => {
                    for raw in &frame.samples {
                        saturation.add(&converter.limits().check(raw));
                    }
                    converter.convert(&frame, &mut samples);
                }
                Err(e) => {
                    if events.len() < MAX_EVENTS {
                        let lost_samples = match &e {
                            FrameError::SequenceGap { lost_samples, .. } => *lost_samples,
                            _ => 0,
                        };
                        events.push(LogEvent {
                            arrival_us: record.arrival_us,
                            message: e.to_string(),
                            corruption: e.is_corruption(),
                            lost_samples,
                        });
                    }
                }
            }
        }
    }
    Ok(DecodedLog {
        device_info,
        samples,
        stats: decoder.stats(),
        events,
        saturation,
        truncated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{notify_chunks, Encoder, FrameLogWriter, RawSample};

    fn log_bytes(frames: usize, drop_frame: Option<usize>) -> (Vec<u8>, DeviceInfo) {
        let info = DeviceInfo::thesis_module([1; 8]);
        let mut enc = Encoder::new(info.sample_rate_hz);
        let mut stream = Vec::new();
        for f in 0..frames {
            let samples: Vec<RawSample> = (0..10)
                .map(|i| RawSample {
                    accel: [0, 0, 256],
                    gyro: [(f * 10 + i) as i16, 0, 0],
                    fsr_heel: 100,
                    fsr_toe: 5,
                })
                .collect();
            let bytes = enc.encode(f as u64 * 100_000, &samples);
            if Some(f) != drop_frame {
                stream.extend_from_slice(&bytes);
            }
        }
        let mut w = FrameLogWriter::new(Vec::new(), &info).expect("header");
        for (i, chunk) in notify_chunks(&stream, 20).iter().enumerate() {
            w.write_record(i as u64 * 1000, chunk).expect("record");
        }
        (w.into_inner().expect("flush"), info)
    }

    #[test]
    fn decodes_every_sample_in_order() {
        let (bytes, info) = log_bytes(5, None);
        let log = decode_frame_log(bytes.as_slice()).expect("decodes");
        assert_eq!(log.device_info, info);
        assert_eq!(log.samples.len(), 50);
        assert!(log.samples.windows(2).all(|w| w[1].t_s > w[0].t_s));
        assert!((log.samples[49].t_s - 0.49).abs() < 1e-9);
        assert!(log.events.is_empty());
        assert!(log.truncated.is_none());
    }

    #[test]
    fn a_lost_frame_is_a_gap_with_its_samples() {
        let (bytes, _) = log_bytes(5, Some(2));
        let log = decode_frame_log(bytes.as_slice()).expect("decodes");
        assert_eq!(log.samples.len(), 40);
        assert_eq!(log.events.len(), 1);
        assert_eq!(log.events[0].lost_samples, 10);
        assert!(!log.events[0].corruption);
    }

    #[test]
    fn a_truncated_log_keeps_what_came_before() {
        let (bytes, _) = log_bytes(5, None);
        let cut = &bytes[..bytes.len() - 7];
        let log = decode_frame_log(cut).expect("decodes");
        assert!(log.truncated.is_some());
        assert!(log.samples.len() >= 40, "{}", log.samples.len());
    }

    #[test]
    fn not_a_log_is_refused() {
        assert!(decode_frame_log(&b"t_s,ax,ay,az\n0,0,0,0\n"[..]).is_err());
    }
}
