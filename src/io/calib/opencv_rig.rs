//! [`Rig`] ⇄ OpenCV FileStorage keys.
//!
//! Stereo keys as OpenCV's `stereo_calib` sample writes them: `M1 D1 M2 D2 R T` and the
//! rectification `R1 R2 P1 P2 Q` (`K1 K2` are accepted for `M1 M2`), with `R, T` =
//! `right_from_left` as `stereoCalibrate` returns them. One camera as the calibration sample
//! writes it: `camera_matrix distortion_coefficients image_width image_height` → a left-only rig.
//!
//! The distortion length picks the model (4/5 → Brown–Conrady, 8 → rational, 12/14 → rational
//! when the thin-prism and tilt terms are zero). OpenCV has no standard key for the fisheye
//! model: `distortion_model: fisheye` (or `model: fisheye`, or the calibration sample's
//! `fisheye_model: 1`) selects it, and the writer writes `distortion_model: fisheye` for a fisheye
//! rig. Keys this crate adds, read and written only when they carry information:
//! `rectification_alpha`, `rectified_image_width`, `rectified_image_height`,
//! `right_image_width`, `right_image_height`, `right_distortion_model`.
//!
//! OpenCV's `T` (and so `P2`'s last column and `Q`'s last row) is in the unit of the board's
//! square size, often millimetres: [`LengthUnit`] says which.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::camera::{
    CameraModel, Distortion, ModelKind, Rectification, Rig, RigQuality, q_from_projections,
};
use crate::geom::rotation::{FILE_ROTATION_TOL, rotation_from_matrix_checked};
use crate::geom::{Left, Right, Transform};
use crate::io::IoError;
use crate::io::atomic::write_atomic;
use crate::io::calib::opencv_nodes::{FsMap, FsMatrix, FsNode, FsScalar, OPENCV_YAML};
use crate::io::calib::opencv_storage::read_opencv_storage;
use crate::io::calib::opencv_yaml_write::opencv_yaml_from_storage;

/// A baseline longer than this, read as metres, is almost surely millimetres.
pub const MAX_BASELINE_M: f64 = 10.0;

/// The unit of the translations in an OpenCV file (that of the calibration's square size).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres (the crate's unit, and what the writer writes).
    #[default]
    Metres,
    /// Millimetres.
    Millimetres,
}

impl LengthUnit {
    /// Metres per file unit.
    #[must_use]
    pub fn metres_per_unit(self) -> f64 {
        match self {
            Self::Metres => 1.0,
            Self::Millimetres => 1e-3,
        }
    }
}

/// How to read an OpenCV calibration file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpenCvReadOptions {
    /// The unit of `T`, `P1`/`P2`'s last column and `Q`'s last row.
    pub length_unit: LengthUnit,
    /// The image size `(width, height)` in pixels, used only when the file has none (the
    /// `stereo_calib` sample writes no image size).
    pub image_size_px: Option<(u32, u32)>,
}

/// Reads a rig from one OpenCV FileStorage file (YAML or XML).
///
/// # Errors
/// [`IoError`] naming the file and the missing or bad key.
pub fn read_opencv_rig(path: &Path, options: &OpenCvReadOptions) -> Result<Rig, IoError> {
    let map = read_opencv_storage(path)?;
    rig_from_opencv_storage(&[(&map, path)], options)
}

/// Reads a rig from the two files of OpenCV's `stereo_calib` sample: `intrinsics.yml`
/// (`M1 D1 M2 D2`) and `extrinsics.yml` (`R T R1 R2 P1 P2 Q`).
///
/// # Errors
/// [`IoError`] naming the file and the missing or bad key; a key present in both files.
pub fn read_opencv_rig_split(
    intrinsics: &Path,
    extrinsics: &Path,
    options: &OpenCvReadOptions,
) -> Result<Rig, IoError> {
    let a = read_opencv_storage(intrinsics)?;
    let b = read_opencv_storage(extrinsics)?;
    if let Some((k, _)) = b.entries.iter().find(|(k, _)| a.get(k).is_some()) {
        return Err(IoError::format(
            OPENCV_YAML,
            extrinsics,
            Some(format!("key {k}")),
            format!("`{k}` is also in {}", intrinsics.display()),
        ));
    }
    rig_from_opencv_storage(&[(&a, intrinsics), (&b, extrinsics)], options)
}

