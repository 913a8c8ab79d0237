//! Raw frame logs (the simulator's `frames.bin`, a recorded live session) decoded into SI
//! samples: frame log reader -> push decoder -> sample converter, exactly as the live link does.

use std::io::Read;

use serde::Serialize;

use crate::protocol::Decoder;
use crate::protocol::{
    DecoderStats, DeviceInfo, FrameError, FrameLogError, FrameLogReader, FrameLogStats,
    SampleConverter, SaturationCounts,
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
    /// What the log reader skipped to resynchronise (corrupt records).
    pub log_stats: FrameLogStats,
}

/// Most decoder events kept in [`DecodedLog::events`].
pub const MAX_EVENTS: usize = 10_000;

/// A frame log decoded one sample at a time: memory stays bounded whatever the log's size
/// (one record and the samples of one frame at a time; events capped at [`MAX_EVENTS`]).
/// After the last sample, [`FrameLogSamples::finish`] hands back what decoding found.
#[derive(Debug)]
pub struct FrameLogSamples<R: Read> {
    log: FrameLogReader<R>,
    device_info: DeviceInfo,
    converter: SampleConverter,
    decoder: Decoder,
    queue: std::collections::VecDeque<ImuSample>,
    buf: Vec<ImuSample>,
    events: Vec<LogEvent>,
    saturation: SaturationCounts,
    truncated: Option<String>,
    done: bool,
}

impl<R: Read> FrameLogSamples<R> {
    /// Reads the log's header.
    ///
    /// # Errors
    /// Not a frame log, an unknown version, an unusable device info.
    pub fn new(reader: R) -> Result<Self, FrameLogError> {
        let log = FrameLogReader::new(reader)?;
        let device_info = log.device_info().clone();
        let converter = SampleConverter::new(&device_info)?;
        let decoder = Decoder::for_device(&device_info);
        Ok(Self {
            log,
            device_info,
            converter,
            decoder,
            queue: std::collections::VecDeque::new(),
            buf: Vec::new(),
            events: Vec::new(),
            saturation: SaturationCounts::default(),
            truncated: None,
            done: false,
        })
    }

    /// The module's device info from the header.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.device_info
    }

    /// The next sample; `Ok(None)` at the end of the log (also after a truncated last record,
    /// see [`DecodedLog::truncated`]).
    ///
    /// # Errors
    /// The reader failing.
    pub fn next_sample(&mut self) -> Result<Option<ImuSample>, FrameLogError> {
        loop {
            if let Some(s) = self.queue.pop_front() {
                return Ok(Some(s));
            }
            if self.done {
                return Ok(None);
            }
            let record = match self.log.next_record() {
                Ok(Some(r)) => r,
                Ok(None) => {
                    self.done = true;
                    continue;
                }
                Err(e @ FrameLogError::Truncated { .. }) => {
                    self.truncated = Some(e.to_string());
                    self.done = true;
                    continue;
                }
                Err(e) => return Err(e),
            };
            self.decoder.push(&record.bytes);
            while let Some(out) = self.decoder.poll() {
                match out {
                    Ok(frame) => {
                        for raw in &frame.samples {
                            self.saturation.add(&self.converter.limits().check(raw));
                        }
                        self.buf.clear();
                        self.converter.convert(&frame, &mut self.buf);
                        self.queue.extend(self.buf.drain(..));
                    }
                    Err(e) => {
                        if self.events.len() < MAX_EVENTS {
                            let lost_samples = match &e {
                                FrameError::SequenceGap { lost_samples, .. } => *lost_samples,
                                _ => 0,
                            };
                            self.events.push(LogEvent {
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
    }

    /// What decoding found (call after the last sample); `samples` is empty.
    pub fn finish(self) -> DecodedLog {
        DecodedLog {
            device_info: self.device_info,
            samples: Vec::new(),
            stats: self.decoder.stats(),
            events: self.events,
            saturation: self.saturation,
            truncated: self.truncated,
            log_stats: self.log.stats(),
        }
    }
}

/// Reads a whole frame log and decodes it into memory (see [`FrameLogSamples`] to stream it
/// instead). A log that is cut short still yields everything before the cut, with
/// [`DecodedLog::truncated`] saying where; a log whose header is unusable (not a frame log,
/// unknown version, invalid device info) is an error.
pub fn decode_frame_log<R: Read>(reader: R) -> Result<DecodedLog, FrameLogError> {
    let mut stream = FrameLogSamples::new(reader)?;
    let mut samples = Vec::new();
    while let Some(s) = stream.next_sample()? {
        samples.push(s);
    }
    let mut log = stream.finish();
    log.samples = samples;
    Ok(log)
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
