//! Writing PLY point clouds: one `vertex` element with `float x y z` (`double` for a cloud that
//! keeps its file's doubles), then where the cloud has
//! them `float intensity`, `ushort ring`, `double time` (seconds). Bytes are deterministic.

use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::cloud::fields::WrittenFields;
use crate::io::cloud::ply_read::PlyEncoding;
use crate::io::{IoError, write_atomic};

/// Writes `cloud` to `path` atomically as a PLY file (the organised shape is not kept).
///
/// # Errors
/// [`IoError::Os`] when writing fails.
pub fn write_ply(path: &Path, cloud: &PointCloud, encoding: PlyEncoding) -> Result<(), IoError> {
    write_atomic(path, &encode_ply(cloud, encoding))
}

/// The bytes of `cloud` as a PLY file.
#[must_use]
pub fn encode_ply(cloud: &PointCloud, encoding: PlyEncoding) -> Vec<u8> {
    let extra = WrittenFields::with_doubles(cloud);
    let n = cloud.len();
    let doubles = extra.xyz_f64;
    let coord = if doubles.is_some() { "double" } else { "float" };
    let mut header = format!(
        "ply\nformat {} 1.0\ncomment lidarstereo\nelement vertex {n}\n\
         property {coord} x\nproperty {coord} y\nproperty {coord} z\n",
        encoding.name()
    );
    if extra.intensity.is_some() {
        header.push_str("property float intensity\n");
    }
    if extra.ring.is_some() {
        header.push_str("property ushort ring\n");
    }
    if extra.time_s.is_some() {
        header.push_str("property double time\n");
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    let le = encoding == PlyEncoding::BinaryLittleEndian;
    let f32b = |v: f32| if le { v.to_le_bytes() } else { v.to_be_bytes() };
    match encoding {
        PlyEncoding::Ascii => {
            let mut text = String::with_capacity(n * 40);
            for (i, p) in cloud.xyz_m().iter().enumerate() {
                extra.push_ascii_line(&mut text, p, i);
            }
            out.extend_from_slice(text.as_bytes());
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let f64b = |v: f64| if le { v.to_le_bytes() } else { v.to_be_bytes() };
            for (i, p) in cloud.xyz_m().iter().enumerate() {
                match doubles.and_then(|v| v.get(i)) {
                    Some(d) => d.iter().for_each(|&c| out.extend_from_slice(&f64b(c))),
                    None => p.iter().for_each(|&c| out.extend_from_slice(&f32b(c))),
                }
                if let Some(v) = extra.intensity.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&f32b(*v));
                }
                if let Some(v) = extra.ring.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
                }
                if let Some(v) = extra.time_s.and_then(|v| v.get(i)) {
                    out.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
                }
            }
        }
    }
    out
}