/// Keys looked up across one or more parsed files; errors name the file a key came from.
struct Keys<'a> {
    files: &'a [(&'a FsMap, &'a Path)],
}

impl<'a> Keys<'a> {
    fn path(&self) -> &'a Path {
        self.files.first().map_or(Path::new(""), |f| f.1)
    }

    fn get(&self, key: &str) -> Option<(&'a FsNode, &'a Path)> {
        self.files
            .iter()
            .find_map(|(m, p)| m.get(key).map(|n| (n, *p)))
    }

    fn has(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    fn first_of(&self, keys: &[&'a str]) -> Option<&'a str> {
        keys.iter().copied().find(|k| self.has(k))
    }

    fn bad(&self, key: &str, reason: impl Into<String>) -> IoError {
        let path = self.get(key).map_or(self.path(), |(_, p)| p);
        IoError::format(OPENCV_YAML, path, Some(format!("key {key}")), reason)
    }

    fn missing(&self, key: &str, why: &str) -> IoError {
        let mut reason = format!("missing key `{key}` ({why})");
        for (_, p) in self.files.iter().skip(1) {
            reason.push_str(&format!("; also looked in {}", p.display()));
        }
        IoError::format(OPENCV_YAML, self.path(), None, reason)
    }

    fn matrix(&self, key: &str) -> Result<&'a FsMatrix, IoError> {
        let (node, _) = self.get(key).ok_or_else(|| self.missing(key, "a matrix"))?;
        let m = node
            .as_matrix()
            .ok_or_else(|| self.bad(key, "not an opencv-matrix"))?;
        if m.channels != 1 {
            return Err(self.bad(key, format!("a {}-channel matrix", m.channels)));
        }
        if let Some(v) = m.data.iter().find(|v| !v.is_finite()) {
            return Err(self.bad(key, format!("non-finite value {v}")));
        }
        Ok(m)
    }

    fn fixed<const R: usize, const C: usize>(
        &self,
        key: &str,
    ) -> Result<nalgebra::SMatrix<f64, R, C>, IoError> {
        let m = self.matrix(key)?;
        if (m.rows, m.cols) != (R, C) {
            return Err(self.bad(key, format!("is {}×{}, expected {R}×{C}", m.rows, m.cols)));
        }
        Ok(nalgebra::SMatrix::<f64, R, C>::from_row_slice(&m.data))
    }

    fn vector(&self, key: &str) -> Result<&'a [f64], IoError> {
        let m = self.matrix(key)?;
        if m.rows != 1 && m.cols != 1 {
            return Err(self.bad(key, format!("is {}×{}, expected a vector", m.rows, m.cols)));
        }
        Ok(&m.data)
    }

    fn scalar(&self, key: &str) -> Option<&'a FsScalar> {
        self.get(key).and_then(|(n, _)| n.as_scalar())
    }

    fn pixels(&self, key: &str) -> Result<Option<u32>, IoError> {
        let Some(s) = self.scalar(key) else {
            return if self.has(key) {
                Err(self.bad(key, "not a number"))
            } else {
                Ok(None)
            };
        };
        s.as_i64()
            .and_then(|v| u32::try_from(v).ok())
            .filter(|&v| v > 0)
            .map(Some)
            .ok_or_else(|| self.bad(key, format!("`{}` is not a positive pixel count", s.text)))
    }
}

