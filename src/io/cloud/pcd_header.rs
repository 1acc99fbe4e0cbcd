//! The PCD header (v0.7, and the v0.5/v0.6 headers PCL still reads), parsed as PCL's
//! `PCDReader::readHeader` does, but refusing what PCL only warns about.
//!
//! Rules taken from PCL's `io/src/pcd_io.cpp`: `FIELDS` (or the old `COLUMNS`) defaults every
//! field to `F 4 1`, so files without `SIZE`/`TYPE`/`COUNT` read as float32; `TYPE` needs
//! `SIZE` before it and `COUNT` needs both; a field with `COUNT 0` is dropped; without `WIDTH`
//! and `HEIGHT` the cloud is `POINTS × 1`; `WIDTH × HEIGHT` must equal `POINTS`; the data starts
//! right after the `DATA` line's newline. `_` names padding bytes.

use std::path::Path;

use crate::io::IoError;
use crate::io::cloud::fields::Scalar;
use crate::io::cloud::file::PcdViewpoint;

pub(crate) const FORMAT: &str = "PCD";

/// A PCD file's data encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PcdEncoding {
    /// `DATA ascii`: one line of text per point.
    Ascii,
    /// `DATA binary`: packed little-endian records.
    #[default]
    Binary,
    /// `DATA binary_compressed`: LZF-compressed, field-major (PCL's layout).
    BinaryCompressed,
}

impl PcdEncoding {
    /// The word in the `DATA` line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Ascii => "ascii",
            Self::Binary => "binary",
            Self::BinaryCompressed => "binary_compressed",
        }
    }

    /// The encoding a `DATA` word names.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "ascii" => Some(Self::Ascii),
            "binary" => Some(Self::Binary),
            "binary_compressed" => Some(Self::BinaryCompressed),
            _ => None,
        }
    }
}

/// One declared field.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PcdField {
    pub name: String,
    pub kind: Scalar,
    pub count: usize,
    /// Byte offset in a binary record.
    pub offset: usize,
    /// Index of its first value among an ascii line's tokens.
    pub token: usize,
}

impl PcdField {
    pub fn is_padding(&self) -> bool {
        self.name == "_"
    }

    pub fn bytes(&self) -> usize {
        self.count * self.kind.size()
    }
}

/// A parsed header.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PcdHeader {
    pub version: Option<String>,
    pub fields: Vec<PcdField>,
    /// Bytes per binary record, padding included.
    pub point_step: usize,
    /// Tokens per ascii line, padding included.
    pub tokens_per_point: usize,
    pub width: u32,
    pub height: u32,
    pub points: usize,
    pub viewpoint: PcdViewpoint,
    pub encoding: PcdEncoding,
    /// Where the data starts.
    pub data_offset: usize,
}

struct Draft {
    names: Vec<String>,
    sizes: Option<Vec<usize>>,
    types: Option<Vec<char>>,
    counts: Option<Vec<usize>>,
    width: Option<u32>,
    height: Option<u32>,
    points: Option<u64>,
}

fn scalar(kind: char, size: usize) -> Option<Scalar> {
    Some(match (kind, size) {
        ('I', 1) => Scalar::I8,
        ('U', 1) => Scalar::U8,
        ('I', 2) => Scalar::I16,
        ('U', 2) => Scalar::U16,
        ('I', 4) => Scalar::I32,
        ('U', 4) => Scalar::U32,
        ('I', 8) => Scalar::I64,
        ('U', 8) => Scalar::U64,
        ('F', 4) => Scalar::F32,
        ('F', 8) => Scalar::F64,
        _ => return None,
    })
}

