//! OpenCV `cv::FileStorage` documents: the node tree shared by the YAML and XML readers and the
//! YAML writer. The parsers depend on it, not it on them.
//!
//! Only what calibration files use is modelled: scalars, sequences, maps and `opencv-matrix`
//! nodes (`rows`, `cols`, `dt`, `data`). `opencv-nd-matrix` and base64 (`!!binary`) data are
//! refused with an error that says so.

use std::path::Path;

use crate::io::IoError;

/// Format name used in errors about OpenCV FileStorage YAML.
pub const OPENCV_YAML: &str = "OpenCV YAML";
/// Format name used in errors about OpenCV FileStorage XML.
pub const OPENCV_XML: &str = "OpenCV XML";

/// The deepest nesting of sequences and maps accepted (OpenCV's own files nest 2–3 levels).
pub const MAX_NESTING: usize = 64;

/// A scalar exactly as written, typed on access (OpenCV types plain scalars by their spelling).
#[derive(Clone, Debug, PartialEq)]
pub struct FsScalar {
    /// The text, unquoted and unescaped.
    pub text: String,
    /// Whether it was quoted (a quoted scalar is always a string).
    pub quoted: bool,
}

impl FsScalar {
    /// A plain (unquoted) scalar.
    #[must_use]
    pub fn plain(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            quoted: false,
        }
    }

    /// A string scalar (written quoted when OpenCV would quote it).
    #[must_use]
    pub fn string(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            quoted: true,
        }
    }

    /// The value as a number: integers, reals and YAML's `.nan`, `.inf`, `-.inf`.
    #[must_use]
    pub fn as_f64(&self) -> Option<f64> {
        if self.quoted {
            return None;
        }
        parse_number(&self.text)
    }

    /// The value as an integer (a decimal integer without fraction or exponent).
    #[must_use]
    pub fn as_i64(&self) -> Option<i64> {
        if self.quoted {
            return None;
        }
        let t = self.text.trim();
        let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        t.parse().ok()
    }
}

/// Parses a number as OpenCV and YAML spell them: `12`, `-0.5`, `0.`, `1e+20`, `.5`, `.Nan`,
/// `.Inf`, `-.Inf`. Words (`nan`, `inf`, `infinity`) are strings, as in OpenCV.
#[must_use]
pub fn parse_number(text: &str) -> Option<f64> {
    let t = text.trim();
    let (sign, body) = match t.as_bytes().first() {
        Some(b'-') => (-1.0, t.get(1..)?),
        Some(b'+') => (1.0, t.get(1..)?),
        _ => (1.0, t),
    };
    match body {
        ".nan" | ".NaN" | ".Nan" | ".NAN" => return Some(f64::NAN),
        ".inf" | ".Inf" | ".INF" => return Some(sign * f64::INFINITY),
        _ => {}
    }
    let first = *body.as_bytes().first()?;
    let mut digits = 0usize;
    for b in body.bytes() {
        match b {
            b'0'..=b'9' => digits += 1,
            b'.' | b'e' | b'E' | b'+' | b'-' => {}
            _ => return None,
        }
    }
    if digits == 0 || !(first.is_ascii_digit() || first == b'.') {
        return None;
    }
    body.parse::<f64>().ok().map(|v| sign * v)
}

/// An `opencv-matrix` node: `rows × cols` elements of `channels` values each, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct FsMatrix {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Values per element (the count in `dt: "2f"`; 1 for `dt: d`).
    pub channels: usize,
    /// OpenCV's element type letter: `u c w s i f d h`.
    pub depth: char,
    /// `rows · cols · channels` values, row-major, converted to `f64` (exact for every depth).
    pub data: Vec<f64>,
}

impl FsMatrix {
    /// A single-channel `dt: d` matrix from row-major values.
    ///
    /// Returns `None` when `data.len() != rows · cols`.
    #[must_use]
    pub fn doubles(rows: usize, cols: usize, data: Vec<f64>) -> Option<Self> {
        (rows.checked_mul(cols) == Some(data.len())).then_some(Self {
            rows,
            cols,
            channels: 1,
            depth: 'd',
            data,
        })
    }

