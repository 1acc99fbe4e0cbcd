//! The rectified left camera of a rig, as the projection needs it.

use nalgebra::{Matrix3, Vector3};

use super::ProjectError;
use crate::camera::{Rectification, Rig};

/// LiDAR → rectified left camera → pixel, and `fx·B` of the rectified rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RectifiedGeometry {
    /// Rotation of `left_rect_from_lidar` (`R1 · R_left_from_lidar`).
    pub rotation: Matrix3<f64>,
    /// Translation of `left_rect_from_lidar`, metres.
    pub translation_m: Vector3<f64>,
    /// Rectified focal lengths and principal point, pixels (`P1`).
    pub fx_px: f64,
    /// See `fx_px`.
    pub fy_px: f64,
    /// See `fx_px`.
    pub cx_px: f64,
    /// See `fx_px`.
    pub cy_px: f64,
    /// `fx · B`: disparity = `fx_b_px_m / z`, pixel·metres.
    pub fx_b_px_m: f64,
    /// Rectified width, pixels.
    pub width: u32,
    /// Rectified height, pixels.
    pub height: u32,
}

impl RectifiedGeometry {
    /// From a rig with a LiDAR pose and the rectification block `rect` (the rig's own, or one
    /// derived with [`Rig::derive_rectification`]).
    ///
    /// # Errors
    /// [`ProjectError::BadRig`] without `left_from_lidar`, for a vertical rig (disparity here
    /// is horizontal), or a non-finite / non-positive focal length or baseline.
    pub fn new(rig: &Rig, rect: &Rectification) -> Result<Self, ProjectError> {
        let bad = |reason: String| ProjectError::BadRig { reason };
        let left_from_lidar = rig
            .left_from_lidar
            .ok_or_else(|| bad("it has no left_from_lidar".into()))?;
        if rect.p2[(1, 3)].abs() > rect.p2[(0, 3)].abs() {
            return Err(bad(
                "its rectification is vertical (P2[1][3] dominates); disparity is horizontal"
                    .into(),
            ));
        }
        if let (Some(t), false) = (rig.right_from_left, rig.images_rectified) {
            check_agreement(&t, rect).map_err(bad)?;
        }
        let rotation = rect.r1 * left_from_lidar.rotation().into_inner();
        let translation_m = rect.r1 * left_from_lidar.translation_m();
        let fx_b = rect.fx_px() * rect.baseline_m();
        let g = Self {
            rotation,
            translation_m,
            fx_px: rect.p1[(0, 0)],
            fy_px: rect.p1[(1, 1)],
            cx_px: rect.p1[(0, 2)],
            cy_px: rect.p1[(1, 2)],
            fx_b_px_m: fx_b,
            width: rect.width,
            height: rect.height,
        };
        let finite = g
            .rotation
            .iter()
            .chain(g.translation_m.iter())
            .all(|v| v.is_finite())
            && [g.cx_px, g.cy_px].iter().all(|v| v.is_finite());
        if !(finite && g.fx_px > 0.0 && g.fy_px > 0.0 && fx_b > 0.0 && fx_b.is_finite()) {
            return Err(bad(format!(
                "rectified fx {} px, fy {} px, fx·B {fx_b} px·m must be finite and positive",
                g.fx_px, g.fy_px
            )));
        }
        // Checked before any image of this size is allocated.
        if !crate::camera::map_size_fits(g.width, g.height) {
            return Err(bad(format!(
                "the rectified size is {}x{} (empty or over {} pixels)",
                g.width,
                g.height,
                crate::camera::MAX_MAP_PIXELS
            )));
        }
        Ok(g)
    }

    /// The rig's rectification block, or one derived with alpha 0 when it has none.
    ///
    /// # Errors
    /// [`ProjectError::BadRig`] when the rig has no right camera or rectification fails, and
    /// those of [`RectifiedGeometry::new`].
    pub fn rectification_of(rig: &Rig) -> Result<Rectification, ProjectError> {
        if let Some(r) = rig.rectification {
            return Ok(r);
        }
        rig.derive_rectification(0.0)
            .map_err(|e| ProjectError::BadRig {
                reason: format!("deriving its rectification: {e}"),
            })?
            .ok_or_else(|| ProjectError::BadRig {
                reason: "it has no right camera and no rectification block".into(),
            })
    }

    /// `left_rect_from_lidar · p`.
    #[must_use]
    pub fn to_rect(&self, p: &[f32; 3]) -> Vector3<f64> {
        self.rotation * Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
            + self.translation_m
    }

    /// The pixel `(u, v)` of a point in the rectified left frame (z > 0).
    #[must_use]
    pub fn pixel(&self, p: &Vector3<f64>) -> (f64, f64) {
        (
            self.fx_px * p.x / p.z + self.cx_px,
            self.fy_px * p.y / p.z + self.cy_px,
        )
    }

    /// The pixel whose centre is nearest to `(u, v)` (pixel (0, 0)'s centre is at (0, 0)), or
    /// `None` outside the image.
    #[must_use]
    pub fn nearest_pixel(&self, u: f64, v: f64) -> Option<(u32, u32)> {
        let (x, y) = ((u + 0.5).floor(), (v + 0.5).floor());
        let inside =
            x >= 0.0 && y >= 0.0 && x < f64::from(self.width) && y < f64::from(self.height);
        // In range, so the casts are exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        inside.then_some((x as u32, y as u32))
    }
}

/// Relative baseline difference and rotation difference (largest matrix entry) allowed between
/// a stored rectification and `right_from_left`: KITTI's own files differ by about 2 % in
/// baseline; a rectification made for another rig differs by far more.
const AGREEMENT_BASELINE_REL: f64 = 0.05;
const AGREEMENT_ROTATION: f64 = 0.05;

/// Checks that `rect` is a rectification of the stereo pair `right_from_left` describes: the
/// projection uses the rectification's baseline, so a disagreement would go unnoticed.
fn check_agreement(
    right_from_left: &crate::geom::Transform<crate::geom::Right, crate::geom::Left>,
    rect: &Rectification,
) -> Result<(), String> {
    let b = right_from_left.translation_m().norm();
    let rb = rect.baseline_m();
    // Written so that a NaN disagrees too.
    let agrees = (rb - b).abs() <= AGREEMENT_BASELINE_REL * b;
    if !agrees {
        return Err(format!(
            "its rectification's baseline {rb} m disagrees with right_from_left's {b} m"
        ));
    }
    // Both rectified frames are parallel: R2 · R = R1.
    let r = right_from_left.rotation().into_inner();
    let diff = (rect.r2 * r - rect.r1).abs().max();
    let agrees = diff <= AGREEMENT_ROTATION;
    if !agrees {
        return Err(format!(
            "its rectification's R1/R2 disagree with right_from_left's rotation by {diff:.3}"
        ));
    }
    Ok(())
}

/// An ideal rectified camera looking along the LiDAR's z (no rotation, no offset), focal
/// `f_px`, baseline `baseline_m`, principal point at the image centre: the unit tests' camera.
#[cfg(test)]
pub(crate) fn ideal_geometry(w: u32, h: u32, f_px: f64, baseline_m: f64) -> RectifiedGeometry {
    RectifiedGeometry {
        rotation: nalgebra::Matrix3::identity(),
        translation_m: nalgebra::Vector3::zeros(),
        fx_px: f_px,
        fy_px: f_px,
        cx_px: f64::from(w - 1) / 2.0,
        cy_px: f64::from(h - 1) / 2.0,
        fx_b_px_m: f_px * baseline_m,
        width: w,
        height: h,
    }
}
