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

/// The result of [`locate_fruits`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocateOutcome {
    /// The located fruits, in fruit-box order.
    pub located: Vec<LocatedFruit>,
    /// Boxes that gave no point: fruit boxes without a usable disparity, and calyx boxes that
    /// belong to no fruit box.
    pub unlocated: Vec<UnlocatedBox>,
}

/// Locates each fruit box of `boxes` (raw left image) on `disparity` (rectified left frame):
/// the centre of its calyx box, or where that has too few valid disparities or there is none,
/// the centre of the fruit box; the disparity is the median over the central part of that box
/// ([`LocateFruitConfig`]).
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
    for &(ki, ci) in &pairs {
        if let Some(u) = ci.and_then(|c| calyx_used.get_mut(c)) {
            *u = true;
        }
        let calyx = ci.and_then(|c| boxes.get(c).map(|b| (c, b)));
        let from_calyx = calyx.and_then(|(_, b)| {
            locate_one(view, disparity, &b.bbox, cfg.calyx_central_fraction, cfg)
        });
        let located = match from_calyx {
            Some((uv, uv_rect, sample, p)) => Some((FruitBoxClass::Calyx, uv, uv_rect, sample, p)),
            None => boxes.get(ki).and_then(|b| {
                locate_one(view, disparity, &b.bbox, cfg.fruit_central_fraction, cfg)
                    .map(|(uv, r, s, p)| (FruitBoxClass::Kiwi, uv, r, s, p))
            }),
        };
        let Some((source, uv_px, uv_rect_px, sample, surface)) = located else {
            out.unlocated.push(UnlocatedBox {
                box_index: ki,
                reason: format!(
                    "fewer than {} valid disparities in its central part{}",
                    cfg.min_valid_px,
                    if calyx.is_some() {
                        " or its calyx box's"
                    } else {
                        ""
                    }
                ),
            });
            continue;
        };
        let mut p = surface;
        let mut radius_m = None;
        if source == FruitBoxClass::Kiwi
            && cfg.fruit_depth == FruitDepth::Centre
            && let Some(r) = boxes
                .get(ki)
                .and_then(|b| view.raw_box_to_rect(&b.bbox))
                .map(|rb| centre_radius_m(&rb, surface.norm(), view.fx_px()))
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
            out.unlocated.push(UnlocatedBox {
                box_index: i,
                reason: "a calyx box inside no fruit box".into(),
            });
        }
    }
    out.unlocated.sort_by_key(|u| u.box_index);
    Ok(out)
}

/// The seen-surface point of one box: its centre's pixel (raw and rectified), the disparity
/// sample over its central part, and the point in the rectified left frame.
fn locate_one(
    view: &RectView,
    disparity: &ImageBuf<f32>,
    bbox: &PixelBox,
    fraction: f64,
    cfg: &LocateFruitConfig,
) -> Option<([f64; 2], [f64; 2], DisparitySample, nalgebra::Vector3<f64>)> {
    let uv = bbox.centre_px();
    let uv_rect = view.raw_to_rect(uv)?;
    let region = view.raw_box_to_rect(&bbox.central(fraction))?;
    let sample = sample_disparity(disparity, &region, cfg.min_valid_px)?;
    let p = view.rect_point(uv_rect, sample.disparity_px)?;
    Some((uv, uv_rect, sample, p))
}

/// The radius of a sphere whose silhouette fills `rect_box` (mean half-size) and whose nearest
/// surface lies `surface_m` from the camera: half-angle `α = atan(half / f)`, `sin α = r / D`,
/// `D = surface + r`, so `r = surface · sin α / (1 − sin α)`.
fn centre_radius_m(rect_box: &PixelBox, surface_m: f64, fx_px: f64) -> f64 {
    let half_px = ((rect_box.x_max - rect_box.x_min) + (rect_box.y_max - rect_box.y_min)) / 4.0;
    let s = (half_px / fx_px).atan().sin();
    if s >= 1.0 || s <= 0.0 {
        return 0.0;
    }
    surface_m * s / (1.0 - s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_filling_its_box_gives_its_radius() {
        // A 25 mm sphere 1 m away (centre) seen by f = 700 px: half-size f·tan(asin(r/D)).
        let (r, d, f) = (0.025f64, 1.0f64, 700.0f64);
        let half = f * (r / d).asin().tan();
        let b = PixelBox {
            x_min: 0.0,
            y_min: 0.0,
            x_max: 2.0 * half,
            y_max: 2.0 * half,
        };
        assert!((centre_radius_m(&b, d - r, f) - r).abs() < 1e-9);
    }
}
