//! `rig.json` (schema `lidarstereo/rig/v1`): the rig file, its serde types and the conversion
//! to and from [`Rig`].

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::{
    CameraModel, Distortion, MAX_MAP_PIXELS, ModelKind, Rectification, Rig, RigQuality,
    map_size_fits,
};
use crate::geom::rotation::FILE_ROTATION_TOL;
use crate::geom::{Frame, Transform};
use crate::io::IoError;
use crate::io::provenance::Provenance;

/// The schema id of rig files.
pub const RIG_SCHEMA: &str = "lidarstereo/rig/v1";
const FORMAT: &str = "rig.json";
/// Largest image side accepted in a rig (pixels).
const MAX_SIDE_PX: u32 = 1 << 16;
/// Focal lengths accepted, pixels: below 1 px a pixel spans more than a radian; 10^6 px is a
/// 65536-px image seeing 3.7°, narrower than any lens this tool serves.
const MIN_FOCAL_PX: f64 = 1.0;
const MAX_FOCAL_PX: f64 = 1e6;
/// How far outside the image the principal point may lie, in image sizes (a decentred or
/// cropped sensor stays well within one).
const PRINCIPAL_POINT_REACH: f64 = 10.0;
/// Shortest stereo baseline accepted, metres (a rig's cameras are at least this far apart).
const MIN_BASELINE_M: f64 = 1e-3;

/// The rig file as written on disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigFile {
    /// Always `lidarstereo/rig/v1`.
    pub schema: String,
    /// Who wrote the file and from what; absent in hand-written rigs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// Free-text notes on where the numbers came from and what was changed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// The cameras.
    pub cameras: CamerasFile,
    /// Pose of the left camera in the right camera's frame (OpenCV's stereo `R, T`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_from_left: Option<TransformFile>,
    /// Pose of the LiDAR in the left camera's frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_from_lidar: Option<TransformFile>,
    /// True when the images are already rectified (no remap is applied).
    #[serde(default)]
    pub images_rectified: bool,
    /// Stereo rectification as OpenCV's `stereoRectify` defines it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rectification: Option<RectificationFile>,
    /// Calibration quality figures (RMS, per-view residuals, standard deviations).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub quality: BTreeMap<String, serde_json::Value>,
}

/// The rig's cameras.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CamerasFile {
    /// The left (reference) camera.
    pub left: CameraFile,
    /// The right camera, absent for a left-only rig.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<CameraFile>,
}

/// One camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The lens model.
    pub model: ModelKind,
    /// Focal length x, pixels.
    pub fx_px: f64,
    /// Focal length y, pixels.
    pub fy_px: f64,
    /// Principal point x, pixels (pixel centres at integers).
    pub cx_px: f64,
    /// Principal point y, pixels.
    pub cy_px: f64,
    /// Coefficients in OpenCV's order for the model: `k1 k2 p1 p2 k3`, `k1 k2 p1 p2 k3 k4 k5 k6`
    /// or fisheye `k1 k2 k3 k4`.
    pub distortion: Vec<f64>,
}

/// A rigid transform `dst_from_src`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransformFile {
    /// 3×3 rotation, as rows.
    pub rotation: [[f64; 3]; 3],
    /// Translation, metres.
    pub translation_m: [f64; 3],
}

/// Rectification block: OpenCV's `stereoRectify` outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RectificationFile {
    /// OpenCV's free scaling parameter.
    pub alpha: f64,
    /// Rectified image width, pixels.
    pub width: u32,
    /// Rectified image height, pixels.
    pub height: u32,
    /// `left_rect_from_left`, rows.
    #[serde(rename = "R1")]
    pub r1: [[f64; 3]; 3],
    /// `right_rect_from_right`, rows.
    #[serde(rename = "R2")]
    pub r2: [[f64; 3]; 3],
    /// Rectified left projection, 3×4 rows.
    #[serde(rename = "P1")]
    pub p1: [[f64; 4]; 3],
    /// Rectified right projection, 3×4 rows.
    #[serde(rename = "P2")]
    pub p2: [[f64; 4]; 3],
    /// Disparity-to-depth matrix, 4×4 rows.
    #[serde(rename = "Q")]
    pub q: [[f64; 4]; 4],
}

