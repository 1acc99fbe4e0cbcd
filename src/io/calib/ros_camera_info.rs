//! ROS `camera_info` YAML, as `camera_calibration_parsers` and `camera_calibration` (`ost.yaml`)
//! write it: `image_width`, `image_height`, `camera_name`, `camera_matrix`,
//! `distortion_model`, `distortion_coefficients`, `rectification_matrix`, `projection_matrix`
//! (each matrix a `rows cols data` map).
//!
//! Read with the FileStorage YAML reader: the files use the same YAML subset, and ROS 1's
//! older `camera_calibration_parsers` wrote them with `cvWrite` (`%YAML:1.0`, `!!opencv-matrix`),
//! which is read too.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix3x4, SMatrix};

use crate::io::IoError;
use crate::io::calib::opencv_nodes::{FsMap, FsMatrix, FsNode};
use crate::io::calib::opencv_storage::read_calibration_text;
use crate::io::calib::opencv_yaml_parse::parse_opencv_yaml;

/// Format name used in errors.
pub const ROS_CAMERA_INFO: &str = "ROS camera_info YAML";

/// One camera's `camera_info`, as in the file. Lengths in `P` are metres (ROS convention).
#[derive(Clone, Debug, PartialEq)]
pub struct RosCameraInfo {
    /// The file it was read from (named in conversion errors); empty when built in memory.
    pub source: PathBuf,
    /// `camera_name` (empty when absent).
    pub camera_name: String,
    /// `image_width`, pixels.
    pub width: u32,
    /// `image_height`, pixels.
    pub height: u32,
    /// `camera_matrix` K.
    pub k: Matrix3<f64>,
    /// `distortion_model` (`plumb_bob` when absent, as `camera_calibration_parsers` assumes).
    pub distortion_model: String,
    /// `distortion_coefficients` D.
    pub d: Vec<f64>,
    /// `rectification_matrix` R (identity when absent).
    pub r: Matrix3<f64>,
    /// `projection_matrix` P (`[K | 0]` when absent).
    pub p: Matrix3x4<f64>,
}

/// Reads a camera_info YAML file.
///
/// # Errors
/// [`IoError`] naming the file and the missing or bad key.
pub fn read_ros_camera_info(path: &Path) -> Result<RosCameraInfo, IoError> {
    let text = read_calibration_text(path, ROS_CAMERA_INFO)?;
    parse_ros_camera_info(&text, path)
}

/// Parses camera_info YAML text; `path` is named in errors and kept as `source`.
///
/// # Errors
/// [`IoError::Format`] naming the key that is missing or wrong.
pub fn parse_ros_camera_info(text: &str, path: &Path) -> Result<RosCameraInfo, IoError> {
    let map = parse_opencv_yaml(text, path)?;
    let bad = |key: &str, reason: String| {
        IoError::format(ROS_CAMERA_INFO, path, Some(format!("key {key}")), reason)
    };
    let pixels = |key: &str| -> Result<u32, IoError> {
        let s = map
            .get(key)
            .and_then(FsNode::as_scalar)
            .ok_or_else(|| bad(key, "missing".into()))?;
        s.as_i64()
            .and_then(|v| u32::try_from(v).ok())
            .filter(|&v| v > 0)
            .ok_or_else(|| bad(key, format!("`{}` is not a positive pixel count", s.text)))
    };
    let width = pixels("image_width")?;
    let height = pixels("image_height")?;
    let text_of = |key: &str| {
        map.get(key)
            .and_then(FsNode::as_scalar)
            .map(|s| s.text.clone())
    };
    let k = fixed::<3, 3>(&map, "camera_matrix", path)?
        .ok_or_else(|| bad("camera_matrix", "missing".into()))?;
    let d = match matrix(&map, "distortion_coefficients", path)? {
        Some(m) if m.rows <= 1 || m.cols <= 1 => m.data,
        Some(m) => {
            return Err(bad(
                "distortion_coefficients",
                format!("is {}×{}, expected a vector", m.rows, m.cols),
            ));
        }
        None => Vec::new(),
    };
    let r = fixed::<3, 3>(&map, "rectification_matrix", path)?.unwrap_or_else(Matrix3::identity);
    let p =
        fixed::<3, 4>(&map, "projection_matrix", path)?.unwrap_or_else(|| k.insert_column(3, 0.0));
    Ok(RosCameraInfo {
        source: path.to_path_buf(),
        camera_name: text_of("camera_name").unwrap_or_default(),
        width,
        height,
        k,
        distortion_model: text_of("distortion_model")
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "plumb_bob".into()),
        d,
        r,
        p,
    })
}

/// A `rows cols data` map (or a legacy `!!opencv-matrix`) under `key`, if present.
fn matrix(map: &FsMap, key: &str, path: &Path) -> Result<Option<FsMatrix>, IoError> {
    let m = match map.get(key) {
        None => return Ok(None),
        Some(FsNode::Matrix(m)) => m.clone(),
        Some(FsNode::Map(m)) => FsMatrix::from_map(m, ROS_CAMERA_INFO, key, path, Some("d"))?,
        Some(_) => {
            return Err(IoError::format(
                ROS_CAMERA_INFO,
                path,
                Some(format!("key {key}")),
                "expected a map of rows, cols and data",
            ));
        }
    };
    if let Some(v) = m.data.iter().find(|v| !v.is_finite()) {
        return Err(IoError::format(
            ROS_CAMERA_INFO,
            path,
            Some(format!("key {key}")),
            format!("non-finite value {v}"),
        ));
    }
    Ok(Some(m))
}

