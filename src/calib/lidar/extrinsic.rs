//! The LiDAR–camera extrinsic `left_from_lidar` from board poses seen by both sensors: the
//! closed-form start ([`super::extrinsic_init`]), then the joint robust
//! Levenberg–Marquardt ([`super::extrinsic_problem`]); poses whose LiDAR board disagrees
//! with the camera's are dropped one at a time and reported; the noise levels are re-estimated
//! from the residuals and the problem solved again, so the covariance `(JᵀWJ)⁻¹` is in the
//! data's own units; then leave-poses-out cross-validation.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Point2, Point3, Vector3};
use serde::Serialize;

use super::board_plane::{Plane, fit_plane};
use super::error::LidarCalibError;
use super::extrinsic_init::closed_form_left_from_lidar;
use super::extrinsic_problem::{
    JointProblem, NoiseLevels, PoseFrame, PoseObservation, outline_distance, rotation_derivatives,
};
use super::report_codes::{DropReason, StdSource};
use super::view_pose::{BoardViewPose, params6, pose_from_params, pose_params};
use crate::calib::board::BoardSpec;
use crate::camera::CameraModel;
use crate::geom::{Left, Lidar, Transform};
use crate::solve::{LmConfig, covariance, levenberg_marquardt};
use crate::stats::{mad, mean, median, rms};

/// One board pose as the estimation takes it.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtrinsicPose {
    /// Name (the capture folder).
    pub name: String,
    /// The board pose from the image alone.
    pub view: BoardViewPose,
    /// Corners, LiDAR board points and edge points.
    pub observation: PoseObservation,
    /// The backing board's corners from the LiDAR rectangle fit, LiDAR frame, when fitted.
    pub lidar_corners_m: Option<[Point3<f64>; 4]>,
}

/// Options of the estimation.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtrinsicOptions {
    /// Cross-validation folds (5; at most one per pose; 0 or 1: none).
    pub folds: usize,
    /// Huber threshold of the LiDAR residuals, in noise units (2.5).
    pub huber: f64,
    /// At most this fraction of the poses is dropped for disagreeing (0.34).
    pub max_drop_fraction: f64,
    /// Leave-one-pose-out jackknife of the covariance (true).
    pub jackknife: bool,
}

impl Default for ExtrinsicOptions {
    fn default() -> Self {
        Self {
            folds: 5,
            huber: 2.5,
            max_drop_fraction: 0.34,
            jackknife: true,
        }
    }
}

/// Residuals of one pose at the solution.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PoseResidual {
    /// The pose's name.
    pub name: String,
    /// LiDAR board points used.
    pub plane_points: usize,
    /// LiDAR edge points used.
    pub edge_points: usize,
    /// RMS point-to-plane distance, mm.
    pub plane_rms_mm: f64,
    /// Mean signed point-to-plane distance (positive: LiDAR behind the camera's board), mm.
    pub plane_mean_mm: f64,
    /// RMS in-plane distance of the edge points from the board outline, mm.
    pub edge_rms_mm: f64,
    /// RMS reprojection error of the corners, px.
    pub reprojection_rms_px: f64,
    /// Livox-tool metric for this pose: mean `|Δu|` of the four board corners (LiDAR fit,
    /// projected) against the image's board corners, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corner_mean_abs_du_px: Option<f64>,
    /// Livox-tool metric: mean `|Δv|`, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corner_mean_abs_dv_px: Option<f64>,
}

/// A pose left out, and why.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct DroppedPose {
    /// The pose's name.
    pub name: String,
    /// Kebab-case code: `no-corners`, `board-not-found`, `disagrees`, `bad-input`.
    #[schemars(with = "String")]
    pub reason: DropReason,
    /// The reason in words, with its numbers.
    pub message: String,
}

/// One cross-validation fold.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FoldResult {
    /// Poses left out.
    pub left_out: Vec<String>,
    /// Rotation of the fold's extrinsic from the full solution's, degrees.
    pub rotation_diff_deg: f64,
    /// Translation difference, mm.
    pub translation_diff_mm: f64,
    /// RMS point-to-plane distance of the left-out poses' LiDAR points from their camera-only
    /// board planes under the fold's extrinsic, mm.
    pub held_out_plane_rms_mm: f64,
}

