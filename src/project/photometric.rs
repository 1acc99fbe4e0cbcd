//! Stage 3, the photometric check (beyond paper 001): a ground-truth pixel is dropped when the
//! right image contradicts it, that is when the census cost of matching it at its disparity is
//! worse, by more than a margin, than at some other disparity within `search_px` of it. What
//! it catches: returns of a leaf that swayed during the scan, tail points, and calibration
//! drift, whose disparity puts the pixel's texture on the wrong place in the right image.
//! Census (Zabih & Woodfill 1994) compares signs of local differences, so it does not care
//! about the gain and offset differences between the two cameras; a textureless window gives
//! the same cost at every disparity and is never dropped.

use serde::{Deserialize, Serialize};

use super::{ProjectError, ProjectedDisparity};
use crate::image::ImageBuf;

/// Settings of stage 3.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PhotometricConfig {
    /// Census window half-size, pixels (1 to 3: a 7 × 7 window has 48 bits). Default 3.
    pub census_radius_px: u32,
    /// Other disparities tried, up to this far from the pixel's, pixels. Default 8.
    pub search_px: u32,
    /// Disparities within this of the pixel's count as its own (its cost is the best of them),
    /// pixels. Default 1.
    pub tolerance_px: f64,
    /// Costs are summed over a box of this half-size around the pixel (census codes of
    /// single pixels match by chance too often to judge one pixel). Default 2 (5 × 5).
    pub aggregate_radius_px: u32,
    /// The pixel is dropped when another disparity's cost is lower than its own by more than
    /// this many census bits per pixel of the box. Default 4 of 48: above what 2-level
    /// sensor noise flips on a textured window, under what a one-leaf shift changes.
    pub margin_bits: f64,
}

impl Default for PhotometricConfig {
    fn default() -> Self {
        Self {
            census_radius_px: 3,
            search_px: 8,
            tolerance_px: 1.0,
            aggregate_radius_px: 2,
            margin_bits: 4.0,
        }
    }
}

/// Census codes of a rectified pair, ready to check disparity maps against.
#[derive(Clone, Debug)]
pub struct PhotometricPair {
    left: ImageBuf<u64>,
    right: ImageBuf<u64>,
    config: PhotometricConfig,
}

/// Census code per pixel: bit set where the neighbour is darker than the centre (neighbours
/// outside the image count as equal, bit clear). Bits run over the window row by row, the
/// first neighbour in the highest bit.
///
/// Rows in parallel; within a row, one neighbour offset at a time over the whole row (a
/// shift, a compare and an or per pixel, which the compiler vectorises): the per-pixel window
/// loop with bounds-checked reads was a quarter of `dataset build`'s time.
fn census(gray: &ImageBuf<u8>, r: u32) -> ImageBuf<u64> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let src = gray.as_slice();
    let r = r as usize;
    ImageBuf::from_rows_par(gray.width(), gray.height(), 0u64, |y, out| {
        let Some(centre) = src.get(y * w..(y + 1) * w) else {
            return;
        };
        for yy in (y as i64 - r as i64)..=(y + r) as i64 {
            for dx in -(r as i64)..=r as i64 {
                if yy == y as i64 && dx == 0 {
                    continue;
                }
                // Pixels whose neighbour lies outside the image get a clear bit.
                let row = usize::try_from(yy)
                    .ok()
                    .filter(|&yy| yy < h)
                    .and_then(|yy| src.get(yy * w..(yy + 1) * w));
                let (lo, hi) = (
                    dx.min(0).unsigned_abs() as usize,
                    w.saturating_sub(dx.max(0) as usize),
                );
                match row {
                    Some(row) if lo < hi => {
                        for o in out.iter_mut().take(lo) {
                            *o <<= 1;
                        }
                        let shifted = row.get((lo as i64 + dx) as usize..(hi as i64 + dx) as usize);
                        if let (Some(n), Some(c), Some(o)) =
                            (shifted, centre.get(lo..hi), out.get_mut(lo..hi))
                        {
                            for ((o, &n), &c) in o.iter_mut().zip(n).zip(c) {
                                *o = (*o << 1) | u64::from(n < c);
                            }
                        }
                        for o in out.iter_mut().skip(hi) {
                            *o <<= 1;
                        }
                    }
                    _ => {
                        for o in out.iter_mut() {
                            *o <<= 1;
                        }
                    }
                }
            }
        }
    })
}

