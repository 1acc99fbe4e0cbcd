//! The error type of the `dataset` module.

use std::path::PathBuf;

use super::capture_problem::CaptureProblem;
use crate::io::{IoError, KittiOverflowError};
use crate::project::ProjectError;

impl From<ProjectError> for DatasetError {
    fn from(source: ProjectError) -> Self {
        Self::Projection { source, rig: None }
    }
}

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
    #[error("capture {capture}: {problem}")]
    BadCapture {
        /// The capture's name.
        capture: String,
        /// What is wrong.
        #[source]
        problem: CaptureProblem,
    },
    /// The rig cannot be projected into, or a projection setting is out of range.
    #[error("{source}{}", rig.as_ref().map(|p| format!(": {}", p.display())).unwrap_or_default())]
    Projection {
        /// What is wrong.
        source: ProjectError,
        /// The rig file, where the rig is at fault.
        rig: Option<PathBuf>,
    },
    /// A disparity map cannot be stored as KITTI 16-bit values.
    #[error(transparent)]
    Kitti(#[from] KittiOverflowError),
    /// A setting cannot be used.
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
