//! Reading PLY point clouds: ascii, binary_little_endian and binary_big_endian.
//!
//! The `vertex` element gives the points: `x y z` (`float` or `double`), optional intensity
//! (`intensity`, `reflectivity`, `reflectance`, CloudCompare's `scalar_Intensity`), time and ring
//! (names as for [`PointCloud`]). Other vertex properties and other elements (faces with list
//! properties, edges, …) are read past. `comment` and `obj_info` lines are ignored. Sizes the
//! header claims are checked against the bytes present before anything is allocated.

use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::IoError;
use crate::io::cloud::fields::{
    Column, Gathered, Role, RoleColumns, Scalar, assemble, assign_roles, gather_columns,
};
use crate::io::cloud::file::{CloudFileInfo, CloudFormat, read_bytes};

pub(crate) const FORMAT: &str = "PLY";

/// A PLY file's data encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    #[default]
    BinaryLittleEndian,
    /// `format binary_big_endian 1.0`.
    BinaryBigEndian,
}

impl PlyEncoding {
    /// The word in the `format` line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Ascii => "ascii",
            Self::BinaryLittleEndian => "binary_little_endian",
            Self::BinaryBigEndian => "binary_big_endian",
        }
    }

    /// The encoding a `format` word names.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "ascii" => Some(Self::Ascii),
            "binary_little_endian" => Some(Self::BinaryLittleEndian),
            "binary_big_endian" => Some(Self::BinaryBigEndian),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
enum Prop {
    Scalar { name: String, kind: Scalar },
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

impl Element {
    /// The least bytes a record can take (binary), or tokens (ascii).
    fn min_record(&self, ascii: bool) -> usize {
        self.props
            .iter()
            .map(|p| match (p, ascii) {
                (_, true) => 1,
                (Prop::Scalar { kind, .. }, false) => kind.size(),
                (Prop::List { count, .. }, false) => count.size(),
            })
            .sum()
    }

    /// The record size when every property is a scalar.
    fn fixed_record(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p {
                Prop::Scalar { kind, .. } => Some(kind.size()),
                Prop::List { .. } => None,
            })
            .sum()
    }
}

struct Header {
    encoding: PlyEncoding,
    version: String,
    elements: Vec<Element>,
    data_offset: usize,
}