/// Leave-poses-out cross-validation.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct CrossValidation {
    /// The folds.
    pub folds: Vec<FoldResult>,
    /// RMS of the folds' rotation differences, degrees.
    pub rotation_rms_deg: f64,
    /// RMS of the folds' translation differences, mm.
    pub translation_rms_mm: f64,
}

/// Noise levels found in the residuals.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct NoiseReport {
    /// Corner noise per axis, px.
    pub corner_px: f64,
    /// LiDAR point-to-plane noise, mm.
    pub plane_mm: f64,
    /// LiDAR edge noise, mm.
    pub edge_mm: f64,
}

/// The quality block written into the rig (`quality.lidar_camera`).
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ExtrinsicQuality {
    /// Poses used in the solution.
    pub views_used: usize,
    /// RMS point-to-plane distance over all poses used, mm.
    pub point_to_plane_rms_mm: f64,
    /// RMS edge-to-outline distance, mm.
    pub edge_rms_mm: f64,
    /// RMS reprojection error of the corners (joint solution), px.
    pub board_reprojection_rms_px: f64,
    /// Standard deviation of the rotation about the left camera's x, y, z axes, degrees.
    pub rotation_std_deg: [f64; 3],
    /// Standard deviation of the translation along the left camera's x, y, z, mm.
    pub translation_std_mm: [f64; 3],
    /// The standard deviations come from: `jackknife` (leave-one-pose-out, when it exceeds the
    /// formal covariance, as per-pose systematic errors make it do) or `formal` (`(JᵀWJ)⁻¹`).
    #[schemars(with = "String")]
    pub std_source: StdSource,
    /// The formal covariance's rotation standard deviations, degrees.
    pub formal_rotation_std_deg: [f64; 3],
    /// The formal covariance's translation standard deviations, mm.
    pub formal_translation_std_mm: [f64; 3],
    /// `√(Σ rotation variances)`: the expected rotation error, degrees.
    pub rotation_std_total_deg: f64,
    /// `√(Σ translation variances)`: the expected translation error, mm.
    pub translation_std_total_mm: f64,
    /// Livox-tool metric over all poses: mean `|Δu|` of the board corners, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub livox_mean_abs_du_px: Option<f64>,
    /// Livox-tool metric: mean `|Δv|`, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub livox_mean_abs_dv_px: Option<f64>,
    /// Noise levels re-estimated from the residuals.
    pub noise: NoiseReport,
    /// Rotation of the closed-form start from the solution, degrees.
    pub closed_form_rotation_diff_deg: f64,
    /// Translation of the closed-form start from the solution, mm.
    pub closed_form_translation_diff_mm: f64,
    /// Per-pose residuals (poses used).
    pub per_pose: Vec<PoseResidual>,
    /// Poses not used, and why.
    pub dropped: Vec<DroppedPose>,
    /// Notes on the inputs (a cloud recognised as millimetres, …).
    pub notes: Vec<String>,
    /// Leave-poses-out cross-validation (absent below 4 poses).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cross_validation: Option<CrossValidation>,
}

/// The estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtrinsicSolution {
    /// The LiDAR's pose in the left camera frame.
    pub left_from_lidar: Transform<Left, Lidar>,
    /// Covariance of (rotation about the left frame's axes in radians, translation in metres).
    pub covariance: Matrix6<f64>,
    /// The board poses of the joint solution, in the order of `quality.per_pose`.
    pub left_from_board: Vec<Transform<Left, crate::geom::Board>>,
    /// Quality figures.
    pub quality: ExtrinsicQuality,
}

struct Setup<'a> {
    camera: &'a CameraModel,
    corners_board_m: Vec<Point3<f64>>,
    outline_m: [f64; 4],
    outline_corners_m: [Point3<f64>; 4],
    huber: f64,
}

fn camera_plane(view: &BoardViewPose) -> Option<Plane> {
    let t = view.left_from_board;
    Plane::through(&t.translation_m(), &t.transform_vector(&Vector3::z()))
}