/// Parses the header of `bytes`.
pub(crate) fn parse_header(bytes: &[u8], path: &Path) -> Result<PcdHeader, IoError> {
    let mut version = None;
    let mut viewpoint = PcdViewpoint {
        translation_m: [0.0; 3],
        rotation_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let mut d = Draft {
        names: Vec::new(),
        sizes: None,
        types: None,
        counts: None,
        width: None,
        height: None,
        points: None,
    };
    let mut pos = 0;
    let mut line_no = 0;
    loop {
        line_no += 1;
        let err =
            |reason: String| IoError::format(FORMAT, path, Some(format!("line {line_no}")), reason);
        if pos >= bytes.len() {
            return Err(IoError::format(
                FORMAT,
                path,
                None,
                "the header ends without a DATA line",
            ));
        }
        let rest = bytes.get(pos..).unwrap_or_default();
        let (raw, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(nl) => (rest.get(..nl).unwrap_or_default(), pos + nl + 1),
            None => (rest, bytes.len()),
        };
        pos = next;
        let line = std::str::from_utf8(raw).map_err(|_| {
            err("the header line is not text (wrong magic or not a PCD file?)".into())
        })?;
        let mut tokens = line.split([' ', '\t', '\r']).filter(|t| !t.is_empty());
        let Some(key) = tokens.next() else { continue };
        if key.starts_with('#') {
            continue;
        }
        let values: Vec<&str> = tokens.collect();
        match key {
            "VERSION" => version = values.first().map(|v| (*v).to_string()),
            "FIELDS" | "COLUMNS" => {
                if values.is_empty() {
                    return Err(err("FIELDS names no field".into()));
                }
                d.names = values.iter().map(|v| (*v).to_string()).collect();
                d.sizes = None;
                d.types = None;
                d.counts = None;
            }
            "SIZE" | "TYPE" | "COUNT" => {
                if values.len() != d.names.len() {
                    return Err(err(format!(
                        "{key} has {} entries but FIELDS has {}",
                        values.len(),
                        d.names.len()
                    )));
                }
                match key {
                    "SIZE" => {
                        let s: Result<Vec<usize>, _> = values.iter().map(|v| v.parse()).collect();
                        d.sizes = Some(s.map_err(|_| err(format!("bad SIZE {values:?}")))?);
                    }
                    "TYPE" => {
                        if d.sizes.is_none() {
                            return Err(err("TYPE comes before SIZE".into()));
                        }
                        let t: Option<Vec<char>> = values
                            .iter()
                            .map(|v| {
                                let mut c = v.chars();
                                match (c.next(), c.next()) {
                                    (Some(k @ ('F' | 'I' | 'U')), None) => Some(k),
                                    _ => None,
                                }
                            })
                            .collect();
                        d.types = Some(t.ok_or_else(|| err(format!("bad TYPE {values:?}")))?);
                    }
                    _ => {
                        if d.sizes.is_none() || d.types.is_none() {
                            return Err(err("COUNT comes before SIZE or TYPE".into()));
                        }
                        let c: Result<Vec<usize>, _> = values.iter().map(|v| v.parse()).collect();
                        d.counts = Some(c.map_err(|_| err(format!("bad COUNT {values:?}")))?);
                    }
                }
            }
            "WIDTH" | "HEIGHT" | "POINTS" => {
                let v: u64 = match values.as_slice() {
                    [v] => v.parse().ok(),
                    _ => None,
                }
                .ok_or_else(|| err(format!("bad {key} {values:?}")))?;
                let as_u32 =
                    || u32::try_from(v).map_err(|_| err(format!("{key} {v} exceeds 2^32 - 1")));
                match key {
                    "WIDTH" => d.width = Some(as_u32()?),
                    "HEIGHT" => d.height = Some(as_u32()?),
                    _ => {
                        if d.names.is_empty() {
                            return Err(err("POINTS comes before FIELDS".into()));
                        }
                        d.points = Some(v);
                    }
                }
            }
            "VIEWPOINT" => {
                let v: Result<Vec<f64>, _> = values.iter().map(|v| v.parse::<f64>()).collect();
                match v.as_deref() {
                    Ok(&[tx, ty, tz, qw, qx, qy, qz]) => {
                        viewpoint = PcdViewpoint {
                            translation_m: [tx, ty, tz],
                            rotation_wxyz: [qw, qx, qy, qz],
                        };
                    }
                    _ => {
                        return Err(err(format!(
                            "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz), got {values:?}"
                        )));
                    }
                }
            }
            "DATA" => {
                let name = values.first().copied().unwrap_or_default();
                let encoding = PcdEncoding::from_name(name).ok_or_else(|| {
                    err(format!(
                        "unknown DATA encoding {name:?} (expected ascii, binary or binary_compressed)"
                    ))
                })?;
                return finish(d, version, viewpoint, encoding, pos, path);
            }
            other => {
                let shown: String = other.chars().take(40).collect();
                return Err(err(format!(
                    "unknown header keyword {shown:?} (wrong magic or not a PCD file?)"
                )));
            }
        }
    }
}

fn finish(
    d: Draft,
    version: Option<String>,
    viewpoint: PcdViewpoint,
    encoding: PcdEncoding,
    data_offset: usize,
    path: &Path,
) -> Result<PcdHeader, IoError> {
    let err = |reason: String| IoError::format(FORMAT, path, None, reason);
    if d.names.is_empty() {
        return Err(err("the header has no FIELDS line".into()));
    }
    let n = d.names.len();
    let sizes = d.sizes.unwrap_or_else(|| vec![4; n]);
    let types = d.types.unwrap_or_else(|| vec!['F'; n]);
    let counts = d.counts.unwrap_or_else(|| vec![1; n]);
    let mut fields = Vec::with_capacity(n);
    let (mut offset, mut token) = (0_usize, 0_usize);
    for (((name, size), kind), count) in d.names.into_iter().zip(sizes).zip(types).zip(counts) {
        let kind = scalar(kind, size)
            .ok_or_else(|| err(format!("field {name} has TYPE {kind} with SIZE {size}")))?;
        if count == 0 {
            continue; // PCL drops such fields
        }
        let field = PcdField {
            name,
            kind,
            count,
            offset,
            token,
        };
        offset = count
            .checked_mul(kind.size())
            .and_then(|b| offset.checked_add(b))
            .ok_or_else(|| err(format!("field {} has an absurd COUNT {count}", field.name)))?;
        token = token
            .checked_add(count)
            .ok_or_else(|| err(format!("field {} has an absurd COUNT {count}", field.name)))?;
        fields.push(field);
    }
    if offset == 0 {
        return Err(err("every field has COUNT 0".into()));
    }
    let points = d
        .points
        .ok_or_else(|| err("the header has no POINTS line".into()))?;
    let (width, height) = match (d.width, d.height) {
        (None, None) => (
            u32::try_from(points).map_err(|_| err(format!("POINTS {points} exceeds 2^32 - 1")))?,
            1,
        ),
        (Some(w), None) => (w, 1),
        (w, Some(h)) => (w.unwrap_or(0), h),
    };
    if u64::from(width) * u64::from(height) != points {
        return Err(err(format!(
            "WIDTH {width} × HEIGHT {height} = {} disagrees with POINTS {points}",
            u64::from(width) * u64::from(height)
        )));
    }
    Ok(PcdHeader {
        version,
        fields,
        point_step: offset,
        tokens_per_point: token,
        width,
        height,
        points: usize::try_from(points).map_err(|_| err(format!("POINTS {points} too large")))?,
        viewpoint,
        encoding,
        data_offset,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<PcdHeader, IoError> {
        parse_header(s.as_bytes(), Path::new("t.pcd"))
    }

    #[test]
    fn pcl_binary_header_with_padding() {
        let h = parse(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z _ intensity _\n\
             SIZE 4 4 4 1 4 1\nTYPE F F F U F U\nCOUNT 1 1 1 4 1 12\nWIDTH 3\nHEIGHT 1\n\
             VIEWPOINT 1 2 3 0 1 0 0\nPOINTS 3\nDATA binary\nXYZ",
        )
        .unwrap();
        assert_eq!(h.data_offset, 197);
        assert_eq!(h.point_step, 32);
        assert_eq!(h.tokens_per_point, 20);
        let offs: Vec<usize> = h.fields.iter().map(|f| f.offset).collect();
        assert_eq!(offs, vec![0, 4, 8, 12, 16, 20]);
        assert_eq!((h.width, h.height, h.points), (3, 1, 3));
        assert_eq!(h.version.as_deref(), Some("0.7"));
        assert_eq!(h.viewpoint.translation_m, [1.0, 2.0, 3.0]);
        assert_eq!(h.viewpoint.rotation_wxyz, [0.0, 1.0, 0.0, 0.0]);
        assert_eq!(h.encoding, PcdEncoding::Binary);
    }

    #[test]
    fn old_headers_default_to_float32_and_points_by_one() {
        let h = parse("COLUMNS x y z\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n").unwrap();
        assert!(
            h.fields
                .iter()
                .all(|f| f.kind == Scalar::F32 && f.count == 1)
        );
        assert_eq!((h.width, h.height, h.points, h.point_step), (2, 1, 2, 12));
        assert_eq!(h.version, None);
        let h = parse(
            "VERSION .5\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 2\nPOINTS 2\nDATA binary\n",
        )
        .unwrap();
        assert_eq!((h.width, h.height, h.point_step), (2, 1, 24));
    }

    #[test]
    fn count_zero_fields_are_dropped() {
        let h = parse(
            "FIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 0\nPOINTS 0\nDATA ascii\n",
        )
        .unwrap();
        assert_eq!(h.fields.len(), 3);
    }

    #[test]
    fn bad_headers_are_named_errors() {
        let cases = [
            ("", "without a DATA line"),
            ("FIELDS x y z\nPOINTS 1\n", "without a DATA line"),
            (
                "FIELDS x y z\nSIZE 4 4\nPOINTS 1\nDATA ascii\n",
                "SIZE has 2 entries",
            ),
            (
                "FIELDS x y z\nTYPE F F F\nDATA ascii\n",
                "TYPE comes before SIZE",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nCOUNT 1 1 1\nDATA ascii\n",
                "COUNT comes before",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nPOINTS 1\nDATA ascii\n",
                "SIZE 3",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nDATA ascii\n",
                "bad TYPE",
            ),
            (
                "FIELDS x y z\nWIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n",
                "disagrees with POINTS 3",
            ),
            (
                "FIELDS x y z\nHEIGHT 2\nPOINTS 3\nDATA ascii\n",
                "disagrees",
            ),
            (
                "FIELDS x y z\nPOINTS 1\nDATA zip\n",
                "unknown DATA encoding",
            ),
            ("FIELDS x y z\nDATA ascii\n", "no POINTS line"),
            ("POINTS 3\nDATA ascii\n", "POINTS comes before FIELDS"),
            ("ply\nformat ascii 1.0\n", "unknown header keyword \"ply\""),
            (
                "FIELDS x y z\nVIEWPOINT 0 0 0 1\nDATA ascii\n",
                "VIEWPOINT needs 7",
            ),
            (
                "FIELDS x y z\nPOINTS 1000000000000\nDATA ascii\n",
                "exceeds 2^32 - 1",
            ),
            (
                "FIELDS x\nSIZE 8\nTYPE F\nCOUNT 99999999999999999999\n",
                "bad COUNT",
            ),
            (
                "FIELDS x y\nSIZE 8 8\nTYPE F F\nCOUNT 9999999999999999999 9999999999999999999\nPOINTS 1\nDATA ascii\n",
                "absurd COUNT",
            ),
            ("\u{0}\u{159}PNG\n", "unknown header keyword"),
        ];
        for (text, want) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
            assert!(e.contains("t.pcd"), "{e}");
        }
        let e = parse_header(b"\xff\xfe\n", Path::new("t.pcd"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not text"), "{e}");
    }
}
