//! Boxes and a disparity map to one 3D point per fruit box.

use super::{
    DisparitySample, FruitBoxClass, FruitDepth, LocateBox, LocateError, LocateFruitConfig,
    PixelBox, RectView, pair_calyx_boxes, sample_disparity,
};
use crate::image::ImageBuf;

/// One located fruit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocatedFruit {
    /// Index of its fruit box in the input.
    pub fruit_box: usize,
    /// Index of the calyx box paired with it, if any (even when that box gave no disparity).
    pub calyx_box: Option<usize>,
    /// The box the point came from: the calyx box, or the fruit box as the fallback.
    pub source: FruitBoxClass,
    /// The point's pixel in the raw left image (the source box's centre), pixel-centre
    /// convention.
    pub uv_px: [f64; 2],
    /// The same pixel in the rectified left image.
    pub uv_rect_px: [f64; 2],
    /// The disparity used, its spread and count.
    pub sample: DisparitySample,
    /// The radius added behind the seen surface ([`FruitDepth::Centre`] on a fruit box), m.
    pub radius_m: Option<f64>,
    /// Position in the left camera frame, m (x right, y down, z forward).
    pub xyz_m: [f64; 3],
}

/// A box that gave no point, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct UnlocatedBox {
    /// Index of the box in the input.
    pub box_index: usize,
    /// Why: too few valid disparities, outside the rectified image, a calyx inside no fruit.
    pub reason: String,
}

/// A box under [`LocateFruitConfig::min_score`], not located.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkippedBox {
    /// Index of the box in the input.
    pub box_index: usize,
    /// Its confidence (a calyx box skipped with its fruit box has its own).
    pub score: Option<f64>,
}

/// The result of [`locate_fruits`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocateOutcome {
    /// The located fruits, in fruit-box order.
    pub located: Vec<LocatedFruit>,
    /// Boxes that gave no point: fruit boxes without a usable disparity, and calyx boxes that
    /// belong to no fruit box.
    pub unlocated: Vec<UnlocatedBox>,
    /// Boxes under the score: fruit boxes with their calyx box, and lone calyx boxes.
    pub skipped: Vec<SkippedBox>,
}

/// Locates each fruit box of `boxes` (raw left image) on `disparity` (rectified left frame):
/// the centre of its calyx box, or where that has too few valid disparities or there is none,
/// the centre of the fruit box; the disparity is the median over the central part of that box
/// ([`LocateFruitConfig`]). Fruit boxes under `cfg.min_score`, with their calyx box, and calyx
/// boxes in no fruit box under it are skipped.
///
/// # Errors
/// [`LocateError::DisparitySize`] when the map is not the rectified size;
/// [`LocateError::BadConfig`] for a setting out of range.
pub fn locate_fruits(
    view: &RectView,
    disparity: &ImageBuf<f32>,
    boxes: &[LocateBox],
    cfg: &LocateFruitConfig,
) -> Result<LocateOutcome, LocateError> {
    cfg.validate()?;
    let (w, h) = view.rectified_size();
    if (disparity.width(), disparity.height()) != (w, h) {
        return Err(LocateError::DisparitySize {
            got_width: disparity.width(),
            got_height: disparity.height(),
            width: w,
            height: h,
        });
    }
    let pairs = pair_calyx_boxes(boxes, cfg.calyx_inside_fraction);
    let mut out = LocateOutcome::default();
    let mut calyx_used = vec![false; boxes.len()];
    let below = |i: usize| {
        boxes
            .get(i)
            .and_then(|b| b.score)
            .is_some_and(|s| s < cfg.min_score)
    };
    let skip = |i: usize| SkippedBox {
        box_index: i,
        score: boxes.get(i).and_then(|b| b.score),
    };
    for &(ki, ci) in &pairs {
        if let Some(u) = ci.and_then(|c| calyx_used.get_mut(c)) {
            *u = true;
        }
        // Pairing comes first, so a skipped fruit takes its calyx along rather than leaving it
        // to be reported as a calyx in no fruit.
        if below(ki) {
            out.skipped.push(skip(ki));
            out.skipped.extend(ci.map(skip));
            continue;
        }
        let calyx = ci.and_then(|c| boxes.get(c));
        let from_calyx = calyx.map(|b| {
            locate_one(view, disparity, &b.bbox, cfg.calyx_central_fraction, cfg)
                .map(|seen| (FruitBoxClass::Calyx, seen))
        });
        let located = match from_calyx {
            Some(Ok(found)) => Ok(found),
            _ => boxes.get(ki).map_or(Err(Miss::Outside), |b| {
                locate_one(view, disparity, &b.bbox, cfg.fruit_central_fraction, cfg)
                    .map(|seen| (FruitBoxClass::Kiwi, seen))
            }),
        };
        let (source, (uv_px, uv_rect_px, sample, surface)) = match located {
            Ok(found) => found,
            Err(miss) => {
                out.unlocated.push(UnlocatedBox {
                    box_index: ki,
                    reason: match miss {
                        Miss::Outside => {
                            "its centre lies outside the rectified image (no disparity there)"
                                .into()
                        }
                        Miss::TooFew => format!(
                            "fewer than {} valid disparities in the central part of its box{}",
                            cfg.min_valid_px,
                            if calyx.is_some() {
                                " and of its calyx box"
                            } else {
                                ""
                            }
                        ),
                    },
                });
                continue;
            }
        };
        let mut p = surface;
        let mut radius_m = None;
        if source == FruitBoxClass::Kiwi
            && cfg.fruit_depth == FruitDepth::Centre
            && let Some(r) = boxes
                .get(ki)
                .and_then(|b| angular_radius_rad(view, &b.bbox))
                .map(|alpha| centre_radius_m(alpha, surface.norm()))
        {
            p = surface * ((surface.norm() + r) / surface.norm());
            radius_m = Some(r);
        }
        let left = view.left_from_rect(&p);
        out.located.push(LocatedFruit {
            fruit_box: ki,
            calyx_box: ci,
            source,
            uv_px,
            uv_rect_px,
            sample,
            radius_m,
            xyz_m: [left.x, left.y, left.z],
        });
    }
    for (i, b) in boxes.iter().enumerate() {
        if b.class == FruitBoxClass::Calyx && !calyx_used.get(i).copied().unwrap_or(true) {
            if below(i) {
                out.skipped.push(skip(i));
                continue;
            }
            out.unlocated.push(UnlocatedBox {
                box_index: i,
                reason: "a calyx box inside no fruit box".into(),
            });
        }
    }
    out.unlocated.sort_by_key(|u| u.box_index);
    out.skipped.sort_by_key(|u| u.box_index);
    Ok(out)
}