fn scalar_type(name: &str) -> Option<Scalar> {
    Some(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return None,
    })
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, IoError> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut version = String::new();
    let mut elements: Vec<Element> = Vec::new();
    loop {
        line_no += 1;
        let err =
            |reason: String| IoError::format(FORMAT, path, Some(format!("line {line_no}")), reason);
        let rest = bytes.get(pos..).unwrap_or_default();
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            return Err(IoError::format(
                FORMAT,
                path,
                None,
                "the header ends without end_header",
            ));
        };
        let raw = rest.get(..nl).unwrap_or_default();
        pos += nl + 1;
        let line = std::str::from_utf8(raw)
            .map_err(|_| err("the header line is not text".into()))?
            .trim_end_matches('\r');
        if line_no == 1 {
            if line.trim_end() != "ply" {
                return Err(err(
                    "wrong magic: the file does not start with \"ply\"".into()
                ));
            }
            continue;
        }
        let t: Vec<&str> = line.split_ascii_whitespace().collect();
        match t.as_slice() {
            [] => {}
            ["comment" | "obj_info", ..] => {}
            ["format", enc, ver] => {
                encoding = Some(
                    PlyEncoding::from_name(enc)
                        .ok_or_else(|| err(format!("unknown format {enc:?}")))?,
                );
                version = (*ver).to_string();
            }
            ["element", name, count] => {
                let count: u64 = count
                    .parse()
                    .map_err(|_| err(format!("bad element count {count:?}")))?;
                let count = usize::try_from(count)
                    .map_err(|_| err(format!("element count {count} too large")))?;
                elements.push(Element {
                    name: (*name).to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", count, item, _name] => {
                let (Some(count), Some(item)) = (scalar_type(count), scalar_type(item)) else {
                    return Err(err(format!("bad list property types in {line:?}")));
                };
                if count.is_float() {
                    return Err(err("a list count must have an integer type".into()));
                }
                elements
                    .last_mut()
                    .ok_or_else(|| err("property before any element".into()))?
                    .props
                    .push(Prop::List { count, item });
            }
            ["property", kind, name] => {
                let kind = scalar_type(kind)
                    .ok_or_else(|| err(format!("unknown property type {kind:?}")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| err("property before any element".into()))?
                    .props
                    .push(Prop::Scalar {
                        name: (*name).to_string(),
                        kind,
                    });
            }
            ["end_header"] => {
                let encoding =
                    encoding.ok_or_else(|| err("end_header before a format line".into()))?;
                return Ok(Header {
                    encoding,
                    version,
                    elements,
                    data_offset: pos,
                });
            }
            _ => {
                let shown: String = line.chars().take(60).collect();
                return Err(err(format!("unrecognised header line {shown:?}")));
            }
        }
    }
}

/// Reads a PLY file's vertices as a point cloud.
///
/// # Errors
/// [`IoError::Os`] when it cannot be read, [`IoError::Format`] or [`IoError::TooLarge`] when
/// its content is not a valid PLY file with a `vertex` element holding `x y z`.
pub fn read_ply(path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    decode_ply(&read_bytes(path)?, path)
}

/// Decodes the bytes of a PLY file; `path` only names it in errors.
///
/// # Errors
/// As [`read_ply`].
pub fn decode_ply(bytes: &[u8], path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    let h = parse_header(bytes, path)?;
    let fail = |reason: String| IoError::format(FORMAT, path, None, reason);
    let vi = h
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| fail("no vertex element".into()))?;
    let vertex = h
        .elements
        .get(vi)
        .ok_or_else(|| fail("no vertex element".into()))?;
    let scalar_names = vertex.props.iter().map(|p| match p {
        Prop::Scalar { name, .. } => (name.as_str(), 1),
        Prop::List { .. } => ("", 0),
    });
    let roles = assign_roles(scalar_names);
    // For each vertex property, the role it fills.
    let mut slot: Vec<Option<Role>> = vec![None; vertex.props.len()];
    for (role, index) in roles {
        if let Some(s) = index.and_then(|i| slot.get_mut(i)) {
            *s = Some(role);
        }
    }
    let prop = |role: Role| {
        slot.iter()
            .position(|s| *s == Some(role))
            .and_then(|i| match vertex.props.get(i) {
                Some(Prop::Scalar { name, kind }) => Some((name.clone(), *kind)),
                _ => None,
            })
    };
    for (role, name) in [(Role::X, "x"), (Role::Y, "y"), (Role::Z, "z")] {
        match prop(role) {
            None => return Err(fail(format!("the vertex element has no property {name}"))),
            Some((_, kind)) if !kind.is_float() => {
                return Err(fail(format!(
                    "vertex property {name} is {kind:?}; coordinates must be float or double"
                )));
            }
            Some(_) => {}
        }
    }
    let ascii = h.encoding == PlyEncoding::Ascii;
    let data = bytes.get(h.data_offset..).unwrap_or_default();
    // Every element must fit in what is left of the file before anything is allocated.
    let mut need = 0_usize;
    for e in &h.elements {
        let unit = if ascii { 2 } else { 1 };
        need = e
            .count
            .checked_mul(e.min_record(ascii) * unit)
            .and_then(|b| need.checked_add(b))
            .ok_or_else(|| too_large(path, e, data.len()))?;
        if need > data.len() + usize::from(ascii) {
            return Err(too_large(path, e, data.len()));
        }
    }
    let n = vertex.count;
    // Doubles, and ascii decimals (which Open3D reads as doubles whatever the type): kept when
    // some differ from the f32 positions.
    let doubles = h.encoding == PlyEncoding::Ascii
        || [Role::X, Role::Y, Role::Z]
            .iter()
            .any(|&r| prop(r).is_some_and(|(_, kind)| kind == Scalar::F64));
    let mut g = Gathered {
        xyz_m: Vec::with_capacity(n),
        xyz_f64: doubles.then(|| Vec::with_capacity(n)),
        intensity: prop(Role::Intensity).map(|_| Vec::with_capacity(n)),
        time_raw: prop(Role::Time).map(|(name, kind)| (name, kind, Vec::with_capacity(n))),
        ring_raw: prop(Role::Ring).map(|_| Vec::with_capacity(n)),
    };
    if ascii {
        read_ascii(data, &h, vi, &slot, &mut g, path)?;
    } else {
        let le = h.encoding == PlyEncoding::BinaryLittleEndian;
        read_binary(data, &h, vi, &slot, le, &mut g, path)?;
    }
    let width = u32::try_from(n).map_err(|_| fail(format!("{n} vertices exceed 2^32 - 1")))?;
    let info = CloudFileInfo {
        format: CloudFormat::Ply,
        encoding: h.encoding.name().to_string(),
        version: Some(h.version.clone()),
        fields: vertex
            .props
            .iter()
            .filter_map(|p| match p {
                Prop::Scalar { name, .. } => Some(name.clone()),
                Prop::List { .. } => None,
            })
            .collect(),
        width,
        height: 1,
        points: n,
        intensity_field: prop(Role::Intensity).map(|p| p.0),
        time_field: prop(Role::Time).map(|p| p.0),
        time_unit: None,
        ring_field: prop(Role::Ring).map(|p| p.0),
        viewpoint: None,
    };
    let (cloud, unit) = assemble(g, width, 1).map_err(fail)?;
    Ok((
        cloud,
        CloudFileInfo {
            time_unit: unit.map(|u| u.name()),
            ..info
        },
    ))
}