/// The joint solve over `poses` from `ext`; returns the parameters and `JᵀWJ`.
fn solve(
    s: &Setup,
    poses: &[&ExtrinsicPose],
    start: &[f64; 6],
    starts: &[[f64; 6]],
    noise: NoiseLevels,
) -> Result<(DVector<f64>, DMatrix<f64>), LidarCalibError> {
    let obs: Vec<&PoseObservation> = poses.iter().map(|p| &p.observation).collect();
    let problem = JointProblem {
        camera: s.camera,
        corners_board_m: &s.corners_board_m,
        outline_m: s.outline_m,
        poses: &obs,
        noise,
        huber: s.huber,
    };
    let mut x0 = Vec::with_capacity(6 + 6 * poses.len());
    x0.extend_from_slice(start);
    for st in starts {
        x0.extend_from_slice(st);
    }
    let sol = levenberg_marquardt(&problem, DVector::from_vec(x0), &LmConfig::default())?;
    Ok((sol.params, sol.jtj))
}

struct Residuals {
    plane_m: Vec<Vec<f64>>,
    edge_m: Vec<Vec<f64>>,
    corner_px: Vec<Vec<f64>>,
}

fn residuals(s: &Setup, poses: &[&ExtrinsicPose], params: &DVector<f64>) -> Residuals {
    let mut out = Residuals {
        plane_m: Vec::new(),
        edge_m: Vec::new(),
        corner_px: Vec::new(),
    };
    for (i, p) in poses.iter().enumerate() {
        let frame = PoseFrame::new(params, i);
        let o = &p.observation;
        out.plane_m.push(
            o.plane_points_m
                .iter()
                .map(|q| frame.board_point(q).p_board.z)
                .collect(),
        );
        out.edge_m.push(
            o.edge_points_m
                .iter()
                .map(|q| outline_distance(&s.outline_m, &frame.board_point(q).p_board).0)
                .collect(),
        );
        let pose: Transform<Left, crate::geom::Board> = pose_from_params(params, 6 + 6 * i);
        let mut c = Vec::new();
        for (x, uv) in s.corners_board_m.iter().zip(&o.corners_px) {
            let r = s
                .camera
                .project(&pose.transform_point(x))
                .map_or([1e3, 1e3], |q| [q.x - uv.x, q.y - uv.y]);
            c.extend_from_slice(&r);
        }
        out.corner_px.push(c);
    }
    out
}

fn robust_sigma(values: &[f64]) -> Option<f64> {
    mad(values).map(|m| 1.4826 * m)
}

