//! The raw frame log: notification payloads exactly as received, with arrival times.
//!
//! The format of the simulator's `frames.bin` and of what storage keeps (normative description
//! in `docs/protocol.md`, "Raw frame log"). All integers little-endian.
//!
//! File header:
//!
//! | offset | size | field                                   |
//! |--------|------|-----------------------------------------|
//! | 0      | 8    | magic `50 4C 41 53 46 4C 4F 47` "PLASFLOG" |
//! | 8      | 2    | log format version, u16 (1)             |
//! | 10     | 2    | device info length D, u16               |
//! | 12     | D    | device info characteristic value        |
//!
//! Then records until the end of the file, each:
//!
//! | offset | size | field                                         |
//! |--------|------|-----------------------------------------------|
//! | 0      | 8    | arrival time, u64 microseconds (receiver clock) |
//! | 8      | 2    | payload length L, u16                         |
//! | 10     | L    | notification payload as received              |
//!
//! Reading and writing take any `std::io::Read` / `std::io::Write` handed in (the crate opens
//! no files itself).

use std::io::{self, Read, Write};

use super::decoder::{Decoder, FrameError};
use super::device_info::DeviceInfoError;
use super::frame::Frame;
use super::types::DeviceInfo;

/// First 8 bytes of every frame log.
pub const FRAMELOG_MAGIC: [u8; 8] = *b"PLASFLOG";
/// Log format version this code writes and reads.
pub const FRAMELOG_VERSION: u16 = 1;
/// Bytes of the file header before the device info.
pub const FRAMELOG_HEADER_LEN: usize = 12;
/// Bytes of a record header (arrival time and length).
pub const RECORD_HEADER_LEN: usize = 10;
/// Longest record payload, bytes.
pub const MAX_RECORD_LEN: usize = u16::MAX as usize;

/// One notification as received.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogRecord {
    /// Arrival time on the receiver's clock, microseconds (origin chosen by the writer).
    pub arrival_us: u64,
    /// The notification payload, byte for byte.
    pub bytes: Vec<u8>,
}

