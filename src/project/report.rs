//! What each stage of the projection did, in points and pixels.

use serde::{Deserialize, Serialize};

/// Counts of every stage of [`super::project_disparity`] (and [`super::apply_sky_mask`]).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProjectionReport {
    /// Points given.
    pub points_in: usize,
    /// Dropped as LiDAR no-returns (0, 0, 0).
    pub dropped_no_return: usize,
    /// Dropped for a NaN or infinite coordinate.
    pub dropped_non_finite: usize,
    /// Dropped behind the rectified left camera or nearer than `min_depth_m`.
    pub dropped_behind_camera: usize,
    /// Dropped outside the left image.
    pub dropped_outside_image: usize,
    /// Points inside the left image.
    pub points_in_image: usize,
    /// Pixels that received at least one point.
    pub pixels_hit: usize,
    /// Hit pixels dropped by the occlusion test (background seen through foreground gaps).
    pub occluded_px: usize,
    /// Kept pixels dropped for too few supporting points (`min_support_points`).
    pub unsupported_px: usize,
    /// Kept pixels dropped because their own nearest point disagrees with the surface fit.
    #[serde(default)]
    pub inconsistent_px: usize,
    /// Kept pixels dropped by the foreground-edge test.
    #[serde(default)]
    pub edge_px: usize,
    /// Pixels dropped because their disparity was ≥ `max_disparity_px`.
    pub disparity_too_large_px: usize,
    /// Pixels deleted by the sky mask (stage 2; 0 without it).
    pub sky_px: usize,
    /// Pixels deleted by the photometric check (stage 3; 0 without it).
    #[serde(default)]
    pub photometric_px: usize,
    /// Pixels filled by the densification (0 without it; included in `valid_px`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub filled_px: usize,
    /// Of those, in `disp_noc` (included in `noc_px`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub filled_noc_px: usize,
    /// Valid pixels of `disp_occ`.
    pub valid_px: usize,
    /// Valid pixels dropped from `disp_noc`: occluded in the right view or matching outside it.
    pub not_visible_right_px: usize,
    /// Valid pixels of `disp_noc`.
    pub noc_px: usize,
}

/// Whether a count is 0 (then left out of the JSON, so reports made without the densification
/// keep their bytes).
#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_zero(n: &usize) -> bool {
    *n == 0
}
