//! Reading PCD data: ascii, binary and binary_compressed, any field list.
//!
//! `x y z` must be `F4` or `F8`; intensity, time and ring may be any numeric type (see
//! [`PointCloud`] for which names fill them). Other fields — PCL's packed-float `rgb`, normals,
//! `COUNT > 1` descriptors, `_` padding — are skipped. Every size the header claims is checked
//! against the bytes present before anything is allocated.

use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::IoError;
use crate::io::cloud::fields::{
    Column, Gathered, Role, RoleColumns, assemble, assign_roles, gather_columns,
};
use crate::io::cloud::file::{CloudFileInfo, CloudFormat, read_bytes};
use crate::io::cloud::lzf;
use crate::io::cloud::pcd_header::{FORMAT, PcdEncoding, PcdField, PcdHeader, parse_header};

/// Reads a PCD file.
///
/// # Errors
/// [`IoError::Os`] when it cannot be read, [`IoError::Format`] or [`IoError::TooLarge`] when
/// its content is not a valid PCD cloud with `x y z` fields.
pub fn read_pcd(path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    decode_pcd(&read_bytes(path)?, path)
}

/// Decodes the bytes of a PCD file; `path` only names it in errors.
///
/// # Errors
/// As [`read_pcd`].
pub fn decode_pcd(bytes: &[u8], path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    let h = parse_header(bytes, path)?;
    let roles = assign_roles(h.fields.iter().map(|f| (f.name.as_str(), f.count)));
    let field_of = |role: Role| {
        roles
            .iter()
            .find(|(r, _)| *r == role)
            .and_then(|(_, i)| *i)
            .and_then(|i| h.fields.get(i))
    };
    let mut xyz = Vec::with_capacity(3);
    for (role, name) in [(Role::X, "x"), (Role::Y, "y"), (Role::Z, "z")] {
        let f = field_of(role).ok_or_else(|| {
            IoError::format(FORMAT, path, None, format!("no field {name} with COUNT 1"))
        })?;
        if !f.kind.is_float() {
            return Err(IoError::format(
                FORMAT,
                path,
                None,
                format!("field {name} is {:?}; coordinates must be F4 or F8", f.kind),
            ));
        }
        xyz.push(f);
    }
    let [fx, fy, fz] = [xyz[0], xyz[1], xyz[2]];
    let wanted = Wanted {
        xyz: [fx, fy, fz],
        intensity: field_of(Role::Intensity),
        time: field_of(Role::Time),
        ring: field_of(Role::Ring),
    };
    let data = bytes.get(h.data_offset..).unwrap_or_default();
    let gathered = match h.encoding {
        PcdEncoding::Ascii => {
            let header_lines = bytes
                .get(..h.data_offset)
                .unwrap_or_default()
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            read_ascii(data, header_lines, &h, &wanted, path)?
        }
        PcdEncoding::Binary => read_binary(data, &h, &wanted, path)?,
        PcdEncoding::BinaryCompressed => read_compressed(data, &h, &wanted, path)?,
    };
    let (cloud, unit) = assemble(gathered, h.width, h.height)
        .map_err(|reason| IoError::format(FORMAT, path, None, reason))?;
    let info = CloudFileInfo {
        format: CloudFormat::Pcd,
        encoding: h.encoding.name().to_string(),
        version: h.version.clone(),
        fields: h
            .fields
            .iter()
            .filter(|f| !f.is_padding())
            .map(|f| f.name.clone())
            .collect(),
        width: h.width,
        height: h.height,
        points: h.points,
        intensity_field: wanted.intensity.map(|f| f.name.clone()),
        time_field: wanted.time.map(|f| f.name.clone()),
        time_unit: unit.map(|u| u.name()),
        ring_field: wanted.ring.map(|f| f.name.clone()),
        viewpoint: Some(h.viewpoint),
    };
    Ok((cloud, info))
}

/// The fields that fill the cloud's arrays.
struct Wanted<'a> {
    xyz: [&'a PcdField; 3],
    intensity: Option<&'a PcdField>,
    time: Option<&'a PcdField>,
    ring: Option<&'a PcdField>,
}

