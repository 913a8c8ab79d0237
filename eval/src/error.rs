//! What can go wrong while evaluating.

use std::path::PathBuf;

use plasys_core::nav::NavError;
use plasys_core::recording::ImportError;
use plasys_core::sim::SimError;

/// An evaluation that could not run: which file or walk, and why.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A dataset file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A recording did not import.
    #[error("importing {path}: {source}")]
    Import {
        /// The recording.
        path: PathBuf,
        /// The importer's reason (with the line and column).
        #[source]
        source: ImportError,
    },
    /// Navigation failed on a recording or a simulated walk.
    #[error("navigating {what}: {source}")]
    Nav {
        /// The recording or walk.
        what: String,
        /// The navigator's reason.
        #[source]
        source: NavError,
    },
    /// A simulated walk could not be generated.
    #[error("simulating {what}: {source}")]
    Sim {
        /// The walk.
        what: String,
        /// The simulator's reason.
        #[source]
        source: SimError,
    },
}
