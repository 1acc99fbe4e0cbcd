//! What can go wrong in matching: inputs that disagree or settings out of range.

/// Errors of the stereo matcher.
#[derive(Debug, thiserror::Error)]
pub enum StereoError {
    /// The two images differ in size.
    #[error(
        "the left image is {left_width}x{left_height} but the right one is {right_width}x{right_height}"
    )]
    SizeMismatch {
        /// Left width, pixels.
        left_width: u32,
        /// Left height, pixels.
        left_height: u32,
        /// Right width, pixels.
        right_width: u32,
        /// Right height, pixels.
        right_height: u32,
    },
    /// The disparity range is empty or wider than the image.
    #[error(
        "disparity range [{min_disp_px}, {max_disp_px}) px is empty or exceeds the image width {width} px (need min < max <= width)"
    )]
    BadRange {
        /// Smallest disparity searched, pixels.
        min_disp_px: u32,
        /// One past the largest disparity searched, pixels.
        max_disp_px: u32,
        /// Image width, pixels.
        width: u32,
    },
    /// A setting is out of range.
    #[error("bad stereo setting {key} = {value}: {reason}")]
    BadConfig {
        /// The setting's name.
        key: &'static str,
        /// Its value.
        value: String,
        /// The allowed range.
        reason: &'static str,
    },
}
