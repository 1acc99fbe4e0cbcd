//! KITTI raw-data calibration files: `calib_cam_to_cam.txt` (+ `calib_velo_to_cam.txt`).
//!
//! `calib_cam_to_cam.txt` holds `calib_time:`, `corner_dist:` and, for cameras `00`–`03`,
//! `S_xx` (2: w h), `K_xx` (9), `D_xx` (5), `R_xx` (9), `T_xx` (3), `S_rect_xx` (2),
//! `R_rect_xx` (9), `P_rect_xx` (12), row-major. `calib_velo_to_cam.txt` holds `calib_time:`,
//! `R:` (9), `T:` (3), `delta_f:` (2), `delta_c:` (2). Every known key's value count is
//! checked; the import uses `S_rect_02`, `S_rect_03`, `R_rect_00`, `P_rect_02`, `P_rect_03`,
//! `R` and `T`, as KITTI's raw devkit projects velodyne points into camera 2:
//! `x = P_rect_02 · R_rect_00 · [R|T] · X`. The unrectified intrinsics and distortion are not
//! used: KITTI's published images are rectified. `delta_f`/`delta_c` (zero in KITTI) are
//! ignored.

use std::path::Path;

use nalgebra::Vector3;

use crate::camera::Rig;
use crate::io::IoError;
use crate::io::calib::kitti::{Arity, KittiProjections, KittiText, rig_from_kitti};

const CAM_FORMAT: &str = "KITTI calib_cam_to_cam";
const VELO_FORMAT: &str = "KITTI calib_velo_to_cam";

fn cam_schema(key: &str) -> Option<(String, Arity)> {
    let arity = match key {
        "calib_time" => Arity::Text,
        "corner_dist" => Arity::Numbers(1),
        _ => {
            let (stem, cam) = key.rsplit_once('_')?;
            if !matches!(cam, "00" | "01" | "02" | "03") {
                return None;
            }
            Arity::Numbers(match stem {
                "S" | "S_rect" => 2,
                "K" | "R" | "R_rect" => 9,
                "D" => 5,
                "T" => 3,
                "P_rect" => 12,
                _ => return None,
            })
        }
    };
    Some((key.to_string(), arity))
}

fn velo_schema(key: &str) -> Option<(String, Arity)> {
    let arity = match key {
        "calib_time" => Arity::Text,
        "R" => Arity::Numbers(9),
        "T" => Arity::Numbers(3),
        "delta_f" | "delta_c" => Arity::Numbers(2),
        _ => return None,
    };
    Some((key.to_string(), arity))
}

/// Parses KITTI raw calibration text into a rig: camera 2 (rectified) is the left camera,
/// camera 3 the right, `images_rectified: true`, image sizes from `S_rect_02`/`S_rect_03`.
/// With `velo_to_cam` (its text and path), `left_from_lidar` maps velodyne points into camera
/// 2's rectified frame so that `K · left_from_lidar · X = P_rect_02 · R_rect_00 · [R|T] · X`.
/// Rotations are checked (orthonormal within 10⁻³) and replaced by the nearest rotation: the
/// files' 7-digit values are orthonormal only to ~10⁻⁷, which moves projections by up to
/// 4·10⁻⁸ relative for 2011_09_26 (a few 10⁻⁵ px) against the product of the raw matrices.
///
/// # Errors
/// [`IoError::Format`] naming the file, line and key: a malformed line, a wrong value count,
/// a missing key, projections that are not a rectified pair, a matrix that is not a rotation.
pub fn parse_kitti_raw_calib(
    cam_to_cam: &str,
    cam_to_cam_path: &Path,
    velo_to_cam: Option<(&str, &Path)>,
) -> Result<Rig, IoError> {
    let cam = KittiText::parse(cam_to_cam, cam_to_cam_path, CAM_FORMAT, cam_schema)?;
    let p2 = cam.require("P_rect_02")?;
    let p3 = cam.require("P_rect_03")?;
    let left_size = cam.size(cam.require("S_rect_02")?)?;
    let right_size = match cam.get("S_rect_03") {
        Some(e) => cam.size(e)?,
        None => left_size,
    };
    let lidar = match velo_to_cam {
        None => None,
        Some((text, path)) => {
            let velo = KittiText::parse(text, path, VELO_FORMAT, velo_schema)?;
            let r = velo.require("R")?;
            let t = velo.require("T")?;
            let r0 = cam.require("R_rect_00")?;
            Some((
                cam.rotation(r0, &KittiText::matrix3(r0))?,
                velo.rotation(r, &KittiText::matrix3(r))?,
                Vector3::from_iterator(t.values.iter().copied()),
            ))
        }
    };
    rig_from_kitti(
        &cam,
        &KittiProjections {
            p2: (p2, KittiText::matrix3x4(p2)),
            p3: (p3, KittiText::matrix3x4(p3)),
            lidar,
            left_size,
            right_size,
        },
    )
}