/// The per-pixel census of the first version, kept to check [`census`] against.
#[cfg(test)]
fn census_per_pixel(gray: &ImageBuf<u8>, r: u32) -> ImageBuf<u64> {
    let (w, h) = (gray.width(), gray.height());
    let r = i64::from(r);
    ImageBuf::from_fn(w, h, |x, y| {
        let c = gray.get(x, y).unwrap_or(0);
        let mut code = 0u64;
        for dy in -r..=r {
            for dx in -r..=r {
                if dx == 0 && dy == 0 {
                    continue;
                }
                let n = u32::try_from(i64::from(x) + dx)
                    .ok()
                    .zip(u32::try_from(i64::from(y) + dy).ok())
                    .and_then(|(xx, yy)| gray.get(xx, yy))
                    .unwrap_or(c);
                code = (code << 1) | u64::from(n < c);
            }
        }
        code
    })
}

impl PhotometricPair {
    /// Census codes of the rectified gray pair.
    ///
    /// # Errors
    /// [`ProjectError::SizeMismatch`] when the images differ in size;
    /// [`ProjectError::BadConfig`] for a census radius outside 1..=3 or a bad tolerance.
    pub fn new(
        left: &ImageBuf<u8>,
        right: &ImageBuf<u8>,
        config: &PhotometricConfig,
    ) -> Result<Self, ProjectError> {
        if !(1..=3).contains(&config.census_radius_px) {
            return Err(ProjectError::BadConfig {
                reason: format!(
                    "census_radius_px is {}; it must be 1 to 3",
                    config.census_radius_px
                ),
            });
        }
        let finite = |v: f64| v.is_finite() && v >= 0.0;
        if !(finite(config.tolerance_px) && finite(config.margin_bits))
            || config.search_px > 64
            || config.aggregate_radius_px > 8
        {
            return Err(ProjectError::BadConfig {
                reason: format!(
                    "tolerance_px {} and margin_bits {} must be finite and ≥ 0, search_px {} at most 64, aggregate_radius_px {} at most 8",
                    config.tolerance_px,
                    config.margin_bits,
                    config.search_px,
                    config.aggregate_radius_px
                ),
            });
        }
        if (right.width(), right.height()) != (left.width(), left.height()) {
            return Err(ProjectError::SizeMismatch {
                what: "the right image",
                got_width: right.width(),
                got_height: right.height(),
                width: left.width(),
                height: left.height(),
            });
        }
        let (l, r) = rayon::join(
            || census(left, config.census_radius_px),
            || census(right, config.census_radius_px),
        );
        Ok(Self {
            left: l,
            right: r,
            config: *config,
        })
    }

    /// Census cost of matching left `(x, y)` at integer disparity `k`, summed over the
    /// aggregation box (None where a census window leaves its image: a clipped window's codes
    /// do not compare), or any partial sum at which `stop` holds: the sum only grows row by
    /// row, so a caller that only asks whether the cost passes a bound learns it after the
    /// first rows on most pixels (a wrong disparity's cost passes the bound within a row).
    #[inline(always)]
    fn cost_until(&self, x: u32, y: u32, k: i64, stop: impl Fn(u32) -> bool) -> Option<u32> {
        let a = i64::from(self.config.aggregate_radius_px);
        let r = i64::from(self.config.census_radius_px) + a;
        let inside = |c: i64, n: u32| c >= r && c + r < i64::from(n);
        let (w, h) = (self.left.width(), self.left.height());
        let (x, y) = (i64::from(x), i64::from(y));
        if !(inside(x, w) && inside(x - k, w) && inside(y, h)) {
            return None;
        }
        // Inside, every window column lies in the row: one slice per row and side.
        let span = |c: i64| {
            usize::try_from(c - a)
                .ok()
                .zip(usize::try_from(c + a + 1).ok())
        };
        let ((l0, l1), (r0, r1)) = (span(x)?, span(x - k)?);
        let mut sum = 0;
        for yy in y - a..=y + a {
            if stop(sum) {
                return Some(sum);
            }
            let yy = u32::try_from(yy).ok()?;
            let left = self.left.row(yy).get(l0..l1)?;
            let right = self.right.row(yy).get(r0..r1)?;
            for (l, r) in left.iter().zip(right) {
                sum += (l ^ r).count_ones();
            }
        }
        Some(sum)
    }

