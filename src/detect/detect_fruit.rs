//! The pipeline: stages in paper 000's order, boxes with a confidence, picking ranks.

use super::{
    ColourFeature, DetectError, FruitConfig, Homomorphic, TrackConfig, TrackInput, clean_mask,
    colour_feature, disc_saturation, distance_transform, find_calyx, histogram, homomorphic_filter,
    inscribed_circle_peaks, pick_ranks, refine_calyx, region_grow, ridge_ratio, saturation,
    select_threshold, split_regions, track_fruits,
};
use crate::eval::BoxXywh;
use crate::image::{AnyImage, ImageBuf, LumaWeights, gray_f32};

/// The smallest image side the detector accepts, px.
pub const MIN_SIDE_PX: u32 = 16;

/// Box classes, numbered as `synth field`'s labels.txt (YOLO class ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FruitClass {
    /// A kiwifruit.
    Kiwi = 0,
    /// The calyx of a kiwifruit.
    Calyx = 1,
}

/// One detected box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FruitBox {
    /// Kiwi or calyx.
    pub class: FruitClass,
    /// The box, px (edges of the pixels it covers).
    pub bbox: BoxXywh,
    /// Confidence in `[0, 1]`.
    pub score: f64,
    /// Picking rank of a kiwi (0 first); `None` for a calyx.
    pub pick_rank: Option<usize>,
    /// Kiwi: centre of the maximum inscribed circle; calyx: centre of its box, px.
    pub centre_px: [f64; 2],
    /// Kiwi: inscribed radius; calyx: half the box's mean side, px.
    pub radius_px: f64,
    /// For a calyx, the index of its kiwi in the same list.
    pub fruit: Option<usize>,
    /// Track id over a sequence ([`assign_track_ids`]); a calyx has its kiwi's.
    pub track_id: Option<usize>,
}

/// The luminance the detector works on: BT.601 gray, homomorphically filtered.
#[must_use]
pub fn fruit_luma(image: &ImageBuf<[u8; 3]>, cfg: &FruitConfig) -> ImageBuf<f32> {
    filtered_luma(&plain_luma(image), cfg)
}

/// BT.601 gray of an RGB image.
fn plain_luma(image: &ImageBuf<[u8; 3]>) -> ImageBuf<f32> {
    gray_f32(&AnyImage::Rgb8(image.clone()), &LumaWeights::BT601)
}

/// [`fruit_luma`] from the gray image.
fn filtered_luma(gray: &ImageBuf<f32>, cfg: &FruitConfig) -> ImageBuf<f32> {
    homomorphic_filter(
        gray,
        &Homomorphic {
            gamma_high: cfg.homomorphic_gamma_high,
            gamma_low: cfg.homomorphic_gamma_low,
            c: cfg.homomorphic_c,
            d0: cfg.homomorphic_d0,
        },
    )
}

