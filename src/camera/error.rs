//! The error type of the `camera` module.

use super::model::ModelKind;

/// A camera computation that cannot give a trustworthy answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// Iterative unprojection did not reach the pixel tolerance.
    #[error(
        "unprojection of pixel ({u_px:.3}, {v_px:.3}) did not converge: residual {residual_px:.3e} px after {iterations} iterations"
    )]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Reprojection residual of the last iterate, pixels.
        residual_px: f64,
        /// The pixel's u.
        u_px: f64,
        /// The pixel's v.
        v_px: f64,
    },
    /// The pixel's ray lies at or beyond 90° from the optical axis, which the model cannot
    /// project back (OpenCV's fisheye functions stop at 90° too).
    #[error("pixel ({u_px:.3}, {v_px:.3}) maps to a ray {theta_deg:.2}° off axis, beyond 90°")]
    BeyondFieldOfView {
        /// Angle of the ray from the optical axis, degrees.
        theta_deg: f64,
        /// The pixel's u.
        u_px: f64,
        /// The pixel's v.
        v_px: f64,
    },
    /// A value needed by the computation is NaN or infinite.
    #[error("non-finite {what}")]
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// The two cameras of a rig have different image sizes (OpenCV's `stereoRectify` takes one).
    #[error(
        "left image is {left_width}x{left_height} but right image is {right_width}x{right_height}"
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
    /// The function does not handle this lens model.
    #[error("{function} does not take {found} cameras ({expected})")]
    WrongModel {
        /// The function called.
        function: &'static str,
        /// The model it got.
        found: &'static str,
        /// What it takes, in words.
        expected: &'static str,
    },
    /// The stereo baseline is zero: the cameras sit at the same place.
    #[error("stereo baseline is zero (|T| = {baseline_m:e} m)")]
    ZeroBaseline {
        /// The translation's length, metres.
        baseline_m: f64,
    },
    /// An image or map size that is zero or too large to allocate.
    #[error("image size {width}x{height} is {reason}")]
    BadImageSize {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A matrix that must be inverted is singular.
    #[error("{what} is singular")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
}

impl CameraError {
    pub(crate) fn wrong_model(
        function: &'static str,
        found: ModelKind,
        expected: &'static str,
    ) -> Self {
        Self::WrongModel {
            function,
            found: found.name(),
            expected,
        }
    }
}
