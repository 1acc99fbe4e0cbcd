//! The projection difference of two camera models, as mrcal's `projection_diff` computes it at
//! infinity: grid A's imager, unproject each grid pixel through A, rotate the rays by the
//! rotation that best aligns them with B's unprojections of the same pixels (fitted on the
//! pixels within a focus radius of the image centre: the cameras' frames float relative to the
//! housing, so the comparison must not count that rotation), project through B and measure the
//! pixel distance to the grid pixel.

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector3};

use super::camera::CalibError;
use crate::camera::CameraModel;

/// How to compare.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// Grid points across the width (mrcal's default 60).
    pub grid_cols: usize,
    /// Grid points down the height (40).
    pub grid_rows: usize,
    /// Rays within this many pixels of the image centre fit the rotation; `None`: mrcal's
    /// default `min(width, height) / 6`; `Some(0.0)`: no fit (the identity, intrinsics only).
    pub focus_radius_px: Option<f64>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            grid_cols: 60,
            grid_rows: 40,
            focus_radius_px: None,
        }
    }
}

/// The projection difference over A's image.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionDiff {
    /// Grid points across.
    pub grid_cols: usize,
    /// Grid points down.
    pub grid_rows: usize,
    /// The grid pixels (row by row).
    pub pixels: Vec<Point2<f64>>,
    /// The difference at each grid pixel, px; `None` where A does not unproject or B does not
    /// project.
    pub diff_px: Vec<Option<f64>>,
    /// Median over the grid, px.
    pub median_px: f64,
    /// Worst over the grid, px.
    pub worst_px: f64,
    /// The fitted rotation from A's frame to B's.
    pub b_from_a: Rotation3<f64>,
    /// Rays that took part in the fit.
    pub fit_count: usize,
}

/// Unit ray of `uv` through `cam`.
fn ray(cam: &CameraModel, uv: &Point2<f64>) -> Option<Vector3<f64>> {
    let v = cam.unproject(uv).ok()?;
    let n = v.norm();
    (n > 0.0 && n.is_finite()).then(|| v / n)
}

/// Kabsch: the rotation `R` minimising `Σ ‖R a_i − b_i‖²`.
fn kabsch(pairs: &[(Vector3<f64>, Vector3<f64>)]) -> Option<Rotation3<f64>> {
    let mut h = Matrix3::zeros();
    for (a, b) in pairs {
        h += b * a.transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let d = (u * v_t).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t;
    Some(Rotation3::from_matrix_unchecked(r))
}

/// The projection difference of `a` and `b` over `a`'s image.
///
/// # Errors
/// [`CalibError::BadInput`] for an empty grid or when fewer than 3 rays fall in the focus
/// region (no rotation can be fitted).
pub fn projection_diff(
    a: &CameraModel,
    b: &CameraModel,
    opts: &CompareOptions,
) -> Result<ProjectionDiff, CalibError> {
    if opts.grid_cols < 2 || opts.grid_rows < 2 {
        return Err(CalibError::BadInput {
            reason: format!(
                "grid {}x{} is too small (at least 2x2)",
                opts.grid_cols, opts.grid_rows
            ),
        });
    }
    let (w, h) = (f64::from(a.width) - 1.0, f64::from(a.height) - 1.0);
    #[allow(clippy::cast_precision_loss)]
    let pixels: Vec<Point2<f64>> = (0..opts.grid_rows)
        .flat_map(|r| {
            (0..opts.grid_cols).map(move |c| {
                Point2::new(
                    w * c as f64 / (opts.grid_cols - 1) as f64,
                    h * r as f64 / (opts.grid_rows - 1) as f64,
                )
            })
        })
        .collect();
    let rays_a: Vec<Option<Vector3<f64>>> = pixels.iter().map(|q| ray(a, q)).collect();
    let radius = opts
        .focus_radius_px
        .unwrap_or_else(|| f64::from(a.width.min(a.height)) / 6.0);
    let centre = Point2::new(w / 2.0, h / 2.0);
    let (b_from_a, fit_count) = if radius > 0.0 {
        let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = pixels
            .iter()
            .zip(&rays_a)
            .filter(|(q, _)| (*q - centre).norm() <= radius)
            .filter_map(|(q, ra)| Some(((*ra)?, ray(b, q)?)))
            .collect();
        if pairs.len() < 3 {
            return Err(CalibError::BadInput {
                reason: format!(
                    "{} grid rays within the focus radius {radius:.1} px: use a denser grid or a larger radius",
                    pairs.len()
                ),
            });
        }
        let r = kabsch(&pairs).ok_or_else(|| CalibError::BadInput {
            reason: "no rotation fits the rays".into(),
        })?;
        (r, pairs.len())
    } else {
        (Rotation3::identity(), 0)
    };
    let diff_px: Vec<Option<f64>> = pixels
        .iter()
        .zip(&rays_a)
        .map(|(q, ra)| {
            let p = b.project(&Point3::from(b_from_a * (*ra)?))?;
            Some((p - q).norm())
        })
        .collect();
    let valid: Vec<f64> = diff_px.iter().flatten().copied().collect();
    Ok(ProjectionDiff {
        grid_cols: opts.grid_cols,
        grid_rows: opts.grid_rows,
        pixels,
        median_px: crate::stats::median(&valid).unwrap_or(f64::NAN),
        worst_px: valid.iter().copied().fold(f64::NAN, f64::max),
        diff_px,
        b_from_a,
        fit_count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    #[test]
    fn a_rotated_frame_is_not_a_difference_but_a_focal_change_is() {
        let a = CameraModel {
            distortion: Distortion::BrownConrady {
                k: [-0.1, 0.02, 0.0],
                p: [0.0; 2],
            },
            ..CameraModel::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5)
        };
        let same = projection_diff(&a, &a, &CompareOptions::default()).unwrap();
        assert!(same.worst_px < 1e-6, "{}", same.worst_px);
        // A principal point moved by 2 px is (near the centre) a rotation of the frame: the
        // fit absorbs it, so the difference is far below 2 px in the middle.
        let shifted = CameraModel {
            cx_px: a.cx_px + 2.0,
            ..a
        };
        let d = projection_diff(&a, &shifted, &CompareOptions::default()).unwrap();
        assert!(d.median_px < 0.5, "{}", d.median_px);
        let no_fit = projection_diff(
            &a,
            &shifted,
            &CompareOptions {
                focus_radius_px: Some(0.0),
                ..CompareOptions::default()
            },
        )
        .unwrap();
        assert!(
            (no_fit.median_px - 2.0).abs() < 0.05,
            "{}",
            no_fit.median_px
        );
        // A 1 % focal change grows towards the edges: ~0 at the centre, several px at corners.
        let longer = CameraModel {
            fx_px: 505.0,
            fy_px: 505.0,
            ..a
        };
        let d = projection_diff(&a, &longer, &CompareOptions::default()).unwrap();
        assert!(d.worst_px > 2.0 && d.worst_px < 5.0, "{}", d.worst_px);
        let centre = d
            .pixels
            .iter()
            .zip(&d.diff_px)
            .filter(|(q, _)| (q.x - 319.5).abs() < 6.0 && (q.y - 239.5).abs() < 7.0)
            .map(|(_, v)| v.unwrap())
            .fold(0.0, f64::max);
        // (A scale is not a rotation: the fit leaves a little at the centre.)
        assert!(centre < 0.15, "{centre}");
    }
}