fn too_large(path: &Path, e: &Element, have: usize) -> IoError {
    IoError::TooLarge {
        format: FORMAT,
        what: "elements",
        claimed: e.count as u64,
        limit: format!(
            "element {} cannot fit in the {have} bytes of data the file holds",
            e.name
        ),
        path: path.to_path_buf(),
    }
}

/// A vertex's position as it is read, in `f32` and in `f64`.
#[derive(Default)]
struct Position {
    f32s: [f32; 3],
    f64s: [f64; 3],
}

impl Position {
    fn push(self, g: &mut Gathered) {
        g.xyz_m.push(self.f32s);
        if let Some(v) = g.xyz_f64.as_mut() {
            v.push(self.f64s);
        }
    }
}

/// Stores one vertex value in the array its role fills.
fn store(g: &mut Gathered, xyz: &mut Position, role: Role, as_f32: f32, as_f64: f64) {
    let axis = |xyz: &mut Position, a: usize| {
        xyz.f32s[a] = as_f32;
        xyz.f64s[a] = as_f64;
    };
    match role {
        Role::X => axis(xyz, 0),
        Role::Y => axis(xyz, 1),
        Role::Z => axis(xyz, 2),
        Role::Intensity => {
            if let Some(v) = g.intensity.as_mut() {
                v.push(as_f32);
            }
        }
        Role::Time => {
            if let Some((_, _, v)) = g.time_raw.as_mut() {
                v.push(as_f64);
            }
        }
        Role::Ring => {
            if let Some(v) = g.ring_raw.as_mut() {
                v.push(as_f64);
            }
        }
    }
}