/// Builds a rig from parsed FileStorage maps (one file, or the `stereo_calib` pair), each with
/// the path named in errors.
///
/// # Errors
/// [`IoError::Format`] naming the file and key that is missing or wrong.
pub fn rig_from_opencv_storage(
    files: &[(&FsMap, &Path)],
    options: &OpenCvReadOptions,
) -> Result<Rig, IoError> {
    let keys = Keys { files };
    let (width, height) = image_size(&keys, options)?;
    let left_hint = model_hint(&keys, &["distortion_model", "model"])?;
    let right_hint = model_hint(&keys, &["right_distortion_model"])?.or(left_hint);
    let stereo_k1 = keys.first_of(&["M1", "K1"]);
    let (left, right) = match stereo_k1 {
        Some(k1) => {
            let left = camera(&keys, k1, "D1", width, height, left_hint)?;
            let right = match keys.first_of(&["M2", "K2"]) {
                Some(k2) => {
                    let rw = keys.pixels("right_image_width")?.unwrap_or(width);
                    let rh = keys.pixels("right_image_height")?.unwrap_or(height);
                    Some(camera(&keys, k2, "D2", rw, rh, right_hint)?)
                }
                None => None,
            };
            (left, right)
        }
        None if keys.has("camera_matrix") => (
            camera(
                &keys,
                "camera_matrix",
                "distortion_coefficients",
                width,
                height,
                left_hint,
            )?,
            None,
        ),
        None => {
            return Err(keys.missing(
                "M1",
                "expected the stereo keys M1 (or K1) … or one camera's camera_matrix",
            ));
        }
    };
    let metres = options.length_unit.metres_per_unit();
    let right_from_left = match right {
        Some(_) => Some(extrinsics(&keys, metres, options.length_unit)?),
        None => None,
    };
    let rect_keys = ["R1", "R2", "P1", "P2", "Q"];
    let rectification = match (right, keys.first_of(&rect_keys)) {
        (_, None) => None,
        (None, Some(k)) => {
            return Err(keys.bad(k, "rectification keys without a right camera (M2)"));
        }
        (Some(_), Some(_)) => Some(rectification(&keys, metres, width, height)?),
    };
    Ok(Rig {
        left,
        right,
        right_from_left,
        left_from_lidar: None,
        images_rectified: false,
        rectification,
        quality: RigQuality::default(),
    })
}

fn image_size(keys: &Keys<'_>, options: &OpenCvReadOptions) -> Result<(u32, u32), IoError> {
    if let (Some(w), Some(h)) = (keys.pixels("image_width")?, keys.pixels("image_height")?) {
        return Ok((w, h));
    }
    if let Some(key) = keys.first_of(&["imageSize", "image_size"]) {
        let values: Vec<f64> = match keys.get(key).map(|(n, _)| n) {
            Some(FsNode::Seq(items)) => items
                .iter()
                .filter_map(|n| n.as_scalar().and_then(FsScalar::as_f64))
                .collect(),
            Some(FsNode::Matrix(m)) => m.data.clone(),
            _ => Vec::new(),
        };
        return match values.as_slice() {
            [w, h]
                if *w >= 1.0
                    && *h >= 1.0
                    && *w <= f64::from(u32::MAX)
                    && *h <= f64::from(u32::MAX)
                    && w.fract() == 0.0
                    && h.fract() == 0.0 =>
            {
                Ok((*w as u32, *h as u32))
            }
            _ => Err(keys.bad(key, "expected [ width, height ] in pixels")),
        };
    }
    options.image_size_px.ok_or_else(|| {
        keys.missing(
            "image_width",
            "no image size in the file (image_width/image_height or imageSize); give it (command line: --image-size WxH)",
        )
    })
}

