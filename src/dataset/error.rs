//! The error type of the `dataset` module.

use std::path::PathBuf;

use crate::io::IoError;

/// A dataset build or merge that cannot go on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The output holds a dataset built otherwise (or other files), and `--force` was not given.
    #[error("{reason}; give --force to overwrite it: {path}")]
    Exists {
        /// What is there.
        reason: String,
        /// The output directory.
        path: PathBuf,
    },
    /// A capture is bad and the build is strict.
    #[error("capture {capture}: {reason}")]
    BadCapture {
        /// The capture's name.
        capture: String,
        /// What is wrong.
        reason: String,
    },
    /// The rig or a setting cannot be used.
    #[error("{0}")]
    Config(String),
    /// Shards that do not belong together.
    #[error("cannot merge: {reason}: {path}")]
    Merge {
        /// Why.
        reason: String,
        /// The shard directory at fault.
        path: PathBuf,
    },
}
