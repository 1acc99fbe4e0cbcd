//! The reference stereo matcher: census transform, Hamming costs, semi-global aggregation over
//! 4 or 8 paths (Hirschmüller 2008), winner-take-all with sub-pixel refinement, uniqueness,
//! left–right check, speckle filter and optional median and fill.
//!
//! [`match_stereo`] takes a rectified gray pair and returns both views' disparities in pixels
//! (NaN: no disparity). Memory: one u16 volume of partial path sums (2 bytes per pixel and
//! disparity, 472 MB at 1280×720×256), plus a few rows of matching and path costs per sweep.

mod aggregate;
mod census;
mod config;
mod cost;
mod error;
mod filters;
mod path_step;
mod select;
mod sum_volume;
mod sweep;

pub use census::census;
pub use config::{PathCount, SgmConfig, Subpixel};
pub use error::StereoError;

use crate::image::ImageBuf;
use select::Reject;

/// How many pixels each stage left without a disparity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct MatchCounts {
    /// Pixels of the left image.
    pub pixels: u64,
    /// Pixels with a disparity in the output.
    pub valid_px: u64,
    /// Best match outside the right image.
    pub border_px: u64,
    /// Failed the uniqueness test.
    pub ambiguous_px: u64,
    /// Failed the left–right check.
    pub left_right_px: u64,
    /// Removed by the speckle filter.
    pub speckle_px: u64,
    /// Filled by the row fill (only with `fill`).
    pub filled_px: u64,
}

/// The matcher's output, in the rectified frames of the pair.
#[derive(Clone, Debug)]
pub struct StereoMatch {
    /// Left view's disparity, pixels (NaN: none).
    pub disparity_px: ImageBuf<f32>,
    /// Right view's disparity, pixels (NaN: none), from the same aggregated costs.
    pub right_disparity_px: ImageBuf<f32>,
    /// Left view's confidence, 0–255: how much the best cost beats the best one more than
    /// 1 px away (`255 · (second − best) / second`); 0 where there is no disparity.
    pub confidence: ImageBuf<u8>,
    /// Counts per stage.
    pub counts: MatchCounts,
}

/// Matches a rectified gray pair.
///
/// # Errors
/// [`StereoError::SizeMismatch`] when the images differ in size, and the config's errors
/// ([`SgmConfig::validate`]).
pub fn match_stereo(
    left: &ImageBuf<u8>,
    right: &ImageBuf<u8>,
    config: &SgmConfig,
) -> Result<StereoMatch, StereoError> {
    if (left.width(), left.height()) != (right.width(), right.height()) {
        return Err(StereoError::SizeMismatch {
            left_width: left.width(),
            left_height: left.height(),
            right_width: right.width(),
            right_height: right.height(),
        });
    }
    config.validate(left.width())?;
    let (wu, hu) = (left.width(), left.height());
    let (w, h) = (wu as usize, hu as usize);
    let (cl, cr) = rayon::join(
        || census(left, config.census_width_px, config.census_height_px),
        || census(right, config.census_width_px, config.census_height_px),
    );
    let sel = sweep::sweep(&cl, &cr, left, config);
    drop((cl, cr));
    let mut counts = MatchCounts {
        pixels: (w * h) as u64,
        ..MatchCounts::default()
    };
    for r in &sel.reject {
        match r {
            Reject::None => {}
            Reject::Border => counts.border_px += 1,
            Reject::Ambiguous => counts.ambiguous_px += 1,
            Reject::LeftRight => counts.left_right_px += 1,
        }
    }
    let (mut dl, mut dr) = (sel.left_px, sel.right_px);
    let (window, range) = (config.speckle_window_px, config.speckle_range_px);
    let (speckle_px, ()) = rayon::join(
        || {
            let n = filters::remove_speckles(&mut dl, w, h, window, range);
            if config.median {
                dl = filters::median3(&dl, w, h);
            }
            n
        },
        || {
            filters::remove_speckles(&mut dr, w, h, window, range);
            if config.median {
                dr = filters::median3(&dr, w, h);
            }
        },
    );
    counts.speckle_px = speckle_px as u64;
    let mut confidence = sel.confidence;
    for (c, d) in confidence.iter_mut().zip(&dl) {
        if d.is_nan() {
            *c = 0;
        }
    }
    counts.valid_px = dl.iter().filter(|d| !d.is_nan()).count() as u64;
    if config.fill {
        filters::fill_rows(&mut dl, w);
        filters::fill_rows(&mut dr, w);
        counts.filled_px = dl.iter().filter(|d| !d.is_nan()).count() as u64 - counts.valid_px;
    }
    let image = |v: Vec<f32>| {
        ImageBuf::from_vec(wu, hu, v).unwrap_or_else(|| ImageBuf::filled(wu, hu, f32::NAN))
    };
    Ok(StereoMatch {
        disparity_px: image(dl),
        right_disparity_px: image(dr),
        confidence: ImageBuf::from_vec(wu, hu, confidence)
            .unwrap_or_else(|| ImageBuf::filled(wu, hu, 0)),
        counts,
    })
}
