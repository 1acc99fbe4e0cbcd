//! KITTI object-benchmark calibration files (`calib/NNNNNN.txt`): import and export.
//!
//! Lines `P0:` … `P3:` (3×4, row-major), `R0_rect:` (3×3), `Tr_velo_to_cam:` and
//! `Tr_imu_to_velo:` (3×4). The tracking benchmark's spellings `R_rect`, `Tr_velo_cam` and
//! `Tr_imu_velo` are accepted. KITTI 2012 stereo calib files hold only `P0`–`P3`: then the rig
//! has no LiDAR. `P0`/`P1` (the gray cameras) and `Tr_imu_to_velo` are unused; their value
//! counts are checked.

use std::path::Path;

use nalgebra::{Matrix3x4, Vector3};

use crate::camera::Rig;
use crate::io::calib::kitti::{Arity, KittiProjections, KittiText, kitti_line, rig_from_kitti};
use crate::io::{IoError, write_atomic};

const FORMAT: &str = "KITTI object calib";

/// KITTI's usual image width; object calib files carry no image size.
pub const KITTI_OBJECT_WIDTH_PX: u32 = 1242;
/// KITTI's usual image height; object calib files carry no image size.
pub const KITTI_OBJECT_HEIGHT_PX: u32 = 375;

fn schema(key: &str) -> Option<(String, Arity)> {
    let (name, arity) = match key {
        "P0" => ("P0", Arity::Numbers(12)),
        "P1" => ("P1", Arity::Numbers(12)),
        "P2" => ("P2", Arity::Numbers(12)),
        "P3" => ("P3", Arity::Numbers(12)),
        "R0_rect" | "R_rect" => ("R0_rect", Arity::Numbers(9)),
        "Tr_velo_to_cam" | "Tr_velo_cam" => ("Tr_velo_to_cam", Arity::Numbers(12)),
        "Tr_imu_to_velo" | "Tr_imu_velo" => ("Tr_imu_to_velo", Arity::Numbers(12)),
        _ => return None,
    };
    Some((name.to_string(), arity))
}

/// Parses an object calib file into a rig (camera 2 left, camera 3 right, see
/// [`crate::io::read_kitti_raw_calib`] for the conventions). The file has no image size, so the
/// caller gives it: KITTI's is [`KITTI_OBJECT_WIDTH_PX`] × [`KITTI_OBJECT_HEIGHT_PX`] for most
/// frames (sizes vary by a few pixels between drives). `path` is used in error messages.
///
/// # Errors
/// [`IoError::Format`] naming the line and key: a malformed line, a wrong value count, a
/// missing `P2`/`P3`, projections that are not a rectified pair, a matrix that is not a
/// rotation, `Tr_velo_to_cam` without `R0_rect`.
pub fn parse_kitti_object_calib(
    text: &str,
    path: &Path,
    width_px: u32,
    height_px: u32,
) -> Result<Rig, IoError> {
    let kt = KittiText::parse(text, path, FORMAT, schema)?;
    let p2 = kt.require("P2")?;
    let p3 = kt.require("P3")?;
    let lidar = match (kt.get("Tr_velo_to_cam"), kt.get("R0_rect")) {
        (None, _) => None,
        (Some(tr), None) => {
            return Err(kt.error_at(tr, "a LiDAR transform needs R0_rect, which is missing"));
        }
        (Some(tr), Some(r0)) => {
            let m = KittiText::matrix3x4(tr);
            Some((
                kt.rotation(r0, &KittiText::matrix3(r0))?,
                kt.rotation(tr, &m.fixed_view::<3, 3>(0, 0).into_owned())?,
                Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
            ))
        }
    };
    if let Some(r0) = kt.get("R0_rect") {
        kt.rotation(r0, &KittiText::matrix3(r0))?;
    }
    rig_from_kitti(
        &kt,
        &KittiProjections {
            p2: (p2, KittiText::matrix3x4(p2)),
            p3: (p3, KittiText::matrix3x4(p3)),
            lidar,
            left_size: (width_px, height_px),
            right_size: (width_px, height_px),
        },
    )
}

/// Reads an object calib file (see [`parse_kitti_object_calib`]).
///
/// # Errors
/// [`IoError::Os`] when the file cannot be read, [`IoError::Format`] as for the parser.
pub fn read_kitti_object_calib(path: &Path, width_px: u32, height_px: u32) -> Result<Rig, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_kitti_object_calib(&text, path, width_px, height_px)
}

/// A rig cannot be written as a KITTI object calib file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KittiExportError {
    /// KITTI files hold rectified projections; the rig has none.
    #[error("the rig has no rectification block: KITTI calib files hold rectified projections")]
    NoRectification,
    /// KITTI's cameras sit side by side; the rectification is a vertical or skewed pair.
    #[error(
        "the rectified right projection has P2[1][3] = {p2_13} and P2[2][3] = {p2_23}: KITTI \
         needs a horizontal pair"
    )]
    NotHorizontal {
        /// `P2[1][3]` of the rectification.
        p2_13: f64,
        /// `P2[2][3]` of the rectification.
        p2_23: f64,
    },
}