/// The model named by the first of `keys` present, or by the calibration sample's
/// `fisheye_model: 1`.
fn model_hint(keys: &Keys<'_>, names: &[&str]) -> Result<Option<ModelKind>, IoError> {
    if let Some(key) = keys.first_of(names) {
        let text = keys
            .scalar(key)
            .map(|s| s.text.as_str())
            .unwrap_or_default();
        return model_from_name(text)
            .map(Some)
            .ok_or_else(|| keys.bad(key, format!("unknown distortion model `{text}`")));
    }
    if names.first() == Some(&"distortion_model")
        && let Some(s) = keys.scalar("fisheye_model")
    {
        return Ok((s.as_i64() == Some(1)).then_some(ModelKind::Fisheye));
    }
    Ok(None)
}

/// A distortion model from its name in our files, OpenCV-side keys or ROS camera_info.
#[must_use]
pub fn model_from_name(name: &str) -> Option<ModelKind> {
    match name.trim() {
        "fisheye" | "equidistant" | "kannala-brandt" => Some(ModelKind::Fisheye),
        "brown-conrady" | "plumb_bob" | "radtan" => Some(ModelKind::BrownConrady),
        "rational" | "rational_polynomial" => Some(ModelKind::Rational),
        _ => None,
    }
}

/// The distortion for a coefficient list: the model when named, else by length (4/5 →
/// Brown–Conrady, 8 → rational, 12/14 → rational when the extra terms are zero).
///
/// # Errors
/// A sentence saying why the list fits no model.
pub fn distortion_from_coefficients(
    c: &[f64],
    hint: Option<ModelKind>,
) -> Result<Distortion, String> {
    let kind = match (hint, c.len()) {
        (Some(k), _) => k,
        (None, 4 | 5) => ModelKind::BrownConrady,
        (None, 8) => ModelKind::Rational,
        (None, 12 | 14) => {
            if c.iter().skip(8).any(|&x| x != 0.0) {
                return Err(format!(
                    "{} coefficients with nonzero thin-prism (s1..s4) or tilt (τx, τy) terms: not supported",
                    c.len()
                ));
            }
            ModelKind::Rational
        }
        (None, n) => {
            return Err(format!(
                "{n} distortion coefficients; expected 4 or 5 (Brown–Conrady), 8 (rational) or 4 with distortion_model: fisheye"
            ));
        }
    };
    Distortion::from_coefficients(kind, c).ok_or_else(|| {
        format!(
            "{} coefficients do not fit the {} model (it takes {})",
            c.len(),
            kind.name(),
            kind.coefficient_count()
        )
    })
}

/// A camera from a 3×3 `K` (no skew, last row `0 0 1`) and its distortion.
///
/// # Errors
/// A sentence saying what is wrong with `K`.
pub fn camera_from_k(
    k: &Matrix3<f64>,
    width: u32,
    height: u32,
    distortion: Distortion,
) -> Result<CameraModel, String> {
    let (fx, fy) = (k[(0, 0)], k[(1, 1)]);
    if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
        return Err(format!("focal lengths fx {fx}, fy {fy} are not positive"));
    }
    let off = [k[(1, 0)], k[(2, 0)], k[(2, 1)], k[(2, 2)] - 1.0];
    if off.iter().any(|v| v.abs() > 1e-9) {
        return Err(format!(
            "not a camera matrix: last row {} {} {} and K[1][0] {}, expected 0 0 1 and 0",
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)],
            k[(1, 0)]
        ));
    }
    if k[(0, 1)].abs() > 1e-9 * fx {
        return Err(format!("skew K[0][1] = {} is not supported", k[(0, 1)]));
    }
    Ok(CameraModel {
        width,
        height,
        fx_px: fx,
        fy_px: fy,
        cx_px: k[(0, 2)],
        cy_px: k[(1, 2)],
        distortion,
    })
}

