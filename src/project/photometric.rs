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
    /// do not compare).
    fn cost(&self, x: u32, y: u32, k: i64) -> Option<u32> {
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
            let yy = u32::try_from(yy).ok()?;
            let left = self.left.row(yy).get(l0..l1)?;
            let right = self.right.row(yy).get(r0..r1)?;
            sum += left
                .iter()
                .zip(right)
                .map(|(l, r)| (l ^ r).count_ones())
                .sum::<u32>();
        }
        Some(sum)
    }

    /// Whether the right image contradicts disparity `d` at left `(x, y)`.
    pub(crate) fn contradicts(&self, x: u32, y: u32, d: f32) -> bool {
        let c = &self.config;
        let d = f64::from(d);
        let (lo, hi) = ((d - c.tolerance_px).ceil(), (d + c.tolerance_px).floor());
        // Finite and < 256 px (the projection's cap), so the casts are exact.
        #[allow(clippy::cast_possible_truncation)]
        let (lo, hi, centre) = (lo as i64, hi.max(lo) as i64, d.round() as i64);
        // Every disparity of the pixel's own must be comparable, or it is not checked.
        let own = (lo..=hi).try_fold(None::<u32>, |m, k| {
            self.cost(x, y, k).map(|c| Some(m.map_or(c, |m| m.min(c))))
        });
        let Some(Some(own)) = own else {
            return false;
        };
        let s = i64::from(c.search_px);
        let other = (centre - s..=centre + s)
            .filter(|k| !(lo..=hi).contains(k))
            .filter_map(|k| self.cost(x, y, k))
            .min();
        let box_px = (2 * c.aggregate_radius_px + 1).pow(2);
        other.is_some_and(|o| f64::from(o) + c.margin_bits * f64::from(box_px) < f64::from(own))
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
    let drop: Vec<bool> = {
        use rayon::prelude::*;
        let d = disparity.disparity_px.as_slice();
        (0..d.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|p| {
                let v = d.get(p).copied().unwrap_or(f32::NAN);
                #[allow(clippy::cast_possible_truncation)]
                let (x, y) = ((p % w as usize) as u32, (p / w as usize) as u32);
                v.is_finite() && pair.contradicts(x, y, v)
            })
            .collect()
    };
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
