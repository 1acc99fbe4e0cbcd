//! The point cloud: a struct of arrays with an optional organised shape.

/// A point cloud as a struct of arrays: positions plus optional per-point intensity, time and
/// ring, all of one length, and the organised shape `width × height` (height 1 when
/// unorganised).
///
/// Positions are `f32` so that files round-trip bit-exactly. Doubles that `f32` cannot hold
/// (PLY `double`, PCD F8, long ascii decimals) are also kept ([`PointCloud::xyz_f64`]): PLY
/// writes them back unchanged and Open3D-rule SOR, which computes on doubles, uses them.
/// Invalid points — NaN coordinates,
/// or Livox no-return points at exactly `(0, 0, 0)` — are kept as read: later stages drop and
/// count them.
///
/// **Per-point time.** [`PointCloud::time_s`] is in seconds on the file's own clock (relative to
/// the scan start for most drivers, absolute for some). Readers map driver fields as follows,
/// taking the first present of `time`, `t`, `offset_time`, `timestamp`:
/// - integer-typed fields are nanoseconds: Ouster `t` (u32 ns from the scan start), Livox ROS
///   driver `offset_time` (u32 ns from the message's `timebase`);
/// - floating-point fields are seconds: Velodyne `time` (f32 s from the scan start), Hesai and
///   RoboSense `timestamp` (f64 s, absolute);
/// - except a floating `timestamp` whose values exceed 1e14 in magnitude, which is taken as
///   nanoseconds (livox_ros_driver2 stores absolute ns in a float64; 1e14 s would be three
///   million years).
///
/// The ring (laser line) comes from `ring` (Velodyne, Ouster) or `line` (Livox); intensity from
/// `intensity`, `reflectivity` or `reflectance` (KITTI), as the file has it, unscaled.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud {
    xyz_m: Vec<[f32; 3]>,
    /// The file's double-precision positions, when some differ from `xyz_m` (which holds the
    /// `f32` values the reader gave them).
    xyz_f64: Option<Vec<[f64; 3]>>,
    intensity: Option<Vec<f32>>,
    time_s: Option<Vec<f64>>,
    ring: Option<Vec<u16>>,
    width: u32,
    height: u32,
}

/// A point cloud's parts disagree.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CloudError {
    /// A per-point array has a different length from the positions.
    #[error("{field} has {len} values but the cloud has {points} points")]
    LengthMismatch {
        /// `intensity`, `time_s`, `ring` or `keep`.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The number of points.
        points: usize,
    },
    /// The organised shape does not hold the number of points.
    #[error("organised shape {width} × {height} does not hold {points} points")]
    ShapeMismatch {
        /// Columns.
        width: u32,
        /// Rows.
        height: u32,
        /// The number of points.
        points: usize,
    },
}

/// Checks that `width × height == points` (an empty cloud may have width 0 and any height).
fn check_shape(width: u32, height: u32, points: usize) -> Result<(), CloudError> {
    if u64::from(width) * u64::from(height) == points as u64 {
        Ok(())
    } else {
        Err(CloudError::ShapeMismatch {
            width,
            height,
            points,
        })
    }
}

fn check_len<T>(field: &'static str, v: &Option<Vec<T>>, points: usize) -> Result<(), CloudError> {
    match v {
        Some(v) if v.len() != points => Err(CloudError::LengthMismatch {
            field,
            len: v.len(),
            points,
        }),
        _ => Ok(()),
    }
}

/// The unorganised shape of `points` points: `points × 1`.
fn unorganised_width(points: usize) -> Result<u32, CloudError> {
    u32::try_from(points).map_err(|_| CloudError::ShapeMismatch {
        width: u32::MAX,
        height: 1,
        points,
    })
}

impl PointCloud {
    /// An unorganised cloud (`len × 1`) of positions only.
    ///
    /// # Errors
    /// [`CloudError::ShapeMismatch`] for more than `u32::MAX` points.
    pub fn from_xyz(xyz_m: Vec<[f32; 3]>) -> Result<Self, CloudError> {
        let width = unorganised_width(xyz_m.len())?;
        Ok(Self {
            xyz_m,
            xyz_f64: None,
            intensity: None,
            time_s: None,
            ring: None,
            width,
            height: 1,
        })
    }

