//! The schema, in one place: [`VERSION`], the statements that create a new database, and the
//! forward migrations ([`upgrade_from`]).
//!
//! Rules for changing it: bump [`VERSION`], change [`CREATE_SQL`] to the new schema, add a step
//! to [`upgrade_from`] that takes a database of the previous version to exactly the same schema,
//! and freeze the previous creation script as `tests/schema_history/vN.sql`. The test
//! `every_old_version_upgrades_to_the_new_schema` checks that every frozen version, upgraded,
//! matches a new database table by table, column by column.

use crate::error::{Error, Result};
use rusqlite::Transaction;

/// The schema version this build writes (`PRAGMA user_version`).
pub const VERSION: u32 = 5;

/// `PRAGMA application_id` of a PLASYS database: ASCII "PLSY".
pub const APPLICATION_ID: i32 = 0x504C_5359;

/// Creates the newest schema in an empty database.
///
/// Times: `*_at` columns are Unix time in seconds (UTC, REAL); `t_s`/`arrival_s` columns are
/// seconds on the trip's own monotonic time base (the one the IMU samples use). Positions are
/// metres east/north/up from the trip's start. Latitude/longitude only in `gps_fixes`.
pub const CREATE_SQL: &str = r#"
CREATE TABLE devices (
    id            INTEGER PRIMARY KEY,
    device_id     TEXT NOT NULL UNIQUE,          -- 16 hex digits (DeviceInfo::device_id_hex)
    name          TEXT NOT NULL,
    info_json     TEXT NOT NULL,                 -- protocol::DeviceInfo as JSON
    last_seen_at  REAL NOT NULL
);

CREATE TABLE users (
    id            INTEGER PRIMARY KEY,
    name          TEXT NOT NULL UNIQUE,
    height_m      REAL,
    model_json    TEXT,                          -- calibrated step-length model + learned corrections
    created_at    REAL NOT NULL
);

CREATE TABLE trips (
    id            INTEGER PRIMARY KEY AUTOINCREMENT, -- ids never reused after a delete
    started_at    REAL NOT NULL,
    ended_at      REAL,
    device_ref    INTEGER REFERENCES devices(id) ON DELETE SET NULL,
    user_ref      INTEGER REFERENCES users(id) ON DELETE SET NULL,
    state         TEXT NOT NULL CHECK (state IN ('recording', 'finished', 'interrupted')),
    method        TEXT NOT NULL,
    device_info   TEXT,                          -- DeviceInfo JSON as it was during the trip
    writer_lock   TEXT,                          -- lock file name of the live writer
    distance_m    REAL,
    strides       INTEGER,
    steps         INTEGER,
    duration_s    REAL,
    final_e_m     REAL,
    final_n_m     REAL,
    final_u_m     REAL,
    gap_s         REAL,
    skipped_samples INTEGER
);
CREATE INDEX trips_newest ON trips(started_at DESC, id DESC);
CREATE INDEX trips_state ON trips(state);

CREATE TABLE frames (
    id            INTEGER PRIMARY KEY,           -- arrival order
    trip_id       INTEGER NOT NULL REFERENCES trips(id) ON DELETE CASCADE,
    arrival_s     REAL NOT NULL,
    data          BLOB NOT NULL                  -- the BLE notification bytes as received
);
CREATE INDEX frames_trip ON frames(trip_id, id);

CREATE TABLE decoder_events (
    id            INTEGER PRIMARY KEY,
    trip_id       INTEGER NOT NULL REFERENCES trips(id) ON DELETE CASCADE,
    t_s           REAL NOT NULL,
    kind          TEXT NOT NULL CHECK (kind IN ('gap', 'crc_error', 'resync', 'disconnect', 'reconnect', 'restart', 'other')),
    value         REAL,                          -- gap length s, bytes skipped, ...
    detail        TEXT NOT NULL
);
CREATE INDEX decoder_events_trip ON decoder_events(trip_id, t_s);

CREATE TABLE gps_fixes (
    id            INTEGER PRIMARY KEY,
    trip_id       INTEGER NOT NULL REFERENCES trips(id) ON DELETE CASCADE,
    t_s           REAL NOT NULL,
    lat_deg       REAL NOT NULL,
    lon_deg       REAL NOT NULL,
    alt_m         REAL NOT NULL,
    h_acc_m       REAL NOT NULL,
    speed_mps     REAL,                          -- Doppler speed with the fix (NULL: none)
    speed_acc_mps REAL,
    bearing_deg   REAL,                          -- course over ground, deg from north
    bearing_acc_deg REAL
);
CREATE INDEX gps_fixes_trip ON gps_fixes(trip_id, t_s);

CREATE TABLE tracks (
    id            INTEGER PRIMARY KEY AUTOINCREMENT, -- the run id
    trip_id       INTEGER NOT NULL REFERENCES trips(id) ON DELETE CASCADE,
    method        TEXT NOT NULL,
    source        TEXT NOT NULL CHECK (source IN ('live', 'reprocess')),
    created_at    REAL NOT NULL,
    distance_m    REAL NOT NULL,
    strides       INTEGER NOT NULL,
    steps         INTEGER NOT NULL,
    duration_s    REAL NOT NULL,
    final_e_m     REAL NOT NULL,
    final_n_m     REAL NOT NULL,
    final_u_m     REAL NOT NULL,
    gap_s         REAL NOT NULL,
    skipped_samples INTEGER NOT NULL DEFAULT 0,
    -- learning_json: what the learning layer applied (profile priors, fusion counts); NULL: none
    learning_json TEXT
);
CREATE INDEX tracks_trip ON tracks(trip_id, id);

