-- PLASYS schema version 5, frozen. Never edit: a migration test creates old databases from it.
-- application_id 0x504C5359, user_version 5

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
