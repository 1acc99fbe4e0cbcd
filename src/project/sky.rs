//! TSPFA stage 2: disparity on the sky is deleted (only the canopy has LiDAR returns; what
//! lands on the sky is tailing or wind).

use super::{ProjectError, ProjectedDisparity};
use crate::image::ImageBuf;

/// Sets both disparity maps to NaN where `sky` is true and updates the report's `sky_px`,
/// `valid_px` and `noc_px`. Returns the pixels deleted from `disparity_px`.
///
/// # Errors
/// [`ProjectError::SizeMismatch`] when the mask's size differs from the maps'.
pub fn apply_sky_mask(
    disparity: &mut ProjectedDisparity,
    sky: &ImageBuf<bool>,
) -> Result<usize, ProjectError> {
    let (w, h) = (
        disparity.disparity_px.width(),
        disparity.disparity_px.height(),
    );
    if (sky.width(), sky.height()) != (w, h) {
        return Err(ProjectError::SizeMismatch {
            what: "the sky mask",
            got_width: sky.width(),
            got_height: sky.height(),
            width: w,
            height: h,
        });
    }
    let mut deleted = 0;
    let occ = disparity.disparity_px.as_mut_slice().iter_mut();
    let noc = disparity.disparity_noc_px.as_mut_slice().iter_mut();
    for ((d, n), &s) in occ.zip(noc).zip(sky.as_slice()) {
        if s {
            if d.is_finite() {
                deleted += 1;
                if n.is_finite() {
                    disparity.report.noc_px = disparity.report.noc_px.saturating_sub(1);
                }
            }
            *d = f32::NAN;
            *n = f32::NAN;
        }
    }
    disparity.report.sky_px += deleted;
    disparity.report.valid_px = disparity.report.valid_px.saturating_sub(deleted);
    Ok(deleted)
}