    /// The value at `(row, col)` of a single-channel matrix.
    #[must_use]
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        if self.channels != 1 || row >= self.rows || col >= self.cols {
            return None;
        }
        self.data.get(row * self.cols + col).copied()
    }

    /// Builds a matrix from the map under an `!!opencv-matrix` tag (or `type_id="opencv-matrix"`),
    /// checking `rows · cols · channels` against the number of values actually present.
    ///
    /// `default_dt` is used when the map has no `dt` (ROS camera_info's `rows cols data` maps).
    ///
    /// # Errors
    /// [`IoError::Format`] naming `key` when a field is missing, malformed or the sizes disagree.
    pub fn from_map(
        map: &FsMap,
        format: &'static str,
        key: &str,
        path: &Path,
        default_dt: Option<&str>,
    ) -> Result<Self, IoError> {
        let bad =
            |reason: String| IoError::format(format, path, Some(format!("key {key}")), reason);
        let size = |name: &str| -> Result<usize, IoError> {
            let node = map
                .get(name)
                .ok_or_else(|| bad(format!("matrix has no `{name}`")))?;
            node.as_scalar()
                .and_then(FsScalar::as_i64)
                .and_then(|v| usize::try_from(v).ok())
                .ok_or_else(|| bad(format!("matrix `{name}` is not a non-negative integer")))
        };
        let rows = size("rows")?;
        let cols = size("cols")?;
        let dt = match (map.get("dt"), default_dt) {
            (Some(node), _) => node
                .as_scalar()
                .map(|s| s.text.as_str())
                .ok_or_else(|| bad("matrix `dt` is not a scalar".into()))?,
            (None, Some(d)) => d,
            (None, None) => return Err(bad("matrix has no `dt`".into())),
        };
        let (channels, depth) = parse_dt(dt)
            .ok_or_else(|| bad(format!("unsupported matrix element type dt `{dt}`")))?;
        let data = match map.get("data") {
            Some(FsNode::Seq(items)) => items
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    n.as_scalar()
                        .and_then(FsScalar::as_f64)
                        .ok_or_else(|| bad(format!("matrix data item {i} is not a number")))
                })
                .collect::<Result<Vec<f64>, IoError>>()?,
            // XML writes a one-element matrix's data as a bare scalar.
            Some(FsNode::Scalar(s)) => vec![
                s.as_f64()
                    .ok_or_else(|| bad("matrix data item 0 is not a number".into()))?,
            ],
            Some(FsNode::Map(_) | FsNode::Matrix(_)) => {
                return Err(bad("matrix `data` is not a list of numbers".into()));
            }
            None => return Err(bad("matrix has no `data`".into())),
        };
        // Float matrices hold f32 values: keep what OpenCV holds in memory, not the 9-digit text.
        let data = if matches!(depth, 'f' | 'h') {
            data.into_iter().map(|v| f64::from(v as f32)).collect()
        } else {
            data
        };
        let claimed = rows.checked_mul(cols).and_then(|n| n.checked_mul(channels));
        if claimed != Some(data.len()) {
            return Err(bad(format!(
                "matrix claims rows {rows} × cols {cols} × channels {channels} values but holds {}",
                data.len()
            )));
        }
        Ok(Self {
            rows,
            cols,
            channels,
            depth,
            data,
        })
    }
}

/// Parses OpenCV's `dt` of a matrix: an optional channel count (1–512) and one type letter.
fn parse_dt(dt: &str) -> Option<(usize, char)> {
    let dt = dt.trim();
    let letter = dt.chars().last()?;
    if !"ucwsifdh".contains(letter) {
        return None;
    }
    let count = dt.get(..dt.len() - 1)?;
    let channels = if count.is_empty() {
        1
    } else {
        count.parse::<usize>().ok()?
    };
    (1..=512).contains(&channels).then_some((channels, letter))
}

/// An ordered map of keys to nodes (FileStorage keeps the file's order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FsMap {
    /// The entries in file order; keys are unique.
    pub entries: Vec<(String, FsNode)>,
}

impl FsMap {
    /// The node under `key`.
    #[must_use]
    pub fn get(&self, key: &str) -> Option<&FsNode> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// Appends an entry (replacing an existing one of the same key, in place).
    pub fn insert(&mut self, key: impl Into<String>, value: FsNode) {
        let key = key.into();
        if let Some(slot) = self.entries.iter_mut().find(|(k, _)| *k == key) {
            slot.1 = value;
        } else {
            self.entries.push((key, value));
        }
    }
}

/// A FileStorage node.
#[derive(Clone, Debug, PartialEq)]
pub enum FsNode {
    /// A number or string.
    Scalar(FsScalar),
    /// A sequence.
    Seq(Vec<FsNode>),
    /// A map.
    Map(FsMap),
    /// An `opencv-matrix`.
    Matrix(FsMatrix),
}

impl FsNode {
    /// The scalar, if this is one.
    #[must_use]
    pub fn as_scalar(&self) -> Option<&FsScalar> {
        match self {
            Self::Scalar(s) => Some(s),
            _ => None,
        }
    }

    /// The matrix, if this is one.
    #[must_use]
    pub fn as_matrix(&self) -> Option<&FsMatrix> {
        match self {
            Self::Matrix(m) => Some(m),
            _ => None,
        }
    }

    /// The map, if this is one.
    #[must_use]
    pub fn as_map(&self) -> Option<&FsMap> {
        match self {
            Self::Map(m) => Some(m),
            _ => None,
        }
    }
}

/// The 1-based line of byte offset `at` in `bytes` (for parser error locations).
pub(in crate::io) fn line_at(bytes: &[u8], at: usize) -> usize {
    bytes
        .get(..at.min(bytes.len()))
        .map_or(0, |s| s.iter().filter(|&&c| c == b'\n').count())
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_parsed_as_opencv_spells_them() {
        assert_eq!(parse_number("0."), Some(0.0));
        assert_eq!(parse_number("-120."), Some(-120.0));
        assert_eq!(parse_number("1e+20"), Some(1e20));
        assert_eq!(parse_number("-2.0000000000000002e-05"), Some(-2e-5));
        assert_eq!(parse_number(".5"), Some(0.5));
        assert_eq!(parse_number("-.Inf"), Some(f64::NEG_INFINITY));
        assert!(parse_number(".Nan").is_some_and(f64::is_nan));
        for word in ["nan", "inf", "-infinity", "e5", "1,5", "", "-", "."] {
            assert_eq!(parse_number(word), None, "{word}");
        }
    }

    #[test]
    fn integers_need_integer_spelling() {
        assert_eq!(FsScalar::plain("1280").as_i64(), Some(1280));
        assert_eq!(FsScalar::plain("-5").as_i64(), Some(-5));
        assert_eq!(FsScalar::plain("12.").as_i64(), None);
        assert_eq!(FsScalar::string("12").as_i64(), None);
    }

    #[test]
    fn dt_gives_channels_and_depth() {
        assert_eq!(parse_dt("d"), Some((1, 'd')));
        assert_eq!(parse_dt("2f"), Some((2, 'f')));
        assert_eq!(parse_dt("3u"), Some((3, 'u')));
        assert_eq!(parse_dt("x"), None);
        assert_eq!(parse_dt("0d"), None);
        assert_eq!(parse_dt("iif"), None);
    }
}