/// The rig as a KITTI object calib file.
///
/// `P2` = the rectification's `P1` (rectified left), `P3` = its `P2` (rectified right); KITTI's
/// gray cameras have no counterpart, so `P0 = P2` and `P1 = P3`. `R0_rect` = `R1`,
/// `Tr_velo_to_cam` = `left_from_lidar` (into the unrectified left frame, which `R0_rect` then
/// rotates), so that `P2 · R0_rect · Tr_velo_to_cam` is the rig's rectified projection of LiDAR
/// points; `Tr_imu_to_velo` is the identity (there is no IMU). The two `Tr_` lines are written
/// only when the rig has a LiDAR. Numbers are C's `%.12e`, as in KITTI's own object files.
/// The right camera's offset off the x axis (`right_from_left` beyond the baseline) is not
/// representable in a rectified `P3` and is not written.
///
/// # Errors
/// [`KittiExportError`] when the rig has no rectification or is not a horizontal pair.
pub fn kitti_object_calib_from_rig(rig: &Rig) -> Result<String, KittiExportError> {
    let rect = rig
        .rectification
        .as_ref()
        .ok_or(KittiExportError::NoRectification)?;
    let (p2_13, p2_23) = (rect.p2[(1, 3)], rect.p2[(2, 3)]);
    if p2_13 != 0.0 || p2_23 != 0.0 {
        return Err(KittiExportError::NotHorizontal { p2_13, p2_23 });
    }
    let mut out = String::new();
    out.push_str(&kitti_line("P0", &rect.p1));
    out.push_str(&kitti_line("P1", &rect.p2));
    out.push_str(&kitti_line("P2", &rect.p1));
    out.push_str(&kitti_line("P3", &rect.p2));
    out.push_str(&kitti_line("R0_rect", &rect.r1));
    if let Some(left_from_lidar) = &rig.left_from_lidar {
        let tr: Matrix3x4<f64> = left_from_lidar
            .to_homogeneous()
            .fixed_view::<3, 4>(0, 0)
            .into();
        out.push_str(&kitti_line("Tr_velo_to_cam", &tr));
        out.push_str(&kitti_line("Tr_imu_to_velo", &Matrix3x4::identity()));
    }
    Ok(out)
}

