//! The matcher's settings: one documented struct, defaults chosen by measurement on Middlebury
//! pairs and `synth field` captures (README, "stereo match").

use serde::{Deserialize, Serialize};

use super::StereoError;

/// How many aggregation directions semi-global matching sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum PathCount {
    /// Horizontal and vertical, both ways: half the work, streaks along the axes.
    Four,
    /// The four axes and the four diagonals (Hirschmüller 2008).
    Eight,
}

/// How the winner's integer disparity is refined to a fraction of a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Subpixel {
    /// No refinement: integer disparities.
    None,
    /// A parabola through the three costs around the minimum (OpenCV's SGBM).
    Parabola,
    /// Two lines of equal and opposite slope through them (the fit that suits costs that grow
    /// linearly with the shift, as Hamming distances of census bits do).
    Equiangular,
}

/// Settings of the census + semi-global matcher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SgmConfig {
    /// Smallest disparity searched, pixels.
    pub min_disp_px: u32,
    /// One past the largest disparity searched, pixels (OpenCV's `minDisparity +
    /// numDisparities`). 128 covers a 12 cm baseline at 0.65 m with a 700 px focal length.
    pub max_disp_px: u32,
    /// Census window width, pixels (odd). 9×7 = 63 comparisons fills a u64 and is what the
    /// fastest CPU and GPU SGMs use; wider windows blur depth edges.
    pub census_width_px: u32,
    /// Census window height, pixels (odd; width × height ≤ 65).
    pub census_height_px: u32,
    /// Aggregation directions.
    pub paths: PathCount,
    /// Penalty of a ±1 px disparity change between neighbours, in census bits (the cost unit).
    /// 14 (with P2 160) beat 10/120, 8/96 and 20/240 on bad-2 over Cones, Teddy and the orchard
    /// capture (README, "stereo match").
    pub p1: u16,
    /// Penalty of a larger jump, in census bits (at most 8000 so eight path sums fit u16).
    pub p2: u16,
    /// Intensity step at which the large-jump penalty halves, gray levels: P2 is
    /// `max(P1 + 1, P2 · s / (|ΔI| + s))` across an intensity step ΔI, so depth edges that
    /// coincide with image edges are cheap (0: constant P2). 32 measured better than 0 and 16
    /// on all three pairs.
    pub p2_intensity_scale: u16,
    /// Sub-pixel refinement.
    pub subpixel: Subpixel,
    /// Sub-pixel fit on the matching costs summed over a (2r + 1)² window at the winning
    /// disparity, radius r in pixels; 0: on the aggregated costs, whose curve the P1 penalty
    /// flattens (pixel locking).
    pub subpixel_window_px: u32,
    /// Margin in percent by which the best cost must beat every disparity more than 1 px away
    /// (OpenCV's `uniquenessRatio`; 0: off). Off by default: with the left–right check the
    /// test removed more right disparities than wrong ones (5 %: bad-2 up by 0.2–1.6 points).
    pub uniqueness_pct: u8,
    /// Largest difference between the left disparity and the right disparity it points at,
    /// pixels (OpenCV's `disp12MaxDiff`; negative: no left–right check). 2 rather than 1: the
    /// right view's integer winner is one pixel off on slanted surfaces often enough that 1
    /// cost 3 points of density on the orchard capture; 3 gains little more.
    pub lr_max_diff_px: i32,
    /// Connected regions of similar disparity smaller than this are removed, pixels (OpenCV's
    /// `speckleWindowSize`; 0: off).
    pub speckle_window_px: u32,
    /// Neighbours whose disparities differ by at most this belong to one region, pixels
    /// (OpenCV's `speckleRange`).
    pub speckle_range_px: f32,
    /// A 3×3 median over valid pixels after the filters.
    pub median: bool,
    /// Fill invalid pixels from the nearer-background valid neighbour in the row (the KITTI
    /// devkit's rule); off, invalid pixels stay NaN.
    pub fill: bool,
}

impl Default for SgmConfig {
    fn default() -> Self {
        Self {
            min_disp_px: 0,
            max_disp_px: 128,
            census_width_px: 9,
            census_height_px: 7,
            paths: PathCount::Eight,
            p1: 14,
            p2: 160,
            p2_intensity_scale: 32,
            subpixel: Subpixel::Equiangular,
            subpixel_window_px: 2,
            uniqueness_pct: 0,
            lr_max_diff_px: 2,
            speckle_window_px: 100,
            speckle_range_px: 2.0,
            median: false,
            fill: false,
        }
    }
}

impl SgmConfig {
    /// Checks every setting against the image width.
    ///
    /// # Errors
    /// [`StereoError::BadRange`] or [`StereoError::BadConfig`] naming the setting.
    pub fn validate(&self, width: u32) -> Result<(), StereoError> {
        if self.min_disp_px >= self.max_disp_px
            || self.max_disp_px > width
            || self.max_disp_px - self.min_disp_px > u32::from(u16::MAX)
        {
            return Err(StereoError::BadRange {
                min_disp_px: self.min_disp_px,
                max_disp_px: self.max_disp_px,
                width,
            });
        }
        let bad = |key, value: String, reason| Err(StereoError::BadConfig { key, value, reason });
        for (key, v) in [
            ("census_width_px", self.census_width_px),
            ("census_height_px", self.census_height_px),
        ] {
            if v % 2 == 0 || v > 15 {
                return bad(key, v.to_string(), "an odd number of pixels, 1 to 15");
            }
        }
        if self.census_width_px * self.census_height_px > 65 {
            return bad(
                "census_width_px",
                format!("{}x{}", self.census_width_px, self.census_height_px),
                "the window may hold at most 65 pixels (64 comparisons in a u64)",
            );
        }
        if self.p1 == 0 || self.p2 <= self.p1 || self.p2 > 8000 {
            return bad(
                "p2",
                format!("{} (p1 {})", self.p2, self.p1),
                "need 0 < p1 < p2 <= 8000",
            );
        }
        if self.uniqueness_pct >= 100 {
            return bad(
                "uniqueness_pct",
                self.uniqueness_pct.to_string(),
                "a percentage below 100",
            );
        }
        if !(self.speckle_range_px.is_finite() && self.speckle_range_px >= 0.0) {
            return bad(
                "speckle_range_px",
                self.speckle_range_px.to_string(),
                "a finite number of pixels >= 0",
            );
        }
        Ok(())
    }

    /// Disparities searched.
    #[must_use]
    pub fn disparities(&self) -> usize {
        (self.max_disp_px - self.min_disp_px) as usize
    }
}
