//! Region masks from boxes: score disparity only on the fruit (or any labelled structure).

use crate::eval::BoxXywh;
use crate::image::ImageBuf;

/// The pixels inside any of `boxes`, in pixel-edge coordinates (a box spans `[x, x + w] ×
/// [y, y + h]`, pixel `(i, j)` covering `[i, i + 1] × [j, j + 1]`): a pixel is inside when its
/// centre `(i + ½, j + ½)` is, with the far edges open. A VOC box with inclusive integer corners
/// `xmin..=xmax` is `x = xmin`, `w = xmax − xmin + 1` here.
#[must_use]
pub fn box_region_mask(width: u32, height: u32, boxes: &[BoxXywh]) -> ImageBuf<bool> {
    let mut mask = ImageBuf::filled(width, height, false);
    let w = width as usize;
    // Index range of pixel centres c + ½ with lo ≤ c + ½ < hi, clamped to 0..n.
    let span = |lo: f64, hi: f64, n: u32| -> (usize, usize) {
        let first = (lo - 0.5).ceil().max(0.0);
        let end = (hi - 0.5).ceil().clamp(0.0, f64::from(n));
        (first as usize, end as usize)
    };
    let data = mask.as_mut_slice();
    for b in boxes {
        if !(b.x.is_finite() && b.y.is_finite() && b.w.is_finite() && b.h.is_finite()) {
            continue;
        }
        let (x0, x1) = span(b.x, b.x + b.w, width);
        let (y0, y1) = span(b.y, b.y + b.h, height);
        for y in y0..y1 {
            if let Some(row) = data.get_mut(y * w + x0..y * w + x1.max(x0)) {
                row.fill(true);
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_inside_the_box() {
        // [0.4, 2.6) × [1, 2): centres 0.5, 1.5, 2.5 in x, 1.5 in y.
        let m = box_region_mask(4, 3, &[BoxXywh::new(0.4, 1.0, 2.2, 1.0)]);
        let rows: Vec<Vec<bool>> = (0..3).map(|y| m.row(y).to_vec()).collect();
        assert_eq!(rows[0], [false; 4]);
        assert_eq!(rows[1], [true, true, true, false]);
        assert_eq!(rows[2], [false; 4]);
        // Boxes beyond the image are clipped; an edge at 2.5 exactly excludes pixel 2.
        let m = box_region_mask(3, 1, &[BoxXywh::new(-5.0, 0.0, 7.5, 1.0)]);
        assert_eq!(m.as_slice(), &[true, true, false]);
        let m = box_region_mask(2, 2, &[BoxXywh::new(9.0, 9.0, 1.0, 1.0)]);
        assert!(m.as_slice().iter().all(|v| !v));
    }
}
