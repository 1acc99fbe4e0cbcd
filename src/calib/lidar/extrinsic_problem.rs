//! The joint least-squares problem of the LiDAR–camera extrinsic: parameters are
//! `left_from_lidar` (Rodrigues vector, translation) and every pose's `left_from_board`;
//! residuals are the corners' reprojection errors through the full camera model (px), the
//! LiDAR board points' distances from the board plane, and the LiDAR edge points' in-plane
//! distances from the nearest side of the backing board's outline — each divided by its noise
//! level, so the sum is a chi-square and the covariance needs no further scaling. Solving the
//! board poses jointly lets the camera's uncertainty enter the extrinsic's covariance.

use nalgebra::{DVector, Matrix3, Point2, Point3, Vector3};

use super::view_pose::{corner_residual, params6};
use crate::camera::{CameraModel, d_point_d_pose};
use crate::geom::rotation::rotation_from_rodrigues;
use crate::solve::{LeastSquares, NormalEquations, RobustLoss, SolveError};

/// What one board pose contributes.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseObservation {
    /// Detected image corners, px (index `r * cols + c`).
    pub corners_px: Vec<Point2<f64>>,
    /// LiDAR points on the board, LiDAR frame, metres.
    pub plane_points_m: Vec<Point3<f64>>,
    /// LiDAR edge points of the board, LiDAR frame, metres.
    pub edge_points_m: Vec<Point3<f64>>,
}

/// Noise levels that scale the residuals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseLevels {
    /// Corner detection noise per axis, px.
    pub corner_px: f64,
    /// LiDAR point-to-plane noise, metres.
    pub plane_m: f64,
    /// LiDAR edge point in-plane noise, metres.
    pub edge_m: f64,
}

/// The joint problem.
pub(crate) struct JointProblem<'a> {
    pub camera: &'a CameraModel,
    /// Inner corners in the board frame.
    pub corners_board_m: &'a [Point3<f64>],
    /// Backing board outline in the board frame: `[x_min, x_max, y_min, y_max]`.
    pub outline_m: [f64; 4],
    pub poses: &'a [&'a PoseObservation],
    pub noise: NoiseLevels,
    /// Huber threshold of the LiDAR residuals, in noise units.
    pub huber: f64,
}

/// `∂(R(r) p)/∂r = Σ_k p_k A_k`: the three matrices `A_k` at `r`.
pub(crate) fn rotation_derivatives(r: &Vector3<f64>) -> [Matrix3<f64>; 3] {
    let z = Vector3::zeros();
    [Vector3::x(), Vector3::y(), Vector3::z()].map(|e| {
        let (_, j) = d_point_d_pose(r, &z, &Point3::from(e));
        j.fixed_view::<3, 3>(0, 0).into_owned()
    })
}

fn combine(a: &[Matrix3<f64>; 3], p: &Vector3<f64>) -> Matrix3<f64> {
    a[0] * p.x + a[1] * p.y + a[2] * p.z
}

/// A LiDAR point in the board frame with its Jacobians with respect to the extrinsic (3×6) and
/// the board pose (3×6).
pub(crate) struct BoardPoint {
    pub p_board: Vector3<f64>,
    pub d_ext: [[f64; 6]; 3],
    pub d_pose: [[f64; 6]; 3],
}

/// Evaluation context of one pose.
pub(crate) struct PoseFrame {
    r_ext: Matrix3<f64>,
    t_ext: Vector3<f64>,
    a_ext: [Matrix3<f64>; 3],
    r_pose_t: Matrix3<f64>,
    t_pose: Vector3<f64>,
    b_pose: [Matrix3<f64>; 3],
}

impl PoseFrame {
    pub(crate) fn new(params: &DVector<f64>, pose: usize) -> Self {
        let (e, p) = (params6(params, 0), params6(params, 6 + 6 * pose));
        let re = Vector3::new(e[0], e[1], e[2]);
        let rp = Vector3::new(p[0], p[1], p[2]);
        Self {
            r_ext: *rotation_from_rodrigues(&re).matrix(),
            t_ext: Vector3::new(e[3], e[4], e[5]),
            a_ext: rotation_derivatives(&re),
            r_pose_t: rotation_from_rodrigues(&rp).matrix().transpose(),
            t_pose: Vector3::new(p[3], p[4], p[5]),
            b_pose: rotation_derivatives(&-rp),
        }
    }

    /// `p_board = R_poseᵀ (R_ext p + t_ext − t_pose)` and its Jacobians.
    pub(crate) fn board_point(&self, p: &Point3<f64>) -> BoardPoint {
        let y = self.r_ext * p.coords + self.t_ext - self.t_pose;
        let p_board = self.r_pose_t * y;
        let d_er = self.r_pose_t * combine(&self.a_ext, &p.coords);
        let d_pr = -combine(&self.b_pose, &y);
        let mut d_ext = [[0.0; 6]; 3];
        let mut d_pose = [[0.0; 6]; 3];
        for r in 0..3 {
            for c in 0..3 {
                d_ext[r][c] = d_er[(r, c)];
                d_ext[r][c + 3] = self.r_pose_t[(r, c)];
                d_pose[r][c] = d_pr[(r, c)];
                d_pose[r][c + 3] = -self.r_pose_t[(r, c)];
            }
        }
        BoardPoint {
            p_board,
            d_ext,
            d_pose,
        }
    }
}

