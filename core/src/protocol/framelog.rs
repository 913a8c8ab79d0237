//! The raw frame log: notification payloads exactly as received, with arrival times.
//!
//! The format of the simulator's `frames.bin` and of what storage keeps (normative description
//! in `docs/protocol.md`, "Raw frame log"). All integers little-endian.
//!
//! Version 2 (written since 2026-12; version 1 logs are still read). File header:
//!
//! | offset | size | field                                   |
//! |--------|------|-----------------------------------------|
//! | 0      | 8    | magic `50 4C 41 53 46 4C 4F 47` "PLASFLOG" |
//! | 8      | 2    | log format version, u16 (2)             |
//! | 10     | 2    | device info length D, u16               |
//! | 12     | D    | device info characteristic value        |
//! | 12+D   | 4    | CRC-32 (ISO-HDLC) of bytes 0..12+D, u32  |
//!
//! Then records until the end of the file, each:
//!
//! | offset | size | field                                         |
//! |--------|------|-----------------------------------------------|
//! | 0      | 2    | record sync `C3 3C`                            |
//! | 2      | 8    | arrival time, u64 microseconds (receiver clock) |
//! | 10     | 2    | payload length L, u16                         |
//! | 12     | L    | notification payload as received              |
//! | 12+L   | 4    | CRC-32 (ISO-HDLC) of bytes 0..12+L of the record, u32 |
//!
//! A reader that meets a record whose sync or CRC is wrong (a flipped bit anywhere, a length
//! field that runs past the end) skips one byte and searches for the next sync followed by a
//! record whose CRC matches: one damaged record costs that record only, and the bytes skipped
//! are counted ([`FrameLogStats`]). Only a damaged record at the very end, with no good record
//! after it, is reported as the log being truncated.
//!
//! Version 1 (no header CRC; records of arrival time, length and payload with no sync and no
//! CRC) is read as before, without resynchronisation.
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
/// Log format version this code writes (it also reads [`FRAMELOG_VERSION_1`]).
pub const FRAMELOG_VERSION: u16 = 2;
/// The first log format version (no sync, no CRC), still read.
pub const FRAMELOG_VERSION_1: u16 = 1;
/// Bytes of the file header before the device info.
pub const FRAMELOG_HEADER_LEN: usize = 12;
/// Bytes of a version 1 record header (arrival time and length).
pub const RECORD_HEADER_LEN_V1: usize = 10;
/// Bytes of a version 2 record header (sync, arrival time and length).
pub const RECORD_HEADER_LEN: usize = 12;
/// Bytes of the CRC after a version 2 header or record.
pub const RECORD_CRC_LEN: usize = 4;
/// First two bytes of every version 2 record.
pub const RECORD_SYNC: [u8; 2] = [0xC3, 0x3C];
/// The CRC of version 2 headers and records: CRC-32/ISO-HDLC (the zlib/PNG CRC).
pub const FRAMELOG_CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// What a reader skipped to stay in step with a damaged log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameLogStats {
    /// Complete records read.
    pub records: u64,
    /// Places where the reader lost a record and searched for the next one.
    pub resyncs: u64,
    /// Bytes skipped while searching.
    pub bytes_skipped: u64,
}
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
    #[error("frame log I/O error at byte {offset}")]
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
    #[error("frame log format version {got}, this reader supports 1 and {supported}")]
    UnsupportedVersion {
        /// Version found.
        got: u16,
        /// Newest version supported.
        supported: u16,
    },
    /// The header's CRC does not match (version 2): the device info cannot be trusted.
    #[error("frame log header damaged: CRC computed {expected:#010x}, header says {got:#010x}")]
    HeaderCrc {
        /// CRC of the header bytes read.
        expected: u32,
        /// CRC stored after them.
        got: u32,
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
    #[error("frame log device info invalid")]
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
        let crc = FRAMELOG_CRC.checksum(&head);
        head.extend_from_slice(&crc.to_le_bytes());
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
        let mut rec = Vec::with_capacity(RECORD_HEADER_LEN + bytes.len() + RECORD_CRC_LEN);
        rec.extend_from_slice(&RECORD_SYNC);
        rec.extend_from_slice(&arrival_us.to_le_bytes());
        rec.extend_from_slice(&len.to_le_bytes());
        rec.extend_from_slice(bytes);
        let crc = FRAMELOG_CRC.checksum(&rec);
        rec.extend_from_slice(&crc.to_le_bytes());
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
/// the records one by one (also as an `Iterator`, which ends after the first error). Version 2
/// logs resynchronise after a damaged record (see the module docs); memory is one record.
#[derive(Debug)]
pub struct FrameLogReader<R: Read> {
    r: R,
    /// Bytes read from `r`; `buf[pos..]` are not consumed yet, `buf[pos]` is at file offset
    /// `offset`.
    buf: Vec<u8>,
    pos: usize,
    eof: bool,
    offset: u64,
    version: u16,
    device_info: DeviceInfo,
    device_info_bytes: Vec<u8>,
    stats: FrameLogStats,
    /// Offset of the first record start that ran past the end of the file, while searching.
    incomplete_at: Option<(u64, usize, usize)>,
    done: bool,
}

/// How much more to read from the source at a time, bytes.
const READ_CHUNK: usize = 8192;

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
        if version != FRAMELOG_VERSION && version != FRAMELOG_VERSION_1 {
            return Err(FrameLogError::UnsupportedVersion {
                got: version,
                supported: FRAMELOG_VERSION,
            });
        }
        let len = usize::from(u16::from_le_bytes([head[10], head[11]]));
        let crc_len = if version == FRAMELOG_VERSION_1 {
            0
        } else {
            RECORD_CRC_LEN
        };
        let mut info = vec![0u8; len + crc_len];
        let got = read_full(&mut r, &mut info).map_err(|source| FrameLogError::Io {
            offset: FRAMELOG_HEADER_LEN as u64,
            source,
        })?;
        if got < len + crc_len {
            return Err(FrameLogError::Truncated {
                offset: FRAMELOG_HEADER_LEN as u64,
                what: "device info",
                expected: len + crc_len,
                got,
            });
        }
        if crc_len > 0 {
            let stored =
                u32::from_le_bytes([info[len], info[len + 1], info[len + 2], info[len + 3]]);
            let mut digest = FRAMELOG_CRC.digest();
            digest.update(&head);
            digest.update(&info[..len]);
            let computed = digest.finalize();
            if computed != stored {
                return Err(FrameLogError::HeaderCrc {
                    expected: computed,
                    got: stored,
                });
            }
            info.truncate(len);
        }
        let device_info = DeviceInfo::decode(&info)?;
        Ok(Self {
            r,
            buf: Vec::new(),
            pos: 0,
            eof: false,
            offset: (FRAMELOG_HEADER_LEN + len + crc_len) as u64,
            version,
            device_info,
            device_info_bytes: info,
            stats: FrameLogStats::default(),
            incomplete_at: None,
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

    /// The log's format version (1 or 2).
    pub fn version(&self) -> u16 {
        self.version
    }

    /// Complete records read so far.
    pub fn records_read(&self) -> u64 {
        self.stats.records
    }

    /// Records read and what was skipped to resynchronise.
    pub fn stats(&self) -> FrameLogStats {
        self.stats
    }

    /// Byte offset of the next record.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// The bytes read and not consumed.
    fn data(&self) -> &[u8] {
        &self.buf[self.pos..]
    }

    /// Reads until `n` bytes are buffered or the source ends.
    fn fill(&mut self, n: usize) -> Result<(), FrameLogError> {
        if self.buf.len() - self.pos < n && self.pos > 0 {
            self.buf.drain(..self.pos);
            self.pos = 0;
        }
        while self.buf.len() < n && !self.eof {
            let have = self.buf.len();
            let want = (n - have).max(READ_CHUNK);
            self.buf.resize(have + want, 0);
            let got = read_full(&mut self.r, &mut self.buf[have..]);
            let got = match got {
                Ok(g) => g,
                Err(source) => {
                    self.buf.truncate(have);
                    return Err(FrameLogError::Io {
                        offset: self.offset + (have - self.pos) as u64,
                        source,
                    });
                }
            };
            self.buf.truncate(have + got);
            if got < want {
                self.eof = true;
            }
        }
        Ok(())
    }

    fn consume(&mut self, n: usize) {
        self.pos += n;
        self.offset += n as u64;
    }

    /// Skips `n` damaged bytes while searching for the next record.
    fn skip(&mut self, n: usize, searching: &mut bool) {
        if !*searching {
            *searching = true;
            self.stats.resyncs += 1;
        }
        self.stats.bytes_skipped += n as u64;
        self.consume(n);
    }

    /// The next record, `Ok(None)` at a clean end of the log.
    pub fn next_record(&mut self) -> Result<Option<LogRecord>, FrameLogError> {
        if self.done {
            return Ok(None);
        }
        let r = if self.version == FRAMELOG_VERSION_1 {
            self.next_record_v1()
        } else {
            self.next_record_v2()
        };
        if !matches!(r, Ok(Some(_))) {
            self.done = true;
        }
        r
    }

    fn next_record_v1(&mut self) -> Result<Option<LogRecord>, FrameLogError> {
        let start = self.offset;
        self.fill(RECORD_HEADER_LEN_V1)?;
        if self.data().is_empty() {
            return Ok(None);
        }
        if self.data().len() < RECORD_HEADER_LEN_V1 {
            return Err(FrameLogError::Truncated {
                offset: start,
                what: "record",
                expected: RECORD_HEADER_LEN_V1,
                got: self.data().len(),
            });
        }
        let mut t = [0u8; 8];
        t.copy_from_slice(&self.data()[..8]);
        let arrival_us = u64::from_le_bytes(t);
        let len = usize::from(u16::from_le_bytes([self.data()[8], self.data()[9]]));
        let need = RECORD_HEADER_LEN_V1 + len;
        self.fill(need)?;
        if self.data().len() < need {
            return Err(FrameLogError::Truncated {
                offset: start,
                what: "record",
                expected: need,
                got: self.data().len(),
            });
        }
        let bytes = self.data()[RECORD_HEADER_LEN_V1..need].to_vec();
        self.consume(need);
        self.stats.records += 1;
        Ok(Some(LogRecord { arrival_us, bytes }))
    }

    fn next_record_v2(&mut self) -> Result<Option<LogRecord>, FrameLogError> {
        let mut searching = false;
        loop {
            self.fill(RECORD_HEADER_LEN + RECORD_CRC_LEN)?;
            if self.data().is_empty() {
                return match self.incomplete_at.take() {
                    Some((offset, expected, got)) => Err(FrameLogError::Truncated {
                        offset,
                        what: "record",
                        expected,
                        got,
                    }),
                    None => Ok(None),
                };
            }
            if self.data()[0] != RECORD_SYNC[0]
                || self.data().get(1).is_some_and(|&b| b != RECORD_SYNC[1])
            {
                // Not a record start: skip to the next candidate sync byte.
                let next = self.data()[1..]
                    .iter()
                    .position(|&b| b == RECORD_SYNC[0])
                    .map_or(self.data().len(), |p| p + 1);
                self.skip(next, &mut searching);
                continue;
            }
            let have = self.data().len();
            if have < RECORD_HEADER_LEN + RECORD_CRC_LEN {
                // Only possible at the end: a record start with too few bytes after it.
                self.incomplete_at.get_or_insert((
                    self.offset,
                    RECORD_HEADER_LEN + RECORD_CRC_LEN,
                    have,
                ));
                self.skip(1, &mut searching);
                continue;
            }
            let len = usize::from(u16::from_le_bytes([self.data()[10], self.data()[11]]));
            let need = RECORD_HEADER_LEN + len + RECORD_CRC_LEN;
            self.fill(need)?;
            if self.data().len() < need {
                // Runs past the end: a cut record, or a damaged length. Keep searching; it is
                // a truncation only if no good record follows.
                self.incomplete_at
                    .get_or_insert((self.offset, need, self.data().len()));
                self.skip(1, &mut searching);
                continue;
            }
            let data = self.data();
            let body = &data[..need - RECORD_CRC_LEN];
            let c = &data[need - RECORD_CRC_LEN..need];
            let stored = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            if FRAMELOG_CRC.checksum(body) != stored {
                self.skip(1, &mut searching);
                continue;
            }
            let mut t = [0u8; 8];
            t.copy_from_slice(&self.data()[2..10]);
            let arrival_us = u64::from_le_bytes(t);
            let bytes = self.data()[RECORD_HEADER_LEN..need - RECORD_CRC_LEN].to_vec();
            if searching {
                tracing::debug!(
                    offset = self.offset,
                    "frame log: resynchronised on the next good record"
                );
            }
            // A good record after a damaged one: the damage was not a truncation.
            self.incomplete_at = None;
            self.consume(need);
            self.stats.records += 1;
            return Ok(Some(LogRecord { arrival_us, bytes }));
        }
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
