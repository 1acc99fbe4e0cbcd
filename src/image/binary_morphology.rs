//! Binary erosion and dilation with a disk, equal to imageproc's `erode_mut` / `dilate_mut`
//! with `Norm::L2` on 0/255 images, without its Euclidean distance transform.
//!
//! imageproc erodes a pixel when the ceiling of its L2 distance to the nearest background
//! pixel of the image is at most `k`, that is when a background pixel lies in the disk
//! `dx² + dy² ≤ k²` (distances are integers' square roots, so the ceiling changes nothing
//! below 255); distances saturate at 255, so `k = 255` erodes everything. Here each row first
//! gets every pixel's distance to the nearest background pixel of that row, and a pixel
//! survives when, on every row of the disk inside the image, that distance exceeds the
//! disk's half-width there: `O(k)` per pixel instead of a distance transform.

use super::ImageBuf;
use super::otsu_local::disk_half_widths;

/// Erosion of the `true` pixels by `disk(k)` (only pixels inside the image count).
#[must_use]
pub fn erode_disk(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    if k == u8::MAX || w == 0 {
        return ImageBuf::filled(mask.width(), mask.height(), false);
    }
    // Distance along the row to its nearest `false` pixel (u32::MAX: none).
    let mut row_dist = vec![u32::MAX; w * h];
    for (row, dist) in mask.as_slice().chunks(w).zip(row_dist.chunks_mut(w)) {
        let mut last = None;
        for (x, (&m, d)) in row.iter().zip(dist.iter_mut()).enumerate() {
            if !m {
                last = Some(x);
            }
            if let Some(l) = last {
                *d = u32::try_from(x - l).unwrap_or(u32::MAX);
            }
        }
        let mut next = None;
        for (x, (&m, d)) in row.iter().zip(dist.iter_mut()).enumerate().rev() {
            if !m {
                next = Some(x);
            }
            if let Some(n) = next {
                *d = (*d).min(u32::try_from(n - x).unwrap_or(u32::MAX));
            }
        }
    }
    let half = disk_half_widths(u32::from(k));
    let r = usize::from(k);
    let mut img = ImageBuf::filled(mask.width(), mask.height(), false);
    for (y, out_row) in img.as_mut_slice().chunks_mut(w).enumerate() {
        out_row.fill(true);
        for (i, &hw) in half.iter().enumerate() {
            let Some(yy) = (y + i).checked_sub(r).filter(|&yy| yy < h) else {
                continue;
            };
            let hw = u32::try_from(hw).unwrap_or(u32::MAX);
            let dist = row_dist.get(yy * w..(yy + 1) * w).unwrap_or(&[]);
            for (o, &d) in out_row.iter_mut().zip(dist) {
                *o &= d > hw;
            }
        }
    }
    img
}

/// Dilation of the `true` pixels by `disk(k)`: the complement's erosion, complemented.
#[must_use]
pub fn dilate_disk(mask: &ImageBuf<bool>, k: u8) -> ImageBuf<bool> {
    erode_disk(&mask.map(|m| !m), k).map(|m| !m)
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