/// Signed in-plane distance of a board-frame point from the nearest outline side (positive
/// outside) and which coordinate (0: x, 1: y) that side constrains, with the sign of
/// `∂distance/∂coordinate`.
pub(crate) fn outline_distance(outline: &[f64; 4], p: &Vector3<f64>) -> (f64, usize, f64) {
    let [x0, x1, y0, y1] = *outline;
    let sides = [
        (x0 - p.x, 0, -1.0),
        (p.x - x1, 0, 1.0),
        (y0 - p.y, 1, -1.0),
        (p.y - y1, 1, 1.0),
    ];
    // The nearest side is the one with the largest signed distance (least inside / most
    // outside) among the two of each axis; then the smaller magnitude of the two axes.
    let bx = if sides[0].0 > sides[1].0 {
        sides[0]
    } else {
        sides[1]
    };
    let by = if sides[2].0 > sides[3].0 {
        sides[2]
    } else {
        sides[3]
    };
    if bx.0.abs() < by.0.abs() { bx } else { by }
}

impl JointProblem<'_> {
    fn cols(pose: usize) -> [usize; 12] {
        let b = 6 + 6 * pose;
        [0, 1, 2, 3, 4, 5, b, b + 1, b + 2, b + 3, b + 4, b + 5]
    }

    fn row(bp: &BoardPoint, axis: usize, sign: f64, scale: f64) -> [f64; 12] {
        let mut j = [0.0; 12];
        for c in 0..6 {
            j[c] = sign * bp.d_ext[axis][c] * scale;
            j[c + 6] = sign * bp.d_pose[axis][c] * scale;
        }
        j
    }
}

impl LeastSquares for JointProblem<'_> {
    fn param_count(&self) -> usize {
        6 + 6 * self.poses.len()
    }

    fn normal_equations(&self, params: &DVector<f64>) -> Result<NormalEquations, SolveError> {
        let mut ne = NormalEquations::new(self.param_count());
        let huber = RobustLoss::Huber { delta: self.huber };
        for (i, obs) in self.poses.iter().enumerate() {
            let base = 6 + 6 * i;
            let v = params6(params, base);
            let (rv, tv) = (
                Vector3::new(v[0], v[1], v[2]),
                Vector3::new(v[3], v[4], v[5]),
            );
            let pose_cols: [usize; 6] = std::array::from_fn(|k| base + k);
            let s_px = 1.0 / self.noise.corner_px;
            for (x, uv) in self.corners_board_m.iter().zip(&obs.corners_px) {
                match corner_residual(self.camera, &rv, &tv, x, uv) {
                    Some((r, j)) => {
                        let j = j.map(|e| e * s_px);
                        ne.add_block(
                            &[r[0] * s_px, r[1] * s_px],
                            &pose_cols,
                            &j,
                            RobustLoss::None,
                        )?;
                    }
                    None => ne.add_block(&[1e6], &[], &[], RobustLoss::None)?,
                }
            }
            let frame = PoseFrame::new(params, i);
            let cols = Self::cols(i);
            let s_plane = 1.0 / self.noise.plane_m;
            for p in &obs.plane_points_m {
                let bp = frame.board_point(p);
                let j = Self::row(&bp, 2, 1.0, s_plane);
                ne.add_block(&[bp.p_board.z * s_plane], &cols, &j, huber)?;
            }
            let s_edge = 1.0 / self.noise.edge_m;
            for p in &obs.edge_points_m {
                let bp = frame.board_point(p);
                let (d, axis, sign) = outline_distance(&self.outline_m, &bp.p_board);
                let j = Self::row(&bp, axis, sign, s_edge);
                ne.add_block(&[d * s_edge], &cols, &j, huber)?;
            }
        }
        Ok(ne)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::check_jacobian;
    use nalgebra::DMatrix;

    #[test]
    fn board_point_jacobians_match_central_differences() {
        let params = DVector::from_vec(vec![
            1.2, -1.1, 1.3, 0.05, -0.04, 0.1, 0.3, -0.4, 0.2, -0.3, 0.1, 2.2,
        ]);
        let p = Point3::new(2.1, 0.3, -0.2);
        let f = |x: &DVector<f64>| {
            let bp = PoseFrame::new(x, 0).board_point(&p);
            DVector::from_column_slice(bp.p_board.as_slice())
        };
        let bp = PoseFrame::new(&params, 0).board_point(&p);
        let analytic = DMatrix::from_fn(3, 12, |r, c| {
            if c < 6 {
                bp.d_ext[r][c]
            } else {
                bp.d_pose[r][c - 6]
            }
        });
        let check = check_jacobian(f, &params, &analytic, 1e-6);
        assert!(check.passes(1e-6), "{check:?}");
        // The edge distance's derivative sign: moving the point outwards grows the distance.
        let outline = [-0.1, 0.8, -0.1, 0.6];
        for q in [
            Vector3::new(0.81, 0.3, 0.0),
            Vector3::new(-0.12, 0.3, 0.0),
            Vector3::new(0.4, 0.58, 0.0),
            Vector3::new(0.4, -0.09, 0.0),
        ] {
            let (d, axis, sign) = outline_distance(&outline, &q);
            let mut q2 = q;
            q2[axis] += 1e-4 * sign;
            assert!((outline_distance(&outline, &q2).0 - d - 1e-4).abs() < 1e-9);
        }
    }
}
