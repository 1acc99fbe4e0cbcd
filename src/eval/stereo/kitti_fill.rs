//! The KITTI devkit's `DisparityImage::interpolateBackground` (`io_disp.h`).
//!
//! Row by row: a run of invalid pixels with a valid pixel on both sides takes the smaller of the
//! two; a leading run copies the first valid pixel of the row, a trailing run the last. Then
//! column by column, rows above the first valid pixel copy it, rows below the last copy it.
//! A column pass never fills *between* valid pixels, so a row with no valid pixel that lies
//! between rows with valid pixels stays invalid; the devkit then scores it as its invalid value
//! −1 (see [`super`]).

use crate::image::ImageBuf;

/// The devkit's validity test, `d >= 0` (false for NaN).
#[inline]
fn valid(d: f32) -> bool {
    d >= 0.0
}

/// Fills `data` (`width × height`, row-major) in place as the devkit does. Invalid pixels are
/// non-finite ones (set to the devkit's `-1.0`) and negative ones; those the devkit cannot fill
/// keep their value.
pub(crate) fn fill_devkit(data: &mut [f32], width: usize, height: usize) {
    if width == 0 || data.len() < width * height {
        return;
    }
    // Our missing value (NaN, or ±inf from a PFM) becomes the devkit's −1, as its PNG reader
    // makes it; negative values stay as they are (invalid to the devkit, scored as they are).
    for d in data.iter_mut() {
        if !d.is_finite() {
            *d = -1.0;
        }
    }
    for row in data.chunks_exact_mut(width).take(height) {
        fill_row(row);
    }
    for u in 0..width {
        let first = (0..height).find(|&v| valid(data[v * width + u]));
        if let Some(v0) = first {
            let val = data[v0 * width + u];
            for v in 0..v0 {
                data[v * width + u] = val;
            }
        }
        let last = (0..height).rev().find(|&v| valid(data[v * width + u]));
        if let Some(v1) = last {
            let val = data[v1 * width + u];
            for v in v1 + 1..height {
                data[v * width + u] = val;
            }
        }
    }
}

fn fill_row(row: &mut [f32]) {
    let w = row.len();
    let mut count = 0_usize;
    for u in 0..w {
        if valid(row[u]) {
            if count >= 1 {
                let u1 = u - count;
                let u2 = u - 1;
                // Interior runs only: the devkit's `u1 > 0 && u2 < width - 1`.
                if u1 > 0 && u2 < w - 1 {
                    let fill = row[u1 - 1].min(row[u2 + 1]);
                    for d in &mut row[u1..=u2] {
                        *d = fill;
                    }
                }
            }
            count = 0;
        } else {
            count += 1;
        }
    }
    if let Some(first) = row.iter().position(|&d| valid(d)) {
        let val = row[first];
        for d in &mut row[..first] {
            *d = val;
        }
    }
    if let Some(last) = row.iter().rposition(|&d| valid(d)) {
        let val = row[last];
        for d in &mut row[last + 1..] {
            *d = val;
        }
    }
}

/// A disparity map with its missing predictions filled as the KITTI devkit fills them before
/// scoring (`interpolateBackground`). Missing means not finite or negative (the devkit's
/// `d >= 0` test); pixels the devkit cannot fill are NaN.
#[must_use]
pub fn kitti_interpolate_background(disp: &ImageBuf<f32>) -> ImageBuf<f32> {
    let mut out = disp.clone();
    let (w, h) = (disp.width() as usize, disp.height() as usize);
    fill_devkit(out.as_mut_slice(), w, h);
    for d in out.as_mut_slice() {
        if !valid(*d) {
            *d = f32::NAN;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: f32 = f32::NAN;

    #[test]
    fn rows_interior_min_edges_copy() {
        let mut r = [N, 5.0, N, N, 3.0, N, 7.0, N, N];
        fill_row(&mut r);
        assert_eq!(r, [5.0, 5.0, 3.0, 3.0, 3.0, 3.0, 7.0, 7.0, 7.0]);
    }

    #[test]
    fn empty_rows_between_valid_rows_stay_invalid() {
        // 3 × 4: row 1 and row 3 empty. Row 3 is below the last valid row → copied from row 2;
        // row 1 lies between valid rows → stays invalid (−1).
        let mut d = vec![
            1.0, N, 2.0, //
            N, N, N, //
            N, 4.0, N, //
            N, N, N,
        ];
        fill_devkit(&mut d, 3, 4);
        assert_eq!(
            d,
            vec![
                1.0, 1.0, 2.0, -1.0, -1.0, -1.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0
            ]
        );
    }

    #[test]
    fn top_rows_copied_from_first_valid() {
        let mut d = vec![N, N, N, N, 3.0, N];
        fill_devkit(&mut d, 2, 3);
        assert_eq!(d, vec![3.0, 3.0, 3.0, 3.0, 3.0, 3.0]);
        let img = ImageBuf::from_vec(1, 2, vec![N, N]).unwrap();
        assert!(
            kitti_interpolate_background(&img)
                .as_slice()
                .iter()
                .all(|d| d.is_nan())
        );
    }
}
