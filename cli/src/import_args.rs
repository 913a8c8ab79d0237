//! Import flags shared by every command that reads a recording.