/// Gathers the wanted fields of `n` points, `column` locating each field's values.
fn gather(data: &[u8], n: usize, column: impl Fn(&PcdField) -> Column, w: &Wanted) -> Gathered {
    let cols = RoleColumns {
        xyz: w.xyz.map(&column),
        intensity: w.intensity.map(&column),
        time: w.time.map(|f| (f.name.as_str(), column(f))),
        ring: w.ring.map(&column),
    };
    gather_columns(data, n, &cols)
}

fn too_large(path: &Path, h: &PcdHeader, have: usize, per_point: usize) -> IoError {
    IoError::TooLarge {
        format: FORMAT,
        what: "points",
        claimed: h.points as u64,
        limit: format!(
            "the file holds only {have} bytes of data, room for {} points of {per_point} bytes",
            have / per_point.max(1)
        ),
        path: path.to_path_buf(),
    }
}

fn read_binary(data: &[u8], h: &PcdHeader, w: &Wanted, path: &Path) -> Result<Gathered, IoError> {
    let need = h.points.checked_mul(h.point_step);
    if need.is_none_or(|need| need > data.len()) {
        return Err(too_large(path, h, data.len(), h.point_step));
    }
    let step = h.point_step;
    Ok(gather(
        data,
        h.points,
        |f| Column {
            kind: f.kind,
            base: f.offset,
            stride: step,
            little_endian: true,
        },
        w,
    ))
}

fn read_compressed(
    data: &[u8],
    h: &PcdHeader,
    w: &Wanted,
    path: &Path,
) -> Result<Gathered, IoError> {
    let u32_at = |k: usize| {
        data.get(k..k + 4)
            .and_then(|b| b.try_into().ok())
            .map(u32::from_le_bytes)
            .ok_or_else(|| {
                IoError::format(
                    FORMAT,
                    path,
                    None,
                    format!(
                        "binary_compressed data is {} bytes, too short for its 8-byte size header",
                        data.len()
                    ),
                )
            })
    };
    let compressed = u32_at(0)? as usize;
    let uncompressed = u32_at(4)? as usize;
    let payload = data.get(8..).unwrap_or_default();
    if compressed > payload.len() {
        return Err(IoError::TooLarge {
            format: FORMAT,
            what: "compressed bytes",
            claimed: compressed as u64,
            limit: format!(
                "the file holds only {} bytes after the size header",
                payload.len()
            ),
            path: path.to_path_buf(),
        });
    }
    // PCL packs only the non-padding fields, each field's values for all points in turn.
    let packed: usize = h
        .fields
        .iter()
        .filter(|f| !f.is_padding())
        .map(PcdField::bytes)
        .sum();
    let want_packed = h.points.checked_mul(packed);
    let want_padded = h.points.checked_mul(h.point_step);
    if want_packed != Some(uncompressed) && want_padded != Some(uncompressed) {
        return Err(IoError::format(
            FORMAT,
            path,
            Some(format!("byte {}", h.data_offset + 4)),
            format!(
                "uncompressed size {uncompressed} disagrees with POINTS {} × {packed} bytes per point",
                h.points
            ),
        ));
    }
    if uncompressed > lzf::max_decompressed_len(compressed) {
        return Err(IoError::TooLarge {
            format: FORMAT,
            what: "uncompressed bytes",
            claimed: uncompressed as u64,
            limit: format!(
                "{compressed} bytes of LZF data expand to at most {}",
                lzf::max_decompressed_len(compressed)
            ),
            path: path.to_path_buf(),
        });
    }
    let plain = lzf::decompress(payload.get(..compressed).unwrap_or_default(), uncompressed)
        .map_err(|e| {
            IoError::format(
                FORMAT,
                path,
                Some(format!("byte {}", h.data_offset + 8)),
                e.to_string(),
            )
        })?;
    let n = h.points;
    // Field offsets grow strictly, so the planes before a field are those at lower offsets.
    let plane_base = |f: &PcdField| -> usize {
        h.fields
            .iter()
            .filter(|g| !g.is_padding() && g.offset < f.offset)
            .map(|g| g.bytes() * n)
            .sum()
    };
    Ok(gather(
        &plain,
        n,
        |f| Column {
            kind: f.kind,
            base: plane_base(f),
            stride: f.bytes(),
            little_endian: true,
        },
        w,
    ))
}

