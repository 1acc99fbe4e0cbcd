//! Morton (Z-curve) order of a cloud and runs of exact copies in it: consecutive points in this
//! order lie close in space, so their searches share tree nodes and candidate lists.

use rayon::prelude::*;

/// For each point, the length of the run of consecutive exact copies it belongs to.
pub(crate) fn copy_runs<T: PartialEq>(points: &[[T; 3]]) -> Vec<u32> {
    let mut out = Vec::with_capacity(points.len());
    for run in points.chunk_by(|a, b| a == b) {
        let len = u32::try_from(run.len()).unwrap_or(u32::MAX);
        out.extend(std::iter::repeat_n(len, run.len()));
    }
    out
}

/// Spreads the low 21 bits of `v` to every third bit (bit `i` → bit `3i`).
fn spread_bits_3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    (x | (x << 2)) & 0x1249_2492_4924_9249
}

/// Subset positions sorted by the Morton code of their points over the points' bounding box.
pub(crate) fn morton_order(points: &[[f32; 3]]) -> Vec<usize> {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let scale: [f64; 3] = std::array::from_fn(|a| {
        let span = f64::from(hi[a]) - f64::from(lo[a]);
        if span > 0.0 { 2_097_151.0 / span } else { 0.0 }
    });
    let code = |p: &[f32; 3]| {
        (0..3).fold(0u64, |acc, a| {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let q = ((f64::from(p[a]) - f64::from(lo[a])) * scale[a]) as u64;
            acc | (spread_bits_3(q) << a)
        })
    };
    let mut keyed: Vec<(u64, usize)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| (code(p), i))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}
