//! Recordings: CSV import of IMU files (ours and other IMUs'), and checks of a recording
//! before it is trusted ([`inspect`]).
//!
//! Parsing works on any [`std::io::Read`] handed in; this module opens no files itself.

pub mod csv_import;
pub mod framelog_import;
pub mod inspect;
pub mod presets;

pub use csv_import::{
    import_csv, AccelUnit, ColumnMap, GyroUnit, ImportError, ImportOptions, ImportReport,
    Recording, TimeUnit,
};
pub use framelog_import::{decode_frame_log, DecodedLog, LogEvent};
pub use inspect::{inspect, InspectReport};
pub use presets::Preset;