fn read_ascii(
    data: &[u8],
    header_lines: usize,
    h: &PcdHeader,
    w: &Wanted,
    path: &Path,
) -> Result<Gathered, IoError> {
    // A point needs at least one character and one separator per value.
    let min_bytes = h.tokens_per_point.saturating_mul(2);
    if h.points
        .checked_mul(min_bytes)
        .is_none_or(|b| b > data.len() + 1)
    {
        return Err(too_large(path, h, data.len(), min_bytes));
    }
    let n = h.points;
    let mut xyz_m = Vec::with_capacity(n);
    // Open3D reads every ascii coordinate as a double, F4 too: kept when some differ.
    let mut xyz_f64 = Some(Vec::with_capacity(n));
    let mut intensity = w.intensity.map(|_| Vec::with_capacity(n));
    let mut time = w.time.map(|_| Vec::with_capacity(n));
    let mut ring = w.ring.map(|_| Vec::with_capacity(n));
    let mut tokens: Vec<&str> = Vec::with_capacity(h.tokens_per_point);
    let mut line_no = 0;
    let mut lines = data.split(|&b| b == b'\n');
    while xyz_m.len() < n {
        let Some(raw) = lines.next() else {
            return Err(IoError::format(
                FORMAT,
                path,
                None,
                format!("ascii data holds only {} of {n} points", xyz_m.len()),
            ));
        };
        line_no += 1;
        let at = || Some(format!("line {}", header_lines + line_no));
        let line = std::str::from_utf8(raw)
            .map_err(|_| IoError::format(FORMAT, path, at(), "the line is not text"))?;
        tokens.clear();
        tokens.extend(line.split([' ', '\t', '\r']).filter(|t| !t.is_empty()));
        if tokens.is_empty() {
            continue;
        }
        if tokens.len() != h.tokens_per_point {
            return Err(IoError::format(
                FORMAT,
                path,
                at(),
                format!("{} values, expected {}", tokens.len(), h.tokens_per_point),
            ));
        }
        let value = |f: &PcdField| -> Result<f64, IoError> {
            let t = tokens.get(f.token).copied().unwrap_or_default();
            f.kind.parse(t).ok_or_else(|| {
                IoError::format(
                    FORMAT,
                    path,
                    at(),
                    format!("{} {t:?} is not a number", f.name),
                )
            })
        };
        let both = |f: &PcdField| -> Result<(f32, f64), IoError> {
            let t = tokens.get(f.token).copied().unwrap_or_default();
            f.kind.parse_coordinate(t).ok_or_else(|| {
                IoError::format(
                    FORMAT,
                    path,
                    at(),
                    format!("{} {t:?} is not a number", f.name),
                )
            })
        };
        let [fx, fy, fz] = w.xyz;
        let [x, y, z] = [both(fx)?, both(fy)?, both(fz)?];
        xyz_m.push([x.0, y.0, z.0]);
        if let Some(v) = xyz_f64.as_mut() {
            v.push([x.1, y.1, z.1]);
        }
        if let (Some(v), Some(f)) = (intensity.as_mut(), w.intensity) {
            v.push(value(f)? as f32);
        }
        if let (Some(v), Some(f)) = (time.as_mut(), w.time) {
            v.push(value(f)?);
        }
        if let (Some(v), Some(f)) = (ring.as_mut(), w.ring) {
            v.push(value(f)?);
        }
    }
    Ok(Gathered {
        xyz_m,
        xyz_f64,
        intensity,
        time_raw: time.and_then(|v| w.time.map(|f| (f.name.clone(), f.kind, v))),
        ring_raw: ring,
    })
}
