//! The values that go in and come out of the database.

use plasys_core::nav::activity;
use plasys_core::nav::{ActivityCounts, Method, NavSummary, StrideRecord};
use plasys_core::protocol::DeviceInfo;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Database id of a trip.
pub type TripId = i64;
/// Database id of a track (one navigation run over a trip).
pub type TrackId = i64;

/// The life of a trip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TripState {
    /// A writer is (or was, until it died) recording it.
    Recording,
    /// Finished normally: summary and track stored.
    Finished,
    /// The recording stopped without finishing (crash, kill, dropped writer). Frames up to the
    /// last commit are kept; there is no stored track until it is reprocessed.
    Interrupted,
}

impl TripState {
    /// The name stored in the database and printed by the CLI.
    pub fn name(self) -> &'static str {
        match self {
            TripState::Recording => "recording",
            TripState::Finished => "finished",
            TripState::Interrupted => "interrupted",
        }
    }
}

impl fmt::Display for TripState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TripState {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "recording" => Ok(TripState::Recording),
            "finished" => Ok(TripState::Finished),
            "interrupted" => Ok(TripState::Interrupted),
            other => Err(format!("unknown trip state {other:?}")),
        }
    }
}

/// What a new trip starts with.
#[derive(Clone, Debug, PartialEq)]
pub struct NewTrip {
    /// Wall-clock start, Unix time, s.
    pub started_at_unix_s: f64,
    /// The shoe module, if known (stored, and its info snapshot kept with the trip).
    pub device: Option<DeviceInfo>,
    /// The user's database id, if any.
    pub user: Option<i64>,
    /// The navigation method used live.
    pub method: Method,
}

/// A trip's row as listed (newest first).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TripRow {
    /// Trip id.
    pub id: TripId,
    /// State.
    pub state: TripState,
    /// Wall-clock start, Unix time, s.
    pub started_at: f64,
    /// Wall-clock end, Unix time, s (none while recording or when interrupted).
    pub ended_at: Option<f64>,
    /// Navigation method used live.
    pub method: String,
    /// Walked distance, m (none until finished).
    pub distance_m: Option<f64>,
    /// Strides (none until finished).
    pub strides: Option<u32>,
    /// Body steps (none until finished).
    pub steps: Option<u32>,
    /// Duration, s (none until finished).
    pub duration_s: Option<f64>,
    /// Final position [east, north, up] from the start, m (none until finished).
    pub final_position_m: Option<[f64; 3]>,
    /// Time not integrated across (link gaps), s.
    pub gap_s: Option<f64>,
    /// Samples navigation skipped (non-finite, time not advancing) (none until finished).
    pub skipped_samples: Option<u32>,
    /// Shoe module id (16 hex digits), if known.
    pub device_id: Option<String>,
    /// User id, if any.
    pub user: Option<i64>,
}

/// One navigation run over a trip (the live one or a reprocessing), without its points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackInfo {
    /// Track (run) id.
    pub id: TrackId,
    /// The trip.
    pub trip_id: TripId,
    /// Method name.
    pub method: String,
    /// "live" or "reprocess".
    pub source: String,
    /// When it was stored, Unix time, s.
    pub created_at: f64,
    /// Walked distance, m.
    pub distance_m: f64,
    /// Strides.
    pub strides: u32,
    /// Body steps.
    pub steps: u32,
    /// Duration, s.
    pub duration_s: f64,
    /// Final position [east, north, up], m.
    pub final_position_m: [f64; 3],
    /// Gap time, s.
    pub gap_s: f64,
    /// Samples navigation skipped.
    pub skipped_samples: u32,
}

/// Everything about one trip except its bulk rows (frames, points).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TripDetail {
    /// The listed row.
    pub trip: TripRow,
    /// The device info snapshot of the trip, if known.
    pub device_info: Option<DeviceInfo>,
    /// Raw frames stored.
    pub frames: u64,
    /// Bytes of raw frames stored.
    pub frame_bytes: u64,
    /// Arrival time of the last stored frame, s.
    pub last_frame_s: Option<f64>,
    /// Decoder events by kind.
    pub events: Vec<(String, u64)>,
    /// GPS fixes stored.
    pub gps_fixes: u64,
    /// Navigation runs, oldest first.
    pub tracks: Vec<TrackInfo>,
}

/// A stored track: its run info and the per-stride records.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Run info.
    pub info: TrackInfo,
    /// Stride records in order.
    pub points: Vec<StrideRecord>,
}