fn flat(v: &[Vec<f64>]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

/// The pose that disagrees most, if any does: its plane offset or spread stands out from the
/// other poses'.
fn worst_disagreeing(res: &Residuals) -> Option<(usize, String)> {
    let means: Vec<f64> = res.plane_m.iter().map(|v| mean(v).unwrap_or(0.0)).collect();
    let rmss: Vec<f64> = res.plane_m.iter().map(|v| rms(v).unwrap_or(0.0)).collect();
    let (mm, ms) = (median(&means)?, robust_sigma(&means)?.max(0.003));
    let mr = median(&rmss)?;
    let mut worst: Option<(f64, usize, String)> = None;
    for (i, (m, r)) in means.iter().zip(&rmss).enumerate() {
        let z_offset = (m - mm).abs() / ms;
        let offset_bad = z_offset > 5.0 && (m - mm).abs() > 0.010;
        let spread_bad = *r > 2.0 * mr && r - mr > 0.010;
        if offset_bad || spread_bad {
            let score = z_offset.max(r / mr.max(1e-9));
            if worst.as_ref().is_none_or(|(w, _, _)| score > *w) {
                let msg = format!(
                    "LiDAR board {:.1} mm from the camera's board plane (others: median {:.1} mm), point RMS {:.1} mm (others: median {:.1} mm)",
                    m * 1e3,
                    mm * 1e3,
                    r * 1e3,
                    mr * 1e3
                );
                worst = Some((score, i, msg));
            }
        }
    }
    worst.map(|(_, i, m)| (i, m))
}

fn noise_from(res: &Residuals, prev: NoiseLevels, pose_count: usize) -> NoiseLevels {
    let c = flat(&res.corner_px);
    #[allow(clippy::cast_precision_loss)]
    let dof = (c.len() as f64 - 6.0 * pose_count as f64).max(1.0);
    #[allow(clippy::cast_precision_loss)]
    let corner_px = rms(&c).map_or(prev.corner_px, |r| r * (c.len() as f64 / dof).sqrt());
    let plane_m = robust_sigma(&flat(&res.plane_m)).unwrap_or(prev.plane_m);
    let edge_m = robust_sigma(&flat(&res.edge_m)).unwrap_or(prev.edge_m);
    NoiseLevels {
        corner_px: corner_px.max(1e-3),
        plane_m: plane_m.max(1e-4),
        edge_m: edge_m.max(1e-4),
    }
}

/// `ω = G δr`: the left-frame rotation perturbation of a Rodrigues step `δr` at `r`.
fn left_frame_rotation_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    let rot = crate::geom::rotation::rotation_from_rodrigues(r);
    let a = rotation_derivatives(r);
    let mut g = Matrix3::zeros();
    for (k, ak) in a.iter().enumerate() {
        let u = rot * Vector3::ith(k, 1.0);
        let skew = Matrix3::new(0.0, -u.z, u.y, u.z, 0.0, -u.x, -u.y, u.x, 0.0);
        g += skew * ak;
    }
    g * 0.5
}

fn ext_of(params: &DVector<f64>) -> [f64; 6] {
    params6(params, 0)
}

fn diff(a: &[f64; 6], b: &[f64; 6]) -> (f64, f64) {
    let ta: Transform<Left, Lidar> = pose_from_params(&DVector::from_row_slice(a), 0);
    let tb: Transform<Left, Lidar> = pose_from_params(&DVector::from_row_slice(b), 0);
    let d = ta.inverse() * tb;
    (
        d.rotation().angle().to_degrees(),
        (ta.translation_m() - tb.translation_m()).norm() * 1e3,
    )
}

/// Livox-tool metric of a pose: the LiDAR-fitted board corners mapped by `ext` and projected,
/// against the board corners projected from the camera-only pose; each LiDAR corner is paired
/// with the nearest image corner. Mean `|Δu|`, mean `|Δv|`.
fn livox_metric(s: &Setup, p: &ExtrinsicPose, ext: &Transform<Left, Lidar>) -> Option<(f64, f64)> {
    let lidar = p.lidar_corners_m?;
    let image: Vec<Point2<f64>> = s
        .outline_corners_m
        .iter()
        .filter_map(|c| s.camera.project(&p.view.left_from_board.transform_point(c)))
        .collect();
    if image.len() != 4 {
        return None;
    }
    let (mut du, mut dv) = (0.0, 0.0);
    for c in &lidar {
        let q = s.camera.project(&ext.transform_point(c))?;
        let nearest = image
            .iter()
            .min_by(|a, b| (*a - q).norm().total_cmp(&(*b - q).norm()))?;
        du += (q.x - nearest.x).abs() / 4.0;
        dv += (q.y - nearest.y).abs() / 4.0;
    }
    Some((du, dv))
}

