//! What KITTI's calibration text files share: the `key: v1 v2 …` line format and the
//! construction of a [`Rig`] from the rectified projections `P2`, `P3`, `R0_rect` and
//! `Tr_velo_to_cam`.
//!
//! KITTI projects a LiDAR point as `x = P2 · R0_rect · Tr_velo_to_cam · X` (raw data:
//! `P_rect_02 · R_rect_00 · [R|T]`). `P2 = K [I | t2]`: the rectified camera 2 sits at `−t2` in
//! the rectified camera-0 frame. The rig built here has camera 2's rectified frame as its left
//! frame, camera 3's as its right, `images_rectified: true`, and
//! `left_from_lidar = (t2) ∘ R0_rect ∘ Tr_velo_to_cam`, so that `K · left_from_lidar · X`
//! equals `P2 · R0_rect · Tr_velo_to_cam · X`.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Rotation3, Vector3};

use crate::camera::{CameraModel, Rectification, Rig, RigQuality, q_from_projections};
use crate::geom::rotation::{FILE_ROTATION_TOL, rotation_from_matrix_checked};
use crate::geom::{Left, Lidar, Right, Transform};
use crate::io::IoError;

/// How many values a key holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Arity {
    /// Exactly this many numbers.
    Numbers(usize),
    /// Free text (`calib_time: 09-Jan-2012 13:57:47`), not parsed.
    Text,
}

/// One parsed line.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    /// 1-based line number.
    pub line: usize,
    /// The key as written in the file (may be an alias of the canonical key).
    pub written: String,
    /// The numbers (empty for a text entry).
    pub values: Vec<f64>,
}

/// A KITTI calibration text file: canonical key → entry.
pub(crate) struct KittiText<'a> {
    format: &'static str,
    path: &'a Path,
    entries: BTreeMap<String, Entry>,
}

impl<'a> KittiText<'a> {
    /// Parses `key: values` lines. `schema(key)` gives a known key's canonical name and arity;
    /// unknown keys are skipped (KITTI variants add their own), blank lines are allowed.
    pub fn parse(
        text: &str,
        path: &'a Path,
        format: &'static str,
        schema: impl Fn(&str) -> Option<(String, Arity)>,
    ) -> Result<Self, IoError> {
        let mut entries: BTreeMap<String, Entry> = BTreeMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() {
                continue;
            }
            let Some((key, rest)) = trimmed.split_once(':') else {
                return Err(IoError::format(
                    format,
                    path,
                    Some(format!("line {line}")),
                    format!(
                        "expected 'key: values', found '{}'",
                        trimmed.chars().take(40).collect::<String>()
                    ),
                ));
            };
            let key = key.trim();
            let Some((canonical, arity)) = schema(key) else {
                continue;
            };
            let loc = Some(format!("line {line} ({key})"));
            if let Some(prev) = entries.get(&canonical) {
                return Err(IoError::format(
                    format,
                    path,
                    loc,
                    format!("duplicate key (first given on line {})", prev.line),
                ));
            }
            let values = match arity {
                Arity::Text => Vec::new(),
                Arity::Numbers(n) => {
                    let mut values = Vec::with_capacity(n);
                    for (j, tok) in rest.split_ascii_whitespace().enumerate() {
                        let v: f64 = tok.parse().map_err(|_| {
                            IoError::format(
                                format,
                                path,
                                loc.clone(),
                                format!("value {} '{tok}' is not a number", j + 1),
                            )
                        })?;
                        if !v.is_finite() {
                            return Err(IoError::format(
                                format,
                                path,
                                loc.clone(),
                                format!("value {} is {v}", j + 1),
                            ));
                        }
                        values.push(v);
                    }
                    if values.len() != n {
                        return Err(IoError::format(
                            format,
                            path,
                            loc,
                            format!("expected {n} values, found {}", values.len()),
                        ));
                    }
                    values
                }
            };
            entries.insert(
                canonical,
                Entry {
                    line,
                    written: key.to_string(),
                    values,
                },
            );
        }
        Ok(Self {
            format,
            path,
            entries,
        })
    }

    /// The entry for a canonical key, if present.
    pub fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.get(key)
    }

    /// The entry for a canonical key, or an error naming the missing key.
    pub fn require(&self, key: &str) -> Result<&Entry, IoError> {
        self.get(key).ok_or_else(|| {
            IoError::format(
                self.format,
                self.path,
                Some(format!("key {key}")),
                "missing".to_string(),
            )
        })
    }

    /// An error located at an entry: `line 3 (P2)`.
    pub fn error_at(&self, entry: &Entry, reason: impl Into<String>) -> IoError {
        IoError::format(
            self.format,
            self.path,
            Some(format!("line {} ({})", entry.line, entry.written)),
            reason,
        )
    }

    /// A 3×4 matrix from a 12-value entry (row-major).
    pub fn matrix3x4(entry: &Entry) -> Matrix3x4<f64> {
        Matrix3x4::from_row_iterator(entry.values.iter().copied())
    }

    /// A 3×3 matrix from a 9-value entry (row-major).
    pub fn matrix3(entry: &Entry) -> Matrix3<f64> {
        Matrix3::from_row_iterator(entry.values.iter().copied())
    }

    /// An image size `w h` from a 2-value entry (`1.242000e+03 3.750000e+02`).
    pub fn size(&self, entry: &Entry) -> Result<(u32, u32), IoError> {
        let side = |v: f64| {
            (v.fract() == 0.0 && v >= 1.0 && v <= f64::from(crate::io::MAX_IMAGE_SIDE_PX))
                // In 1..=MAX_IMAGE_SIDE_PX and whole, so the cast is exact.
                .then_some(v as u32)
        };
        match entry.values[..] {
            [w, h] => match (side(w), side(h)) {
                (Some(w), Some(h)) => Ok((w, h)),
                _ => Err(self.error_at(
                    entry,
                    format!(
                        "image size {w} × {h} is not two whole numbers in 1..={}",
                        crate::io::MAX_IMAGE_SIDE_PX
                    ),
                )),
            },
            _ => Err(self.error_at(entry, "expected 2 values")),
        }
    }

    /// The rotation in a 3×3 block of an entry, checked to be one.
    pub fn rotation(&self, entry: &Entry, m: &Matrix3<f64>) -> Result<Rotation3<f64>, IoError> {
        rotation_from_matrix_checked(m, FILE_ROTATION_TOL)
            .map_err(|e| self.error_at(entry, e.to_string()))
    }
}