/// Why a box gave no point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Miss {
    /// Its centre lies outside the rectified image (or does not map there).
    Outside,
    /// Too few valid disparities in its central part.
    TooFew,
}

type Seen = ([f64; 2], [f64; 2], DisparitySample, nalgebra::Vector3<f64>);

/// The seen-surface point of one box: its centre's pixel (raw and rectified), the disparity
/// sample over its central part, and the point in the rectified left frame.
fn locate_one(
    view: &RectView,
    disparity: &ImageBuf<f32>,
    bbox: &PixelBox,
    fraction: f64,
    cfg: &LocateFruitConfig,
) -> Result<Seen, Miss> {
    let uv = bbox.centre_px();
    let uv_rect = view.raw_to_rect(uv).ok_or(Miss::Outside)?;
    let (w, h) = view.rectified_size();
    let inside = |c: f64, n: u32| c >= -0.5 && c <= f64::from(n) - 0.5;
    if !(inside(uv_rect[0], w) && inside(uv_rect[1], h)) {
        return Err(Miss::Outside);
    }
    let region = view
        .raw_box_to_rect(&bbox.central(fraction))
        .ok_or(Miss::Outside)?;
    let sample = sample_disparity(disparity, &region, cfg.min_valid_px).ok_or(Miss::TooFew)?;
    let p = view
        .rect_point(uv_rect, sample.disparity_px)
        .ok_or(Miss::TooFew)?;
    Ok((uv, uv_rect, sample, p))
}

/// The angular radius of the fruit a box outlines: half the mean of the angles its width and
/// its height subtend (rays through the raw camera, so a fruit near the image border, stretched
/// by the projection, is not taken for a larger one).
fn angular_radius_rad(view: &RectView, b: &PixelBox) -> Option<f64> {
    let [cx, cy] = b.centre_px();
    let across = view.ray_angle_rad([b.x_min - 0.5, cy], [b.x_max - 0.5, cy])?;
    let down = view.ray_angle_rad([cx, b.y_min - 0.5], [cx, b.y_max - 0.5])?;
    Some((across + down) / 4.0)
}

/// The radius of a sphere of angular radius `alpha` whose nearest surface lies `surface_m` from
/// the camera: `sin α = r / D` with `D = surface + r`, so `r = surface · sin α / (1 − sin α)`.
fn centre_radius_m(alpha_rad: f64, surface_m: f64) -> f64 {
    let s = alpha_rad.sin();
    if !(s > 0.0 && s < 1.0) {
        return 0.0;
    }
    surface_m * s / (1.0 - s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_filling_its_box_gives_its_radius() {
        // A 25 mm sphere 1 m away (centre): angular radius asin(r / D).
        let (r, d) = (0.025f64, 1.0f64);
        assert!((centre_radius_m((r / d).asin(), d - r) - r).abs() < 1e-12);
    }
}