/// Estimates `left_from_lidar` from the poses.
///
/// # Errors
/// [`LidarCalibError::TooFewPoses`] below 3 poses; [`LidarCalibError::Degenerate`] when the
/// board normals are near-parallel; solver failures.
pub fn estimate_left_from_lidar(
    camera: &CameraModel,
    board: &BoardSpec,
    poses: &[ExtrinsicPose],
    opts: &ExtrinsicOptions,
) -> Result<ExtrinsicSolution, LidarCalibError> {
    let outline = board.outline_board_m();
    let s = Setup {
        camera,
        corners_board_m: board.corners_board_m(),
        outline_m: [outline[0].x, outline[2].x, outline[0].y, outline[2].y],
        outline_corners_m: outline,
        huber: opts.huber,
    };
    let mut planes = Vec::new();
    for p in poses {
        let pts: Vec<Vector3<f64>> = p
            .observation
            .plane_points_m
            .iter()
            .map(|q| q.coords)
            .collect();
        if let (Some(c), Some((l, _))) = (camera_plane(&p.view), fit_plane(&pts)) {
            planes.push((c, l));
        }
    }
    if planes.len() != poses.len() {
        return Err(LidarCalibError::TooFewPoses {
            found: planes.len(),
            needed: poses.len(),
        });
    }
    let start = closed_form_left_from_lidar(&planes)?;
    let start_params = pose_params(&start);
    let plane_m0 = median(
        &planes
            .iter()
            .zip(poses)
            .filter_map(|((_, l), p)| {
                let d: Vec<f64> = p
                    .observation
                    .plane_points_m
                    .iter()
                    .map(|q| l.distance_m(&q.coords))
                    .collect();
                rms(&d)
            })
            .collect::<Vec<_>>(),
    )
    .unwrap_or(0.02);
    let mut noise = NoiseLevels {
        corner_px: median(&poses.iter().map(|p| p.view.rms_px).collect::<Vec<_>>())
            .unwrap_or(0.3)
            .max(0.02),
        plane_m: plane_m0.max(1e-3),
        edge_m: 0.005,
    };
    let mut active: Vec<usize> = (0..poses.len()).collect();
    let mut dropped = Vec::new();
    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    let max_drops = ((poses.len() as f64 * opts.max_drop_fraction).floor() as usize)
        .min(poses.len().saturating_sub(3));
    let view_starts = |act: &[usize]| -> Vec<[f64; 6]> {
        act.iter()
            .filter_map(|&i| poses.get(i))
            .map(|p| pose_params(&p.view.left_from_board))
            .collect()
    };
    let sel = |act: &[usize]| -> Vec<&ExtrinsicPose> {
        act.iter().filter_map(|&i| poses.get(i)).collect()
    };
    let (mut params, _) = solve(
        &s,
        &sel(&active),
        &start_params,
        &view_starts(&active),
        noise,
    )?;
    loop {
        let res = residuals(&s, &sel(&active), &params);
        let Some((worst, msg)) = worst_disagreeing(&res) else {
            break;
        };
        if dropped.len() >= max_drops {
            break;
        }
        // `worst` indexes the residuals of the active poses, and `active` the poses.
        let idx = active.remove(worst);
        dropped.push(DroppedPose {
            name: poses[idx].name.clone(),
            reason: DropReason::Disagrees,
            message: msg,
        });
        params = solve(
            &s,
            &sel(&active),
            &ext_of(&params),
            &view_starts(&active),
            noise,
        )?
        .0;
    }
    let act = sel(&active);
    // Noise from the residuals, twice, so that the weights and the covariance are the data's.
    let mut jtj = DMatrix::zeros(0, 0);
    for _ in 0..2 {
        noise = noise_from(&residuals(&s, &act, &params), noise, act.len());
        let starts: Vec<[f64; 6]> = (0..act.len())
            .map(|i| params6(&params, 6 + 6 * i))
            .collect();
        let (p, j) = solve(&s, &act, &ext_of(&params), &starts, noise)?;
        params = p;
        jtj = j;
    }
    let ext = ext_of(&params);
    let left_from_lidar: Transform<Left, Lidar> = pose_from_params(&params, 0);
    let cov = covariance(&jtj, 1.0, &[])?;
    let g = left_frame_rotation_jacobian(&Vector3::new(ext[0], ext[1], ext[2]));
    let mut j6 = Matrix6::zeros();
    j6.fixed_view_mut::<3, 3>(0, 0).copy_from(&g);
    j6.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&Matrix3::identity());
    // The covariance is of all parameters, the extrinsic's six first.
    let c6: Matrix6<f64> = cov.fixed_view::<6, 6>(0, 0).into_owned();
    let formal = j6 * c6 * j6.transpose();
    let jack = if opts.jackknife {
        jackknife(&s, &act, &params, noise)?
    } else {
        None
    };
    // Per-pose errors that do not average over a pose's points (mixed returns, edge effects)
    // make the formal covariance optimistic; the jackknife over poses sees them.
    let covariance6 = match jack {
        Some(j) if j.trace() > formal.trace() => j,
        _ => formal,
    };
    let formal_std = |i: usize| formal[(i, i)].max(0.0).sqrt();
    let formal_rotation_std_deg = [0, 1, 2].map(|i| formal_std(i).to_degrees());
    let formal_translation_std_mm = [3, 4, 5].map(|i| formal_std(i) * 1e3);
    let std_of = |i: usize| covariance6[(i, i)].max(0.0).sqrt();
    let rotation_std_deg = [0, 1, 2].map(|i| std_of(i).to_degrees());
    let translation_std_mm = [3, 4, 5].map(|i| std_of(i) * 1e3);

    let res = residuals(&s, &act, &params);
    let mut per_pose = Vec::new();
    let mut left_from_board = Vec::new();
    let (mut du_all, mut dv_all) = (Vec::new(), Vec::new());
    for (i, p) in act.iter().enumerate() {
        let livox = livox_metric(&s, p, &left_from_lidar);
        if let Some((du, dv)) = livox {
            du_all.push(du);
            dv_all.push(dv);
        }
        // `residuals` gives one entry per pose of `act`.
        let (pl, ed, co) = (&res.plane_m[i], &res.edge_m[i], &res.corner_px[i]);
        per_pose.push(PoseResidual {
            name: p.name.clone(),
            plane_points: pl.len(),
            edge_points: ed.len(),
            plane_rms_mm: rms(pl).unwrap_or(0.0) * 1e3,
            plane_mean_mm: mean(pl).unwrap_or(0.0) * 1e3,
            edge_rms_mm: rms(ed).unwrap_or(0.0) * 1e3,
            reprojection_rms_px: rms(co).unwrap_or(0.0) * std::f64::consts::SQRT_2,
            corner_mean_abs_du_px: livox.map(|l| l.0),
            corner_mean_abs_dv_px: livox.map(|l| l.1),
        });
        left_from_board.push(pose_from_params(&params, 6 + 6 * i));
    }
    let (cf_rot, cf_tr) = diff(&start_params, &ext);
    let cross_validation = cross_validate(&s, &act, &params, noise, opts.folds)?;
    let quality = ExtrinsicQuality {
        views_used: act.len(),
        point_to_plane_rms_mm: rms(&flat(&res.plane_m)).unwrap_or(0.0) * 1e3,
        edge_rms_mm: rms(&flat(&res.edge_m)).unwrap_or(0.0) * 1e3,
        board_reprojection_rms_px: rms(&flat(&res.corner_px)).unwrap_or(0.0)
            * std::f64::consts::SQRT_2,
        rotation_std_deg,
        translation_std_mm,
        std_source: if jack.is_some_and(|j| j.trace() > formal.trace()) {
            StdSource::Jackknife
        } else {
            StdSource::Formal
        },
        formal_rotation_std_deg,
        formal_translation_std_mm,
        rotation_std_total_deg: rotation_std_deg.iter().map(|v| v * v).sum::<f64>().sqrt(),
        translation_std_total_mm: translation_std_mm.iter().map(|v| v * v).sum::<f64>().sqrt(),
        livox_mean_abs_du_px: mean(&du_all),
        livox_mean_abs_dv_px: mean(&dv_all),
        noise: NoiseReport {
            corner_px: noise.corner_px,
            plane_mm: noise.plane_m * 1e3,
            edge_mm: noise.edge_m * 1e3,
        },
        closed_form_rotation_diff_deg: cf_rot,
        closed_form_translation_diff_mm: cf_tr,
        per_pose,
        dropped,
        notes: Vec::new(),
        cross_validation,
    };
    Ok(ExtrinsicSolution {
        left_from_lidar,
        covariance: covariance6,
        left_from_board,
        quality,
    })
}