    /// Whether the right image contradicts disparity `d` at left `(x, y)`: some other
    /// disparity's cost plus the margin is below the pixel's own cost. Decided with the same
    /// comparisons as summing every cost in full, but each sum stops as soon as its outcome is
    /// known (an own cost at the best so far, another cost at the own cost less the margin),
    /// and the search stops at the first contradicting disparity.
    #[inline(always)]
    fn contradicts(&self, x: u32, y: u32, d: f32) -> bool {
        let c = &self.config;
        let d = f64::from(d);
        let (lo, hi) = ((d - c.tolerance_px).ceil(), (d + c.tolerance_px).floor());
        // Finite and < 256 px (the projection's cap), so the casts are exact.
        #[allow(clippy::cast_possible_truncation)]
        let (lo, hi, centre) = (lo as i64, hi.max(lo) as i64, d.round() as i64);
        // Every disparity of the pixel's own must be comparable, or it is not checked. A sum
        // stopped at the best so far is not below it, so the minimum is unchanged. (Plain
        // loops: an iterator adapter's fold is a function of its own, compiled without the
        // instruction set `contradicted` dispatches to.)
        let mut own = u32::MAX;
        let mut k = lo;
        while k <= hi {
            let best = own;
            let Some(c) = self.cost_until(x, y, k, |s| s >= best) else {
                return false;
            };
            own = own.min(c);
            k += 1;
        }
        let box_px = (2 * c.aggregate_radius_px + 1).pow(2);
        let margin = c.margin_bits * f64::from(box_px);
        let own_f = f64::from(own);
        // `o + margin < own` is monotone in `o`: it holds exactly for `o < bound`, which is
        // found once with that test, so the sums compare integers.
        let beats = |o: u32| f64::from(o) + margin < own_f;
        // Within 0..=own (margin ≥ 0, so `own` itself does not beat), so the cast is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let mut bound = (own_f - margin).ceil().clamp(0.0, own_f) as u32;
        while bound > 0 && !beats(bound - 1) {
            bound -= 1;
        }
        while bound < own && beats(bound) {
            bound += 1;
        }
        if bound == 0 {
            return false;
        }
        let s = i64::from(c.search_px);
        let mut k = centre - s;
        while k <= centre + s {
            // A partial sum at the bound already fails, and so does the whole.
            if !(lo..=hi).contains(&k)
                && self
                    .cost_until(x, y, k, |o| o >= bound)
                    .is_some_and(|o| o < bound)
            {
                return true;
            }
            k += 1;
        }
        false
    }
}

impl PhotometricPair {
    /// Which of `items` the right image contradicts, in parallel: `at(i, item)` gives the
    /// pixel and disparity of item `i`, or None where it is not to be checked.
    pub(crate) fn contradicted<T: Sync>(
        &self,
        items: &[T],
        at: impl Fn(usize, &T) -> Option<(u32, u32, f32)> + Sync,
    ) -> Vec<bool> {
        use rayon::prelude::*;
        let arch = pulp::Arch::new();
        let mut out = vec![false; items.len()];
        out.par_chunks_mut(CHECKS_PER_TASK)
            .zip(items.par_chunks(CHECKS_PER_TASK))
            .enumerate()
            .for_each(|(n, (out, items))| {
                arch.dispatch(Checks {
                    pair: self,
                    first: n * CHECKS_PER_TASK,
                    items,
                    at: &at,
                    out,
                });
            });
        out
    }
}

/// Pixels per parallel task of [`PhotometricPair::contradicted`].
const CHECKS_PER_TASK: usize = 512;

