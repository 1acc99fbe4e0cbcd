//! The board-observation least-squares problem behind mono and stereo calibration: one or two
//! cameras (same lens model), `right_from_left` when there are two, and one board pose
//! (`left_from_board`) per view; a residual is `project(corner) − observed` in pixels.
//!
//! Parameter vector: per camera `fx fy cx cy` then its distortion coefficients (OpenCV's order),
//! then `right_from_left` as `rvec t` (two cameras only), then per view `rvec t` of
//! `left_from_board`. Rotations are Rodrigues vectors, OpenCV's parametrisation.

use nalgebra::{DVector, Matrix2x6, Point2, Point3, Vector3};

use crate::camera::{CameraModel, Distortion, ModelKind, d_point_d_pose};
use crate::geom::rotation::rotation_from_rodrigues;

/// One observed board corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Observation {
    /// View index.
    pub view: usize,
    /// Camera: 0 left, 1 right.
    pub camera: usize,
    /// Board corner index (`r * cols + c`).
    pub corner: usize,
    /// Observed pixel.
    pub uv_px: Point2<f64>,
}

/// Where each block sits in the parameter vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Layout {
    /// The lens model of every camera.
    pub kind: ModelKind,
    /// 1 or 2.
    pub n_cameras: usize,
    /// Number of views (board poses).
    pub n_views: usize,
}

impl Layout {
    /// Parameters per camera.
    pub fn intrinsics_len(&self) -> usize {
        4 + self.kind.coefficient_count()
    }
    /// First parameter of camera `c`.
    pub fn camera_offset(&self, c: usize) -> usize {
        c * self.intrinsics_len()
    }
    /// First parameter of `right_from_left` (two cameras only).
    pub fn extrinsic_offset(&self) -> Option<usize> {
        (self.n_cameras == 2).then(|| self.stereo_extrinsic_offset())
    }
    /// First parameter of `right_from_left` in a two-camera layout (the caller built it so).
    pub fn stereo_extrinsic_offset(&self) -> usize {
        debug_assert_eq!(self.n_cameras, 2);
        2 * self.intrinsics_len()
    }
    /// First parameter of view `v`'s pose.
    pub fn view_offset(&self, v: usize) -> usize {
        self.n_cameras * self.intrinsics_len() + 6 * usize::from(self.n_cameras == 2) + 6 * v
    }
    /// Total parameter count.
    pub fn param_count(&self) -> usize {
        self.view_offset(self.n_views)
    }
}

/// Reads `rvec, t` at `at`.
pub(crate) fn pose_at(params: &DVector<f64>, at: usize) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(params[at], params[at + 1], params[at + 2]),
        Vector3::new(params[at + 3], params[at + 4], params[at + 5]),
    )
}

/// Writes `rvec, t` at `at`.
pub(crate) fn set_pose(
    params: &mut DVector<f64>,
    at: usize,
    rvec: &Vector3<f64>,
    t: &Vector3<f64>,
) {
    for i in 0..3 {
        params[at + i] = rvec[i];
        params[at + 3 + i] = t[i];
    }
}

/// Writes a camera's intrinsics at `at`.
pub(crate) fn set_camera(params: &mut DVector<f64>, at: usize, cam: &CameraModel) {
    params[at] = cam.fx_px;
    params[at + 1] = cam.fy_px;
    params[at + 2] = cam.cx_px;
    params[at + 3] = cam.cy_px;
    for (i, c) in cam.distortion.coefficients().iter().enumerate() {
        params[at + 4 + i] = *c;
    }
}

/// Camera `c` of a parameter vector with the given image size; `fy = a · fx` when the aspect
/// ratio is held. `None` when its coefficients are not finite.
pub(crate) fn camera_at(
    params: &DVector<f64>,
    layout: &Layout,
    c: usize,
    (width, height): (u32, u32),
    fy_over_fx: Option<f64>,
) -> Option<CameraModel> {
    let at = layout.camera_offset(c);
    let n = layout.intrinsics_len();
    let coeffs: Vec<f64> = params.rows(at + 4, n - 4).iter().copied().collect();
    let fx = params[at];
    Some(CameraModel {
        width,
        height,
        fx_px: fx,
        fy_px: fy_over_fx.map_or(params[at + 1], |a| a * fx),
        cx_px: params[at + 2],
        cy_px: params[at + 3],
        distortion: Distortion::from_coefficients(layout.kind, &coeffs)?,
    })
}

/// A board corner in its camera's frame, with `∂p/∂(right_from_left)` (right camera only) and
/// `∂p/∂(view pose)`.
type PointInCamera = (
    Point3<f64>,
    Option<nalgebra::Matrix3x6<f64>>,
    nalgebra::Matrix3x6<f64>,
);

