//! Recordings: CSV import of IMU files (ours and other IMUs'), and checks of a recording
//! before it is trusted ([`inspect()`]).
//!
//! Importers stream ([`CsvSamples`], [`FrameLogSamples`]: one sample at a time, memory
//! bounded whatever the file size); [`sanity`] names unit mistakes; [`source`] is how every
//! front end chooses the import options and reads a recording (frame log or CSV).
//!
//! Parsing works on any [`std::io::Read`] handed in; this module opens no files itself.

pub mod csv_import;
pub mod framelog_import;
pub mod inspect;
pub mod presets;
pub mod sanity;
pub mod source;

pub use csv_import::{
    import_csv, AccelUnit, ColumnMap, CsvSamples, GyroUnit, ImportError, ImportOptions,
    ImportReport, Recording, TimeUnit,
};
pub use framelog_import::{decode_frame_log, DecodedLog, FrameLogSamples, LogEvent};
pub use inspect::{inspect, InspectReport, Inspector};
pub use presets::Preset;
pub use sanity::{unit_problems, UnitProblem, UnitSource};
pub use source::{
    check_stream, is_frame_log, Checked, ChoiceError, ImportChoice, ImportChoiceText,
    RecordingStream, SourceError, StreamEnd,
};