/// Writes the rig as a KITTI object calib file, atomically (see
/// [`kitti_object_calib_from_rig`]).
///
/// # Errors
/// [`IoError::Unrepresentable`] when the rig cannot be expressed, [`IoError::Os`] when writing
/// fails.
pub fn write_kitti_object_calib(path: &Path, rig: &Rig) -> Result<(), IoError> {
    let text = kitti_object_calib_from_rig(rig).map_err(|e| IoError::Unrepresentable {
        format: FORMAT,
        reason: e.to_string(),
        path: path.into(),
    })?;
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::calib::kitti_raw::tests::{
        lidar_points, naive, project_file_chain, project_with_rig, rel_err,
    };
    use proptest::prelude::*;

    /// Built from the published KITTI raw 2011_09_26 calibration the way KITTI's object files
    /// are (see tests/data/kitti/README.md).
    const OBJECT: &str = include_str!("../../../tests/data/kitti/object_2011_09_26.txt");
    const P: &str = "calib/000000.txt";

    fn rig() -> Rig {
        parse_kitti_object_calib(OBJECT, Path::new(P), 1242, 375).unwrap()
    }

    #[test]
    fn import_projects_like_the_file_chain() {
        let rig = rig();
        assert!(rig.images_rectified);
        assert_eq!((rig.left.width, rig.left.height), (1242, 375));
        let b = rig.baseline_m().unwrap();
        // KITTI's nominal baseline is 0.54 m; P2/P3 give (44.85728 + 339.5242) / 721.5377.
        assert!((b - 0.532_725_4).abs() < 1e-6, "{b}");
        let worst = lidar_points()
            .iter()
            .map(|x| rel_err(&project_with_rig(&rig, x), &object_chain(OBJECT, x)))
            .fold(0.0, f64::max);
        // Not 1e-9: the file's 7-digit rotations are orthonormal only to ~1e-7, and the rig
        // holds the nearest true rotations (see the raw test for the split of this figure).
        assert!(worst < 1e-7, "{worst:e}");
    }

    /// `P2 · R0_rect · Tr_velo_to_cam · X` straight from the text.
    fn object_chain(text: &str, x: &[f64; 3]) -> [f64; 2] {
        project_file_chain(
            &naive(text, "P2"),
            &naive(text, "R0_rect"),
            &naive(text, "Tr_velo_to_cam"),
            x,
        )
    }

    #[test]
    fn export_then_import_preserves_the_lidar_projection() {
        let rig = rig();
        let text = kitti_object_calib_from_rig(&rig).unwrap();
        assert!(
            text.starts_with("P0: 7.215377000000e+02 0.000000000000e+00"),
            "{text}"
        );
        let back = parse_kitti_object_calib(&text, Path::new("x.txt"), 1242, 375).unwrap();
        for x in lidar_points() {
            let (a, b) = (project_with_rig(&rig, &x), project_with_rig(&back, &x));
            assert!(rel_err(&b, &a) < 1e-9, "{a:?} vs {b:?}");
        }
        // And the exported chain P2 · R0_rect · Tr_velo_to_cam is the rig's projection.
        for x in lidar_points() {
            let e = rel_err(&object_chain(&text, &x), &project_with_rig(&rig, &x));
            assert!(e < 1e-9, "{e:e}");
        }
        let (r1, r2) = (rig.rectification.unwrap(), back.rectification.unwrap());
        assert!((r1.p2 - r2.p2).abs().max() < 1e-9 * r1.p2.abs().max());
        // Exporting the re-imported rig gives the same numbers (to the rotation's round trip
        // through a quaternion, ~1e-15).
        let again = kitti_object_calib_from_rig(&back).unwrap();
        for key in [
            "P0",
            "P1",
            "P2",
            "P3",
            "R0_rect",
            "Tr_velo_to_cam",
            "Tr_imu_to_velo",
        ] {
            for (a, b) in naive(&text, key).iter().zip(naive(&again, key)) {
                assert!(
                    (a - b).abs() < 1e-12 * a.abs().max(1.0),
                    "{key}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn export_needs_a_horizontal_rectification() {
        let mut rig = rig();
        rig.rectification.as_mut().unwrap().p2[(1, 3)] = -50.0;
        assert!(matches!(
            kitti_object_calib_from_rig(&rig),
            Err(KittiExportError::NotHorizontal { .. })
        ));
        rig.rectification = None;
        let err = write_kitti_object_calib(Path::new("/tmp/k.txt"), &rig).unwrap_err();
        assert!(matches!(err, IoError::Unrepresentable { .. }), "{err}");
    }

    #[test]
    fn stereo_only_file_gives_a_rig_without_lidar() {
        let text: String = OBJECT.lines().take(4).map(|l| format!("{l}\n")).collect();
        let rig = parse_kitti_object_calib(&text, Path::new(P), 1242, 375).unwrap();
        assert!(rig.left_from_lidar.is_none());
        let no_r0: String = OBJECT
            .lines()
            .filter(|l| !l.starts_with("R0_rect"))
            .map(|l| format!("{l}\n"))
            .collect();
        let err = parse_kitti_object_calib(&no_r0, Path::new(P), 1242, 375).unwrap_err();
        assert!(err.to_string().contains("(Tr_velo_to_cam)"), "{err}");
    }

    #[test]
    fn errors_name_the_line_and_key() {
        let replace = |key: &str, new: &str| -> String {
            OBJECT
                .lines()
                .map(|l| {
                    if l.starts_with(key) {
                        new.to_string()
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        };
        let cases = [
            (
                replace("P2:", "P2: 1 2 3"),
                "line 3 (P2)",
                "expected 12 values, found 3",
            ),
            (
                replace(
                    "P3:",
                    "P3: 7.215377e2 0 6.1e2 -3.4e2 0 7.0e2 1.72854e2 0 0 0 1 0",
                ),
                "line 4 (P3)",
                "fy",
            ),
            (
                replace("P2:", "P2: 7.2e2 1 6.1e2 0 0 7.2e2 1.7e2 0 0 0 1 0"),
                "line 3 (P2)",
                "skew",
            ),
            (
                replace("R0_rect:", "R0_rect: 1 0 0 0 1 0 0 0 2"),
                "line 5 (R0_rect)",
                "orthonormal",
            ),
            (
                replace("P1:", "P1: 1 2 x 4 5 6 7 8 9 10 11 12"),
                "line 2 (P1)",
                "'x'",
            ),
            (replace("P0:", "P0 1 2 3"), "line 1", "key: values"),
            (
                replace("P3:", "P2: 1 2 3 4 5 6 7 8 9 10 11 12"),
                "line 4 (P2)",
                "duplicate",
            ),
            (replace("P3:", ""), "key P3", "missing"),
        ];
        for (text, loc, why) in cases {
            let err = parse_kitti_object_calib(&text, Path::new(P), 1242, 375).unwrap_err();
            let msg = err.to_string();
            assert!(
                msg.contains(loc) && msg.contains(why) && msg.contains(P),
                "{msg}"
            );
        }
    }

    proptest! {
        #[test]
        fn corrupt_text_never_panics(
            edits in prop::collection::vec((0usize..OBJECT.len(), any::<u8>()), 1..8),
            cut in 0usize..OBJECT.len(),
        ) {
            let mut bytes = OBJECT.as_bytes()[..cut.max(1)].to_vec();
            for (i, b) in edits {
                if i < bytes.len() {
                    bytes[i] = b;
                }
            }
            let text = String::from_utf8_lossy(&bytes);
            let _ = parse_kitti_object_calib(&text, Path::new(P), 1242, 375);
        }
    }
}
