//! Writing PCD v0.7 files in PCL's header layout: fields `x y z` (F4: the `f32` positions even
//! of a cloud that keeps its file's doubles, as Open3D's writer does, because Open3D 0.20's
//! `read_point_cloud` reads F8 coordinates as zeros) then,
//! where the cloud has them, `intensity` (F4), `ring` (U2) and `time` (F8, seconds). Bytes are deterministic.

use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::cloud::fields::WrittenFields;
use crate::io::cloud::lzf;
use crate::io::cloud::pcd_header::{FORMAT, PcdEncoding};
use crate::io::{IoError, write_atomic};

/// Writes `cloud` to `path` atomically as a PCD file.
///
/// # Errors
/// [`IoError::Unrepresentable`] when a binary_compressed cloud exceeds the format's 32-bit
/// sizes, [`IoError::Os`] when writing fails.
pub fn write_pcd(path: &Path, cloud: &PointCloud, encoding: PcdEncoding) -> Result<(), IoError> {
    let bytes = encode_pcd(cloud, encoding).map_err(|reason| IoError::Unrepresentable {
        format: FORMAT,
        reason,
        path: path.to_path_buf(),
    })?;
    write_atomic(path, &bytes)
}

/// The bytes of `cloud` as a PCD file.
///
/// # Errors
/// A reason when a binary_compressed cloud's sizes do not fit in 32 bits.
pub fn encode_pcd(cloud: &PointCloud, encoding: PcdEncoding) -> Result<Vec<u8>, String> {
    let extra = WrittenFields::of(cloud);
    let mut names = vec!["x", "y", "z"];
    let mut sizes = vec!["4", "4", "4"];
    let mut types = vec!["F", "F", "F"];
    let mut record = 12;
    if extra.intensity.is_some() {
        names.push("intensity");
        sizes.push("4");
        types.push("F");
        record += 4;
    }
    if extra.ring.is_some() {
        names.push("ring");
        sizes.push("2");
        types.push("U");
        record += 2;
    }
    if extra.time_s.is_some() {
        names.push("time");
        sizes.push("8");
        types.push("F");
        record += 8;
    }
    let n = cloud.len();
    let header = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\n\
         COUNT {}\nWIDTH {}\nHEIGHT {}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {}\n",
        names.join(" "),
        sizes.join(" "),
        types.join(" "),
        vec!["1"; names.len()].join(" "),
        cloud.width(),
        cloud.height(),
        encoding.name(),
    );
    let mut out = header.into_bytes();
    match encoding {
        PcdEncoding::Ascii => {
            let mut text = String::with_capacity(n * names.len() * 12);
            for (i, p) in cloud.xyz_m().iter().enumerate() {
                extra.push_ascii_line(&mut text, p, i);
            }
            out.extend_from_slice(text.as_bytes());
        }
        PcdEncoding::Binary => {
            out.reserve(n * record);
            for (i, p) in cloud.xyz_m().iter().enumerate() {
                for c in p {
                    out.extend_from_slice(&c.to_le_bytes());
                }
                if let Some(v) = extra.intensity.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                if let Some(v) = extra.ring.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                if let Some(v) = extra.time_s.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        PcdEncoding::BinaryCompressed => {
            // PCL's layout: all x, then all y, …, each field's values for every point.
            let mut planes = Vec::with_capacity(n * record);
            for k in 0..3 {
                for p in cloud.xyz_m() {
                    planes.extend_from_slice(&p[k].to_le_bytes());
                }
            }
            for v in extra.intensity.unwrap_or_default() {
                planes.extend_from_slice(&v.to_le_bytes());
            }
            for v in extra.ring.unwrap_or_default() {
                planes.extend_from_slice(&v.to_le_bytes());
            }
            for v in extra.time_s.unwrap_or_default() {
                planes.extend_from_slice(&v.to_le_bytes());
            }
            let packed = lzf::compress(&planes);
            let sizes = (u32::try_from(packed.len()), u32::try_from(planes.len()));
            let (Ok(c), Ok(u)) = sizes else {
                return Err(format!(
                    "{} bytes of point data exceed binary_compressed's 32-bit sizes",
                    planes.len()
                ));
            };
            out.extend_from_slice(&c.to_le_bytes());
            out.extend_from_slice(&u.to_le_bytes());
            out.extend_from_slice(&packed);
        }
    }
    Ok(out)
}