/// The board problem: observations, which are used, and the cameras' fixed properties.
#[derive(Clone, Debug)]
pub(crate) struct BoardProblem<'a> {
    /// Parameter layout.
    pub layout: Layout,
    /// Image size per camera.
    pub sizes: Vec<(u32, u32)>,
    /// Board corners in the board frame.
    pub board_m: &'a [Point3<f64>],
    /// All observations.
    pub obs: &'a [Observation],
    /// Which observations take part (outliers are switched off).
    pub active: Vec<bool>,
    /// Per camera: `fy = a · fx` imposed (aspect ratio fixed), else free.
    pub fy_over_fx: Vec<Option<f64>>,
}

/// A residual and its Jacobian blocks.
pub(crate) struct ResidualJac {
    /// `project − observed`, px.
    pub r: [f64; 2],
    /// ∂r/∂(intrinsics of the observing camera), 2 × intrinsics_len, row-major.
    pub d_intrinsics: Vec<f64>,
    /// ∂r/∂(right_from_left), right camera only.
    pub d_extrinsic: Option<Matrix2x6<f64>>,
    /// ∂r/∂(view pose).
    pub d_view: Matrix2x6<f64>,
}

impl BoardProblem<'_> {
    /// Camera `c` from the parameters; `None` when its coefficients are not finite.
    pub fn camera(&self, params: &DVector<f64>, c: usize) -> Option<CameraModel> {
        camera_at(
            params,
            &self.layout,
            c,
            *self.sizes.get(c)?,
            self.fy_over_fx.get(c).copied().flatten(),
        )
    }

    /// The point of observation `o` in its camera's frame, with `right_from_left`'s and the
    /// view pose's Jacobians when `jac` is set.
    fn point_in_camera(&self, params: &DVector<f64>, o: &Observation) -> Option<PointInCamera> {
        let x = self.board_m.get(o.corner)?;
        let (rv, tv) = pose_at(params, self.layout.view_offset(o.view));
        let (p_left, d_left) = d_point_d_pose(&rv, &tv, x);
        if o.camera == 0 {
            return Some((p_left, None, d_left));
        }
        let (rs, ts) = pose_at(params, self.layout.extrinsic_offset()?);
        let (p_right, d_ext) = d_point_d_pose(&rs, &ts, &p_left);
        let r = rotation_from_rodrigues(&rs);
        Some((p_right, Some(d_ext), r.matrix() * d_left))
    }

    /// Residual of observation `o` without Jacobians; `None` when the corner is behind the
    /// camera or the parameters are not usable.
    pub fn residual(
        &self,
        params: &DVector<f64>,
        cams: &[CameraModel],
        o: &Observation,
    ) -> Option<[f64; 2]> {
        let x = self.board_m.get(o.corner)?;
        let (rv, tv) = pose_at(params, self.layout.view_offset(o.view));
        let mut p = rotation_from_rodrigues(&rv) * x + tv;
        if o.camera == 1 {
            let (rs, ts) = pose_at(params, self.layout.extrinsic_offset()?);
            p = rotation_from_rodrigues(&rs) * p + ts;
        }
        let uv = cams.get(o.camera)?.project(&p)?;
        Some([uv.x - o.uv_px.x, uv.y - o.uv_px.y])
    }

    /// Residual of observation `o` with its Jacobian blocks.
    pub fn residual_jac(
        &self,
        params: &DVector<f64>,
        cams: &[CameraModel],
        o: &Observation,
    ) -> Option<ResidualJac> {
        let (p, d_ext, d_view) = self.point_in_camera(params, o)?;
        let cam = cams.get(o.camera)?;
        let j = cam.project_with_jacobians(&p)?;
        let n = self.layout.intrinsics_len();
        let mut d_intrinsics = vec![0.0; 2 * n];
        for row in 0..2 {
            for col in 0..4 {
                d_intrinsics[row * n + col] = j.d_uv_d_intrinsics[(row, col)];
            }
            for col in 0..n - 4 {
                d_intrinsics[row * n + 4 + col] = j.d_uv_d_distortion[(row, col)];
            }
            if let Some(a) = self.fy_over_fx.get(o.camera).copied().flatten() {
                // fy = a·fx: fx's column takes a times fy's; fy itself is held fixed.
                d_intrinsics[row * n] += a * d_intrinsics[row * n + 1];
                d_intrinsics[row * n + 1] = 0.0;
            }
        }
        Some(ResidualJac {
            r: [j.uv.x - o.uv_px.x, j.uv.y - o.uv_px.y],
            d_intrinsics,
            d_extrinsic: d_ext.map(|d| j.d_uv_d_point * d),
            d_view: j.d_uv_d_point * d_view,
        })
    }

    /// The cameras at `params`.
    pub fn cameras(&self, params: &DVector<f64>) -> Option<Vec<CameraModel>> {
        (0..self.layout.n_cameras)
            .map(|c| self.camera(params, c))
            .collect()
    }

    /// Columns and row-major 2 × cols Jacobian of one residual, as the solver's blocks want.
    pub fn block(&self, o: &Observation, rj: &ResidualJac) -> (Vec<usize>, Vec<f64>) {
        let n = self.layout.intrinsics_len();
        let cam_at = self.layout.camera_offset(o.camera);
        let mut cols: Vec<usize> = (cam_at..cam_at + n).collect();
        let ext = rj.d_extrinsic.zip(self.layout.extrinsic_offset());
        if let Some((_, at)) = ext {
            cols.extend(at..at + 6);
        }
        let view_at = self.layout.view_offset(o.view);
        cols.extend(view_at..view_at + 6);
        let mut jac = Vec::with_capacity(2 * cols.len());
        for row in 0..2 {
            jac.extend_from_slice(&rj.d_intrinsics[row * n..(row + 1) * n]);
            if let Some((d, _)) = ext {
                jac.extend(d.row(row).iter());
            }
            jac.extend(rj.d_view.row(row).iter());
        }
        (cols, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::check_jacobian;
    use nalgebra::DMatrix;

    #[test]
    fn analytic_jacobians_match_central_differences() {
        let board: Vec<Point3<f64>> = (0..4)
            .flat_map(|r| {
                (0..5).map(move |c| Point3::new(0.03 * f64::from(c), 0.03 * f64::from(r), 0.0))
            })
            .collect();
        for kind in [
            ModelKind::BrownConrady,
            ModelKind::Rational,
            ModelKind::Fisheye,
        ] {
            for fixed_aspect in [None, Some(1.002)] {
                let layout = Layout {
                    kind,
                    n_cameras: 2,
                    n_views: 2,
                };
                let mut params = DVector::zeros(layout.param_count());
                let coeffs: Vec<f64> = match kind {
                    ModelKind::BrownConrady => vec![-0.2, 0.05, 1e-3, -5e-4, -0.01],
                    ModelKind::Rational => vec![-0.2, 0.05, 1e-3, -5e-4, -0.01, 0.03, -0.01, 0.002],
                    ModelKind::Fisheye => vec![0.04, -0.01, 0.003, -0.0005],
                };
                for c in 0..2 {
                    let cam = CameraModel {
                        distortion: Distortion::from_coefficients(kind, &coeffs).unwrap(),
                        ..CameraModel::pinhole(
                            640,
                            480,
                            500.0 + f64::from(c as u8),
                            498.0,
                            321.0,
                            239.0,
                        )
                    };
                    set_camera(&mut params, layout.camera_offset(c), &cam);
                }
                set_pose(
                    &mut params,
                    layout.extrinsic_offset().unwrap(),
                    &Vector3::new(0.01, -0.02, 0.005),
                    &Vector3::new(-0.12, 0.002, 0.001),
                );
                set_pose(
                    &mut params,
                    layout.view_offset(0),
                    &Vector3::new(0.2, -0.3, 0.1),
                    &Vector3::new(-0.05, -0.04, 0.8),
                );
                set_pose(
                    &mut params,
                    layout.view_offset(1),
                    &Vector3::new(-0.3, 0.25, 1.4),
                    &Vector3::new(0.02, -0.03, 1.1),
                );
                let obs: Vec<Observation> = (0..2)
                    .flat_map(|view| {
                        (0..2).flat_map(move |camera| {
                            [0, 7, 19].map(|corner| Observation {
                                view,
                                camera,
                                corner,
                                uv_px: Point2::new(300.0, 200.0),
                            })
                        })
                    })
                    .collect();
                let problem = BoardProblem {
                    layout,
                    sizes: vec![(640, 480); 2],
                    board_m: &board,
                    obs: &obs,
                    active: vec![true; obs.len()],
                    fy_over_fx: vec![fixed_aspect; 2],
                };
                let np = layout.param_count();
                for o in &obs {
                    let cams = problem.cameras(&params).unwrap();
                    let rj = problem.residual_jac(&params, &cams, o).unwrap();
                    assert_eq!(problem.residual(&params, &cams, o).unwrap(), rj.r);
                    let (cols, jac) = problem.block(o, &rj);
                    let mut analytic = DMatrix::zeros(2, np);
                    for (k, &c) in cols.iter().enumerate() {
                        analytic[(0, c)] = jac[k];
                        analytic[(1, c)] = jac[cols.len() + k];
                    }
                    let f = |v: &DVector<f64>| {
                        let cams = problem.cameras(v).unwrap();
                        let r = problem.residual(v, &cams, o).unwrap();
                        DVector::from_vec(vec![r[0], r[1]])
                    };
                    let c = check_jacobian(f, &params, &analytic, 1e-6);
                    assert!(c.passes(1e-5), "{kind:?} {fixed_aspect:?} {o:?} {c:?}");
                }
            }
        }
    }
}
