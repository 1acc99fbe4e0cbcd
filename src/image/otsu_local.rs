//! Local Otsu thresholds over a disk, equal pixel for pixel to scikit-image's
//! `skimage.filters.rank.otsu(image, disk(r))` on 8-bit images.
//!
//! The window of pixel `(x, y)` is the disk `dx² + dy² ≤ r²` (skimage's `disk(r)`), and only
//! pixels inside the image enter it (no padding: the population shrinks at the borders). The
//! threshold is [`crate::stats::otsu_bin`] of the window's histogram (first maximum, 0 for a
//! uniform window). The histogram slides along each row: moving right removes the disk's left
//! column ends and adds its right ones, `2·(2r + 1)` updates, so the cost per pixel grows with
//! the disk's perimeter and not with its area; the Otsu scan is pruned by chunk bounds (see
//! `otsu_local_hist`). Rows are independent: pairs of rows run in parallel, each pair's two
//! windows sliding in step; the output does not depend on the thread count.

use super::ImageBuf;
use super::otsu_local_hist::{MAX_POP, SlidingHistogram, Window, finish};

/// The half-widths of `disk(r)`'s rows: for `dy = −r..=r`, the largest `w` with
/// `w² + dy² ≤ r²`.
pub(super) fn disk_half_widths(radius: u32) -> Vec<usize> {
    let r = u64::from(radius);
    (0..=2 * r)
        .map(|i| {
            let dy = i.abs_diff(r);
            let rem = r * r - dy * dy;
            let mut w = rem.isqrt();
            while w * w > rem {
                w -= 1;
            }
            usize::try_from(w).unwrap_or(usize::MAX)
        })
        .collect()
}

/// Plain 64-bit counts and a full scan, for windows of [`MAX_POP`] values or more.
struct WideHistogram([u64; 256]);

impl Window for WideHistogram {
    fn key(v: u8) -> u8 {
        v
    }
    fn add(&mut self, k: u8) {
        self.0[usize::from(k)] += 1;
    }
    fn remove(&mut self, k: u8) {
        let c = &mut self.0[usize::from(k)];
        *c = c.saturating_sub(1);
    }
    fn otsu(&self, _seed: u8, min_gap: u8) -> (u8, bool) {
        finish(&crate::stats::otsu_scan(&self.0), min_gap)
    }
}

/// Per-pixel local Otsu thresholds over `disk(radius_px)`, as scikit-image's
/// `filters.rank.otsu(gray, disk(radius_px))`.
#[must_use]
pub fn local_otsu(gray: &ImageBuf<u8>, radius_px: u32) -> ImageBuf<u8> {
    otsu_image(gray, radius_px, 0).map(|(t, _)| t)
}

/// [`local_otsu`]'s thresholds, each with whether its window is bimodal: its two classes'
/// means differ by at least `min_gap` gray levels (tested exactly, in integers). A smaller gap
/// means a unimodal window, which Otsu splits through its noise; a uniform window has a gap
/// of 0.
#[must_use]
pub fn local_otsu_bimodal(
    gray: &ImageBuf<u8>,
    radius_px: u32,
    min_gap: u8,
) -> ImageBuf<(u8, bool)> {
    otsu_image(gray, radius_px, min_gap)
}

/// Thresholds and the bimodal test.
fn otsu_image(gray: &ImageBuf<u8>, radius_px: u32, min_gap: u8) -> ImageBuf<(u8, bool)> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    if w == 0 || h == 0 {
        return ImageBuf::filled(gray.width(), gray.height(), (0, false));
    }
    let half = disk_half_widths(radius_px);
    // The largest window: the disk, or the whole image if smaller.
    let disk_px: u64 = half.iter().map(|&hw| 2 * hw as u64 + 1).sum();
    if disk_px.min(w as u64 * h as u64) >= MAX_POP {
        otsu_rows(gray, &half, min_gap, || WideHistogram([0; 256]))
    } else {
        otsu_rows(gray, &half, min_gap, SlidingHistogram::new)
    }
}