/// The inputs of [`rig_from_kitti`]; the projections with the entries they came from (for
/// error messages), the rotations already checked by the caller.
pub(crate) struct KittiProjections<'e> {
    /// Rectified projection of camera 2 (left) and its entry.
    pub p2: (&'e Entry, Matrix3x4<f64>),
    /// Rectified projection of camera 3 (right) and its entry.
    pub p3: (&'e Entry, Matrix3x4<f64>),
    /// `R0_rect` / `R_rect_00` and `[R | T]` LiDAR → camera 0, when the files have them.
    pub lidar: Option<(Rotation3<f64>, Rotation3<f64>, Vector3<f64>)>,
    /// Image size of camera 2, pixels.
    pub left_size: (u32, u32),
    /// Image size of camera 3, pixels.
    pub right_size: (u32, u32),
}

/// A projection's intrinsics `fx fy cx cy` and the translation it carries, `t = K⁻¹ · P[:, 3]`.
struct Decomposed {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    t: Vector3<f64>,
}

fn decompose(kt: &KittiText<'_>, entry: &Entry, p: &Matrix3x4<f64>) -> Result<Decomposed, IoError> {
    let s = p[(2, 2)];
    if s <= 0.0 {
        return Err(kt.error_at(entry, format!("P[2][2] = {s} must be positive")));
    }
    // A projection is defined up to scale; KITTI writes P[2][2] = 1.
    let p = p / s;
    let (fx, fy) = (p[(0, 0)], p[(1, 1)]);
    if fx <= 0.0 || fy <= 0.0 {
        return Err(kt.error_at(entry, format!("fx = {fx}, fy = {fy} must be positive")));
    }
    let tol = 1e-9 * fx;
    let off = [p[(0, 1)], p[(1, 0)], p[(2, 0)], p[(2, 1)]];
    if off.iter().any(|v| v.abs() > tol) {
        return Err(kt.error_at(
            entry,
            format!(
                "the left 3×3 block is not a camera matrix K = [fx 0 cx; 0 fy cy; 0 0 1] \
                 (skew {:e}, below-diagonal {:e} {:e} {:e})",
                off[0], off[1], off[2], off[3]
            ),
        ));
    }
    let (cx, cy) = (p[(0, 2)], p[(1, 2)]);
    let tz = p[(2, 3)];
    let t = Vector3::new((p[(0, 3)] - cx * tz) / fx, (p[(1, 3)] - cy * tz) / fy, tz);
    Ok(Decomposed { fx, fy, cx, cy, t })
}

/// Relative difference of two positive numbers.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

/// The rig described by KITTI's rectified projections (see the module docs).
///
/// The baseline is KITTI's `B = (P2[0][3] − P3[0][3]) / fx`. `right_from_left` is the exact
/// offset between the two rectified cameras (`t3 − t2`, which in KITTI also holds a few mm in
/// y and z); the rectification block is OpenCV's ideal horizontal rig on that baseline
/// (`R1 = R2 = I`, `P1 = K[I|0]`, `P2 = K3[I | (−fx·B, 0, 0)]`), as KITTI's disparity
/// `d = fx·B/z` assumes. `alpha` is 0 (unknown).
pub(crate) fn rig_from_kitti(kt: &KittiText<'_>, k: &KittiProjections<'_>) -> Result<Rig, IoError> {
    let (p2_entry, p2) = k.p2;
    let (p3_entry, p3) = k.p3;
    let l = decompose(kt, p2_entry, &p2)?;
    let r = decompose(kt, p3_entry, &p3)?;
    for (name, a, b) in [("fx", l.fx, r.fx), ("fy", l.fy, r.fy), ("cy", l.cy, r.cy)] {
        if rel(a, b) > 1e-9 {
            return Err(kt.error_at(
                p3_entry,
                format!("{name} = {b} differs from camera 2's {a}: the pair is not rectified"),
            ));
        }
    }
    let baseline_m = (p2[(0, 3)] / p2[(2, 2)] - p3[(0, 3)] / p3[(2, 2)]) / l.fx;
    if !baseline_m.is_finite() || baseline_m <= 0.0 {
        return Err(kt.error_at(
            p3_entry,
            format!("baseline {baseline_m} m: camera 3 must be to the right of camera 2"),
        ));
    }
    let (lw, lh) = k.left_size;
    let (rw, rh) = k.right_size;
    let left = CameraModel::pinhole(lw, lh, l.fx, l.fy, l.cx, l.cy);
    let right = CameraModel::pinhole(rw, rh, l.fx, l.fy, r.cx, l.cy);
    let right_from_left = Transform::<Right, Left>::new(Rotation3::identity(), r.t - l.t);

    // left ← rect0 (translation t2) ← cam0 (R0_rect) ← lidar ([R|T]).
    let left_from_lidar = k
        .lidar
        .map(|(r0, r_velo, t_velo)| Transform::<Left, Lidar>::new(r0 * r_velo, r0 * t_velo + l.t));

    let k_left = left.k_matrix();
    let k_right = right.k_matrix();
    let mut p1 = Matrix3x4::zeros();
    p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&k_left);
    let mut p2_rect = Matrix3x4::zeros();
    p2_rect.fixed_view_mut::<3, 3>(0, 0).copy_from(&k_right);
    p2_rect[(0, 3)] = -l.fx * baseline_m;
    // Positive baseline and focal length were checked above, so Q exists.
    let q = q_from_projections(&p1, &p2_rect).unwrap_or_else(Matrix4::zeros);
    let rectification = Rectification {
        alpha: 0.0,
        width: lw,
        height: lh,
        r1: Matrix3::identity(),
        r2: Matrix3::identity(),
        p1,
        p2: p2_rect,
        q,
    };
    Ok(Rig {
        left,
        right: Some(right),
        right_from_left: Some(right_from_left),
        left_from_lidar,
        images_rectified: true,
        rectification: Some(rectification),
        quality: RigQuality::default(),
    })
}

