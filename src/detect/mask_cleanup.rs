//! Morphological clean-up of the fruit mask (paper 000 step 4: mathematical morphology and hole
//! filling): a closing joins the speckle that sensor noise leaves in the colour mask, an
//! opening removes what is thinner than the smallest fruit, and holes (the dark calyx, which
//! has no reliable colour) are filled.

use std::collections::VecDeque;

use crate::image::{ImageBuf, dilate_disk, erode_disk};

/// Closing by `disk(close_px)`, then opening by `disk(open_px)`, then hole filling.
#[must_use]
pub fn clean_mask(mask: &ImageBuf<bool>, close_px: u8, open_px: u8) -> ImageBuf<bool> {
    let mut m = mask.clone();
    if close_px > 0 {
        m = erode_disk(&dilate_disk(&m, close_px), close_px);
    }
    if open_px > 0 {
        m = dilate_disk(&erode_disk(&m, open_px), open_px);
    }
    fill_holes(&m)
}

/// Sets to `true` every `false` pixel not 4-connected to the image border through `false`
/// pixels.
#[must_use]
pub fn fill_holes(mask: &ImageBuf<bool>) -> ImageBuf<bool> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let m = mask.as_slice();
    let mut outside = vec![false; w * h];
    let mut queue = VecDeque::new();
    for (i, o) in outside.iter_mut().enumerate() {
        let (x, y) = (i % w, i / w);
        let border = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
        if border && !m.get(i).copied().unwrap_or(true) {
            *o = true;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        let next = [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ];
        for j in next.into_iter().flatten() {
            if !m.get(j).copied().unwrap_or(true) && !outside.get(j).copied().unwrap_or(true) {
                outside[j] = true;
                queue.push_back(j);
            }
        }
    }
    ImageBuf::from_vec(
        mask.width(),
        mask.height(),
        outside.iter().map(|&o| !o).collect(),
    )
    .unwrap_or_else(|| mask.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_holes_and_drops_thin_lines() {
        // A ring (disk of 10 with a hole of 3) and a line 3 px wide.
        let mask = ImageBuf::from_fn(60, 40, |x, y| {
            let d = (x as f64 - 15.0).hypot(y as f64 - 20.0);
            (d < 10.0 && d > 3.0) || (x > 35 && y.abs_diff(20) <= 1)
        });
        let clean = clean_mask(&mask, 1, 2);
        assert_eq!(clean.get(15, 20), Some(true), "hole filled");
        assert_eq!(clean.get(45, 20), Some(false), "line removed");
        assert_eq!(clean.get(15, 13), Some(true));
        assert_eq!(clean.get(15, 31), Some(false));
    }
}
