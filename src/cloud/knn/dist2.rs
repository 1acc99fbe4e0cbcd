//! The arithmetic of a squared distance, in the reference tool's own precision.

/// How squared distances are computed: in `f64` (Open3D's doubles) or `f32` (PCL's floats),
/// always as `((dx² + dy²) + dz²)`, the order of nanoflann's and FLANN's loops.
pub(crate) trait Dist2: Sync {
    /// The distance type (its in-radius lists are compacted in vector lanes).
    type Out: Copy + Send + PartialOrd + super::keep_below::Key4 + super::keep_below::Lane4;
    /// Zero, to fill buffers.
    const ZERO: Self::Out;
    /// Above every distance.
    const INFINITY: Self::Out;
    /// The squared distance between two points.
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> Self::Out;
    /// A threshold at or below the squared distance `v` (f64) whatever this type's rounding:
    /// a point it passes lies within √v.
    fn below(v: f64) -> Self::Out;
    /// The value as `f64`.
    fn to_f64(v: Self::Out) -> f64;
    /// Total order for sorting.
    fn cmp(a: &Self::Out, b: &Self::Out) -> std::cmp::Ordering;
    /// Sorts squared distances (non-negative, not NaN) ascending: by their bits, whose
    /// integer order is the values' order there and sorts faster than a float comparison.
    fn sort(v: &mut [Self::Out]);
}

/// Squared distances in `f64` (Open3D converts points to doubles).
pub(crate) struct Dist2F64;

impl Dist2 for Dist2F64 {
    type Out = f64;
    const ZERO: f64 = 0.0;
    const INFINITY: f64 = f64::INFINITY;
    #[inline]
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
        let d = |k: usize| f64::from(a[k]) - f64::from(b[k]);
        let (x, y, z) = (d(0), d(1), d(2));
        (x * x + y * y) + z * z
    }
    fn below(v: f64) -> f64 {
        v * (1.0 - 1e-9)
    }
    fn to_f64(v: f64) -> f64 {
        v
    }
    fn sort(v: &mut [f64]) {
        v.sort_unstable_by_key(|d| d.to_bits());
    }
    fn cmp(a: &f64, b: &f64) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}

/// Squared distances in `f32` (PCL's FLANN k-d tree on float points).
pub(crate) struct Dist2F32;

impl Dist2 for Dist2F32 {
    type Out = f32;
    const ZERO: f32 = 0.0;
    const INFINITY: f32 = f32::INFINITY;
    #[inline]
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
        let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        (x * x + y * y) + z * z
    }
    fn below(v: f64) -> f32 {
        // f32 differences, squares and sums are within a few 1e-7 of the exact value.
        #[allow(clippy::cast_possible_truncation)]
        let t = (v * (1.0 - 1e-5)) as f32;
        t
    }
    fn to_f64(v: f32) -> f64 {
        f64::from(v)
    }
    fn sort(v: &mut [f32]) {
        v.sort_unstable_by_key(|d| d.to_bits());
    }
    fn cmp(a: &f32, b: &f32) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}