CREATE TABLE track_points (
    track_id      INTEGER NOT NULL REFERENCES tracks(id) ON DELETE CASCADE,
    idx           INTEGER NOT NULL,
    t_s           REAL NOT NULL,
    e_m           REAL NOT NULL,
    n_m           REAL NOT NULL,
    u_m           REAL NOT NULL,
    heading_rad   REAL NOT NULL,
    sigma_e_m     REAL NOT NULL,
    sigma_n_m     REAL NOT NULL,
    sigma_u_m     REAL NOT NULL,
    activity      TEXT NOT NULL DEFAULT 'walk',  -- nav::Activity name (still, walk, run, stairs-up, ...)
    floor         INTEGER NOT NULL DEFAULT 0,    -- storeys from the start (stair strides' height)
    PRIMARY KEY (track_id, idx)
) WITHOUT ROWID;

CREATE TABLE calibration_walks (
    id                  INTEGER PRIMARY KEY,
    user_ref            INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
    trip_ref            INTEGER REFERENCES trips(id) ON DELETE SET NULL,
    walked_at           REAL NOT NULL,
    true_distance_m     REAL NOT NULL,
    measured_distance_m REAL,
    result_json         TEXT
);
CREATE INDEX calibration_walks_user ON calibration_walks(user_ref, walked_at);
CREATE INDEX calibration_walks_trip ON calibration_walks(trip_ref);

-- Corrupt users.model_json kept aside when the profile is reset.
CREATE TABLE profile_quarantine (
    id            INTEGER PRIMARY KEY,
    user_ref      INTEGER REFERENCES users(id) ON DELETE CASCADE,
    saved_at      REAL NOT NULL,
    model_json    TEXT NOT NULL,
    reason        TEXT NOT NULL
);
"#;

/// Creates the newest schema in an empty database and stamps its version and application id.
pub(crate) fn init(tx: &Transaction<'_>) -> Result<()> {
    tx.execute_batch(CREATE_SQL)?;
    tx.pragma_update(None, "application_id", APPLICATION_ID)?;
    tx.pragma_update(None, "user_version", VERSION)?;
    Ok(())
}

/// Migrates a database of schema `version` (older than [`VERSION`]) forward, one step at a time,
/// and stamps the new version. Refuses versions it does not know.
pub fn upgrade_from(tx: &Transaction<'_>, version: u32) -> Result<()> {
    if version == 0 || version > VERSION {
        return Err(Error::InvalidInput(format!(
            "cannot upgrade from schema version {version} (this build knows 1..={VERSION})"
        )));
    }
    for from in version..VERSION {
        migrate_step(tx, from)?;
    }
    tx.pragma_update(None, "user_version", VERSION)?;
    Ok(())
}

/// One step `from -> from + 1`.
fn migrate_step(tx: &Transaction<'_>, from: u32) -> Result<()> {
    match from {
        // v2: navigation reports the samples it skipped (NaN, time not advancing).
        1 => tx.execute_batch(
            "ALTER TABLE trips ADD COLUMN skipped_samples INTEGER;
             ALTER TABLE tracks ADD COLUMN skipped_samples INTEGER NOT NULL DEFAULT 0;",
        )?,
        // v3: activity and floor per stride (tracks stored before read as walking on floor 0).
        2 => tx.execute_batch(
            "ALTER TABLE track_points ADD COLUMN activity TEXT NOT NULL DEFAULT 'walk';
             ALTER TABLE track_points ADD COLUMN floor INTEGER NOT NULL DEFAULT 0;",
        )?,
        // v4: the learning layer: what a track had applied, corrupt profiles kept aside.
        3 => tx.execute_batch(
            "ALTER TABLE tracks ADD COLUMN learning_json TEXT;
CREATE TABLE profile_quarantine (
    id            INTEGER PRIMARY KEY,
    user_ref      INTEGER REFERENCES users(id) ON DELETE CASCADE,
    saved_at      REAL NOT NULL,
    model_json    TEXT NOT NULL,
    reason        TEXT NOT NULL
);",
        )?,
        // v5: the receiver's Doppler speed and course with each GPS fix (older fixes: none).
        4 => tx.execute_batch(
            "ALTER TABLE gps_fixes ADD COLUMN speed_mps REAL;
             ALTER TABLE gps_fixes ADD COLUMN speed_acc_mps REAL;
             ALTER TABLE gps_fixes ADD COLUMN bearing_deg REAL;
             ALTER TABLE gps_fixes ADD COLUMN bearing_acc_deg REAL;",
        )?,
        other => {
            return Err(Error::InvalidInput(format!(
                "no migration from schema version {other}"
            )))
        }
    }
    Ok(())
}