fn camera(
    keys: &Keys<'_>,
    k_key: &str,
    d_key: &str,
    width: u32,
    height: u32,
    hint: Option<ModelKind>,
) -> Result<CameraModel, IoError> {
    let k = keys.fixed::<3, 3>(k_key)?;
    let d = keys.vector(d_key)?;
    let distortion = distortion_from_coefficients(d, hint).map_err(|r| keys.bad(d_key, r))?;
    camera_from_k(&k, width, height, distortion).map_err(|r| keys.bad(k_key, r))
}

fn extrinsics(
    keys: &Keys<'_>,
    metres: f64,
    unit: LengthUnit,
) -> Result<Transform<Right, Left>, IoError> {
    let t = keys.vector("T")?;
    let &[tx, ty, tz] = t else {
        return Err(keys.bad("T", format!("{} values, expected 3", t.len())));
    };
    let t_m = Vector3::new(tx, ty, tz) * metres;
    if unit == LengthUnit::Metres && t_m.norm() > MAX_BASELINE_M {
        return Err(keys.bad(
            "T",
            format!(
                "|T| = {:.4} read as metres is longer than {MAX_BASELINE_M} m; the file is probably in millimetres (command line: --length-unit mm)",
                t_m.norm()
            ),
        ));
    }
    let r = keys.matrix("R")?;
    match (r.rows, r.cols) {
        (3, 3) => {
            let m = Matrix3::from_row_slice(&r.data);
            Transform::from_matrix_checked(&m, t_m, FILE_ROTATION_TOL)
                .map_err(|e| keys.bad("R", e.to_string()))
        }
        // A Rodrigues vector, as `cv2.Rodrigues` gives it.
        (3, 1) | (1, 3) => Ok(Transform::from_rodrigues(
            Vector3::from_row_slice(&r.data),
            t_m,
        )),
        (rows, cols) => Err(keys.bad("R", format!("is {rows}×{cols}, expected 3×3 or a 3-vector"))),
    }
}

fn rotation(keys: &Keys<'_>, key: &str) -> Result<Matrix3<f64>, IoError> {
    let m = keys.fixed::<3, 3>(key)?;
    let r = rotation_from_matrix_checked(&m, FILE_ROTATION_TOL)
        .map_err(|e| keys.bad(key, e.to_string()))?;
    Ok(*r.matrix())
}

fn rectification(
    keys: &Keys<'_>,
    metres: f64,
    width: u32,
    height: u32,
) -> Result<Rectification, IoError> {
    let r1 = rotation(keys, "R1")?;
    let r2 = rotation(keys, "R2")?;
    let mut p1 = keys.fixed::<3, 4>("P1")?;
    let mut p2 = keys.fixed::<3, 4>("P2")?;
    for p in [&mut p1, &mut p2] {
        for row in 0..3 {
            p[(row, 3)] *= metres;
        }
    }
    let q = if keys.has("Q") {
        let mut q = keys.fixed::<4, 4>("Q")?;
        // Q's last row carries 1/T: scaling T by `metres` divides it.
        for col in 0..4 {
            q[(3, col)] /= metres;
        }
        q
    } else {
        q_from_projections(&p1, &p2)
            .ok_or_else(|| keys.bad("P2", "P1/P2 give a zero baseline; cannot build Q"))?
    };
    let alpha = match keys.scalar("rectification_alpha") {
        Some(s) => s
            .as_f64()
            .filter(|a| a.is_finite())
            .ok_or_else(|| keys.bad("rectification_alpha", "not a number"))?,
        None => 0.0,
    };
    Ok(Rectification {
        alpha,
        width: keys.pixels("rectified_image_width")?.unwrap_or(width),
        height: keys.pixels("rectified_image_height")?.unwrap_or(height),
        r1,
        r2,
        p1,
        p2,
        q,
    })
}

fn matrix_node<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> FsNode {
    let data: Vec<f64> = (0..R)
        .flat_map(|r| (0..C).map(move |c| m[(r, c)]))
        .collect();
    FsNode::Matrix(FsMatrix {
        rows: R,
        cols: C,
        channels: 1,
        depth: 'd',
        data,
    })
}

