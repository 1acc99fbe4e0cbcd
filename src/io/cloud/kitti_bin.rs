//! KITTI velodyne scans (`.bin`): headerless 16-byte records of little-endian f32
//! `x y z reflectance`, as the KITTI devkit reads them (`np.fromfile(…, np.float32)
//! .reshape(-1, 4)`).

use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::cloud::file::{CloudFileInfo, CloudFormat, read_bytes};
use crate::io::{IoError, write_atomic};

const FORMAT: &str = "KITTI .bin";
const RECORD: usize = 16;

/// Reads a KITTI velodyne scan; reflectance becomes intensity.
///
/// # Errors
/// [`IoError::Os`] when it cannot be read, [`IoError::Format`] when its length is not a
/// multiple of 16 bytes.
pub fn read_kitti_bin(path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    decode_kitti_bin(&read_bytes(path)?, path)
}

/// Decodes the bytes of a KITTI `.bin` file; `path` only names it in errors.
///
/// # Errors
/// As [`read_kitti_bin`].
pub fn decode_kitti_bin(bytes: &[u8], path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    if !bytes.len().is_multiple_of(RECORD) {
        return Err(IoError::format(
            FORMAT,
            path,
            None,
            format!(
                "length {} bytes is not a multiple of 16 (records of f32 x y z reflectance)",
                bytes.len()
            ),
        ));
    }
    let n = bytes.len() / RECORD;
    let mut xyz_m = Vec::with_capacity(n);
    let mut reflectance = Vec::with_capacity(n);
    for r in bytes.chunks_exact(RECORD) {
        let mut v = [0.0_f32; 4];
        for (dst, src) in v.iter_mut().zip(r.chunks_exact(4)) {
            let mut b = [0_u8; 4];
            b.copy_from_slice(src);
            *dst = f32::from_le_bytes(b);
        }
        xyz_m.push([v[0], v[1], v[2]]);
        reflectance.push(v[3]);
    }
    let too_many = |_| IoError::format(FORMAT, path, None, format!("{n} points exceed 2^32 - 1"));
    let cloud = PointCloud::from_xyz(xyz_m)
        .and_then(|c| c.with_intensity(reflectance))
        .map_err(too_many)?;
    let info = CloudFileInfo {
        format: CloudFormat::KittiBin,
        encoding: "binary".into(),
        version: None,
        fields: ["x", "y", "z", "reflectance"].map(String::from).to_vec(),
        width: cloud.width(),
        height: 1,
        points: n,
        intensity_field: Some("reflectance".into()),
        time_field: None,
        time_unit: None,
        ring_field: None,
        viewpoint: None,
    };
    Ok((cloud, info))
}

/// The bytes of `cloud` as a KITTI scan: intensity as reflectance (0 where absent); time, ring
/// and the organised shape are not kept.
#[must_use]
pub fn encode_kitti_bin(cloud: &PointCloud) -> Vec<u8> {
    let mut out = Vec::with_capacity(cloud.len() * RECORD);
    for (i, p) in cloud.xyz_m().iter().enumerate() {
        let r = cloud
            .intensity()
            .and_then(|v| v.get(i))
            .copied()
            .unwrap_or(0.0);
        for v in [p[0], p[1], p[2], r] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes `cloud` to `path` atomically as a KITTI scan (see [`encode_kitti_bin`]).
///
/// # Errors
/// [`IoError::Os`] when writing fails.
pub fn write_kitti_bin(path: &Path, cloud: &PointCloud) -> Result<(), IoError> {
    write_atomic(path, &encode_kitti_bin(cloud))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn reads_records_and_rejects_partial_ones() {
        let mut b = Vec::new();
        for v in [1.0_f32, -2.0, 3.5, 0.25, 0.0, 0.0, 0.0, 0.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let (c, info) = decode_kitti_bin(&b, Path::new("s.bin")).unwrap();
        assert_eq!(c.xyz_m(), &[[1.0, -2.0, 3.5], [0.0, 0.0, 0.0]]);
        assert_eq!(c.intensity(), Some(&[0.25, 0.0][..]));
        assert_eq!((info.points, info.width, info.height), (2, 2, 1));
        let e = decode_kitti_bin(&b[..31], Path::new("s.bin"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("length 31 bytes") && e.contains("s.bin"), "{e}");
        assert_eq!(
            decode_kitti_bin(&[], Path::new("e.bin")).unwrap().0.len(),
            0
        );
    }

    proptest! {
        #[test]
        fn round_trip_is_bit_exact(raw in proptest::collection::vec(any::<[u32; 4]>(), 0..50)) {
            let xyz: Vec<[f32; 3]> = raw.iter().map(|r| [r[0], r[1], r[2]].map(f32::from_bits)).collect();
            let refl: Vec<f32> = raw.iter().map(|r| f32::from_bits(r[3])).collect();
            let c = PointCloud::from_xyz(xyz).unwrap().with_intensity(refl).unwrap();
            let bytes = encode_kitti_bin(&c);
            prop_assert_eq!(bytes.len(), 16 * raw.len());
            let (back, _) = decode_kitti_bin(&bytes, Path::new("p.bin")).unwrap();
            prop_assert_eq!(encode_kitti_bin(&back), bytes);
        }

        #[test]
        fn any_length_never_panics(data in proptest::collection::vec(any::<u8>(), 0..100)) {
            let r = decode_kitti_bin(&data, Path::new("p.bin"));
            prop_assert_eq!(r.is_ok(), data.len() % 16 == 0);
        }
    }
}