/// Every row's thresholds, in parallel, from the image's keys ([`Window::key`], once per
/// pixel rather than once per update). Each task slides two rows' windows in step: the first
/// row's chunk sums read counts that its moves just wrote, and the second row's moves between
/// the two give those writes time to land (a vector load of values just stored one by one
/// waits for the stores).
fn otsu_rows<H: Window>(
    gray: &ImageBuf<u8>,
    half: &[usize],
    min_gap: u8,
    new: impl Fn() -> H + Sync,
) -> ImageBuf<(u8, bool)> {
    let keys = gray.map(H::key);
    let w = gray.width() as usize;
    ImageBuf::from_row_blocks_par(gray.width(), gray.height(), 2, (0, false), |y, out| {
        let (first, second) = out.split_at_mut(w.min(out.len()));
        let mut a = RowWindow::new(new(), &keys, y, half, min_gap);
        if second.is_empty() {
            for (x, o) in first.iter_mut().enumerate() {
                a.slide(x);
                *o = a.otsu();
            }
            return;
        }
        let mut b = RowWindow::new(new(), &keys, y + 1, half, min_gap);
        for (x, (oa, ob)) in first.iter_mut().zip(second.iter_mut()).enumerate() {
            a.slide(x);
            b.slide(x);
            *oa = a.otsu();
            *ob = b.otsu();
        }
    })
}

/// The window of row `y` of the thresholds, over the keys `keys`: it starts at `x = 0` and
/// slides right.
struct RowWindow<'a, H> {
    hist: H,
    src: &'a [u8],
    w: usize,
    r: usize,
    /// The disk's rows that fall inside the image: (start of the source row in `src`,
    /// half-width).
    rows: Vec<(usize, usize)>,
    /// In the interior, each disk row's removed and added values lie at these flat indices
    /// plus `x`: one index pair per disk row and update.
    ends: Vec<(usize, usize)>,
    /// The current block's leaving and entering values (see [`load_edges`]).
    edges: Vec<[[u8; BLOCK]; 2]>,
    seed: u8,
    min_gap: u8,
}

impl<'a, H: Window> RowWindow<'a, H> {
    fn new(hist: H, keys: &'a ImageBuf<u8>, y: usize, half: &[usize], min_gap: u8) -> Self {
        let (w, src) = (keys.width() as usize, keys.as_slice());
        let r = half.len() / 2;
        let rows: Vec<(usize, usize)> = half
            .iter()
            .enumerate()
            .filter_map(|(i, &hw)| {
                let start = (y + i).checked_sub(r)? * w;
                (start + w <= src.len()).then_some((start, hw))
            })
            .collect();
        let ends: Vec<(usize, usize)> = rows
            .iter()
            .map(|&(start, hw)| (start.wrapping_sub(1 + hw), start + hw))
            .collect();
        let mut window = Self {
            hist,
            src,
            w,
            r,
            edges: vec![[[0u8; BLOCK]; 2]; ends.len()],
            rows,
            ends,
            seed: 0,
            min_gap,
        };
        for &(start, hw) in &window.rows {
            for &v in window.row_of(start).iter().take(hw + 1) {
                window.hist.add(v);
            }
        }
        window
    }

    fn row_of(&self, start: usize) -> &'a [u8] {
        self.src.get(start..start + self.w).unwrap_or_default()
    }

    /// Moves the window to `x` (from `x − 1`; at 0 it is where [`Self::new`] put it). The
    /// interior is `r < x < w − r`; in it the window moves by blocks of [`BLOCK`] pixels
    /// from copied edge values, except in a last, shorter block.
    #[inline(always)]
    fn slide(&mut self, x: usize) {
        let (r, w) = (self.r, self.w);
        let interior_end = w.saturating_sub(r);
        if x > r && x < interior_end {
            let k = (x - r - 1) % BLOCK;
            if x - k + BLOCK <= interior_end {
                if k == 0 {
                    load_edges(&mut self.edges, self.src, &self.ends, x);
                }
                slide_block(&mut self.hist, &self.edges, k);
            } else {
                slide(&mut self.hist, self.src, &self.ends, x);
            }
        } else if x > 0 {
            for &(start, hw) in &self.rows {
                let row = self.row_of(start);
                if let Some(&v) = (x - 1).checked_sub(hw).and_then(|i| row.get(i)) {
                    self.hist.remove(v);
                }
                if let Some(&v) = row.get(x + hw) {
                    self.hist.add(v);
                }
            }
        }
    }

    /// The threshold at the window's place, and the next pixel's seed.
    #[inline(always)]
    fn otsu(&mut self) -> (u8, bool) {
        let o = self.hist.otsu(self.seed, self.min_gap);
        self.seed = o.0;
        o
    }
}

/// Pixels per block of interior moves: each disk row's leaving and entering values for the
/// block are copied out once (16 bytes each), so the moves themselves index a small buffer
/// without bounds checks.
const BLOCK: usize = 16;

