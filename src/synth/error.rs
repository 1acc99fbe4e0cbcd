//! Errors of the synthetic generator.

use std::path::PathBuf;

use crate::camera::CameraError;
use crate::cloud::CloudError;
use crate::io::IoError;

/// What went wrong while generating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SynthError {
    /// A configuration value is out of range.
    #[error("bad synth configuration: {reason}")]
    BadConfig {
        /// What and why, with the numbers.
        reason: String,
    },
    /// More objects than 16-bit instance ids can name.
    #[error("the scene has {count} objects; instance ids are 16-bit (at most 65535)")]
    TooManyObjects {
        /// Objects asked for.
        count: usize,
    },
    /// The rig lacks what the generator needs.
    #[error("rig: {reason}")]
    Rig {
        /// What is missing.
        reason: String,
    },
    /// The output directory is not empty and `force` was not given.
    #[error("output directory is not empty (give --force to write into it): {path}")]
    OutNotEmpty {
        /// The directory.
        path: PathBuf,
    },
    /// A camera computation failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A cloud could not be assembled.
    #[error(transparent)]
    Cloud(#[from] CloudError),
    /// Reading or writing failed.
    #[error(transparent)]
    Io(#[from] IoError),
}