/// Kiwi and calyx boxes in an RGB image: each kiwi followed by its calyx where one is found,
/// kiwis strongest circle first.
///
/// # Errors
/// [`DetectError::TooSmall`] for an image under [`MIN_SIDE_PX`] on a side,
/// [`DetectError::BadConfig`] for a setting out of range.
pub fn detect_fruit(
    image: &ImageBuf<[u8; 3]>,
    cfg: &FruitConfig,
) -> Result<Vec<FruitBox>, DetectError> {
    cfg.validate()?;
    let (w, h) = (image.width(), image.height());
    if w < MIN_SIDE_PX || h < MIN_SIDE_PX {
        return Err(DetectError::TooSmall {
            width: w,
            height: h,
            min: MIN_SIDE_PX,
        });
    }
    let gray = plain_luma(image);
    let luma = filtered_luma(&gray, cfg);
    let feature = colour_feature(image, cfg.feature, cfg.feature_gain, cfg.feature_eps);
    let floor = match cfg.feature {
        ColourFeature::HsvHue => 0,
        _ => cfg.min_threshold_level,
    };
    let t = select_threshold(&histogram(feature.as_slice()), cfg.threshold, floor).unwrap_or(floor);
    let seeds = feature.map(|v| v > t);
    // Growth may not cross into the other side of the floor: fruit is redder than green.
    let grown = region_grow(&feature, &seeds, cfg.grow_tolerance);
    let grown = ImageBuf::from_vec(
        w,
        h,
        grown
            .as_slice()
            .iter()
            .zip(feature.as_slice())
            .zip(image.as_slice())
            .map(|((&g, &f), &p)| g && f > floor && saturation(p) >= cfg.grow_min_saturation)
            .collect(),
    )
    .unwrap_or(grown);
    let mask = clean_mask(&grown, cfg.close_radius_px, cfg.open_radius_px);
    let dt = distance_transform(&mask);
    let circles: Vec<([u32; 2], f64, f64)> = inscribed_circle_peaks(&dt, cfg.min_radius_px)
        .into_iter()
        .map(|(c, r)| (c, r, ridge_ratio(&dt, c, r)))
        .filter(|c| c.2 <= cfg.max_ridge)
        .collect();
    let regions = split_regions(&mask, &circles, cfg.extent);
    let mut boxes = Vec::new();
    let mut kiwis = Vec::new();
    for reg in &regions {
        let [x0, y0, x1, y1] = reg.bounds;
        let (bw, bh) = (f64::from(x1 - x0 + 1), f64::from(y1 - y0 + 1));
        let fill = (reg.area_px as f64 / (std::f64::consts::FRAC_PI_4 * bw * bh)).min(1.0);
        let shape = 1.0 - reg.ridge.min(1.0);
        let size = 1.0 - (-reg.radius_px / (2.0 * cfg.min_radius_px)).exp();
        let score = (fill * shape * size).clamp(0.0, 1.0);
        let centre = [f64::from(reg.centre[0]), f64::from(reg.centre[1])];
        if score < cfg.min_score
            || disc_saturation(image, centre, reg.radius_px / 2.0) < cfg.min_saturation
        {
            continue;
        }
        kiwis.push(boxes.len());
        boxes.push(FruitBox {
            class: FruitClass::Kiwi,
            bbox: BoxXywh::new(f64::from(x0), f64::from(y0), bw, bh),
            score,
            pick_rank: None,
            centre_px: centre,
            radius_px: reg.radius_px,
            fruit: None,
            track_id: None,
        });
        if let Some(c) = find_calyx(
            &luma,
            &mask,
            reg.bounds,
            reg.area_px,
            cfg.calyx_dark_fraction,
            cfg.calyx_min_px,
            cfg.calyx_max_area_fraction,
        ) {
            let [cx0, cy0, cx1, cy1] = refine_calyx(&gray, c.bounds).unwrap_or(c.bounds);
            let p = cfg.calyx_pad_px;
            let bbox = BoxXywh::new(
                f64::from(cx0) - p,
                f64::from(cy0) - p,
                f64::from(cx1 - cx0 + 1) + 2.0 * p,
                f64::from(cy1 - cy0 + 1) + 2.0 * p,
            );
            boxes.push(FruitBox {
                class: FruitClass::Calyx,
                bbox,
                score: (score * c.contrast).clamp(0.0, 1.0),
                pick_rank: None,
                centre_px: [bbox.x + bbox.w / 2.0, bbox.y + bbox.h / 2.0],
                radius_px: (bbox.w + bbox.h) / 4.0,
                fruit: kiwis.last().copied(),
                track_id: None,
            });
        }
    }
    let keys: Vec<([f64; 2], f64)> = kiwis
        .iter()
        .filter_map(|&i| boxes.get(i).map(|b| (b.centre_px, b.radius_px)))
        .collect();
    for (&i, rank) in kiwis.iter().zip(pick_ranks(&keys, w, h, cfg.pick_order)) {
        if let Some(b) = boxes.get_mut(i) {
            b.pick_rank = Some(rank);
        }
    }
    Ok(boxes)
}

