//! Local Otsu thresholds over a disk, equal pixel for pixel to scikit-image's
//! `skimage.filters.rank.otsu(image, disk(r))` on 8-bit images.
//!
//! The window of pixel `(x, y)` is the disk `dx² + dy² ≤ r²` (skimage's `disk(r)`), and only
//! pixels inside the image enter it (no padding: the population shrinks at the borders). The
//! threshold is [`crate::stats::otsu_bin`] of the window's histogram (first maximum, 0 for a
//! uniform window). The histogram slides along each row: moving right removes the disk's left
//! column ends and adds its right ones, `2·(2r + 1)` updates, so the cost per pixel grows with
//! the disk's perimeter and not with its area; the Otsu scan visits only occupied bins, found
//! through a 256-bit occupancy mask. Rows are independent and run in parallel; the output does
//! not depend on the thread count.

use rayon::prelude::*;

use super::ImageBuf;
use crate::stats::OtsuScan;

/// Chunks of 16 bins, the unit of the pruned Otsu scan.
const CHUNKS: usize = 16;

/// The half-widths of `disk(r)`'s rows: for `dy = −r..=r`, the largest `w` with
/// `w² + dy² ≤ r²`.
fn disk_half_widths(radius: u32) -> Vec<i64> {
    let r = i64::from(radius);
    (-r..=r)
        .map(|dy| {
            let rem = r * r - dy * dy;
            let mut w = rem.isqrt();
            while w * w > rem {
                w -= 1;
            }
            w
        })
        .collect()
}

/// A 256-bin histogram with an occupancy mask, the count and the sum of its values.
struct SlidingHistogram {
    counts: [u32; 256],
    occupied: [u64; 4],
    chunk_count: [u32; CHUNKS],
    chunk_sum: [u32; CHUNKS],
    pop: u64,
    sum: u64,
}

impl SlidingHistogram {
    fn new() -> Self {
        Self {
            counts: [0; 256],
            occupied: [0; 4],
            chunk_count: [0; CHUNKS],
            chunk_sum: [0; CHUNKS],
            pop: 0,
            sum: 0,
        }
    }

    #[inline]
    fn add(&mut self, v: u8) {
        let c = &mut self.counts[usize::from(v)];
        if *c == 0 {
            self.occupied[usize::from(v >> 6)] |= 1 << (v & 63);
        }
        *c += 1;
        let k = usize::from(v >> 4);
        self.chunk_count[k] += 1;
        self.chunk_sum[k] += u32::from(v);
        self.pop += 1;
        self.sum += u64::from(v);
    }

    #[inline]
    fn remove(&mut self, v: u8) {
        let c = &mut self.counts[usize::from(v)];
        *c = c.saturating_sub(1);
        if *c == 0 {
            self.occupied[usize::from(v >> 6)] &= !(1 << (v & 63));
        }
        let k = usize::from(v >> 4);
        self.chunk_count[k] = self.chunk_count[k].saturating_sub(1);
        self.chunk_sum[k] = self.chunk_sum[k].saturating_sub(u32::from(v));
        self.pop = self.pop.saturating_sub(1);
        self.sum = self.sum.saturating_sub(u64::from(v));
    }

    /// skimage's `_kernel_otsu` over the occupied bins, and the gap between the two class
    /// means (gray levels, rounded down).
    #[inline]
    fn otsu(&self) -> (u8, u8) {
        if self.pop == 0 {
            return (0, 0);
        }
        let mut scan = OtsuScan::new(self.pop, self.sum, u64::from(self.counts[0]));
        // Cumulative counts and sums before each chunk of 16 bins.
        let (mut cq, mut cs) = ([0u64; CHUNKS + 1], [0u64; CHUNKS + 1]);
        for c in 0..CHUNKS {
            cq[c + 1] = cq[c] + u64::from(self.chunk_count[c]);
            cs[c + 1] = cs[c] + u64::from(self.chunk_sum[c]);
        }
        // The chunk holding the mean first: the maximum is usually there or next to it, and
        // with it most other chunks are pruned by their bound.
        let mean_chunk = usize::try_from(self.sum / self.pop / 16)
            .unwrap_or(0)
            .min(CHUNKS - 1);
        // (Its `false` – the last occupied bin – says nothing about the chunks below.)
        let _ = self.scan_chunk(&mut scan, mean_chunk, cq[mean_chunk], cs[mean_chunk]);
        #[allow(clippy::cast_precision_loss)]
        let (pop, mu) = (self.pop as f64, self.sum as f64);
        for c in (0..CHUNKS).filter(|&c| c != mean_chunk) {
            if cq[c + 1] == cq[c] {
                continue;
            }
            // Scored thresholds in the chunk have q1 in [q_lo, q_hi]; q1·(pop − q1) is concave,
            // so its least value is at an end. f = pop·mu1 − mu·q1 (= skimage's t) is ≤ 0 and
            // |f| grows through bins below the mean and shrinks through bins above it, so below
            // the mean |f| ≤ |f| at the chunk's end, above it ≤ |f| at its start.
            let q_lo = cq[c] + 1;
            let q_hi = cq[c + 1].min(self.pop - 1);
            if q_lo > q_hi {
                continue;
            }
            #[allow(clippy::cast_precision_loss)]
            let d = |q: u64| q as f64 * (pop - q as f64);
            let d_min = d(q_lo).min(d(q_hi));
            let e = if c < mean_chunk { c + 1 } else { c };
            #[allow(clippy::cast_precision_loss)]
            let f = pop * cs[e] as f64 - mu * cq[e] as f64;
            if f * f < scan.max_sigma() * d_min * (1.0 - 1e-9) {
                continue;
            }
            if !self.scan_chunk(&mut scan, c, cq[c], cs[c]) {
                break;
            }
        }
        finish(&scan)
    }

