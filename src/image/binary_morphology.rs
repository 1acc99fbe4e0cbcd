//! Binary erosion and dilation with a disk, equal to imageproc's `erode_mut` / `dilate_mut`
//! with `Norm::L2` on 0/255 images, without its Euclidean distance transform.
//!
//! imageproc erodes a pixel when the ceiling of its L2 distance to the nearest background
//! pixel of the image is at most `k`, that is when a background pixel lies in the disk
//! `dx² + dy² ≤ k²` (distances are integers' square roots, so the ceiling changes nothing
//! below 255); distances saturate at 255, so `k = 255` erodes everything. Here each row first
//! gets every pixel's distance to the nearest background pixel of that row, and a pixel
//! survives when, on every row of the disk inside the image, that distance exceeds the
//! disk's half-width there: `O(k)` per pixel instead of a distance transform. Both passes
//! run by rows in parallel (the mask's clean-up is otherwise serial after the local Otsu).

use super::ImageBuf;
use super::otsu_local::disk_half_widths;

/// Erosion of the `true` pixels by `disk(k)` (only pixels inside the image count).
#[must_use]
pub fn erode_disk(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    erode_or_dilate::<false>(mask, k)
}

/// Dilation of the `true` pixels by `disk(k)`: the complement's erosion, complemented.
#[must_use]
pub fn dilate_disk(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    erode_or_dilate::<true>(mask, k)
}

/// Radii up to this erode by direct shifted ANDs of the disk's rows (`(2k + 1)²` byte
/// operations per pixel that vectorise), larger ones through the row distances.
const DIRECT_MAX_K: u8 = 3;

/// [`erode_or_dilate`] for small `k`: a pixel survives when every pixel of the disk inside
/// the image is foreground (`!INV`).
fn erode_direct<const INV: bool>(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let half = disk_half_widths(u32::from(k));
    let r = usize::from(k);
    let src = mask.as_slice();
    ImageBuf::from_rows_par(mask.width(), mask.height(), false, |y, out_row| {
        out_row.fill(true);
        for (i, &hw) in half.iter().enumerate() {
            let Some(row) = (y + i)
                .checked_sub(r)
                .filter(|&yy| yy < h)
                .and_then(|yy| src.get(yy * w..(yy + 1) * w))
            else {
                continue;
            };
            // Shift `s` right and left: the pixels past the row's ends do not count.
            for s in 0..=hw.min(w) {
                for (o, &m) in out_row.iter_mut().zip(row.iter().skip(s)) {
                    *o &= m != INV;
                }
                for (o, &m) in out_row.iter_mut().skip(s).zip(row) {
                    *o &= m != INV;
                }
            }
        }
        if INV {
            for o in out_row.iter_mut() {
                *o = !*o;
            }
        }
    })
}

/// The erosion of the pixels that are `!INV`, complemented when `INV` (so `INV` dilates the
/// `true` pixels) without building either complement. Rows run in parallel, in both passes.
fn erode_or_dilate<const INV: bool>(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    if k == u8::MAX || w == 0 {
        return ImageBuf::filled(mask.width(), mask.height(), INV);
    }
    if k <= DIRECT_MAX_K {
        return erode_direct::<INV>(mask, k);
    }
    // Distance along the row to its nearest background (`INV`) pixel, saturated at
    // `u8::MAX` (none, or farther than any half-width: those are at most `k` < 255).
    let row_dist = ImageBuf::from_rows_par(mask.width(), mask.height(), u8::MAX, |y, dist| {
        let row = mask.row(u32::try_from(y).unwrap_or(u32::MAX));
        let mut run = u8::MAX;
        for (&m, d) in row.iter().zip(dist.iter_mut()) {
            run = if m == INV { 0 } else { run.saturating_add(1) };
            *d = run;
        }
        run = u8::MAX;
        for (&m, d) in row.iter().zip(dist.iter_mut()).rev() {
            run = if m == INV { 0 } else { run.saturating_add(1) };
            *d = (*d).min(run);
        }
    });
    let half = disk_half_widths(u32::from(k));
    let r = usize::from(k);
    let dist_rows = row_dist.as_slice();
    ImageBuf::from_rows_par(mask.width(), mask.height(), false, |y, out_row| {
        out_row.fill(true);
        for (i, &hw) in half.iter().enumerate() {
            let Some(yy) = (y + i).checked_sub(r).filter(|&yy| yy < h) else {
                continue;
            };
            let hw = u8::try_from(hw).unwrap_or(u8::MAX);
            let dist = dist_rows.get(yy * w..(yy + 1) * w).unwrap_or(&[]);
            for (o, &d) in out_row.iter_mut().zip(dist) {
                *o &= d > hw;
            }
        }
        if INV {
            for o in out_row.iter_mut() {
                *o = !*o;
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_rng::Lcg;
    use super::*;
    use image::{GrayImage, Luma};
    use imageproc::distance_transform::Norm;

    fn to_gray(mask: &ImageBuf<bool>) -> GrayImage {
        GrayImage::from_fn(mask.width(), mask.height(), |x, y| {
            Luma([if mask.get(x, y).unwrap() { 255 } else { 0 }])
        })
    }

    #[test]
    fn equals_imageproc_l2_erode_and_dilate() {
        let mut rng = Lcg(3);
        let mut masks = vec![
            ImageBuf::filled(9, 7, true),
            ImageBuf::filled(9, 7, false),
            ImageBuf::filled(1, 1, true),
            ImageBuf::filled(0, 4, true),
        ];
        masks.extend(rng.shaped_masks());
        for mask in &masks {
            for k in [0u8, 1, 2, 3, 5, 12, 255] {
                let mut e = to_gray(mask);
                imageproc::morphology::erode_mut(&mut e, Norm::L2, k);
                assert_eq!(to_gray(&erode_disk(mask, k)), e, "erode {k}");
                let mut d = to_gray(mask);
                imageproc::morphology::dilate_mut(&mut d, Norm::L2, k);
                assert_eq!(to_gray(&dilate_disk(mask, k)), d, "dilate {k}");
            }
        }
    }
}