fn row_vector(values: &[f64]) -> FsNode {
    FsNode::Matrix(FsMatrix {
        rows: 1,
        cols: values.len(),
        channels: 1,
        depth: 'd',
        data: values.to_vec(),
    })
}

fn int(v: u32) -> FsNode {
    FsNode::Scalar(FsScalar::plain(v.to_string()))
}

/// The FileStorage keys of a rig (translations in metres). A left-only rig is written with the
/// calibration sample's single-camera keys. `left_from_lidar` and the quality block have no
/// OpenCV keys and are not written.
#[must_use]
pub fn opencv_storage_from_rig(rig: &Rig) -> FsMap {
    let mut m = FsMap::default();
    let left = &rig.left;
    m.insert("image_width", int(left.width));
    m.insert("image_height", int(left.height));
    if left.kind() == ModelKind::Fisheye {
        m.insert(
            "distortion_model",
            FsNode::Scalar(FsScalar::plain("fisheye")),
        );
    }
    let Some(right) = &rig.right else {
        m.insert("camera_matrix", matrix_node(&left.k_matrix()));
        m.insert(
            "distortion_coefficients",
            row_vector(&left.distortion.coefficients()),
        );
        return m;
    };
    if (right.width, right.height) != (left.width, left.height) {
        m.insert("right_image_width", int(right.width));
        m.insert("right_image_height", int(right.height));
    }
    if right.kind() != left.kind()
        && (right.kind() == ModelKind::Fisheye || left.kind() == ModelKind::Fisheye)
    {
        m.insert(
            "right_distortion_model",
            FsNode::Scalar(FsScalar::plain(right.kind().name())),
        );
    }
    m.insert("M1", matrix_node(&left.k_matrix()));
    m.insert("D1", row_vector(&left.distortion.coefficients()));
    m.insert("M2", matrix_node(&right.k_matrix()));
    m.insert("D2", row_vector(&right.distortion.coefficients()));
    if let Some(t) = &rig.right_from_left {
        m.insert("R", matrix_node(t.rotation().matrix()));
        m.insert("T", matrix_node(&t.translation_m()));
    }
    if let Some(r) = &rig.rectification {
        m.insert("R1", matrix_node(&r.r1));
        m.insert("R2", matrix_node(&r.r2));
        m.insert("P1", matrix_node(&r.p1));
        m.insert("P2", matrix_node(&r.p2));
        m.insert("Q", matrix_node(&r.q));
        if r.alpha != 0.0 {
            m.insert(
                "rectification_alpha",
                FsNode::Scalar(FsScalar::plain(
                    crate::io::calib::opencv_yaml_write::format_opencv_double(r.alpha),
                )),
            );
        }
        if (r.width, r.height) != (left.width, left.height) {
            m.insert("rectified_image_width", int(r.width));
            m.insert("rectified_image_height", int(r.height));
        }
    }
    m
}

/// The OpenCV FileStorage YAML of a rig, byte-compatible with `cv2.FileStorage`.
#[must_use]
pub fn opencv_yaml_from_rig(rig: &Rig) -> String {
    opencv_yaml_from_storage(&opencv_storage_from_rig(rig))
}

/// Writes a rig as OpenCV FileStorage YAML (atomically). A `.xml` path is refused: only YAML
/// is written.
///
/// # Errors
/// [`IoError::Unrepresentable`] for a `.xml` path, [`IoError::Os`] when the write fails.
pub fn write_opencv_rig(path: &Path, rig: &Rig) -> Result<(), IoError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
    {
        return Err(IoError::Unrepresentable {
            format: "OpenCV XML",
            reason: "only OpenCV FileStorage YAML is written; use a .yml or .yaml name".into(),
            path: path.to_path_buf(),
        });
    }
    write_atomic(path, opencv_yaml_from_rig(rig).as_bytes())
}