    /// Scores the occupied bins of chunk `c` exactly as skimage does, starting from `q1`
    /// values summing to `mu1` below the chunk; `false` once the lower class holds everything.
    ///
    /// A bin whose `t² < max_σ·q1·(pop − q1)` by a margin far above rounding cannot reach the
    /// maximum (not even tie it), so only the running sums advance; the others go through
    /// [`OtsuScan::add`], whose division and tie rule decide. This skips the division, the
    /// scan's bottleneck, for nearly every bin.
    #[inline]
    fn scan_chunk(&self, scan: &mut OtsuScan, c: usize, q1: u64, mu1: u64) -> bool {
        let word = self.occupied[c / 4] >> ((c % 4) * 16);
        let mut bits = word & 0xffff;
        let (mut q1, mut mu1) = (q1, mu1);
        if c == 0 {
            // Bin 0 starts the lower class and is never scored (skimage's loop starts at 1).
            q1 = u64::from(self.counts[0]);
            mu1 = 0;
            bits &= !1;
        }
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_wrap)]
        let (pop_f, mu) = (self.pop as f64, self.sum as i64);
        while bits != 0 {
            let i = c * 16 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let p = u64::from(self.counts.get(i).copied().unwrap_or(0));
            let (q1_next, mu1_next) = (q1 + p, mu1 + i as u64 * p);
            if q1_next == self.pop {
                return false;
            }
            // The same f64 operations as OtsuScan::add, up to the division.
            #[allow(clippy::cast_precision_loss, clippy::cast_possible_wrap)]
            let (q1_f, mu1_f, mu2q1) = (
                q1_next as f64,
                mu1_next as f64,
                ((mu - mu1_next as i64) * q1_next as i64) as f64,
            );
            let t = (pop_f - q1_f) * mu1_f - mu2q1;
            let d = q1_f * (pop_f - q1_f);
            if t * t >= scan.max_sigma() * d * (1.0 - 1e-9) {
                scan.resume(q1, mu1);
                // q1_next < pop was checked, so this scores the bin.
                let _ = scan.add(i, p);
            }
            (q1, mu1) = (q1_next, mu1_next);
        }
        true
    }
}

fn finish(scan: &OtsuScan) -> (u8, u8) {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let gap = scan.class_gap().clamp(0.0, 255.0) as u8;
    (u8::try_from(scan.max_i).unwrap_or(u8::MAX), gap)
}

/// Per-pixel local Otsu thresholds over `disk(radius_px)`, as scikit-image's
/// `filters.rank.otsu(gray, disk(radius_px))`.
#[must_use]
pub fn local_otsu(gray: &ImageBuf<u8>, radius_px: u32) -> ImageBuf<u8> {
    local_otsu_with_gap(gray, radius_px).map(|(t, _)| t)
}

