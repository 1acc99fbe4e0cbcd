//! The error type of the `project` module.

/// A projection that cannot be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProjectError {
    /// The rig lacks what the projection needs.
    #[error("the rig cannot be projected into: {reason}")]
    BadRig {
        /// What is missing or wrong.
        reason: String,
    },
    /// A setting is out of range.
    #[error("bad projection setting: {reason}")]
    BadConfig {
        /// Which and why.
        reason: String,
    },
    /// A mask or image differs in size from the rectified frame.
    #[error("{what} is {got_width}x{got_height} but the rectified frame is {width}x{height}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Its width, pixels.
        got_width: u32,
        /// Its height, pixels.
        got_height: u32,
        /// The rectified width, pixels.
        width: u32,
        /// The rectified height, pixels.
        height: u32,
    },
}
