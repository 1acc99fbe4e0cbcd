//! TSPFA stage 2's sky mask (paper 001, §2.2.2): local Otsu on the left gray image, sky where
//! the gray level reaches the local threshold, then a morphological clean-up.

#[cfg(test)]
use image::{GrayImage, Luma};
#[cfg(test)]
use imageproc::region_labelling::{Connectivity, connected_components};

use rayon::prelude::*;

use super::ImageBuf;
use super::binary_components::drop_small_components;
use super::binary_morphology::{dilate_disk, erode_disk};
use super::otsu_local::local_otsu_bimodal;

/// Sky mask settings.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct SkyMaskParams {
    /// Radius of the local Otsu disk, pixels. Default 15: a 31 px window spans a few leaves at
    /// 1280×720 from a camera looking up at a canopy 1–2 m away, enough to hold both sky and
    /// canopy wherever a boundary is near (001 does not give its window).
    pub radius_px: u32,
    /// Windows whose two Otsu classes have means closer than this (gray levels) are unimodal:
    /// Otsu would split them through their noise (a clear sky, a shaded canopy), so their
    /// pixels are classified by the whole image's Otsu threshold instead. Default 32 (1/8 of
    /// the range; sky against canopy differs by far more, while splitting Gaussian noise of
    /// σ gives a gap near 1.6σ). 0 turns it off: pure `rank.otsu` classification.
    pub min_class_gap: u8,
    /// Opening of the sky (erosion then dilation) with a disk of this radius, pixels. Default 1:
    /// removes bright specks under 3 px wide inside the canopy (sensor noise, glints), below
    /// what the LiDAR and the calibration resolve. 0 turns it off.
    pub open_radius_px: u8,
    /// Closing of the sky with a disk of this radius. Default 0 (off): a closing erases wires
    /// and thin branches seen against the sky, the thin obstacles 001 keeps ground truth for.
    pub close_radius_px: u8,
    /// Sky components (8-connected) smaller than this become canopy. Default 64 px: a gap of
    /// less than about 8×8 px between leaves is too small to trust as sky.
    pub min_sky_component_px: u32,
    /// Canopy components smaller than this become sky. Default 0 (off), for the same reason
    /// as the closing: an isolated wire segment is a small canopy component.
    pub min_canopy_component_px: u32,
}

impl Default for SkyMaskParams {
    fn default() -> Self {
        Self {
            radius_px: 15,
            min_class_gap: 32,
            open_radius_px: 1,
            close_radius_px: 0,
            min_sky_component_px: 64,
            min_canopy_component_px: 0,
        }
    }
}

/// The mask and what went into it.
#[derive(Clone, Debug, PartialEq)]
pub struct SkyMask {
    /// `true` on sky.
    pub sky: ImageBuf<bool>,
    /// The local Otsu threshold of every pixel (scikit-image's `rank.otsu` values).
    pub thresholds: ImageBuf<u8>,
    /// Sky pixels before the clean-up (`gray ≥ threshold`).
    pub raw_sky_px: u64,
    /// Sky pixels after it.
    pub sky_px: u64,
}

#[cfg(test)]
fn to_gray(mask: &ImageBuf<bool>) -> GrayImage {
    let data = mask
        .as_slice()
        .iter()
        .map(|&s| if s { 255 } else { 0 })
        .collect();
    GrayImage::from_raw(mask.width(), mask.height(), data)
        .unwrap_or_else(|| GrayImage::new(mask.width(), mask.height()))
}

#[cfg(test)]
fn from_gray(img: &GrayImage) -> ImageBuf<bool> {
    ImageBuf::from_fn(img.width(), img.height(), |x, y| {
        img.get_pixel(x, y).0[0] > 0
    })
}

/// Sets to `false` the `true` components (8-connected) smaller than `min_px`: imageproc's
/// labelling, the reference for [`drop_small_components`].
#[cfg(test)]
fn drop_small_components_imageproc(mask: &ImageBuf<bool>, min_px: u32) -> ImageBuf<bool> {
    if min_px <= 1 {
        return mask.clone();
    }
    let labels = connected_components(&to_gray(mask), Connectivity::Eight, Luma([0u8]));
    let mut sizes: Vec<u32> = Vec::new();
    for &l in labels.as_raw() {
        let l = l as usize;
        if l >= sizes.len() {
            sizes.resize(l + 1, 0);
        }
        if let Some(s) = sizes.get_mut(l) {
            *s += 1;
        }
    }
    ImageBuf::from_fn(mask.width(), mask.height(), |x, y| {
        let l = labels.get_pixel(x, y).0[0];
        l != 0 && sizes.get(l as usize).is_some_and(|&s| s >= min_px)
    })
}

fn count(mask: &ImageBuf<bool>) -> u64 {
    mask.as_slice().par_iter().filter(|&&s| s).count() as u64
}