/// Jackknife covariance over poses (leave one out; left-frame rotation vector and translation);
/// `None` below 6 poses.
fn jackknife(
    s: &Setup,
    act: &[&ExtrinsicPose],
    params: &DVector<f64>,
    noise: NoiseLevels,
) -> Result<Option<Matrix6<f64>>, LidarCalibError> {
    let n = act.len();
    if n < 6 {
        return Ok(None);
    }
    let full = ext_of(params);
    let full_t: Transform<Left, Lidar> = pose_from_params(params, 0);
    let mut xs = Vec::new();
    for leave in 0..n {
        let kept: Vec<usize> = (0..n).filter(|&i| i != leave).collect();
        let sub: Vec<&ExtrinsicPose> = kept.iter().filter_map(|&i| act.get(i).copied()).collect();
        let starts: Vec<[f64; 6]> = kept.iter().map(|&i| params6(params, 6 + 6 * i)).collect();
        let (p, _) = solve(s, &sub, &full, &starts, noise)?;
        let t: Transform<Left, Lidar> = pose_from_params(&p, 0);
        let w = crate::geom::rotation::rodrigues_from_rotation(
            &(t.rotation() * full_t.rotation().inverse()),
        );
        let dt = t.translation_m() - full_t.translation_m();
        xs.push(nalgebra::Vector6::new(w.x, w.y, w.z, dt.x, dt.y, dt.z));
    }
    #[allow(clippy::cast_precision_loss)]
    let nf = n as f64;
    let m = xs.iter().sum::<nalgebra::Vector6<f64>>() / nf;
    let c = xs
        .iter()
        .map(|x| (x - m) * (x - m).transpose())
        .sum::<Matrix6<f64>>()
        * ((nf - 1.0) / nf);
    Ok(Some(c))
}