/// Disk row `j`'s values leaving (`edges[j][0]`) and entering (`edges[j][1]`) the window as it
/// moves to `x, x + 1, …, x + BLOCK − 1` in the interior.
#[inline(never)]
fn load_edges(edges: &mut [[[u8; BLOCK]; 2]], src: &[u8], ends: &[(usize, usize)], x: usize) {
    let block = |at: usize| src.get(at..).and_then(<[u8]>::first_chunk::<BLOCK>);
    for (e, &(lo, hi)) in edges.iter_mut().zip(ends) {
        // Never `None` in the interior: both ends of every disk row lie inside the image for
        // the whole block there.
        *e = match (block(lo.wrapping_add(x)), block(hi + x)) {
            (Some(&gone), Some(&new)) => [gone, new],
            _ => [[0; BLOCK]; 2],
        };
    }
}

/// The `k`-th move of a block loaded by [`load_edges`]. Not inlined, as [`slide`].
#[inline(never)]
fn slide_block<H: Window>(hist: &mut H, edges: &[[[u8; BLOCK]; 2]], k: usize) {
    let k = k % BLOCK;
    for [gone, new] in edges {
        if let (Some(&g), Some(&n)) = (gone.get(k), new.get(k)) {
            hist.remove(g);
            hist.add(n);
        }
    }
}

/// Moves the window to `x` in the interior: disk row `j`'s value at flat index `ends[j].0 + x`
/// leaves, the one at `ends[j].1 + x` enters. Not inlined: in the row loop, with the Otsu
/// scan's state live around it, the loop reloaded its bounds and indices from the stack.
#[inline(never)]
fn slide<H: Window>(hist: &mut H, src: &[u8], ends: &[(usize, usize)], x: usize) {
    for &(lo, hi) in ends {
        if let (Some(&gone), Some(&new)) = (src.get(lo.wrapping_add(x)), src.get(hi + x)) {
            hist.remove(gone);
            hist.add(new);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_rng::Lcg;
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
        assert_eq!(disk_half_widths(1), vec![0, 1, 0]);
        assert_eq!(disk_half_widths(0), vec![0]);
        assert_eq!(disk_half_widths(5)[0], 0);
        assert_eq!(disk_half_widths(5)[1], 3);
    }

    #[test]
    fn sliding_equals_brute_force_and_any_thread_count() {
        let mut rng = Lcg(12345);
        let img = ImageBuf::from_fn(37, 23, |x, y| {
            u8::try_from((x * 5 + y * 3 + rng.below(40)) % 256).unwrap()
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
            let mut rng = Lcg(seed);
            let img = ImageBuf::from_fn(41, 29, |x, _| {
                let v = rng.below(levels) * (255 / (levels - 1).max(1));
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
    #[test]
    fn edge_shapes_and_two_level_images_match_brute_force() {
        // One row, one column, a single pixel, images narrower than the disk; at radius 5,
        // an interior of exactly two blocks of moves (43 wide) and one pixel more.
        let mut rng = Lcg(99);
        for (w, h) in [
            (50, 1),
            (1, 40),
            (1, 1),
            (3, 60),
            (70, 2),
            (43, 12),
            (44, 12),
        ] {
            let img = ImageBuf::from_fn(w, h, |_, _| u8::try_from(rng.below(256)).unwrap());
            for r in [0, 1, 2, 5, 40] {
                assert_eq!(local_otsu(&img, r), brute(&img, r), "{w}x{h} radius {r}");
            }
        }
        // Two-level images: exact ties everywhere a window is symmetric.
        let checker = ImageBuf::from_fn(33, 21, |x, y| if (x + y) % 2 == 0 { 0 } else { 255 });
        let stripes = ImageBuf::from_fn(33, 21, |x, _| if x % 4 < 2 { 10 } else { 11 });
        let blocks = ImageBuf::from_fn(33, 21, |x, y| {
            [40, 200, 120][((x / 5 + y / 3) % 3) as usize]
        });
        for (name, img) in [
            ("checker", &checker),
            ("stripes", &stripes),
            ("blocks", &blocks),
        ] {
            for r in [0, 1, 3, 8, 25] {
                assert_eq!(local_otsu(img, r), brute(img, r), "{name} radius {r}");
            }
        }
    }

    #[test]
    fn wide_histogram_path_matches_the_sliding_one() {
        let mut rng = Lcg(5);
        let img = ImageBuf::from_fn(29, 17, |x, y| {
            u8::try_from((x * 9 + y * 4 + rng.below(50)) % 256).unwrap()
        });
        for r in [0, 2, 6, 20] {
            let half = disk_half_widths(r);
            let wide = otsu_rows(&img, &half, 20, || WideHistogram([0; 256]));
            assert_eq!(wide, local_otsu_bimodal(&img, r, 20), "radius {r}");
        }
    }
}