/// The sky mask of an 8-bit gray image: sky where `gray ≥ local_otsu(gray, disk(radius))`
/// (scikit-image's documented use of `rank.otsu`), except in unimodal windows (class gap
/// below `min_class_gap`, uniform windows included, whose threshold is 0), where sky is
/// `gray >` the global Otsu threshold (skimage's `threshold_otsu` convention); then opening, closing, and removal of small sky and canopy
/// components, in that order.
#[must_use]
pub fn sky_mask(gray: &ImageBuf<u8>, params: &SkyMaskParams) -> SkyMask {
    let split = local_otsu_bimodal(gray, params.radius_px, params.min_class_gap);
    // What follows the local Otsu would otherwise run on one core: rows (and blocks for the
    // histogram, whose integer sums do not depend on the split) run in parallel.
    let thresholds = ImageBuf::from_rows_par(gray.width(), gray.height(), 0, |y, row| {
        let y = u32::try_from(y).unwrap_or(u32::MAX);
        for (o, &(t, _)) in row.iter_mut().zip(split.row(y)) {
            *o = t;
        }
    });
    let hist = gray
        .as_slice()
        .par_chunks(1 << 16)
        .map(crate::stats::histogram)
        .reduce(
            || [0u64; 256],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    let global = crate::stats::otsu_bin(&hist);
    // `split` is computed from `gray`: the same size, row for row.
    debug_assert_eq!(
        (split.width(), split.height()),
        (gray.width(), gray.height())
    );
    let raw = ImageBuf::from_rows_par(gray.width(), gray.height(), false, |y, row| {
        let y = y as u32;
        for ((o, &g), &(t, bimodal)) in row.iter_mut().zip(gray.row(y)).zip(split.row(y)) {
            *o = if bimodal {
                g >= t
            } else {
                usize::from(g) > global
            };
        }
    });
    let raw_sky_px = count(&raw);
    // imageproc's open_mut / close_mut with Norm::L2, without its distance transforms.
    let mut sky = raw;
    if params.open_radius_px > 0 {
        sky = dilate_disk(
            &erode_disk(&sky, params.open_radius_px),
            params.open_radius_px,
        );
    }
    if params.close_radius_px > 0 {
        sky = erode_disk(
            &dilate_disk(&sky, params.close_radius_px),
            params.close_radius_px,
        );
    }
    let mut sky = drop_small_components(&sky, params.min_sky_component_px);
    if params.min_canopy_component_px > 1 {
        let canopy = drop_small_components(&sky.map(|s| !s), params.min_canopy_component_px);
        sky = canopy.map(|c| !c);
    }
    let sky_px = count(&sky);
    SkyMask {
        sky,
        thresholds,
        raw_sky_px,
        sky_px,
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_rng::Lcg;
    use super::*;
    use imageproc::distance_transform::Norm;

    #[test]
    fn bright_sky_above_dark_canopy_with_specks_and_a_wire() {
        // Top half sky (200 ± 10), bottom canopy (60 ± 10); a 1 px bright speck in the canopy, a
        // 2 px dark wire across the sky.
        let (w, h) = (80u32, 60u32);
        let img = ImageBuf::from_fn(w, h, |x, y| {
            let n = u8::try_from((x * 7 + y * 13) % 21).unwrap();
            if y == 45 && x == 40 {
                255
            } else if (14..16).contains(&y) {
                40 + n
            } else if y < 30 {
                190 + n
            } else {
                50 + n
            }
        });
        let m = sky_mask(&img, &SkyMaskParams::default());
        assert_eq!(m.sky.get(40, 45), Some(false), "speck removed");
        assert_eq!(m.sky.get(40, 15), Some(false), "wire kept as non-sky");
        let sky_rows = (0..10).chain(20..28);
        let (mut sky_ok, mut n_sky) = (0, 0);
        for y in sky_rows {
            for x in 0..w {
                n_sky += 1;
                sky_ok += usize::from(m.sky.get(x, y) == Some(true));
            }
        }
        assert!(sky_ok * 100 >= n_sky * 95, "{sky_ok}/{n_sky}");
        let canopy_wrong = (35..60)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| m.sky.get(x, y) == Some(true))
            .count();
        assert!(canopy_wrong * 100 <= (25 * 80) * 5, "{canopy_wrong}");
        assert!(m.sky_px <= m.raw_sky_px);
    }

    #[test]
    fn component_removal_and_morphology() {
        let mut mask = ImageBuf::filled(20, 20, false);
        for (x, y) in [(2, 2), (3, 2), (2, 3)] {
            *mask.get_mut(x, y).unwrap() = true;
        }
        for y in 10..18 {
            for x in 10..18 {
                *mask.get_mut(x, y).unwrap() = true;
            }
        }
        let out = drop_small_components(&mask, 10);
        assert_eq!(count(&out), 64);
        assert_eq!(out.get(2, 2), Some(false));
        assert_eq!(out, drop_small_components_imageproc(&mask, 10));
        // Run-based labelling equals imageproc's on random masks (diagonal contacts, borders,
        // one row, one column), sizes around every threshold.
        let mut rng = Lcg(11);
        for m in rng.shaped_masks() {
            for min_px in [0, 1, 2, 3, 5, 9, 30, 200, 5000] {
                assert_eq!(
                    drop_small_components(&m, min_px),
                    drop_small_components_imageproc(&m, min_px),
                    "{}x{} min {min_px}",
                    m.width(),
                    m.height()
                );
            }
        }
        // imageproc's opening with an L2 disk of radius 1 removes the 3-pixel blob too.
        let mut g = to_gray(&mask);
        imageproc::morphology::open_mut(&mut g, Norm::L2, 1);
        let opened = from_gray(&g);
        assert_eq!(opened.get(2, 2), Some(false));
        assert_eq!(opened.get(13, 13), Some(true));
    }
}
