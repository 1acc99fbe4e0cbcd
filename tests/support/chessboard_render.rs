//! Checkerboards rendered with exact truth by an area-sampled renderer (8×8 samples per
//! pixel): a pose, a pinhole or distorted camera, blur, noise and a light gradient. Shared by
//! the chessboard_detect tests and examples/chessboard_renders.rs (which reaches it by
//! `#[path]`, with support/rng.rs beside it).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use lidarstereo::calib::{
    BOARD_SCHEMA, BoardDetection, BoardKind, BoardSpec, DetectConfig, DetectError,
    detect_checkerboard,
};
use lidarstereo::camera::{CameraModel, Distortion};
use lidarstereo::image::ImageBuf;
use nalgebra::{Point2, Point3, Rotation3, Vector3};

use super::rng::{normal, seeded};

pub fn board(cols: u32, rows: u32) -> BoardSpec {
    let square_m = 0.03;
    BoardSpec {
        schema: BOARD_SCHEMA.into(),
        kind: BoardKind::Checkerboard,
        cols,
        rows,
        square_m,
        board_width_m: Some(f64::from(cols + 3) * square_m),
        board_height_m: Some(f64::from(rows + 3) * square_m),
        pattern_offset_m: None,
    }
}

/// A view: camera, board and the board's pose in the camera frame.
#[derive(Clone)]
pub struct View {
    pub camera: CameraModel,
    pub board: BoardSpec,
    pub cam_from_board: (Rotation3<f64>, Vector3<f64>),
    pub blur_px: f64,
    pub noise: f64,
    pub light_gradient: bool,
    pub seed: u64,
}

pub fn camera(distortion: Distortion) -> CameraModel {
    CameraModel {
        distortion,
        ..CameraModel::pinhole(640, 480, 600.0, 600.0, 319.5, 239.5)
    }
}

/// A view of the board's centre at `(dx, dy, z)` m, turned by `roll_deg` in the image plane and
/// tilted by `tilt_x_deg`, `tilt_y_deg`.
pub fn view(b: BoardSpec, roll_deg: f64, tilt_x_deg: f64, tilt_y_deg: f64, at: [f64; 3]) -> View {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::y_axis(), tilt_y_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), tilt_x_deg.to_radians());
    let centre = Vector3::new(
        f64::from(b.cols - 1) * b.square_m / 2.0,
        f64::from(b.rows - 1) * b.square_m / 2.0,
        0.0,
    );
    let t = Vector3::new(at[0], at[1], at[2]) - r * centre;
    View {
        camera: camera(Distortion::NONE),
        board: b,
        cam_from_board: (r, t),
        blur_px: 0.0,
        noise: 0.0,
        light_gradient: false,
        seed: 1,
    }
}

/// The board's gray level at a board-frame point (metres): black 40, white 210, background 110.
pub fn board_value(b: &BoardSpec, x: f64, y: f64) -> f64 {
    let s = b.square_m;
    let [ox, oy] = b.pattern_offset_m();
    let (bx0, by0) = (-(ox + s), -(oy + s));
    let [bw, bh] = b.backing_or_pattern_m();
    if x < bx0 || y < by0 || x > bx0 + bw || y > by0 + bh {
        return 110.0;
    }
    let (ix, iy) = ((x / s).floor() as i64 + 1, (y / s).floor() as i64 + 1);
    if ix < 0 || iy < 0 || ix > i64::from(b.cols) || iy > i64::from(b.rows) {
        return 210.0;
    }
    if (ix + iy) % 2 == 0 { 40.0 } else { 210.0 }
}

pub fn blur(img: &mut [f64], w: usize, h: usize, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|d| (-0.5 * (d * d) as f64 / (sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let xx = (x as i64 + i as i64 - r).clamp(0, w as i64 - 1) as usize;
                a += kv * img[y * w + xx];
            }
            tmp[y * w + x] = a / ks;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let yy = (y as i64 + i as i64 - r).clamp(0, h as i64 - 1) as usize;
                a += kv * tmp[yy * w + x];
            }
            img[y * w + x] = a / ks;
        }
    }
}

