//! What can go wrong in locating fruit: a rig that cannot serve, a disparity of the wrong size.

/// Errors of [`crate::locate`].
#[derive(Debug, thiserror::Error)]
pub enum LocateError {
    /// The rig has no rectification (no right camera) or a degenerate one.
    #[error("the rig cannot locate: {reason}")]
    BadRig {
        /// What is missing or wrong.
        reason: String,
    },
    /// The disparity map is not the rectified size.
    #[error(
        "the disparity map is {got_width}x{got_height} but the rig's rectified images are {width}x{height}"
    )]
    DisparitySize {
        /// The map's width, pixels.
        got_width: u32,
        /// The map's height, pixels.
        got_height: u32,
        /// The rectified width, pixels.
        width: u32,
        /// The rectified height, pixels.
        height: u32,
    },
    /// A setting is out of range.
    #[error("bad locate setting {key} = {value}: {reason}")]
    BadConfig {
        /// The setting's name.
        key: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        reason: &'static str,
    },
}
