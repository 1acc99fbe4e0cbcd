//! The rig at another image size: intrinsics scaled, rectification derived afresh.

use super::SynthError;
use crate::camera::{CameraModel, Rig};

fn scaled(cam: &CameraModel, width: u32, height: u32) -> CameraModel {
    let sx = f64::from(width) / f64::from(cam.width.max(1));
    let sy = f64::from(height) / f64::from(cam.height.max(1));
    // Pixel centres at integers: the image edge −0.5 maps to −0.5.
    CameraModel {
        width,
        height,
        fx_px: cam.fx_px * sx,
        fy_px: cam.fy_px * sy,
        cx_px: (cam.cx_px + 0.5) * sx - 0.5,
        cy_px: (cam.cy_px + 0.5) * sy - 0.5,
        distortion: cam.distortion,
    }
}

/// The stereo rig the generator renders with: both cameras at `width × height` (the rig's own
/// size when `None`), a LiDAR pose, and the rectification (the rig's when the size is its own
/// and it has one, else derived with the rig's alpha, 0 by default).
///
/// # Errors
/// [`SynthError::Rig`] without a right camera, `right_from_left` or `left_from_lidar`;
/// the rectification's errors.
pub fn rig_for_render(rig: &Rig, size: Option<(u32, u32)>) -> Result<Rig, SynthError> {
    let (Some(right), Some(_)) = (&rig.right, &rig.right_from_left) else {
        return Err(SynthError::Rig {
            reason: "a stereo rig is needed (right camera and right_from_left)".into(),
        });
    };
    if rig.left_from_lidar.is_none() {
        return Err(SynthError::Rig {
            reason: "the rig has no left_from_lidar".into(),
        });
    }
    let mut out = rig.clone();
    let resized = size.is_some_and(|(w, h)| (w, h) != (rig.left.width, rig.left.height));
    if let Some((w, h)) = size.filter(|_| resized) {
        out.left = scaled(&rig.left, w, h);
        out.right = Some(scaled(right, w, h));
        out.quality = Default::default();
    }
    if resized || out.rectification.is_none() {
        let alpha = rig.rectification.map_or(0.0, |r| r.alpha);
        out.rectification = out.derive_rectification(alpha)?;
    }
    Ok(out)
}
