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
    /// The board was found in too few clouds: most often the board file's backing size is not
    /// the board's.
    #[error(
        "the board ({width_m:.2} x {height_m:.2} m backing) was found in the clouds of only {found} of {poses} poses with corners (3 needed): check the board file's board_width_m and board_height_m against the backing board; {examples}"
    )]
    BoardNotFound {
        /// Poses whose cloud held a board-sized patch.
        found: usize,
        /// Poses with corners.
        poses: usize,
        /// Backing width, metres.
        width_m: f64,
        /// Backing height, metres.
        height_m: f64,
        /// A few poses' refusals.
        examples: String,
    },
    /// The poses' LiDAR boards agree on no extrinsic with the camera's board poses.
    #[error(
        "the LiDAR boards of only {agreeing} of {with_board} poses agree on one extrinsic with the camera's board poses (3 needed): the clouds may not belong to their images (shuffled, or recorded at another time), or the board file's backing size is not the board's"
    )]
    NoConsensus {
        /// Poses agreeing with the best hypothesis.
        agreeing: usize,
        /// Poses whose cloud held a board-sized patch.
        with_board: usize,
    },
    /// The board file lacks what the LiDAR side needs (the backing size).
    #[error("board file: {0}")]
    Board(#[from] crate::calib::board::BoardError),
    /// The least-squares solver failed.
    #[error("solver: {0}")]
    Solve(#[from] SolveError),
}
