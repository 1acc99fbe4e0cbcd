//! The census transform: each pixel becomes a bit string saying which of its window's pixels
//! are darker than it. Costs built on it ignore gain and offset between the two cameras.

use crate::image::ImageBuf;

/// The census bit string of every pixel for a `win_w × win_h` window (odd sides, at most 65
/// pixels): bit `k` is set when the `k`-th window pixel in row-major order (the centre skipped)
/// is darker than the centre. Outside the image the window repeats the border pixels.
#[must_use]
pub fn census(gray: &ImageBuf<u8>, win_w: u32, win_h: u32) -> ImageBuf<u64> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let (rx, ry) = ((win_w / 2) as usize, (win_h / 2) as usize);
    let src = gray.as_slice();
    // Rows padded by rx on both sides, so the inner loop reads without clamping.
    let padded_row = |y: usize, buf: &mut Vec<u8>| {
        buf.clear();
        let row = &src[y * w..(y + 1) * w];
        buf.extend(std::iter::repeat_n(row[0], rx));
        buf.extend_from_slice(row);
        buf.extend(std::iter::repeat_n(row[w - 1], rx));
    };
    let arch = pulp::Arch::new();
    ImageBuf::from_rows_par(gray.width(), gray.height(), 0u64, |y, out| {
        arch.dispatch(CensusRow {
            rows_of: &padded_row,
            y,
            h,
            w,
            rx,
            ry,
            out,
        });
    })
}

/// One row of the census as a unit of work for [`pulp::Arch::dispatch`] (compiled for AVX2 where
/// the CPU has it; the bits are the same on every instruction set).
struct CensusRow<'a, F> {
    rows_of: &'a F,
    y: usize,
    h: usize,
    w: usize,
    rx: usize,
    ry: usize,
    out: &'a mut [u64],
}

impl<F: Fn(usize, &mut Vec<u8>)> pulp::WithSimd for CensusRow<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            rows_of: padded_row,
            y,
            h,
            w,
            rx,
            ry,
            out,
        } = self;
        let mut rows: Vec<Vec<u8>> = Vec::with_capacity(2 * ry + 1);
        for dy in 0..=2 * ry {
            let yy = (y + dy).saturating_sub(ry).min(h - 1);
            let mut buf = Vec::with_capacity(w + 2 * rx);
            padded_row(yy, &mut buf);
            rows.push(buf);
        }
        let centre = &rows[ry][rx..rx + w];
        // Comparisons in window order, the centre skipped. They are packed eight at a time into
        // byte planes (u8 lanes: the loop runs 16 pixels per SSE2 instruction), then each plane
        // is shifted into place: comparison k lands on bit n − 1 − k.
        let offsets: Vec<(usize, usize)> = (0..=2 * ry)
            .flat_map(|dy| (0..=2 * rx).map(move |dx| (dy, dx)))
            .filter(|&(dy, dx)| (dy, dx) != (ry, rx))
            .collect();
        let n = offsets.len();
        let mut plane = vec![0u8; w];
        for (p, group) in offsets.chunks(8).enumerate() {
            plane.fill(0);
            for &(dy, dx) in group {
                let nb = &rows[dy][dx..dx + w];
                for ((o, &c), &v) in plane.iter_mut().zip(centre).zip(nb) {
                    *o = (*o << 1) | u8::from(v < c);
                }
            }
            let shift = n - 8 * p - group.len();
            // The first plane writes (a first touch that reads would map the zero page and
            // fault again on the write).
            if p == 0 {
                for (o, &v) in out.iter_mut().zip(&plane) {
                    *o = u64::from(v) << shift;
                }
            } else {
                for (o, &v) in out.iter_mut().zip(&plane) {
                    *o |= u64::from(v) << shift;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_mark_darker_neighbours() {
        // 3×3 window on a 3×3 image: centre 5, neighbours in row-major order.
        let img = ImageBuf::from_vec(3, 3, vec![1, 9, 2, 8, 5, 3, 9, 9, 4]).unwrap();
        let c = census(&img, 3, 3);
        // Darker than 5: 1, 2, 3, 4 → bits for positions 0, 2, 4(=3), 7(=4) of 8.
        assert_eq!(c.get(1, 1), Some(0b1010_1001));
        // An offset of every pixel leaves the transform unchanged.
        let brighter = img.map(|v| v + 40);
        assert_eq!(census(&brighter, 3, 3), c);
    }
}
