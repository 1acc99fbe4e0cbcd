//! The nearest LiDAR hit around each pixel, for the densification's foreground test: the
//! smallest depth within a `(2r + 1)²` box.

use rayon::prelude::*;

use crate::image::ImageBuf;

/// The smallest of `z` within a `(2r + 1)²` box around each pixel (clipped at the borders;
/// +∞ where the box holds no number), row-major.
///
/// Separable: each row's runs, then each output row as the minimum of the `2r + 1` row results
/// around it. Both passes work on whole rows (one offset at a time over a row, which the
/// compiler vectorises) and rows run in parallel; a transpose for the column pass, and a fold
/// per pixel over its run, were a tenth of the fill's time. `f32::min` ignores NaN and is
/// exact, so the order of the minima does not change a bit.
pub(crate) fn nearest_within(z: &ImageBuf<f32>, r: usize) -> Vec<f32> {
    let (w, h) = (z.width() as usize, z.height() as usize);
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let src = z.as_slice();
    let mut rows = vec![f32::INFINITY; w * h];
    rows.par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(out, row)| row_min(out, row, r));
    let mut out = vec![f32::INFINITY; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        let band = rows.get(y.saturating_sub(r) * w..((y + r + 1).min(h)) * w);
        for run in band.into_iter().flat_map(|b| b.chunks_exact(w)) {
            for (o, &v) in o.iter_mut().zip(run) {
                *o = o.min(v);
            }
        }
    });
    out
}

/// `out[x]` = the smallest of `row[x − r ..= x + r]` (clipped); `out` starts at +∞.
fn row_min(out: &mut [f32], row: &[f32], r: usize) {
    let w = row.len();
    for (o, &v) in out.iter_mut().zip(row) {
        *o = o.min(v);
    }
    for dx in 1..=r.min(w.saturating_sub(1)) {
        // Neighbours to the right: out[x] against row[x + dx].
        if let (Some(o), Some(n)) = (out.get_mut(..w - dx), row.get(dx..)) {
            for (o, &v) in o.iter_mut().zip(n) {
                *o = o.min(v);
            }
        }
        // Neighbours to the left: out[x] against row[x − dx].
        if let (Some(o), Some(n)) = (out.get_mut(dx..), row.get(..w - dx)) {
            for (o, &v) in o.iter_mut().zip(n) {
                *o = o.min(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-pixel box minimum, to check the separable one against.
    fn brute(z: &ImageBuf<f32>, r: usize) -> Vec<f32> {
        let (w, h) = (z.width() as usize, z.height() as usize);
        let mut out = vec![f32::INFINITY; w * h];
        for y in 0..h {
            for x in 0..w {
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                        out[y * w + x] = out[y * w + x].min(z.as_slice()[yy * w + xx]);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn separable_minimum_equals_the_box_minimum() {
        let mut state = 5u64;
        for (w, h) in [(1, 1), (3, 2), (17, 9), (40, 31), (2, 50)] {
            let z = ImageBuf::from_fn(w, h, |_, _| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                // Mostly no hit, some NaN, some depths.
                match state >> 61 {
                    0..=4 => f32::INFINITY,
                    5 => f32::NAN,
                    _ => (state >> 40) as f32 * 1e-6,
                }
            });
            for r in [1, 2, 5, 40] {
                let (a, b) = (nearest_within(&z, r), brute(&z, r));
                assert_eq!(
                    a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{w}x{h} r {r}"
                );
            }
        }
    }
}