fn read_binary(
    data: &[u8],
    h: &Header,
    vi: usize,
    slot: &[Option<Role>],
    le: bool,
    g: &mut Gathered,
    path: &Path,
) -> Result<(), IoError> {
    let mut pos = 0_usize;
    let short = |e: &Element, i: usize| {
        IoError::format(
            FORMAT,
            path,
            Some(format!("element {} record {i}", e.name)),
            format!(
                "the data ends early ({} bytes after the header)",
                data.len()
            ),
        )
    };
    for (ei, e) in h.elements.iter().enumerate() {
        if let Some(size) = e.fixed_record() {
            let end = size
                .checked_mul(e.count)
                .and_then(|b| pos.checked_add(b))
                .filter(|&end| end <= data.len())
                .ok_or_else(|| short(e, e.count))?;
            if ei == vi {
                // Fixed-size vertex records: read each wanted property as a strided column.
                let mut cols: [Option<(&str, Column)>; 6] = [None; 6];
                let mut off = 0;
                for (pi, p) in e.props.iter().enumerate() {
                    if let Prop::Scalar { kind, name } = p {
                        if let Some(role) = slot.get(pi).copied().flatten() {
                            let col = Column {
                                kind: *kind,
                                base: pos + off,
                                stride: size,
                                little_endian: le,
                            };
                            if let Some(c) = cols.get_mut(role as usize) {
                                *c = Some((name.as_str(), col));
                            }
                        }
                        off += kind.size();
                    }
                }
                let col = |r: Role| cols.get(r as usize).copied().flatten();
                if let (Some(x), Some(y), Some(z)) = (col(Role::X), col(Role::Y), col(Role::Z)) {
                    *g = gather_columns(
                        data,
                        e.count,
                        &RoleColumns {
                            xyz: [x.1, y.1, z.1],
                            intensity: col(Role::Intensity).map(|c| c.1),
                            time: col(Role::Time),
                            ring: col(Role::Ring).map(|c| c.1),
                        },
                    );
                }
            }
            pos = end;
            continue;
        }
        for i in 0..e.count {
            let mut xyz = Position::default();
            for (pi, p) in e.props.iter().enumerate() {
                match p {
                    Prop::Scalar { kind, .. } => {
                        let b = data
                            .get(pos..pos + kind.size())
                            .ok_or_else(|| short(e, i))?;
                        pos += kind.size();
                        if ei == vi
                            && let Some(role) = slot.get(pi).copied().flatten()
                        {
                            store(
                                g,
                                &mut xyz,
                                role,
                                kind.decode_f32(b, le),
                                kind.decode(b, le),
                            );
                        }
                    }
                    Prop::List { count, item } => {
                        let b = data
                            .get(pos..pos + count.size())
                            .ok_or_else(|| short(e, i))?;
                        pos += count.size();
                        let k = count.decode(b, le);
                        if k < 0.0 {
                            return Err(IoError::format(
                                FORMAT,
                                path,
                                Some(format!("element {} record {i}", e.name)),
                                format!("list length {k} is negative"),
                            ));
                        }
                        pos = (k as usize)
                            .checked_mul(item.size())
                            .and_then(|b| pos.checked_add(b))
                            .filter(|&end| end <= data.len())
                            .ok_or_else(|| short(e, i))?;
                    }
                }
            }
            if ei == vi {
                xyz.push(g);
            }
        }
    }
    Ok(())
}

fn read_ascii(
    data: &[u8],
    h: &Header,
    vi: usize,
    slot: &[Option<Role>],
    g: &mut Gathered,
    path: &Path,
) -> Result<(), IoError> {
    let text = std::str::from_utf8(data)
        .map_err(|_| IoError::format(FORMAT, path, None, "ascii data is not text"))?;
    let mut tokens = text.split_ascii_whitespace();
    for (ei, e) in h.elements.iter().enumerate() {
        for i in 0..e.count {
            let at = || Some(format!("element {} record {i}", e.name));
            let mut next = || {
                tokens
                    .next()
                    .ok_or_else(|| IoError::format(FORMAT, path, at(), "the data ends early"))
            };
            let mut xyz = Position::default();
            for (pi, p) in e.props.iter().enumerate() {
                match p {
                    Prop::Scalar { kind, name } => {
                        let t = next()?;
                        if ei == vi
                            && let Some(role) = slot.get(pi).copied().flatten()
                        {
                            let bad = || {
                                IoError::format(
                                    FORMAT,
                                    path,
                                    at(),
                                    format!("{name} {t:?} is not a number"),
                                )
                            };
                            let (v32, v64) = match role {
                                Role::X | Role::Y | Role::Z => kind.parse_coordinate(t),
                                _ => kind.parse_f32(t).zip(kind.parse(t)),
                            }
                            .ok_or_else(bad)?;
                            store(g, &mut xyz, role, v32, v64);
                        }
                    }
                    Prop::List { count, .. } => {
                        let t = next()?;
                        let k = count
                            .parse(t)
                            .filter(|k| *k >= 0.0 && k.fract() == 0.0)
                            .ok_or_else(|| {
                                IoError::format(
                                    FORMAT,
                                    path,
                                    at(),
                                    format!("bad list length {t:?}"),
                                )
                            })?;
                        for _ in 0..k as u64 {
                            next()?;
                        }
                    }
                }
            }
            if ei == vi {
                xyz.push(g);
            }
        }
    }
    Ok(())
}
