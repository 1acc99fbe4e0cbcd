//! Errors of the LiDAR–camera extrinsic calibration.

use crate::calib::camera::CalibError;
use crate::solve::SolveError;

/// The LiDAR–camera calibration failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LidarCalibError {
    /// The board pose could not be found from a view's corners.
    #[error("board pose from the corners: {0}")]
    ViewPose(#[source] CalibError),
    /// The board pose puts a corner behind the camera.
    #[error("board pose from the corners: a corner projects behind the camera")]
    CornerBehindCamera,
    /// The closed-form start failed numerically: the SVD of the normals' correlation did not
    /// converge, or their scatter could not be solved for the translation.
    #[error("closed-form start: the board normals gave no rotation or translation")]
    ClosedFormFailed,
    /// Too few usable poses.
    #[error("{found} usable board poses, at least {needed} needed")]
    TooFewPoses {
        /// Poses usable.
        found: usize,
        /// Poses needed.
        needed: usize,
    },
    /// The board normals do not span three directions: the extrinsic is not determined.
    #[error(
        "degenerate poses: the {poses} board normals are near-parallel (spread {spread_deg:.2} deg, smallest eigenvalue of their scatter {min_eigenvalue:.2e} below {threshold:.1e}); tilt the board differently between poses"
    )]
    Degenerate {
        /// Poses used.
        poses: usize,
        /// RMS angle of the normals from their mean, degrees.
        spread_deg: f64,
        /// Smallest eigenvalue of `Σ n nᵀ / N`.
        min_eigenvalue: f64,
        /// The threshold it fell below.
        threshold: f64,
    },
    /// The least-squares solver failed.
    #[error("solver: {0}")]
    Solve(#[from] SolveError),
}