/// What can go wrong writing or reading a frame log.
#[derive(Debug, thiserror::Error)]
pub enum FrameLogError {
    /// The underlying reader or writer failed.
    #[error("frame log I/O error at byte {offset}: {source}")]
    Io {
        /// Byte offset in the log where the operation started.
        offset: u64,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// The file does not start with [`FRAMELOG_MAGIC`].
    #[error("not a frame log: magic {got:02x?}, expected {FRAMELOG_MAGIC:02x?}")]
    BadMagic {
        /// The first bytes found.
        got: [u8; 8],
    },
    /// The log was written in a format version this code does not read.
    #[error("frame log format version {got}, this reader supports {supported}")]
    UnsupportedVersion {
        /// Version found.
        got: u16,
        /// Version supported.
        supported: u16,
    },
    /// The log ends inside the header or a record (e.g. the writer was killed). Every
    /// complete record before `offset` was returned.
    #[error("frame log truncated at byte {offset}: {what} needs {expected} bytes, {got} present")]
    Truncated {
        /// Byte offset of the start of the incomplete header or record.
        offset: u64,
        /// What was being read ("file header", "device info", "record").
        what: &'static str,
        /// Bytes it needs.
        expected: usize,
        /// Bytes present.
        got: usize,
    },
    /// The device info in the header is not usable.
    #[error("frame log device info invalid: {0}")]
    DeviceInfo(#[from] DeviceInfoError),
    /// A payload to write is longer than [`MAX_RECORD_LEN`].
    #[error("record of {len} bytes is longer than the {max} a frame log record can hold")]
    RecordTooLong {
        /// Payload length given.
        len: usize,
        /// Largest allowed.
        max: usize,
    },
}

/// Writes a frame log to any `Write`.
#[derive(Debug)]
pub struct FrameLogWriter<W: Write> {
    w: W,
    offset: u64,
    records: u64,
}

impl<W: Write> FrameLogWriter<W> {
    /// Writes the file header for the module described by `info`.
    pub fn new(w: W, info: &DeviceInfo) -> Result<Self, FrameLogError> {
        Self::with_device_info_bytes(w, &info.encode())
    }

    /// Writes the file header with the device info characteristic value exactly as read.
    pub fn with_device_info_bytes(w: W, device_info: &[u8]) -> Result<Self, FrameLogError> {
        let len = u16::try_from(device_info.len()).map_err(|_| FrameLogError::RecordTooLong {
            len: device_info.len(),
            max: MAX_RECORD_LEN,
        })?;
        let mut me = Self {
            w,
            offset: 0,
            records: 0,
        };
        let mut head = Vec::with_capacity(FRAMELOG_HEADER_LEN + device_info.len());
        head.extend_from_slice(&FRAMELOG_MAGIC);
        head.extend_from_slice(&FRAMELOG_VERSION.to_le_bytes());
        head.extend_from_slice(&len.to_le_bytes());
        head.extend_from_slice(device_info);
        me.put(&head)?;
        Ok(me)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<(), FrameLogError> {
        self.w
            .write_all(bytes)
            .map_err(|source| FrameLogError::Io {
                offset: self.offset,
                source,
            })?;
        self.offset += bytes.len() as u64;
        Ok(())
    }

    /// Appends one notification payload that arrived at `arrival_us`.
    pub fn write_record(&mut self, arrival_us: u64, bytes: &[u8]) -> Result<(), FrameLogError> {
        let len = u16::try_from(bytes.len()).map_err(|_| FrameLogError::RecordTooLong {
            len: bytes.len(),
            max: MAX_RECORD_LEN,
        })?;
        let mut rec = Vec::with_capacity(RECORD_HEADER_LEN + bytes.len());
        rec.extend_from_slice(&arrival_us.to_le_bytes());
        rec.extend_from_slice(&len.to_le_bytes());
        rec.extend_from_slice(bytes);
        self.put(&rec)?;
        self.records += 1;
        Ok(())
    }

    /// Records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Bytes written so far, header included.
    pub fn bytes_written(&self) -> u64 {
        self.offset
    }

    /// Flushes the underlying writer.
    pub fn flush(&mut self) -> Result<(), FrameLogError> {
        self.w.flush().map_err(|source| FrameLogError::Io {
            offset: self.offset,
            source,
        })
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> Result<W, FrameLogError> {
        self.flush()?;
        Ok(self.w)
    }
}

/// Reads until `buf` is full or the reader is exhausted; returns the bytes read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Reads a frame log from any `Read` (a `&[u8]` works): the header on construction, then
/// the records one by one (also as an `Iterator`, which ends after the first error).
#[derive(Debug)]
pub struct FrameLogReader<R: Read> {
    r: R,
    offset: u64,
    device_info: DeviceInfo,
    device_info_bytes: Vec<u8>,
    records: u64,
    done: bool,
}

impl<R: Read> FrameLogReader<R> {
    /// Reads and checks the file header and the device info.
    pub fn new(mut r: R) -> Result<Self, FrameLogError> {
        let mut head = [0u8; FRAMELOG_HEADER_LEN];
        let got = read_full(&mut r, &mut head)
            .map_err(|source| FrameLogError::Io { offset: 0, source })?;
        // Check the magic as far as it goes, so a short non-log says "not a frame log".
        let m = got.min(FRAMELOG_MAGIC.len());
        if head[..m] != FRAMELOG_MAGIC[..m] {
            let mut g = [0u8; 8];
            g.copy_from_slice(&head[..8]);
            return Err(FrameLogError::BadMagic { got: g });
        }
        if got < FRAMELOG_HEADER_LEN {
            return Err(FrameLogError::Truncated {
                offset: 0,
                what: "file header",
                expected: FRAMELOG_HEADER_LEN,
                got,
            });
        }
        let version = u16::from_le_bytes([head[8], head[9]]);
        if version != FRAMELOG_VERSION {
            return Err(FrameLogError::UnsupportedVersion {
                got: version,
                supported: FRAMELOG_VERSION,
            });
        }
        let len = usize::from(u16::from_le_bytes([head[10], head[11]]));
        let mut info = vec![0u8; len];
        let got = read_full(&mut r, &mut info).map_err(|source| FrameLogError::Io {
            offset: FRAMELOG_HEADER_LEN as u64,
            source,
        })?;
        if got < len {
            return Err(FrameLogError::Truncated {
                offset: FRAMELOG_HEADER_LEN as u64,
                what: "device info",
                expected: len,
                got,
            });
        }
        let device_info = DeviceInfo::decode(&info)?;
        Ok(Self {
            r,
            offset: (FRAMELOG_HEADER_LEN + len) as u64,
            device_info,
            device_info_bytes: info,
            records: 0,
            done: false,
        })
    }

    /// The module's device info from the header.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.device_info
    }

    /// The device info characteristic value exactly as stored.
    pub fn device_info_bytes(&self) -> &[u8] {
        &self.device_info_bytes
    }

    /// Complete records read so far.
    pub fn records_read(&self) -> u64 {
        self.records
    }

    /// Byte offset of the next record.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// The next record, `Ok(None)` at a clean end of the log.
    pub fn next_record(&mut self) -> Result<Option<LogRecord>, FrameLogError> {
        if self.done {
            return Ok(None);
        }
        let start = self.offset;
        let io_err = |source| FrameLogError::Io {
            offset: start,
            source,
        };
        let mut head = [0u8; RECORD_HEADER_LEN];
        let got = read_full(&mut self.r, &mut head).map_err(io_err)?;
        if got == 0 {
            self.done = true;
            return Ok(None);
        }
        if got < RECORD_HEADER_LEN {
            self.done = true;
            return Err(FrameLogError::Truncated {
                offset: start,
                what: "record",
                expected: RECORD_HEADER_LEN,
                got,
            });
        }
        let mut t = [0u8; 8];
        t.copy_from_slice(&head[..8]);
        let arrival_us = u64::from_le_bytes(t);
        let len = usize::from(u16::from_le_bytes([head[8], head[9]]));
        let mut bytes = vec![0u8; len];
        let got = read_full(&mut self.r, &mut bytes).map_err(io_err)?;
        if got < len {
            self.done = true;
            return Err(FrameLogError::Truncated {
                offset: start,
                what: "record",
                expected: RECORD_HEADER_LEN + len,
                got: RECORD_HEADER_LEN + got,
            });
        }
        self.offset += (RECORD_HEADER_LEN + len) as u64;
        self.records += 1;
        Ok(Some(LogRecord { arrival_us, bytes }))
    }

    /// Every remaining complete record, and the error that stopped reading, if any.
    pub fn read_all(mut self) -> (Vec<LogRecord>, Option<FrameLogError>) {
        let mut out = Vec::new();
        loop {
            match self.next_record() {
                Ok(Some(r)) => out.push(r),
                Ok(None) => return (out, None),
                Err(e) => return (out, Some(e)),
            }
        }
    }
}

impl<R: Read> Iterator for FrameLogReader<R> {
    type Item = Result<LogRecord, FrameLogError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.next_record() {
            Ok(Some(r)) => Some(Ok(r)),
            Ok(None) => None,
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

/// What a [`replay`] went through.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReplaySummary {
    /// Records pushed.
    pub records: u64,
    /// Payload bytes pushed.
    pub bytes: u64,
}

/// Pushes every record of `reader` through `decoder`, record by record as it arrived, and
/// hands each decoder output with the arrival time of the record that completed it to
/// `on_event`. Stops at the end of the log, or after the last complete record with the
/// reader's error (a truncated log still replays everything before the cut).
pub fn replay<R: Read>(
    reader: &mut FrameLogReader<R>,
    decoder: &mut Decoder,
    mut on_event: impl FnMut(u64, Result<Frame, FrameError>),
) -> Result<ReplaySummary, FrameLogError> {
    let mut summary = ReplaySummary::default();
    while let Some(rec) = reader.next_record()? {
        decoder.push(&rec.bytes);
        summary.records += 1;
        summary.bytes += rec.bytes.len() as u64;
        while let Some(ev) = decoder.poll() {
            on_event(rec.arrival_us, ev);
        }
    }
    Ok(summary)
}

/// True when `prefix` (the first bytes of a file, at least 8) starts with [`FRAMELOG_MAGIC`].
pub fn is_frame_log(prefix: &[u8]) -> bool {
    prefix.starts_with(&FRAMELOG_MAGIC)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trip() {
        let info = DeviceInfo::thesis_module([7; 8]);
        let mut w = FrameLogWriter::new(Vec::new(), &info).expect("header");
        w.write_record(5, &[1, 2, 3]).expect("rec");
        w.write_record(9, &[]).expect("rec");
        let bytes = w.into_inner().expect("flush");
        let r = FrameLogReader::new(bytes.as_slice()).expect("header");
        assert_eq!(r.device_info(), &info);
        let (recs, err) = r.read_all();
        assert!(err.is_none());
        assert_eq!(
            recs,
            vec![
                LogRecord {
                    arrival_us: 5,
                    bytes: vec![1, 2, 3]
                },
                LogRecord {
                    arrival_us: 9,
                    bytes: vec![]
                }
            ]
        );
    }

    #[test]
    fn bad_magic() {
        let r = FrameLogReader::new(&b"NOTALOGFILE!!"[..]);
        assert!(matches!(r, Err(FrameLogError::BadMagic { .. })));
    }
}