/// A run of checks as a unit of work for [`pulp::Arch::dispatch`]: `with_simd` and the cost
/// sums it inlines are compiled for the instruction set found, so a census cost's popcounts are
/// one instruction each where the CPU has it (x86-64-v2 and up) instead of a dozen bit
/// operations; the same integers on every instruction set.
struct Checks<'a, T, F> {
    pair: &'a PhotometricPair,
    /// The index of `items[0]`.
    first: usize,
    items: &'a [T],
    at: &'a F,
    out: &'a mut [bool],
}

impl<T, F: Fn(usize, &T) -> Option<(u32, u32, f32)>> pulp::WithSimd for Checks<'_, T, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for (i, (o, item)) in self.out.iter_mut().zip(self.items).enumerate() {
            *o = (self.at)(self.first + i, item)
                .is_some_and(|(x, y, d)| self.pair.contradicts(x, y, d));
        }
    }
}

/// Stage 3: deletes from both maps the pixels the right image contradicts and updates the
/// report's `photometric_px`, `valid_px` and `noc_px`. Returns the pixels deleted.
///
/// # Errors
/// [`ProjectError::SizeMismatch`] when the pair's size differs from the maps'.
pub fn apply_photometric_check(
    disparity: &mut ProjectedDisparity,
    pair: &PhotometricPair,
) -> Result<usize, ProjectError> {
    let (w, h) = (
        disparity.disparity_px.width(),
        disparity.disparity_px.height(),
    );
    if (pair.left.width(), pair.left.height()) != (w, h) {
        return Err(ProjectError::SizeMismatch {
            what: "the photometric pair",
            got_width: pair.left.width(),
            got_height: pair.left.height(),
            width: w,
            height: h,
        });
    }
    let w = w as usize;
    let drop = pair.contradicted(disparity.disparity_px.as_slice(), |p, &v| {
        // Within the image, so the casts are exact.
        #[allow(clippy::cast_possible_truncation)]
        let (x, y) = ((p % w) as u32, (p / w) as u32);
        v.is_finite().then_some((x, y, v))
    });
    let mut deleted = 0;
    let occ = disparity.disparity_px.as_mut_slice().iter_mut();
    let noc = disparity.disparity_noc_px.as_mut_slice().iter_mut();
    for ((d, n), &x) in occ.zip(noc).zip(&drop) {
        if x {
            deleted += 1;
            if n.is_finite() {
                disparity.report.noc_px = disparity.report.noc_px.saturating_sub(1);
            }
            *d = f32::NAN;
            *n = f32::NAN;
        }
    }
    disparity.report.photometric_px += deleted;
    disparity.report.valid_px = disparity.report.valid_px.saturating_sub(deleted);
    Ok(deleted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::ProjectionReport;

    #[test]
    fn row_census_equals_the_per_pixel_census() {
        let mut state = 9u64;
        for (w, h) in [(1, 1), (2, 5), (7, 3), (40, 23), (3, 40)] {
            let img = ImageBuf::from_fn(w, h, |_, _| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                // Few levels, so equal neighbours (bit clear) are common.
                ((state >> 60) * 17) as u8
            });
            for r in 1..=3 {
                assert_eq!(census(&img, r), census_per_pixel(&img, r), "{w}x{h} r {r}");
            }
        }
    }

    /// A textured pair with true disparity 5 px everywhere.
    fn pair() -> (ImageBuf<u8>, ImageBuf<u8>) {
        let (w, h) = (60u32, 30u32);
        let tex = |x: i64, y: i64| -> u8 {
            // splitmix64 of the position: white noise, no repeats within the search.
            let mut v = ((y * 1000 + x) as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
            v = (v ^ (v >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            v = (v ^ (v >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((v ^ (v >> 31)) >> 56) as u8
        };
        let l = (0..h)
            .flat_map(|y| (0..w).map(move |x| tex(i64::from(x), i64::from(y))))
            .collect();
        let r = (0..h)
            .flat_map(|y| (0..w).map(move |x| tex(i64::from(x) + 5, i64::from(y))))
            .collect();
        (
            ImageBuf::from_vec(w, h, l).unwrap(),
            ImageBuf::from_vec(w, h, r).unwrap(),
        )
    }

    /// The check of the first version: every cost summed in full, then compared.
    fn contradicts_in_full(p: &PhotometricPair, x: u32, y: u32, d: f32) -> bool {
        let c = &p.config;
        let d = f64::from(d);
        let (lo, hi) = ((d - c.tolerance_px).ceil(), (d + c.tolerance_px).floor());
        let (lo, hi, centre) = (lo as i64, hi.max(lo) as i64, d.round() as i64);
        let full = |k| p.cost_until(x, y, k, |_| false);
        let own = (lo..=hi).try_fold(None::<u32>, |m, k| {
            full(k).map(|c| Some(m.map_or(c, |m| m.min(c))))
        });
        let Some(Some(own)) = own else {
            return false;
        };
        let s = i64::from(c.search_px);
        let other = (centre - s..=centre + s)
            .filter(|k| !(lo..=hi).contains(k))
            .filter_map(full)
            .min();
        let box_px = (2 * c.aggregate_radius_px + 1).pow(2);
        other.is_some_and(|o| f64::from(o) + c.margin_bits * f64::from(box_px) < f64::from(own))
    }

    #[test]
    fn stopping_sums_early_decides_as_the_full_sums() {
        let (l, r) = pair();
        let mut state = 3u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            state >> 33
        };
        let mut dropped = 0;
        for (search_px, tolerance_px, aggregate_radius_px, margin_bits) in [
            (8, 1.0, 2, 4.0),
            (3, 0.5, 1, 0.3),
            (12, 2.0, 0, 1.7),
            (8, 1.0, 3, 0.0),
        ] {
            let cfg = PhotometricConfig {
                search_px,
                tolerance_px,
                aggregate_radius_px,
                margin_bits,
                ..PhotometricConfig::default()
            };
            let p = PhotometricPair::new(&l, &r, &cfg).unwrap();
            for _ in 0..3000 {
                let (x, y) = ((next() % 60) as u32, (next() % 30) as u32);
                // Near the truth (5 px) and far from it, fractional.
                let d = (next() % 2000) as f32 / 100.0;
                let full = contradicts_in_full(&p, x, y, d);
                assert_eq!(p.contradicts(x, y, d), full, "({x}, {y}) d {d} {cfg:?}");
                dropped += usize::from(full);
            }
        }
        // Both outcomes were exercised.
        assert!(
            (500..11_000).contains(&dropped),
            "{dropped} of 12000 dropped"
        );
    }

    #[test]
    fn a_wrong_disparity_is_dropped_and_the_right_one_kept() {
        let (l, r) = pair();
        let p = PhotometricPair::new(&l, &r, &PhotometricConfig::default()).unwrap();
        let mut d = ImageBuf::filled(60, 30, 5.0f32);
        // A patch 4 px off, and one 0.4 px off (within tolerance).
        for y in 10..20 {
            for x in 20..30 {
                d.as_mut_slice()[y * 60 + x] = 9.0;
                d.as_mut_slice()[y * 60 + x + 15] = 5.4;
            }
        }
        let mut pd = ProjectedDisparity {
            disparity_noc_px: d.clone(),
            disparity_px: d,
            report: ProjectionReport {
                valid_px: 1800,
                noc_px: 1800,
                ..ProjectionReport::default()
            },
            nearest_z_m: ImageBuf::filled(60, 30, 1.0),
        };
        let n = apply_photometric_check(&mut pd, &p).unwrap();
        // Only patch pixels go (sound ones match at cost 0); a census of white noise has a
        // few chance matches within the search, so not all of the patch.
        let gone = |i: usize| pd.disparity_px.as_slice()[i].is_nan();
        let in_patch = |i: usize| (10..20).contains(&(i / 60)) && (20..30).contains(&(i % 60));
        assert!((0..1800).all(|i| !gone(i) || in_patch(i)));
        assert!(n >= 85, "{n} of the 4-px-off patch's 100 pixels dropped");
        assert_eq!(pd.report.photometric_px, n);
        assert_eq!(pd.report.valid_px, 1800 - n);
        assert!(pd.disparity_px.get(25, 15).unwrap().is_nan());
        assert!(pd.disparity_px.get(40, 15).unwrap().is_finite());
    }
}