fn fixed<const R: usize, const C: usize>(
    map: &FsMap,
    key: &str,
    path: &Path,
) -> Result<Option<SMatrix<f64, R, C>>, IoError> {
    let Some(m) = matrix(map, key, path)? else {
        return Ok(None);
    };
    if (m.rows, m.cols, m.channels) != (R, C, 1) {
        return Err(IoError::format(
            ROS_CAMERA_INFO,
            path,
            Some(format!("key {key}")),
            format!("is {}×{}, expected {R}×{C}", m.rows, m.cols),
        ));
    }
    Ok(Some(SMatrix::<f64, R, C>::from_row_slice(&m.data)))
}

/// A number as YAML 1.1 and 1.2 readers (PyYAML, yaml-cpp) both read as a float, with the
/// fewest digits that give the same double back: always a `.`, an exponent with its sign.
#[must_use]
pub fn ros_number(v: f64) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            ".nan".into()
        } else if v > 0.0 {
            ".inf".into()
        } else {
            "-.inf".into()
        };
    }
    let sci = format!("{v:e}");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci.as_str(), "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-5..16).contains(&exp) {
        let s = format!("{v}");
        if s.contains('.') { s } else { format!("{s}.0") }
    } else {
        let m = if mantissa.contains('.') {
            mantissa.to_string()
        } else {
            format!("{mantissa}.0")
        };
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{m}e{sign}{:02}", exp.unsigned_abs())
    }
}

fn write_matrix(out: &mut String, key: &str, rows: usize, cols: usize, data: &[f64]) {
    let values: Vec<String> = data.iter().map(|&v| ros_number(v)).collect();
    let _ = writeln!(
        out,
        "{key}:\n  rows: {rows}\n  cols: {cols}\n  data: [{}]",
        values.join(", ")
    );
}

/// A camera name as a plain YAML scalar when safe, else double-quoted.
fn yaml_name(name: &str) -> String {
    let plain = !name.is_empty()
        && name
            .bytes()
            .all(|c| c.is_ascii_alphanumeric() || b"_-/.".contains(&c))
        && name.bytes().next().is_some_and(|c| c.is_ascii_alphabetic());
    if plain {
        name.to_string()
    } else {
        let mut s = String::from("\"");
        for ch in name.chars() {
            match ch {
                '"' => s.push_str("\\\""),
                '\\' => s.push_str("\\\\"),
                '\n' => s.push_str("\\n"),
                c if c.is_control() => {
                    let _ = write!(s, "\\u{:04x}", u32::from(c));
                }
                c => s.push(c),
            }
        }
        s.push('"');
        s
    }
}

/// The camera_info YAML text, in `ost.yaml`'s key order and layout, at full precision.
#[must_use]
pub fn ros_camera_info_yaml(info: &RosCameraInfo) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "image_width: {}", info.width);
    let _ = writeln!(out, "image_height: {}", info.height);
    let _ = writeln!(out, "camera_name: {}", yaml_name(&info.camera_name));
    let row_major = |m: &[f64], rows: usize, cols: usize| -> Vec<f64> {
        (0..rows)
            .flat_map(|r| (0..cols).filter_map(move |c| m.get(c * rows + r).copied()))
            .collect()
    };
    write_matrix(
        &mut out,
        "camera_matrix",
        3,
        3,
        &row_major(info.k.as_slice(), 3, 3),
    );
    let _ = writeln!(
        out,
        "distortion_model: {}",
        yaml_name(&info.distortion_model)
    );
    write_matrix(
        &mut out,
        "distortion_coefficients",
        1,
        info.d.len(),
        &info.d,
    );
    write_matrix(
        &mut out,
        "rectification_matrix",
        3,
        3,
        &row_major(info.r.as_slice(), 3, 3),
    );
    write_matrix(
        &mut out,
        "projection_matrix",
        3,
        4,
        &row_major(info.p.as_slice(), 3, 4),
    );
    out
}

/// Whether `bytes` look like a camera_info YAML file: `camera_matrix` and `projection_matrix`
/// keys in the first 16 kB (OpenCV's own single-camera files have `camera_matrix` but never
/// `projection_matrix`). Legacy ROS files in FileStorage format also satisfy
/// [`crate::io::looks_like_opencv_storage`]: test this one first.
#[must_use]
pub fn looks_like_ros_camera_info(bytes: &[u8]) -> bool {
    let head = bytes.get(..bytes.len().min(16384)).unwrap_or(bytes);
    let head = String::from_utf8_lossy(head);
    let has_key = |k: &str| {
        head.lines().any(|l| {
            l.trim_start()
                .strip_prefix(k)
                .is_some_and(|rest| rest.trim_start().starts_with(':'))
        })
    };
    has_key("camera_matrix") && has_key("projection_matrix") && has_key("image_width")
}