impl Track {
    /// The track as a [`NavSummary`] (method parsed from its name).
    pub fn to_summary(&self) -> Option<NavSummary> {
        Some(NavSummary {
            method: self.info.method.parse().ok()?,
            distance_m: self.info.distance_m,
            strides: self.info.strides,
            steps: self.info.steps,
            duration_s: self.info.duration_s,
            final_position_m: self.info.final_position_m,
            gap_s: self.info.gap_s,
            skipped_samples: self.info.skipped_samples,
            track: self.points.clone(),
            activity: ActivityCounts::of_track(&self.points),
            stairs_height_m: activity::stairs_height_m(&self.points),
            floor: self.points.last().map_or(0, |r| r.floor),
        })
    }
}

/// One raw frame as received.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredFrame {
    /// Arrival time on the trip's time base, s.
    pub arrival_s: f64,
    /// The notification bytes.
    pub data: Vec<u8>,
}

/// What the decoder noticed (stored so a review can show link quality).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecoderEventKind {
    /// Missing frames / samples (sequence jump).
    Gap,
    /// A frame with a bad checksum.
    CrcError,
    /// Bytes skipped to find the next frame.
    Resync,
    /// The link dropped.
    Disconnect,
    /// The link came back.
    Reconnect,
    /// The module restarted its stream (time lost unknown).
    Restart,
    /// Anything else.
    Other,
}

impl DecoderEventKind {
    /// The name stored in the database.
    pub fn name(self) -> &'static str {
        match self {
            DecoderEventKind::Gap => "gap",
            DecoderEventKind::CrcError => "crc_error",
            DecoderEventKind::Resync => "resync",
            DecoderEventKind::Disconnect => "disconnect",
            DecoderEventKind::Reconnect => "reconnect",
            DecoderEventKind::Restart => "restart",
            DecoderEventKind::Other => "other",
        }
    }

    /// Parses a stored name.
    pub fn from_name(s: &str) -> Option<Self> {
        [
            DecoderEventKind::Gap,
            DecoderEventKind::CrcError,
            DecoderEventKind::Resync,
            DecoderEventKind::Disconnect,
            DecoderEventKind::Reconnect,
            DecoderEventKind::Restart,
            DecoderEventKind::Other,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }
}

/// One decoder event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecoderEvent {
    /// Time on the trip's time base, s.
    pub t_s: f64,
    /// What happened.
    pub kind: DecoderEventKind,
    /// A number that goes with it (gap length s, bytes skipped, ...), if any.
    pub value: Option<f64>,
    /// Free text for people (never coordinates).
    pub detail: String,
}

impl DecoderEvent {
    /// The event for something the protocol decoder reported, seen at `t_s` (arrival time of
    /// the notification that revealed it). Gaps carry the estimated lost samples as `value`;
    /// corrupt frames their stream byte offset.
    pub fn from_frame_error(t_s: f64, e: &plasys_core::protocol::FrameError) -> Self {
        use plasys_core::protocol::FrameError as F;
        let (kind, value) = match e {
            F::CrcMismatch { offset, .. } => (DecoderEventKind::CrcError, Some(*offset as f64)),
            F::UnsupportedVersion { offset, .. } | F::SampleCountOutOfRange { offset, .. } => {
                (DecoderEventKind::Resync, Some(*offset as f64))
            }
            F::SequenceGap { lost_samples, .. } => {
                (DecoderEventKind::Gap, Some(*lost_samples as f64))
            }
            F::StreamRestart { .. } => (DecoderEventKind::Restart, None),
        };
        DecoderEvent {
            t_s,
            kind,
            value,
            detail: e.to_string(),
        }
    }
}

/// A paired shoe module.
#[derive(Clone, Debug, PartialEq)]
pub struct Device {
    /// Database id.
    pub id: i64,
    /// 16 hex digits.
    pub device_id: String,
    /// Name given by the user or advertised.
    pub name: String,
    /// What the module said about itself.
    pub info: DeviceInfo,
    /// Last seen, Unix time, s.
    pub last_seen_at: f64,
}

/// A user profile.
#[derive(Clone, Debug, PartialEq)]
pub struct User {
    /// Database id.
    pub id: i64,
    /// Name (unique).
    pub name: String,
    /// Body height, m.
    pub height_m: Option<f64>,
    /// Calibrated step-length model and learned corrections, as JSON (owned by the learning layer).
    pub model: Option<serde_json::Value>,
    /// Created, Unix time, s.
    pub created_at: f64,
}

/// A calibration walk (a walk of known length used to calibrate the user's model).
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationWalk {
    /// Database id.
    pub id: i64,
    /// The user.
    pub user: i64,
    /// The trip recorded during the walk, if kept.
    pub trip: Option<TripId>,
    /// When, Unix time, s.
    pub walked_at: f64,
    /// The known length, m.
    pub true_distance_m: f64,
    /// What navigation measured, m.
    pub measured_distance_m: Option<f64>,
    /// The learning layer's result, JSON.
    pub result: Option<serde_json::Value>,
}