/// A number as KITTI's object files print it: C's `%.12e` (13 significant digits, a signed
/// exponent of at least two digits: `7.215377000000e+02`). 13 significant digits reproduce a
/// value to a relative 5·10⁻¹³, far below any calibration's uncertainty.
pub(crate) fn fmt_kitti(v: f64) -> String {
    let s = format!("{v:.12e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let e: i32 = exp.parse().unwrap_or(0);
            let sign = if e < 0 { '-' } else { '+' };
            format!("{mantissa}e{sign}{:02}", e.abs())
        }
        None => s,
    }
}

/// A `key: v v …` line of a matrix, row-major.
pub(crate) fn kitti_line<const R: usize, const C: usize>(
    key: &str,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> String {
    let mut line = format!("{key}:");
    for r in 0..R {
        for c in 0..C {
            line.push(' ');
            line.push_str(&fmt_kitti(m[(r, c)]));
        }
    }
    line.push('\n');
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_like_c_percent_e() {
        assert_eq!(fmt_kitti(721.5377), "7.215377000000e+02");
        assert_eq!(fmt_kitti(-0.002745884), "-2.745884000000e-03");
        assert_eq!(fmt_kitti(0.0), "0.000000000000e+00");
        assert_eq!(fmt_kitti(1.5e-120), "1.500000000000e-120");
        let v = 0.123_456_789_012_345_67;
        assert!((fmt_kitti(v).parse::<f64>().unwrap() - v).abs() < 5e-13 * v);
    }

    #[test]
    fn q_maps_disparity_to_depth() {
        let (f, cx1, cy, cx2, b) = (700.0, 600.0, 180.0, 610.0, 0.5);
        let p1 = Matrix3x4::new(f, 0.0, cx1, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0);
        let p2 = Matrix3x4::new(f, 0.0, cx2, -f * b, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0);
        let q = q_from_projections(&p1, &p2).unwrap();
        // A point at z = 10 m, x = 1 m: u_l = f x/z + cx1, u_r = f (x − b)/z + cx2.
        let (x, z) = (1.0, 10.0);
        let (ul, ur) = (f * x / z + cx1, f * (x - b) / z + cx2);
        let p = q * nalgebra::Vector4::new(ul, cy, ul - ur, 1.0);
        assert!((p[2] / p[3] - z).abs() < 1e-12 && (p[0] / p[3] - x).abs() < 1e-12);
    }
}