fn rows3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
fn rows34(m: &Matrix3x4<f64>) -> [[f64; 4]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
fn rows44(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

impl CameraFile {
    fn from_model(c: &CameraModel) -> Self {
        Self {
            width: c.width,
            height: c.height,
            model: c.kind(),
            fx_px: c.fx_px,
            fy_px: c.fy_px,
            cx_px: c.cx_px,
            cy_px: c.cy_px,
            distortion: c.distortion.coefficients(),
        }
    }

    fn to_model(&self, which: &str) -> Result<CameraModel, String> {
        if self.width == 0
            || self.height == 0
            || self.width > MAX_SIDE_PX
            || self.height > MAX_SIDE_PX
            || !map_size_fits(self.width, self.height)
        {
            return Err(format!(
                "cameras.{which}: image size {}x{} is outside 1..={MAX_SIDE_PX} per side or \
                 over {MAX_MAP_PIXELS} pixels",
                self.width, self.height
            ));
        }
        for (name, v) in [("fx_px", self.fx_px), ("fy_px", self.fy_px)] {
            if !(v.is_finite() && (MIN_FOCAL_PX..=MAX_FOCAL_PX).contains(&v)) {
                return Err(format!(
                    "cameras.{which}.{name} must be in {MIN_FOCAL_PX}..={MAX_FOCAL_PX} px, got {v}"
                ));
            }
        }
        for (name, v, side) in [
            ("cx_px", self.cx_px, self.width),
            ("cy_px", self.cy_px, self.height),
        ] {
            let reach = PRINCIPAL_POINT_REACH * f64::from(side);
            if !(v.is_finite() && v.abs() <= reach) {
                return Err(format!(
                    "cameras.{which}.{name} must be within ±{reach} px \
                     ({PRINCIPAL_POINT_REACH} image sizes), got {v}"
                ));
            }
        }
        // rig.json lists exactly the model's coefficients (OpenCV files may give fewer).
        let exact = self.distortion.len() == self.model.coefficient_count();
        let distortion = Distortion::from_coefficients(self.model, &self.distortion)
            .filter(|_| exact)
            .ok_or_else(|| {
                format!(
                    "cameras.{which}.distortion: {} coefficients do not fit model {} (expects {})",
                    self.distortion.len(),
                    self.model.name(),
                    self.model.coefficient_count()
                )
            })?;
        Ok(CameraModel {
            width: self.width,
            height: self.height,
            fx_px: self.fx_px,
            fy_px: self.fy_px,
            cx_px: self.cx_px,
            cy_px: self.cy_px,
            distortion,
        })
    }
}

impl TransformFile {
    fn from_transform<A: Frame, B: Frame>(t: &Transform<A, B>) -> Self {
        let tr = t.translation_m();
        Self {
            rotation: rows3(t.rotation().matrix()),
            translation_m: [tr.x, tr.y, tr.z],
        }
    }

    fn to_transform<A: Frame, B: Frame>(&self, key: &str) -> Result<Transform<A, B>, String> {
        let r = Matrix3::from_fn(|i, j| self.rotation[i][j]);
        let t = Vector3::from(self.translation_m);
        if t.iter().any(|x| !x.is_finite()) {
            return Err(format!("{key}.translation_m is not finite"));
        }
        Transform::from_matrix_checked(&r, t, FILE_ROTATION_TOL)
            .map_err(|e| format!("{key}.rotation: {e}"))
    }
}

impl RigFile {
    /// The file form of a rig, with optional provenance and notes.
    #[must_use]
    pub fn from_rig(rig: &Rig, provenance: Option<Provenance>, notes: Vec<String>) -> Self {
        Self {
            schema: RIG_SCHEMA.to_owned(),
            provenance,
            notes,
            cameras: CamerasFile {
                left: CameraFile::from_model(&rig.left),
                right: rig.right.as_ref().map(CameraFile::from_model),
            },
            right_from_left: rig
                .right_from_left
                .as_ref()
                .map(TransformFile::from_transform),
            left_from_lidar: rig
                .left_from_lidar
                .as_ref()
                .map(TransformFile::from_transform),
            images_rectified: rig.images_rectified,
            rectification: rig.rectification.as_ref().map(|r| RectificationFile {
                alpha: r.alpha,
                width: r.width,
                height: r.height,
                r1: rows3(&r.r1),
                r2: rows3(&r.r2),
                p1: rows34(&r.p1),
                p2: rows34(&r.p2),
                q: rows44(&r.q),
            }),
            quality: rig.quality.entries.clone(),
        }
    }

    /// The rig this file describes, after checking every value.
    ///
    /// # Errors
    /// A message naming the offending key: wrong schema id, sizes out of range, non-positive
    /// focal lengths, a distortion list that does not fit the model, a rotation that is not one,
    /// a right camera without `right_from_left`, non-finite rectification values.
    pub fn to_rig(&self) -> Result<Rig, String> {
        if self.schema != RIG_SCHEMA {
            return Err(format!(
                "schema is \"{}\", expected \"{RIG_SCHEMA}\"",
                self.schema
            ));
        }
        let left = self.cameras.left.to_model("left")?;
        let right = self
            .cameras
            .right
            .as_ref()
            .map(|c| c.to_model("right"))
            .transpose()?;
        let right_from_left = self
            .right_from_left
            .as_ref()
            .map(|t| t.to_transform("right_from_left"))
            .transpose()?;
        if let Some(t) = &right_from_left {
            let b = t.translation_m().norm();
            let max = crate::io::MAX_BASELINE_M;
            if !(MIN_BASELINE_M..=max).contains(&b) {
                return Err(format!(
                    "right_from_left.translation_m: baseline {b} m is outside {MIN_BASELINE_M}..={max} m"
                ));
            }
        }
        if right.is_some() != right_from_left.is_some() {
            return Err("cameras.right and right_from_left must be given together".to_owned());
        }
        let left_from_lidar = self
            .left_from_lidar
            .as_ref()
            .map(|t| t.to_transform("left_from_lidar"))
            .transpose()?;
        let rectification = self
            .rectification
            .as_ref()
            .map(rectification_from_file)
            .transpose()?;
        Ok(Rig {
            left,
            right,
            right_from_left,
            left_from_lidar,
            images_rectified: self.images_rectified,
            rectification,
            quality: RigQuality {
                entries: self.quality.clone(),
            },
        })
    }
}

fn rectification_from_file(r: &RectificationFile) -> Result<Rectification, String> {
    let flat =
        r.r1.iter()
            .chain(&r.r2)
            .flatten()
            .chain(r.p1.iter().chain(&r.p2).flatten())
            .chain(r.q.iter().flatten());
    if !r.alpha.is_finite() || flat.into_iter().any(|x| !x.is_finite()) {
        return Err("rectification has a non-finite value".to_owned());
    }
    if r.width > MAX_SIDE_PX || r.height > MAX_SIDE_PX || !map_size_fits(r.width, r.height) {
        return Err(format!(
            "rectification size {}x{} is outside 1..={MAX_SIDE_PX} per side or over \
             {MAX_MAP_PIXELS} pixels",
            r.width, r.height
        ));
    }
    if r.p1[0][0] <= 0.0 || r.p2[0][0] <= 0.0 {
        return Err("rectification P1/P2 focal length must be positive".to_owned());
    }
    Ok(Rectification {
        alpha: r.alpha,
        width: r.width,
        height: r.height,
        r1: Matrix3::from_fn(|i, j| r.r1[i][j]),
        r2: Matrix3::from_fn(|i, j| r.r2[i][j]),
        p1: Matrix3x4::from_fn(|i, j| r.p1[i][j]),
        p2: Matrix3x4::from_fn(|i, j| r.p2[i][j]),
        q: Matrix4::from_fn(|i, j| r.q[i][j]),
    })
}

/// Parses `rig.json` bytes; `path` is only used in errors.
///
/// # Errors
/// [`IoError::Format`] with the JSON line/column or the offending key.
pub fn rig_from_json(bytes: &[u8], path: &Path) -> Result<(Rig, RigFile), IoError> {
    let file: RigFile = serde_json::from_slice(bytes).map_err(|e| {
        IoError::format(
            FORMAT,
            path,
            Some(format!("line {} column {}", e.line(), e.column())),
            e.to_string(),
        )
    })?;
    let rig = file
        .to_rig()
        .map_err(|reason| IoError::format(FORMAT, path, None, reason))?;
    Ok((rig, file))
}

/// Reads and checks a `rig.json`.
///
/// # Errors
/// [`IoError`] when the file cannot be read or is not a valid rig.
pub fn read_rig(path: &Path) -> Result<Rig, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    rig_from_json(&bytes, path).map(|(rig, _)| rig)
}

/// The JSON text of a rig file (pretty, deterministic, trailing newline).
#[must_use]
pub fn rig_to_json(file: &RigFile) -> String {
    // Serialising plain data structs with string keys cannot fail.
    let mut s = serde_json::to_string_pretty(file).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes a rig file atomically, after checking that it reads back: a rig [`read_rig`] would
/// refuse (an image size over the bound, a non-finite value) is not written.
///
/// # Errors
/// [`IoError::Unrepresentable`] naming the offending key when the rig would not read back;
/// [`IoError::Os`] when the file cannot be written.
pub fn write_rig(path: &Path, rig: &Rig, provenance: Option<Provenance>) -> Result<(), IoError> {
    let file = RigFile::from_rig(rig, provenance, Vec::new());
    file.to_rig().map_err(|reason| IoError::Unrepresentable {
        format: FORMAT,
        reason,
        path: path.to_path_buf(),
    })?;
    crate::io::write_atomic(path, rig_to_json(&file).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Left, Lidar, Right};
    use nalgebra::Rotation3;

    fn sample_rig() -> Rig {
        let mut left = CameraModel::pinhole(1280, 720, 700.0, 701.0, 640.5, 360.25);
        left.distortion = Distortion::Rational {
            k_num: [-0.1, 0.01, 0.001],
            k_den: [0.02, 0.0, -0.003],
            p: [1e-4, -2e-4],
        };
        let mut right = left;
        right.distortion = Distortion::Fisheye {
            k: [0.1, -0.02, 0.003, -0.0004],
        };
        Rig {
            left,
            right: Some(right),
            right_from_left: Some(Transform::<Right, Left>::new(
                Rotation3::from_euler_angles(0.01, -0.02, 0.003),
                Vector3::new(-0.12, 0.001, 0.002),
            )),
            left_from_lidar: Some(Transform::<Left, Lidar>::new(
                Rotation3::from_euler_angles(-1.5, 0.01, -1.57),
                Vector3::new(0.05, 0.06, -0.004),
            )),
            images_rectified: false,
            rectification: None,
            quality: RigQuality::default(),
        }
    }

    #[test]
    fn round_trips_exactly() {
        let rig = sample_rig();
        let json = rig_to_json(&RigFile::from_rig(&rig, None, vec!["a note".into()]));
        let (back, file) = rig_from_json(json.as_bytes(), Path::new("x.json")).unwrap();
        assert_eq!(file.notes, vec!["a note".to_owned()]);
        assert_eq!(back.left, rig.left);
        assert_eq!(back.right, rig.right);
        assert_eq!(back.right_from_left, rig.right_from_left);
        assert_eq!(back.left_from_lidar, rig.left_from_lidar);
        // Writing again gives the same bytes.
        let json2 = rig_to_json(&RigFile::from_rig(&back, None, vec!["a note".into()]));
        assert_eq!(json, json2);
    }

    #[test]
    fn bad_values_name_the_key() {
        let rig = sample_rig();
        let mut file = RigFile::from_rig(&rig, None, vec![]);
        file.cameras.left.distortion.pop();
        assert!(
            file.to_rig()
                .unwrap_err()
                .contains("cameras.left.distortion")
        );
        let mut file = RigFile::from_rig(&rig, None, vec![]);
        file.cameras.left.fx_px = -1.0;
        assert!(file.to_rig().unwrap_err().contains("fx_px"));
        let mut file = RigFile::from_rig(&rig, None, vec![]);
        file.right_from_left = None;
        assert!(file.to_rig().unwrap_err().contains("together"));
        let mut file = RigFile::from_rig(&rig, None, vec![]);
        if let Some(t) = file.left_from_lidar.as_mut() {
            t.rotation[0][0] = 2.0;
        }
        assert!(
            file.to_rig()
                .unwrap_err()
                .contains("left_from_lidar.rotation")
        );
        let mut file = RigFile::from_rig(&rig, None, vec![]);
        file.schema = "lidarstereo/rig/v2".into();
        assert!(file.to_rig().unwrap_err().contains("schema"));
    }

    #[test]
    fn syntax_errors_give_the_line() {
        let err = rig_from_json(b"{\n \"schema\": 3,\n}", Path::new("r.json")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("line 2") && msg.ends_with("r.json"), "{msg}");
    }

    #[test]
    fn truncation_at_every_byte_is_an_error_not_a_panic() {
        let json = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/calib/zed2i-mid70.json"
        ))
        .unwrap();
        rig_from_json(&json, Path::new("zed.json")).unwrap();
        for n in 0..json.len() - 1 {
            assert!(
                rig_from_json(&json[..n], Path::new("zed.json")).is_err(),
                "prefix {n} accepted"
            );
        }
    }

    proptest::proptest! {
        #[test]
        fn corruption_never_panics(pos in 0usize..4000, byte in proptest::num::u8::ANY) {
            let mut json = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/calib/zed2i-mid70.json")).unwrap();
            let i = pos % json.len();
            json[i] = byte;
            let _ = rig_from_json(&json, Path::new("zed.json"));
        }
    }
}
