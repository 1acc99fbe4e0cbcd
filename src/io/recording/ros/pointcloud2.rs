//! `sensor_msgs/PointCloud2` → [`PointCloud`]: any field list and datatype, padded points and
//! rows, either byte order, organised or not. Which field fills which array follows the PCD and
//! PLY readers' rules (`cloud_fields`).

use super::MsgError;
use super::value::{MsgHeader, Value};
use crate::cloud::PointCloud;
use crate::io::cloud::fields::{Column, Role, RoleColumns, Scalar, assemble, assign_roles};

/// `sensor_msgs/PointField` datatype codes.
fn scalar_of(datatype: u64) -> Option<Scalar> {
    Some(match datatype {
        1 => Scalar::I8,
        2 => Scalar::U8,
        3 => Scalar::I16,
        4 => Scalar::U16,
        5 => Scalar::I32,
        6 => Scalar::U32,
        7 => Scalar::F32,
        8 => Scalar::F64,
        _ => return None,
    })
}

struct Field<'a> {
    name: &'a str,
    offset: usize,
    datatype: u64,
    count: usize,
}

/// Decodes a PointCloud2 message value into its header and cloud (organised `width × height`
/// when `height > 1`). `F32` coordinates are copied bit for bit.
///
/// # Errors
/// [`MsgError::Invalid`] when a field is missing, there are no `x y z` fields, a used field
/// lies outside `point_step` or has an unknown datatype, `row_step` is shorter than a row of
/// points, or `data` is shorter than `height` rows.
pub fn pointcloud2_from_msg(msg: &Value) -> Result<(MsgHeader, PointCloud), MsgError> {
    let header = msg.header()?;
    let height = msg.u32_of("height")?;
    let width = msg.u32_of("width")?;
    let big_endian = msg.bool_of("is_bigendian")?;
    let point_step = msg.u32_of("point_step")? as usize;
    let row_step = msg.u32_of("row_step")? as usize;
    let data = msg.bytes_of("data")?;
    let fields = msg
        .array_of("fields")?
        .iter()
        .map(|f| {
            Ok(Field {
                name: f.str_of("name")?,
                offset: f.u32_of("offset")? as usize,
                datatype: f.u64_of("datatype")?,
                count: f.u32_of("count")? as usize,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let roles = assign_roles(fields.iter().map(|f| (f.name, f.count)));
    let column = |role: Role| -> Result<Option<(&str, Column)>, MsgError> {
        let Some(i) = roles.get(role as usize).and_then(|(_, i)| *i) else {
            return Ok(None);
        };
        let Some(f) = fields.get(i) else {
            return Ok(None);
        };
        let kind = scalar_of(f.datatype).ok_or_else(|| {
            MsgError::Invalid(format!(
                "field `{}` has unknown datatype {}",
                f.name, f.datatype
            ))
        })?;
        if f.offset.saturating_add(kind.size()) > point_step {
            return Err(MsgError::Invalid(format!(
                "field `{}` at offset {} ({} bytes) lies outside point_step {point_step}",
                f.name,
                f.offset,
                kind.size()
            )));
        }
        Ok(Some((
            f.name,
            Column {
                kind,
                base: f.offset,
                stride: point_step,
                little_endian: !big_endian,
            },
        )))
    };
    let (Some(x), Some(y), Some(z)) = (column(Role::X)?, column(Role::Y)?, column(Role::Z)?) else {
        return Err(MsgError::Invalid(format!(
            "no x, y, z fields among {:?}",
            fields.iter().map(|f| f.name).collect::<Vec<_>>()
        )));
    };
    let n = u64::from(width) * u64::from(height);
    let packed_row = u64::from(width) * point_step as u64;
    if n > 0 {
        if (row_step as u64) < packed_row {
            return Err(MsgError::Invalid(format!(
                "row_step {row_step} is shorter than width {width} × point_step {point_step}"
            )));
        }
        let need = (u64::from(height) - 1) * row_step as u64 + packed_row;
        if (data.len() as u64) < need {
            return Err(MsgError::Invalid(format!(
                "data holds {} bytes, {height} rows of {width} points need {need}",
                data.len()
            )));
        }
    }
    // Rows with padding at their end are packed first, so that one stride reaches every point.
    let packed;
    let data = if height > 1 && row_step as u64 != packed_row {
        let row = packed_row as usize;
        let mut v = Vec::with_capacity(row * height as usize);
        for r in 0..height as usize {
            v.extend_from_slice(
                data.get(r * row_step..r * row_step + row)
                    .unwrap_or_default(),
            );
        }
        packed = v;
        packed.as_slice()
    } else {
        data
    };
    let cols = RoleColumns {
        xyz: [x.1, y.1, z.1],
        intensity: column(Role::Intensity)?.map(|c| c.1),
        time: column(Role::Time)?,
        ring: column(Role::Ring)?.map(|c| c.1),
    };
    let g = crate::io::cloud::fields::gather_columns(data, n as usize, &cols);
    let (w, h) = if n == 0 { (0, 1) } else { (width, height) };
    let (cloud, _) = assemble(g, w, h)?;
    Ok((header, cloud))
}