/// Renders the view (8×8 samples per pixel, each traced to the board plane) and returns the
/// image with the true inner corners, index `r * cols + c`.
pub fn render(v: &View) -> (ImageBuf<u8>, Vec<Point2<f64>>) {
    let (w, h) = (v.camera.width as usize, v.camera.height as usize);
    let (r, t) = &v.cam_from_board;
    let n = r.matrix().column(2).into_owned();
    let nt = n.dot(t);
    // Normalised rays at the pixel-corner lattice (x − ½, y − ½), interpolated inside pixels
    // (distortion is smooth: the error is far below 1e-4 px).
    let distorted = !v.camera.distortion.is_zero();
    let lattice: Vec<Point2<f64>> = (0..=h)
        .flat_map(|y| (0..=w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let uv = Point2::new(x as f64 - 0.5, y as f64 - 0.5);
            if distorted {
                v.camera.undistort_normalized(&uv).unwrap()
            } else {
                Point2::new(
                    (uv.x - v.camera.cx_px) / v.camera.fx_px,
                    (uv.y - v.camera.cy_px) / v.camera.fy_px,
                )
            }
        })
        .collect();
    let ss = 8;
    let mut img = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            let l = |dx: usize, dy: usize| lattice[(y + dy) * (w + 1) + x + dx];
            let (p00, p10, p01, p11) = (l(0, 0), l(1, 0), l(0, 1), l(1, 1));
            let mut acc = 0.0;
            for sy in 0..ss {
                let fy = (sy as f64 + 0.5) / ss as f64;
                for sx in 0..ss {
                    let fx = (sx as f64 + 0.5) / ss as f64;
                    let q = p00.coords * (1.0 - fx) * (1.0 - fy)
                        + p10.coords * fx * (1.0 - fy)
                        + p01.coords * (1.0 - fx) * fy
                        + p11.coords * fx * fy;
                    let d = Vector3::new(q.x, q.y, 1.0);
                    let s = nt / n.dot(&d);
                    acc += if s > 0.0 {
                        let pb = r.inverse() * (s * d - t);
                        board_value(&v.board, pb.x, pb.y)
                    } else {
                        110.0
                    };
                }
            }
            img[y * w + x] = acc / (ss * ss) as f64;
        }
    }
    blur(&mut img, w, h, v.blur_px);
    let mut rng = seeded(v.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let bytes: Vec<u8> = img
        .iter()
        .enumerate()
        .map(|(i, &val)| {
            let gain = if v.light_gradient {
                0.55 + 0.6 * (i % w) as f64 / w as f64 + 0.15 * (i / w) as f64 / h as f64
            } else {
                1.0
            };
            (val * gain + v.noise * normal(&mut rng))
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect();
    let truth = v
        .board
        .corners_board_m()
        .iter()
        .map(|p| v.camera.project(&Point3::from(r * p.coords + t)).unwrap())
        .collect();
    (
        ImageBuf::from_vec(w as u32, h as u32, bytes).unwrap(),
        truth,
    )
}

pub fn rms_error(d: &BoardDetection, truth: &[Point2<f64>]) -> f64 {
    assert_eq!(d.corners_px.len(), truth.len());
    let s: f64 = d
        .corners_px
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b).norm_squared())
        .sum();
    (s / truth.len() as f64).sqrt()
}

pub fn max_error(d: &BoardDetection, truth: &[Point2<f64>]) -> f64 {
    d.corners_px
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max)
}

pub fn detect(v: &View) -> (Result<BoardDetection, DetectError>, Vec<Point2<f64>>) {
    let (img, truth) = render(v);
    (
        detect_checkerboard(&img, &v.board, &DetectConfig::default()),
        truth,
    )
}

/// Views used by several tests: moderate tilts and rolls, all of the board in view.
pub fn sharp_views(b: &BoardSpec) -> Vec<View> {
    vec![
        view(b.clone(), 0.0, 0.0, 0.0, [0.0, 0.0, 0.7]),
        view(b.clone(), 15.0, 20.0, -10.0, [0.03, -0.02, 0.75]),
        view(b.clone(), -40.0, -25.0, 15.0, [-0.04, 0.02, 0.8]),
        view(b.clone(), 100.0, 10.0, 30.0, [0.02, 0.03, 0.85]),
        view(b.clone(), 200.0, 35.0, 0.0, [0.0, 0.0, 0.9]),
    ]
}