/// Sets the track id of every box of a frame sequence (`frames[t]`: the frame's
/// [`fruit_luma`] and its boxes) by NCC tracking of the kiwis; a calyx gets its kiwi's id.
pub fn assign_track_ids(frames: &mut [(ImageBuf<f32>, Vec<FruitBox>)], cfg: &TrackConfig) {
    let inputs: Vec<Vec<(usize, TrackInput)>> = frames
        .iter()
        .map(|(_, boxes)| {
            boxes
                .iter()
                .enumerate()
                .filter(|(_, b)| b.class == FruitClass::Kiwi)
                .map(|(i, b)| {
                    (
                        i,
                        TrackInput {
                            centre: b.centre_px,
                            radius_px: b.radius_px,
                        },
                    )
                })
                .collect()
        })
        .collect();
    let plain: Vec<Vec<TrackInput>> = inputs
        .iter()
        .map(|v| v.iter().map(|(_, t)| *t).collect())
        .collect();
    let seq: Vec<(&ImageBuf<f32>, &[TrackInput])> = frames
        .iter()
        .zip(&plain)
        .map(|((img, _), p)| (img, p.as_slice()))
        .collect();
    let ids = track_fruits(&seq, cfg);
    for (((_, boxes), input), frame_ids) in frames.iter_mut().zip(&inputs).zip(ids) {
        for ((i, _), id) in input.iter().zip(frame_ids) {
            if let Some(b) = boxes.get_mut(*i) {
                b.track_id = Some(id);
            }
        }
        let kiwi_ids: Vec<Option<usize>> = boxes.iter().map(|b| b.track_id).collect();
        for b in boxes.iter_mut().filter(|b| b.class == FruitClass::Calyx) {
            b.track_id = b.fruit.and_then(|f| kiwi_ids.get(f).copied().flatten());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A canopy-like scene: sky, a leaf, three kiwis (two touching) with dark calyxes, a
    /// branch, lit by a light falling off 4× from left to right.
    fn scene() -> ImageBuf<[u8; 3]> {
        ImageBuf::from_fn(240, 160, |x, y| {
            let (xf, yf) = (f64::from(x), f64::from(y));
            let light = 1.0 - 0.75 * xf / 239.0;
            let mut c = [150.0, 190.0, 240.0];
            if (xf - 200.0).hypot(yf - 40.0) < 25.0 {
                c = [30.0, 70.0, 25.0];
            }
            if (yf - 0.3 * xf - 100.0).abs() < 4.0 {
                c = [70.0, 50.0, 35.0];
            }
            for (cx, cy) in [(50.0, 50.0), (72.0, 52.0), (170.0, 110.0)] {
                let d = (xf - cx).hypot(yf - cy);
                if d <= 11.0 {
                    c = if (xf - cx - 3.0).hypot(yf - cy - 3.0) < 2.5 {
                        [8.0, 7.0, 5.0]
                    } else {
                        [130.0, 95.0, 55.0]
                    };
                }
            }
            c.map(|v| (v * light) as u8)
        })
    }

    #[test]
    fn finds_the_kiwis_their_calyxes_and_not_the_branch() {
        let boxes = detect_fruit(&scene(), &FruitConfig::default()).unwrap();
        let kiwis: Vec<&FruitBox> = boxes
            .iter()
            .filter(|b| b.class == FruitClass::Kiwi)
            .collect();
        assert_eq!(kiwis.len(), 3, "{boxes:#?}");
        for (cx, cy) in [(50.0, 50.0), (72.0, 52.0), (170.0, 110.0)] {
            let k = kiwis
                .iter()
                .find(|b| (b.centre_px[0] - cx).hypot(b.centre_px[1] - cy) < 2.5)
                .unwrap_or_else(|| panic!("no kiwi at {cx}, {cy}: {kiwis:#?}"));
            assert!(
                k.bbox.w >= 18.0 && k.bbox.w <= 24.0 && k.bbox.h >= 21.0 && k.bbox.h <= 24.0,
                "{k:?}"
            );
            assert!(k.score > 0.2, "{k:?}");
        }
        let calyxes: Vec<&FruitBox> = boxes
            .iter()
            .filter(|b| b.class == FruitClass::Calyx)
            .collect();
        assert_eq!(calyxes.len(), 3, "{boxes:#?}");
        for c in &calyxes {
            let k = &boxes[c.fruit.unwrap()];
            let (dx, dy) = (
                c.centre_px[0] - k.centre_px[0],
                c.centre_px[1] - k.centre_px[1],
            );
            assert!(
                (dx - 3.5).abs() < 1.5 && (dy - 3.5).abs() < 1.5,
                "{c:?} in {k:?}"
            );
        }
        let mut ranks: Vec<usize> = kiwis.iter().map(|k| k.pick_rank.unwrap()).collect();
        ranks.sort_unstable();
        assert_eq!(ranks, vec![0, 1, 2]);
    }

    #[test]
    fn colourless_glare_is_not_fruit() {
        // Overexposed sky on blue: white at the centre warming to a red–green excess of 40
        // levels at the rim, so it passes the red–green threshold, but barely saturated.
        let img = ImageBuf::from_fn(100, 100, |x, y| {
            let t = (f64::from(x) - 50.0).hypot(f64::from(y) - 50.0) / 14.0;
            if t <= 1.0 {
                [255.0, 255.0 - 40.0 * t, 255.0 - 55.0 * t].map(|v| v as u8)
            } else {
                [150, 190, 240]
            }
        });
        let kiwis = |cfg: &FruitConfig| -> Vec<[f64; 2]> {
            detect_fruit(&img, cfg)
                .unwrap()
                .iter()
                .filter(|b| b.class == FruitClass::Kiwi)
                .map(|b| b.centre_px)
                .collect()
        };
        let found = kiwis(&FruitConfig::default());
        assert!(found.is_empty(), "{found:?}");
        let no_gate = FruitConfig {
            min_saturation: 0.0,
            grow_min_saturation: 0.0,
            ..FruitConfig::default()
        };
        let ungated = kiwis(&no_gate);
        assert!(
            ungated
                .iter()
                .any(|c| (c[0] - 50.0).hypot(c[1] - 50.0) < 4.0),
            "without the gate the glare is a fruit: {ungated:?}"
        );
    }

    #[test]
    fn a_grey_post_touching_a_fruit_is_not_grown_into() {
        // A kiwi against a grey post whose sensor noise puts R a few levels above G on most of
        // its pixels: red enough for the colour threshold, but colourless.
        let img = ImageBuf::from_fn(160, 100, |x, y| {
            let (xf, yf) = (f64::from(x), f64::from(y));
            if (xf - 60.0).hypot(yf - 50.0) <= 11.0 {
                [130, 95, 55]
            } else if (71..=100).contains(&x) {
                if (3 * x + y) % 4 == 0 {
                    [96, 98, 92]
                } else {
                    [104, 94, 90]
                }
            } else if (xf - 30.0).hypot(yf - 30.0) < 14.0 {
                [30, 70, 25]
            } else {
                [150, 190, 240]
            }
        });
        let kiwis = |cfg: &FruitConfig| -> Vec<BoxXywh> {
            detect_fruit(&img, cfg)
                .unwrap()
                .iter()
                .filter(|b| b.class == FruitClass::Kiwi)
                .map(|b| b.bbox)
                .collect()
        };
        let found = kiwis(&FruitConfig::default());
        assert_eq!(found.len(), 1, "{found:?}");
        let b = found[0];
        assert!(
            (b.x - 49.0).abs() <= 1.0 && (b.w - 23.0).abs() <= 1.0 && (b.h - 23.0).abs() <= 1.0,
            "{b:?}"
        );
        let ungated = kiwis(&FruitConfig {
            grow_min_saturation: 0.0,
            ..FruitConfig::default()
        });
        assert!(
            ungated.iter().all(|b| b.w > 26.0),
            "without the gate the post joins the fruit: {ungated:?}"
        );
    }

    #[test]
    fn small_images_and_bad_settings_are_refused() {
        let tiny = ImageBuf::filled(8, 8, [0u8; 3]);
        assert!(matches!(
            detect_fruit(&tiny, &FruitConfig::default()),
            Err(DetectError::TooSmall { .. })
        ));
        let cfg = FruitConfig {
            extent: 0.5,
            ..FruitConfig::default()
        };
        let err = detect_fruit(&scene(), &cfg).unwrap_err().to_string();
        assert!(err.contains("extent") && err.contains("0.5"), "{err}");
    }
}