    /// A cloud from all its parts, checking that every array has one value per point and that
    /// `width × height` is the number of points.
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] or [`CloudError::ShapeMismatch`].
    pub fn try_new(
        xyz_m: Vec<[f32; 3]>,
        intensity: Option<Vec<f32>>,
        time_s: Option<Vec<f64>>,
        ring: Option<Vec<u16>>,
        width: u32,
        height: u32,
    ) -> Result<Self, CloudError> {
        let n = xyz_m.len();
        check_len("intensity", &intensity, n)?;
        check_len("time_s", &time_s, n)?;
        check_len("ring", &ring, n)?;
        check_shape(width, height, n)?;
        Ok(Self {
            xyz_m,
            xyz_f64: None,
            intensity,
            time_s,
            ring,
            width,
            height,
        })
    }

    /// The same cloud with the file's double-precision positions, kept (see [`Self::xyz_f64`])
    /// when some coordinate differs from its `f32` position: a file storing doubles, or ascii
    /// decimals with more digits than an `f32` holds (Open3D reads both as doubles).
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] when `xyz_f64` has not one position per point.
    pub fn with_xyz_f64(mut self, xyz_f64: Vec<[f64; 3]>) -> Result<Self, CloudError> {
        if xyz_f64.len() != self.len() {
            return Err(CloudError::LengthMismatch {
                field: "xyz_f64",
                len: xyz_f64.len(),
                points: self.len(),
            });
        }
        // NaN has no value to compare; its payload does not matter.
        let same = |a: f32, b: f64| (a.is_nan() && b.is_nan()) || f64::from(a) == b;
        let exact = self
            .xyz_m
            .iter()
            .zip(&xyz_f64)
            .all(|(p, d)| (0..3).all(|k| same(p[k], d[k])));
        self.xyz_f64 = (!exact).then_some(xyz_f64);
        Ok(self)
    }

    /// The same cloud with per-point intensity.
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] when `intensity` has not one value per point.
    pub fn with_intensity(mut self, intensity: Vec<f32>) -> Result<Self, CloudError> {
        let v = Some(intensity);
        check_len("intensity", &v, self.len())?;
        self.intensity = v;
        Ok(self)
    }

    /// The same cloud with per-point time in seconds.
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] when `time_s` has not one value per point.
    pub fn with_time_s(mut self, time_s: Vec<f64>) -> Result<Self, CloudError> {
        let v = Some(time_s);
        check_len("time_s", &v, self.len())?;
        self.time_s = v;
        Ok(self)
    }

    /// The same cloud with per-point ring (laser line) numbers.
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] when `ring` has not one value per point.
    pub fn with_ring(mut self, ring: Vec<u16>) -> Result<Self, CloudError> {
        let v = Some(ring);
        check_len("ring", &v, self.len())?;
        self.ring = v;
        Ok(self)
    }

    /// The same points seen as an organised `width × height` grid (row-major).
    ///
    /// # Errors
    /// [`CloudError::ShapeMismatch`] when `width × height` is not the number of points.
    pub fn organised(mut self, width: u32, height: u32) -> Result<Self, CloudError> {
        check_shape(width, height, self.len())?;
        self.width = width;
        self.height = height;
        Ok(self)
    }

    /// The points whose `keep` flag is set, as an unorganised cloud with the same optional
    /// arrays.
    ///
    /// # Errors
    /// [`CloudError::LengthMismatch`] when `keep` has not one flag per point.
    pub fn select(&self, keep: &[bool]) -> Result<Self, CloudError> {
        if keep.len() != self.len() {
            return Err(CloudError::LengthMismatch {
                field: "keep",
                len: keep.len(),
                points: self.len(),
            });
        }
        fn pick<T: Copy>(v: &[T], keep: &[bool]) -> Vec<T> {
            v.iter()
                .zip(keep)
                .filter_map(|(x, &k)| k.then_some(*x))
                .collect()
        }
        let xyz_m = pick(&self.xyz_m, keep);
        let width = unorganised_width(xyz_m.len())?;
        Ok(Self {
            xyz_m,
            xyz_f64: self.xyz_f64.as_deref().map(|v| pick(v, keep)),
            intensity: self.intensity.as_deref().map(|v| pick(v, keep)),
            time_s: self.time_s.as_deref().map(|v| pick(v, keep)),
            ring: self.ring.as_deref().map(|v| pick(v, keep)),
            width,
            height: 1,
        })
    }

    /// The number of points, valid or not.
    #[must_use]
    pub fn len(&self) -> usize {
        self.xyz_m.len()
    }

    /// Whether the cloud has no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.xyz_m.is_empty()
    }

    /// Columns of the organised grid (the number of points when unorganised).
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Rows of the organised grid (1 when unorganised).
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether the cloud is an organised grid (height above 1).
    #[must_use]
    pub fn is_organised(&self) -> bool {
        self.height > 1
    }

    /// Positions in metres, in the sensor's frame.
    #[must_use]
    pub fn xyz_m(&self) -> &[[f32; 3]] {
        &self.xyz_m
    }

    /// The file's double-precision positions in metres, present only when some coordinate
    /// differs from its `f32` position in [`Self::xyz_m`].
    #[must_use]
    pub fn xyz_f64(&self) -> Option<&[[f64; 3]]> {
        self.xyz_f64.as_deref()
    }

    /// Positions, mutable (the number of points cannot change); the double-precision copy, if
    /// any, is dropped, as it would no longer match.
    pub fn xyz_m_mut(&mut self) -> &mut [[f32; 3]] {
        self.xyz_f64 = None;
        &mut self.xyz_m
    }

    /// Per-point intensity or reflectivity as the file has it, if present.
    #[must_use]
    pub fn intensity(&self) -> Option<&[f32]> {
        self.intensity.as_deref()
    }

    /// Per-point time in seconds (see the type's docs for the mapping), if present.
    #[must_use]
    pub fn time_s(&self) -> Option<&[f64]> {
        self.time_s.as_deref()
    }

    /// Per-point ring (laser line), if present.
    #[must_use]
    pub fn ring(&self) -> Option<&[u16]> {
        self.ring.as_deref()
    }

    /// The axis-aligned bounds `(min, max)` of the points whose three coordinates are finite;
    /// `None` when there is none.
    #[must_use]
    pub fn bounds_m(&self) -> Option<([f32; 3], [f32; 3])> {
        let mut finite = self
            .xyz_m
            .iter()
            .filter(|p| p.iter().all(|c| c.is_finite()));
        let first = *finite.next()?;
        Some(finite.fold((first, first), |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructor_checks_lengths_and_shape() {
        let xyz = vec![[0.0_f32; 3]; 6];
        assert!(PointCloud::try_new(xyz.clone(), None, None, None, 3, 2).is_ok());
        assert_eq!(
            PointCloud::try_new(xyz.clone(), Some(vec![0.0; 5]), None, None, 6, 1),
            Err(CloudError::LengthMismatch {
                field: "intensity",
                len: 5,
                points: 6
            })
        );
        assert_eq!(
            PointCloud::try_new(xyz.clone(), None, Some(vec![0.0; 7]), None, 6, 1).unwrap_err(),
            CloudError::LengthMismatch {
                field: "time_s",
                len: 7,
                points: 6
            }
        );
        assert!(PointCloud::try_new(xyz.clone(), None, None, Some(vec![1; 2]), 6, 1).is_err());
        assert_eq!(
            PointCloud::try_new(xyz.clone(), None, None, None, 4, 2).unwrap_err(),
            CloudError::ShapeMismatch {
                width: 4,
                height: 2,
                points: 6
            }
        );
        let c = PointCloud::from_xyz(xyz).unwrap();
        assert_eq!((c.width(), c.height(), c.len()), (6, 1, 6));
        assert!(c.clone().organised(2, 3).unwrap().is_organised());
        assert!(c.clone().organised(2, 2).is_err());
        assert!(c.with_ring(vec![0; 3]).is_err());
        let e = PointCloud::from_xyz(vec![]).unwrap();
        assert!(e.is_empty());
        // Doubles are kept only when some coordinate is not an f32, and follow select.
        let fine = [[1_234.567_890_123, 0.1, f64::NAN], [2.0, 3.0, 4.0]];
        let rounded: Vec<[f32; 3]> = fine.iter().map(|p| p.map(|v| v as f32)).collect();
        let base = || PointCloud::from_xyz(rounded.clone()).unwrap();
        let exact: Vec<[f64; 3]> = rounded.iter().map(|p| p.map(f64::from)).collect();
        assert!(base().with_xyz_f64(exact).unwrap().xyz_f64().is_none());
        let mut kept = base().with_xyz_f64(fine.to_vec()).unwrap();
        let bits =
            |v: &[[f32; 3]]| -> Vec<[u32; 3]> { v.iter().map(|p| p.map(f32::to_bits)).collect() };
        assert_eq!(bits(kept.xyz_m()), bits(&rounded));
        let one = kept.select(&[false, true]).unwrap();
        assert_eq!(one.xyz_f64(), Some(&[[2.0, 3.0, 4.0]][..]));
        assert!(base().with_xyz_f64(vec![[0.0; 3]]).is_err());
        kept.xyz_m_mut()[0][0] = 1.0;
        assert!(kept.xyz_f64().is_none());
        assert_eq!((e.width(), e.height()), (0, 1));
    }

    #[test]
    fn bounds_skip_non_finite_points_and_keep_zeros() {
        let c = PointCloud::from_xyz(vec![
            [f32::NAN, 100.0, 100.0],
            [1.0, -2.0, 3.0],
            [0.0, 0.0, 0.0],
            [f32::INFINITY, 0.0, 0.0],
            [-4.0, 5.0, 0.5],
        ])
        .unwrap();
        assert_eq!(c.bounds_m(), Some(([-4.0, -2.0, 0.0], [1.0, 5.0, 3.0])));
        assert_eq!(c.len(), 5, "invalid points are kept");
        let none = PointCloud::from_xyz(vec![[f32::NAN; 3]]).unwrap();
        assert_eq!(none.bounds_m(), None);
    }

    #[test]
    fn select_keeps_flagged_points_and_arrays() {
        let c = PointCloud::from_xyz(vec![[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
            .unwrap()
            .with_intensity(vec![10.0, 20.0, 30.0])
            .unwrap()
            .with_time_s(vec![0.1, 0.2, 0.3])
            .unwrap()
            .with_ring(vec![7, 8, 9])
            .unwrap()
            .organised(3, 1)
            .unwrap();
        let s = c.select(&[true, false, true]).unwrap();
        assert_eq!(s.xyz_m(), &[[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]]);
        assert_eq!(s.intensity(), Some(&[10.0, 30.0][..]));
        assert_eq!(s.time_s(), Some(&[0.1, 0.3][..]));
        assert_eq!(s.ring(), Some(&[7, 9][..]));
        assert_eq!((s.width(), s.height()), (2, 1));
        assert!(c.select(&[true]).is_err());
    }
}