/// [`local_otsu`]'s thresholds, each with the gap between its window's two class means (gray
/// levels, rounded down; 0 for a uniform window): a small gap means a unimodal window, which
/// Otsu splits through its noise.
#[must_use]
pub fn local_otsu_with_gap(gray: &ImageBuf<u8>, radius_px: u32) -> ImageBuf<(u8, u8)> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let half = disk_half_widths(radius_px);
    let r = i64::from(radius_px);
    let src = gray.as_slice();
    let mut out = vec![(0u8, 0u8); w * h];
    if w == 0 {
        return ImageBuf::filled(0, gray.height(), (0, 0));
    }
    out.par_chunks_mut(w).enumerate().for_each(|(y, row_out)| {
        // The disk's rows that fall inside the image: (source row, half-width).
        #[allow(clippy::cast_possible_wrap)]
        let y = y as i64;
        let rows: Vec<(&[u8], i64)> = half
            .iter()
            .zip(-r..=r)
            .filter_map(|(&hw, dy)| {
                let yy = usize::try_from(y + dy).ok()?;
                let row = src.get(yy * w..(yy + 1) * w)?;
                Some((row, hw))
            })
            .collect();
        let mut hist = SlidingHistogram::new();
        for &(row, hw) in &rows {
            for v in row.iter().take(usize::try_from(hw + 1).unwrap_or(0)) {
                hist.add(*v);
            }
        }
        for (x, o) in row_out.iter_mut().enumerate() {
            #[allow(clippy::cast_possible_wrap)]
            let x = x as i64;
            if x > 0 {
                for &(row, hw) in &rows {
                    if let Some(&v) = usize::try_from(x - 1 - hw).ok().and_then(|i| row.get(i)) {
                        hist.remove(v);
                    }
                    if let Some(&v) = usize::try_from(x + hw).ok().and_then(|i| row.get(i)) {
                        hist.add(v);
                    }
                }
            }
            *o = hist.otsu();
        }
    });
    ImageBuf::from_vec(gray.width(), gray.height(), out)
        .unwrap_or_else(|| ImageBuf::filled(gray.width(), gray.height(), (0, 0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the window's histogram built from scratch at every pixel.
    fn brute(gray: &ImageBuf<u8>, r: u32) -> ImageBuf<u8> {
        let ri = i64::from(r);
        ImageBuf::from_fn(gray.width(), gray.height(), |x, y| {
            let mut hist = vec![0u64; 256];
            for dy in -ri..=ri {
                for dx in -ri..=ri {
                    if dx * dx + dy * dy > ri * ri {
                        continue;
                    }
                    let (xx, yy) = (i64::from(x) + dx, i64::from(y) + dy);
                    if let (Ok(xx), Ok(yy)) = (u32::try_from(xx), u32::try_from(yy))
                        && let Some(v) = gray.get(xx, yy)
                    {
                        hist[usize::from(v)] += 1;
                    }
                }
            }
            u8::try_from(crate::stats::otsu_bin(&hist)).unwrap()
        })
    }

    #[test]
    fn disk_matches_skimage_disk() {
        // skimage disk(3) rows: [0 0 0 1 0 0 0], [0 1 1 1 1 1 0], [0 1 1 1 1 1 0], [1 1 1 1 1 1 1], …
        assert_eq!(disk_half_widths(3), vec![0, 2, 2, 3, 2, 2, 0]);
        assert_eq!(disk_half_widths(0), vec![0]);
        assert_eq!(disk_half_widths(5)[0], 0);
        assert_eq!(disk_half_widths(5)[1], 3);
    }

    #[test]
    fn sliding_equals_brute_force_and_any_thread_count() {
        let mut s = 12345u32;
        let img = ImageBuf::from_fn(37, 23, |x, y| {
            s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let noise = (s >> 16) % 40;
            u8::try_from((x * 5 + y * 3 + noise) % 256).unwrap()
        });
        for r in [0, 1, 3, 7, 30] {
            let fast = local_otsu(&img, r);
            assert_eq!(fast, brute(&img, r), "radius {r}");
            let one = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap()
                .install(|| local_otsu(&img, r));
            assert_eq!(fast, one);
        }
        // Pruned scan vs the sequential kernel on images built for ties and sparse histograms.
        for (seed, levels) in [(1u32, 2u32), (2, 3), (3, 5), (4, 256), (5, 17), (6, 64)] {
            let mut s = seed;
            let img = ImageBuf::from_fn(41, 29, |x, _| {
                s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
                let v = ((s >> 16) % levels) * (255 / (levels - 1).max(1));
                u8::try_from((v + x % 3).min(255)).unwrap()
            });
            for r in [2, 5, 11] {
                assert_eq!(
                    local_otsu(&img, r),
                    brute(&img, r),
                    "levels {levels} radius {r}"
                );
            }
        }
        let flat = ImageBuf::filled(9, 4, 77u8);
        assert!(local_otsu(&flat, 2).as_slice().iter().all(|&t| t == 0));
        assert_eq!(local_otsu(&ImageBuf::filled(0, 3, 0u8), 2).height(), 3);
    }
}
