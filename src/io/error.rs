//! The error type of the `io` module.

use std::path::PathBuf;

/// Reading or writing a file failed. The path is always named, last in the message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system refused to open, read or write the file.
    #[error("cannot {action}: {source}: {path}")]
    Os {
        /// `read`, `write`, `create`, `rename`, …
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
        /// The file.
        path: PathBuf,
    },
    /// The file's content is not valid for its format.
    #[error("bad {format} file{}: {reason}: {path}", location.as_deref().map(|l| format!(" at {l}")).unwrap_or_default())]
    Format {
        /// The format name (`PCD`, `PFM`, `OpenCV YAML`, …).
        format: &'static str,
        /// Where in the file: `byte 1234`, `line 7`, `key P2`; absent when the whole file is bad.
        location: Option<String>,
        /// What is wrong, with the numbers involved.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// The file asks for more memory than the limit allows, or claims more data than it holds.
    #[error("{format} file claims {claimed} {what}, but {limit}: {path}")]
    TooLarge {
        /// The format name.
        format: &'static str,
        /// What the header claims (`points`, `pixels`, `bytes`).
        what: &'static str,
        /// The claimed count.
        claimed: u64,
        /// The bound it breaks, in words (`the file holds only 1200 bytes of data`).
        limit: String,
        /// The file.
        path: PathBuf,
    },
    /// The data cannot be written in the requested format (a disparity ≥ 256 px in a KITTI PNG).
    #[error("cannot write {format}: {reason}: {path}")]
    Unrepresentable {
        /// The format name.
        format: &'static str,
        /// Why, with the numbers involved.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// A path read from a file is not a plain relative path under its folder.
    #[error(
        "path {rel:?} {reason}: it must be a relative path under its folder, without .. or a root: {listed_in}"
    )]
    UnsafePath {
        /// The path as the file gives it.
        rel: String,
        /// What is wrong with it.
        reason: String,
        /// The file that lists it.
        listed_in: PathBuf,
    },
    /// The file's format could not be recognised from its name or content.
    #[error("unrecognised file format ({reason}): {path}")]
    UnknownFormat {
        /// What was looked at.
        reason: String,
        /// The file.
        path: PathBuf,
    },
}

impl IoError {
    /// A [`IoError::Format`] error.
    pub fn format(
        format: &'static str,
        path: impl Into<PathBuf>,
        location: Option<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Format {
            format,
            location,
            reason: reason.into(),
            path: path.into(),
        }
    }

    /// A [`IoError::Os`] error.
    pub fn os(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Os {
            action,
            source,
            path: path.into(),
        }
    }
}