/// Leave-poses-out: fold `f` leaves out the poses `i ≡ f (mod folds)`.
fn cross_validate(
    s: &Setup,
    act: &[&ExtrinsicPose],
    params: &DVector<f64>,
    noise: NoiseLevels,
    folds: usize,
) -> Result<Option<CrossValidation>, LidarCalibError> {
    let k = folds.min(act.len());
    if k < 2 || act.len() < 4 {
        return Ok(None);
    }
    let full = ext_of(params);
    let mut out = Vec::new();
    for f in 0..k {
        let (kept, out_idx): (Vec<usize>, Vec<usize>) = (0..act.len()).partition(|i| i % k != f);
        if kept.len() < 3 {
            continue;
        }
        let sub: Vec<&ExtrinsicPose> = kept.iter().filter_map(|&i| act.get(i).copied()).collect();
        let starts: Vec<[f64; 6]> = kept.iter().map(|&i| params6(params, 6 + 6 * i)).collect();
        let Ok((p, _)) = solve(s, &sub, &full, &starts, noise) else {
            continue;
        };
        let ext = ext_of(&p);
        let t: Transform<Left, Lidar> = pose_from_params(&p, 0);
        let mut held = Vec::new();
        for &i in &out_idx {
            let Some(pose) = act.get(i) else { continue };
            let Some(plane) = camera_plane(&pose.view) else {
                continue;
            };
            held.extend(
                pose.observation
                    .plane_points_m
                    .iter()
                    .map(|q| plane.distance_m(&t.transform_point(q).coords)),
            );
        }
        let (dr, dt) = diff(&ext, &full);
        out.push(FoldResult {
            left_out: out_idx
                .iter()
                .filter_map(|&i| act.get(i).map(|p| p.name.clone()))
                .collect(),
            rotation_diff_deg: dr,
            translation_diff_mm: dt,
            held_out_plane_rms_mm: rms(&held).unwrap_or(0.0) * 1e3,
        });
    }
    let rr: Vec<f64> = out.iter().map(|f| f.rotation_diff_deg).collect();
    let tt: Vec<f64> = out.iter().map(|f| f.translation_diff_mm).collect();
    Ok(Some(CrossValidation {
        rotation_rms_deg: rms(&rr).unwrap_or(0.0),
        translation_rms_mm: rms(&tt).unwrap_or(0.0),
        folds: out,
    }))
}
