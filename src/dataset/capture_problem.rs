//! Why one capture cannot become a frame: the build skips it and records the reason in the
//! manifest, or stops with `--strict`.

use std::path::PathBuf;

use crate::cloud::TspfaError;
use crate::io::IoError;
use crate::project::ProjectError;

/// A capture that cannot be built, with what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CaptureProblem {
    /// One of the capture's files is not there.
    #[error("no {0} file")]
    MissingFile(&'static str),
    /// A file could not be read or decoded.
    #[error(transparent)]
    Io(#[from] IoError),
    /// An image does not fit the rig (size), or a mask or check does not fit the frame.
    #[error(transparent)]
    Project(#[from] ProjectError),
    /// Stage 1 could not filter the cloud.
    #[error(transparent)]
    Filter(#[from] TspfaError),
    /// An image's size is not the rig camera's.
    #[error("image is {got_width}x{got_height} but the rig's camera is {width}x{height}: {}", path.display())]
    ImageSize {
        /// The image's width, pixels.
        got_width: u32,
        /// The image's height, pixels.
        got_height: u32,
        /// The rig camera's width, pixels.
        width: u32,
        /// The rig camera's height, pixels.
        height: u32,
        /// The image.
        path: PathBuf,
    },
    /// Nothing in the cloud can be projected.
    #[error(
        "the cloud has no valid points ({points} points, {no_returns} no-returns, {non_finite} non-finite): {}",
        path.display()
    )]
    NoValidPoints {
        /// Points in the file.
        points: usize,
        /// Of which (0, 0, 0) no-returns.
        no_returns: usize,
        /// Of which NaN or infinite.
        non_finite: usize,
        /// The cloud file.
        path: PathBuf,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The manifest stores these texts: they are the ones builds wrote before the reasons were
    /// typed, so older manifests and scripts that read them stay valid.
    #[test]
    fn texts_are_the_manifests_reasons() {
        assert_eq!(
            CaptureProblem::MissingFile("cloud").to_string(),
            "no cloud file"
        );
        let size = CaptureProblem::ImageSize {
            got_width: 640,
            got_height: 360,
            width: 1280,
            height: 720,
            path: "c/left.png".into(),
        };
        assert_eq!(
            size.to_string(),
            "image is 640x360 but the rig's camera is 1280x720: c/left.png"
        );
        let empty = CaptureProblem::NoValidPoints {
            points: 10,
            no_returns: 9,
            non_finite: 1,
            path: "c/cloud.pcd".into(),
        };
        assert_eq!(
            empty.to_string(),
            "the cloud has no valid points (10 points, 9 no-returns, 1 non-finite): c/cloud.pcd"
        );
    }
}
