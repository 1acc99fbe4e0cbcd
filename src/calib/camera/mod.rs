//! Camera calibration: homographies and Zhang's closed-form start, then mono and stereo
//! Levenberg–Marquardt refinement with outlier rounds, and the pose of one board view.

mod homography;
mod init_error;
mod mono_calibrate;
mod mono_config;
mod mono_error;
mod mono_problem;
mod mono_result;
mod mono_solve;
mod stereo_calibrate;
mod stereo_epipolar;
mod stereo_result;
mod view_pose;
mod zhang;

pub use homography::homography_from_plane;
pub use init_error::CalibInitError;
pub use mono_calibrate::{MIN_VIEWS, calibrate_mono};
pub use mono_config::{CalibConfig, CalibFixes};
pub use mono_error::CalibError;
pub use mono_result::{CornerOutlier, IntrinsicsStd, MonoCalibration, projection_std_px};
pub use stereo_calibrate::{StereoCalibError, calibrate_stereo};
pub use stereo_result::{StereoCalibration, StereoViewQuality};
pub use view_pose::{ViewPose, refine_view_pose};
pub use zhang::{ZhangIntrinsics, zhang_intrinsics, zhang_pose};
