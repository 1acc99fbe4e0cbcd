//! Matching costs: the Hamming distance between a left pixel's census bits and those of the
//! right pixel `d` columns to its left, one byte per pixel and disparity.

use rayon::prelude::*;

use crate::image::ImageBuf;

/// The cost volume, laid out `[(y · width + x) · disparities + d]`, `d` counted from the
/// smallest disparity searched. Where `x − d` leaves the image the right image's first column
/// stands in; such disparities cannot win the left–right check anyway.
pub(super) fn cost_volume(
    left: &ImageBuf<u64>,
    right: &ImageBuf<u64>,
    min_disp: usize,
    disparities: usize,
) -> Vec<u8> {
    let w = left.width() as usize;
    let mut volume = vec![0u8; w * left.height() as usize * disparities];
    if w == 0 || disparities == 0 {
        return volume;
    }
    volume
        .par_chunks_mut(w * disparities)
        .enumerate()
        .for_each(|(y, out_row)| {
            #[allow(clippy::cast_possible_truncation)]
            let y = y as u32;
            let (cl, cr) = (left.row(y), right.row(y));
            for (x, out) in out_row.chunks_exact_mut(disparities).enumerate() {
                let l = cl[x];
                // Disparities whose right pixel is inside: d ≤ x − min_disp.
                let inside = (x + 1).saturating_sub(min_disp).min(disparities);
                if inside > 0 {
                    let hi = x - min_disp; // right column of d = 0
                    let right_cols = &cr[hi + 1 - inside..=hi];
                    for (o, &r) in out[..inside].iter_mut().zip(right_cols.iter().rev()) {
                        #[allow(clippy::cast_possible_truncation)]
                        let bits = (l ^ r).count_ones() as u8;
                        *o = bits;
                    }
                }
                #[allow(clippy::cast_possible_truncation)]
                let edge = (l ^ cr[0]).count_ones() as u8;
                out[inside..].fill(edge);
            }
        });
    volume
}