/// Reads `calib_cam_to_cam.txt` and, when given, `calib_velo_to_cam.txt` (see
/// [`parse_kitti_raw_calib`]).
///
/// # Errors
/// [`IoError::Os`] when a file cannot be read, [`IoError::Format`] as for the parser.
pub fn read_kitti_raw_calib(
    cam_to_cam_path: &Path,
    velo_to_cam_path: Option<&Path>,
) -> Result<Rig, IoError> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| IoError::os("read", p, e));
    let cam = read(cam_to_cam_path)?;
    let velo = velo_to_cam_path
        .map(|p| read(p).map(|t| (t, p)))
        .transpose()?;
    parse_kitti_raw_calib(
        &cam,
        cam_to_cam_path,
        velo.as_ref().map(|(t, p)| (t.as_str(), *p)),
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geom::rotation::{FILE_ROTATION_TOL, rotation_from_matrix_checked};
    use nalgebra::{Matrix3, Matrix3x4, Point3};
    use proptest::prelude::*;

    /// The published KITTI raw calibration of 2011_09_26 (see tests/data/kitti/README.md).
    pub const CAM: &str = include_str!("../../../tests/data/kitti/2011_09_26/calib_cam_to_cam.txt");
    /// The published velodyne → camera 0 calibration of 2011_09_26.
    pub const VELO: &str =
        include_str!("../../../tests/data/kitti/2011_09_26/calib_velo_to_cam.txt");

    /// The numbers after `key:` on the line that starts with it, by a parser independent of
    /// the one under test.
    pub fn naive(text: &str, key: &str) -> Vec<f64> {
        let line = text
            .lines()
            .find(|l| l.split(':').next() == Some(key))
            .unwrap();
        line.split_once(':')
            .unwrap()
            .1
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect()
    }

    /// `P · R0 · Tr · X` with the file's matrices as they are, as pixel `(u, v)`.
    pub fn project_file_chain(p: &[f64], r0: &[f64], tr: &[f64], x: &[f64; 3]) -> [f64; 2] {
        let p = Matrix3x4::from_row_slice(p);
        let mut r0_h = nalgebra::Matrix4::identity();
        r0_h.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::from_row_slice(r0));
        let mut tr_h = nalgebra::Matrix4::identity();
        tr_h.fixed_view_mut::<3, 4>(0, 0)
            .copy_from(&Matrix3x4::from_row_slice(tr));
        let h = p * r0_h * tr_h * nalgebra::Vector4::new(x[0], x[1], x[2], 1.0);
        [h[0] / h[2], h[1] / h[2]]
    }

    /// The rig's projection of a LiDAR point: `K · left_from_lidar · X`.
    pub fn project_with_rig(rig: &Rig, x: &[f64; 3]) -> [f64; 2] {
        let c = rig.left_from_lidar.unwrap() * Point3::new(x[0], x[1], x[2]);
        let h = rig.left.k_matrix() * c.coords;
        [h[0] / h[2], h[1] / h[2]]
    }

    /// Largest relative difference of two pixel positions.
    pub fn rel_err(a: &[f64; 2], b: &[f64; 2]) -> f64 {
        (0..2)
            .map(|i| (a[i] - b[i]).abs() / b[i].abs().max(1.0))
            .fold(0.0, f64::max)
    }

    /// A dozen velodyne points in front of the car (x forward, y left, z up), 4–60 m away.
    pub fn lidar_points() -> Vec<[f64; 3]> {
        vec![
            [4.0, 0.0, -1.0],
            [5.5, 2.1, -1.6],
            [7.0, -3.0, 0.4],
            [9.3, 1.0, 1.2],
            [12.0, -5.5, -1.7],
            [15.0, 6.0, 0.0],
            [20.0, -2.2, 2.5],
            [25.0, 8.0, -1.5],
            [31.0, -10.0, 3.0],
            [40.0, 0.5, -1.7],
            [48.0, 15.0, 4.0],
            [60.0, -12.0, 1.0],
        ]
    }

    fn velo_tr() -> Vec<f64> {
        let (r, t) = (naive(VELO, "R"), naive(VELO, "T"));
        vec![
            r[0], r[1], r[2], t[0], r[3], r[4], r[5], t[1], r[6], r[7], r[8], t[2],
        ]
    }

    fn rig() -> Rig {
        parse_kitti_raw_calib(
            CAM,
            Path::new("calib_cam_to_cam.txt"),
            Some((VELO, Path::new("v.txt"))),
        )
        .unwrap()
    }

    #[test]
    fn import_matches_kitti_projection_of_2011_09_26() {
        let rig = rig();
        assert!(rig.images_rectified);
        assert_eq!((rig.left.width, rig.left.height), (1242, 375));
        assert_eq!(
            (rig.left.fx_px, rig.left.cx_px, rig.left.cy_px),
            (721.5377, 609.5593, 172.854)
        );
        assert!(rig.left.distortion.is_zero());
        // KITTI's nominal baseline is 0.54 m; P_rect_02/03 give (44.85728 + 339.5242) / 721.5377.
        let b = rig.baseline_m().unwrap();
        assert!((b - 0.532_725_4).abs() < 1e-6, "{b}");
        let rect = rig.rectification.unwrap();
        assert_eq!(rect.r1, Matrix3::identity());
        assert_eq!(rect.p1[(0, 3)], 0.0);
        assert!((rect.p2[(0, 3)] - (-339.5242 - 44.85728)).abs() < 1e-9);

        let (p2, r0, tr) = (naive(CAM, "P_rect_02"), naive(CAM, "R_rect_00"), velo_tr());
        // The same chain with the rotations made exact (as the rig must hold them): equal to
        // 1e-9 relative, which checks the composition order and the translation P2 carries.
        let exact = |m: &[f64]| {
            rotation_from_matrix_checked(&Matrix3::from_row_slice(m), FILE_ROTATION_TOL).unwrap()
        };
        let r0_exact: Vec<f64> = exact(&r0).matrix().transpose().iter().copied().collect();
        let rv = exact(&[
            tr[0], tr[1], tr[2], tr[4], tr[5], tr[6], tr[8], tr[9], tr[10],
        ]);
        let mut tr_exact = tr.clone();
        for r in 0..3 {
            for c in 0..3 {
                tr_exact[4 * r + c] = rv[(r, c)];
            }
        }
        let (mut worst_exact, mut worst_file) = (0.0f64, 0.0f64);
        for x in lidar_points() {
            let got = project_with_rig(&rig, &x);
            worst_exact = worst_exact.max(rel_err(
                &got,
                &project_file_chain(&p2, &r0_exact, &tr_exact, &x),
            ));
            worst_file = worst_file.max(rel_err(&got, &project_file_chain(&p2, &r0, &tr, &x)));
        }
        assert!(worst_exact < 1e-9, "{worst_exact:e}");
        // Against the file's own (slightly non-orthonormal) matrices.
        assert!(worst_file < 1e-7, "{worst_file:e}");
    }

    #[test]
    fn right_camera_reproduces_p_rect_03() {
        let rig = rig();
        let right = rig.right.unwrap();
        let right_from_left = rig.right_from_left.unwrap();
        let (p3, r0, tr) = (naive(CAM, "P_rect_03"), naive(CAM, "R_rect_00"), velo_tr());
        for x in lidar_points() {
            let c =
                right_from_left * (rig.left_from_lidar.unwrap() * Point3::new(x[0], x[1], x[2]));
            let h = right.k_matrix() * c.coords;
            let got = [h[0] / h[2], h[1] / h[2]];
            assert!(rel_err(&got, &project_file_chain(&p3, &r0, &tr, &x)) < 1e-6);
        }
    }

    #[test]
    fn missing_keys_and_bad_counts_name_the_line() {
        let err = parse_kitti_raw_calib(
            &CAM.replace("S_rect_02", "S_rect_0x"),
            Path::new("c.txt"),
            None,
        )
        .unwrap_err();
        assert!(err.to_string().contains("key S_rect_02"), "{err}");
        let bad = CAM.replace("D_03: -3.639558e-01", "D_03:");
        let err = parse_kitti_raw_calib(&bad, Path::new("c.txt"), None).unwrap_err();
        assert!(err.to_string().contains("line 17 (D_03)"), "{err}");
        assert!(
            err.to_string().contains("expected 5 values, found 4"),
            "{err}"
        );
        let velo = VELO.replace("T: -4.069766e-03 ", "T: ");
        let err = parse_kitti_raw_calib(CAM, Path::new("c.txt"), Some((&velo, Path::new("v.txt"))))
            .unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("line 3 (T)") && msg.ends_with("v.txt"),
            "{msg}"
        );
        let odd = CAM.replace("S_rect_02: 1.242000e+03", "S_rect_02: 1.2425e+03");
        let err = parse_kitti_raw_calib(&odd, Path::new("c.txt"), None).unwrap_err();
        assert!(err.to_string().contains("(S_rect_02)"), "{err}");
    }

    #[test]
    fn reads_the_committed_files() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/kitti/2011_09_26");
        let rig = read_kitti_raw_calib(
            &dir.join("calib_cam_to_cam.txt"),
            Some(&dir.join("calib_velo_to_cam.txt")),
        )
        .unwrap();
        assert_eq!(rig, self::rig());
    }

    proptest! {
        #[test]
        fn corrupt_text_never_panics(
            edits in prop::collection::vec((0usize..CAM.len(), any::<u8>()), 1..8),
            cut in 0usize..CAM.len(),
        ) {
            let mut bytes = CAM.as_bytes()[..cut.max(1)].to_vec();
            for (i, b) in edits {
                if i < bytes.len() {
                    bytes[i] = b;
                }
            }
            let text = String::from_utf8_lossy(&bytes);
            let _ = parse_kitti_raw_calib(&text, Path::new("c.txt"), Some((VELO, Path::new("v.txt"))));
        }
    }
}
