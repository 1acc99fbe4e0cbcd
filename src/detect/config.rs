//! The fruit detector's settings, with paper 000's values where it gives them.

use super::{ColourFeature, DetectError, PickOrder, ThresholdMethod};

/// Settings of [`super::detect_fruit`] (TOML keys are the field names; missing keys keep these
/// defaults).
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct FruitConfig {
    /// Homomorphic filter gain of the high frequencies, `rh > 1` (paper 000 gives only
    /// `rh > 1`; 1.5 is the usual textbook value).
    pub homomorphic_gamma_high: f64,
    /// Homomorphic filter gain of the low frequencies, `rl < 1` (0.5: the illumination's
    /// contrast is square-rooted).
    pub homomorphic_gamma_low: f64,
    /// Homomorphic transfer function's `c` (paper 000: 4).
    pub homomorphic_c: f64,
    /// Homomorphic transfer function's `d0`, frequency samples (paper 000: 4.8).
    pub homomorphic_d0: f64,
    /// The colour feature (measured best: the normalised red–green difference).
    pub feature: ColourFeature,
    /// Gain of the feature onto 8-bit levels (256: a red–green ratio step of 1/256 is a level).
    pub feature_gain: f64,
    /// Added to `R + G` in the ratio, levels: keeps sensor noise on near-black pixels from
    /// giving them a strong colour (10: the noise is a few levels).
    pub feature_eps: f64,
    /// Global threshold of the feature image (paper 000: Otsu; the iterative threshold too).
    pub threshold: ThresholdMethod,
    /// The threshold is re-applied to the upper class while below this level (128: R = G;
    /// fruit is redder than green, so a split below it is the one between leaves and sky).
    pub min_threshold_level: u8,
    /// Region growing tolerance, feature levels (paper 000: T = 30).
    pub grow_tolerance: f64,
    /// Closing radius of the mask, px (1: joins the speckle sensor noise leaves).
    pub close_radius_px: u8,
    /// Opening radius of the mask, px (2: removes wires and twigs under 5 px).
    pub open_radius_px: u8,
    /// Smallest inscribed radius of a fruit, px (4: an 8-px fruit is the smallest labelled).
    pub min_radius_px: f64,
    /// Pixels up to this many inscribed radii from a centre belong to its fruit (1.7: a kiwi's
    /// outline, an ellipse of up to 1.6 : 1 seen obliquely, ends within it).
    pub extent: f64,
    /// Circles with a larger ridge ratio are branches, not fruit (1: a band as wide as the
    /// circle running on past `1.5 r`; below it the confidence's roundness factor
    /// `1 − ridge` ranks a fruit touching a branch or a neighbour, 0.7–0.9, above a branch
    /// piece; measured, a hard cut at 0.8 lost those fruits).
    pub max_ridge: f64,
    /// Boxes scoring less are dropped (0.05: keeps the low end of the precision–recall curve).
    pub min_score: f64,
    /// Fruit candidates whose mean HSV saturation over the central disc (half the inscribed
    /// radius) is lower are dropped (0.15: brown kiwi skin is 0.4–0.6 in sun and shade alike;
    /// overexposed sky and grey wire, whose noise can pass the red–green threshold, are
    /// under 0.1).
    pub min_saturation: f64,
    /// Pixels less saturated than this are not fruit, whatever their red–green ratio
    /// (HSV saturation; a grey post or wire sits at R ≈ G, where noise passes the colour
    /// threshold, but under 0.15, while brown skin is 0.4–0.6).
    pub grow_min_saturation: f64,
    /// A calyx pixel is darker than this fraction of the skin's median luminance (0.45).
    pub calyx_dark_fraction: f64,
    /// Smallest calyx, px (3).
    pub calyx_min_px: u64,
    /// Largest calyx as a fraction of the fruit's area (0.25: larger dark parts are shadow).
    pub calyx_max_area_fraction: f64,
    /// Pixels added on each side of the calyx's dark pixels for its box (0: the box is the
    /// dark pixels' outer edges, as a label boxes the pixels the calyx covers; measured, 0.5
    /// made the box a pixel too wide and high in most calyxes).
    pub calyx_pad_px: f64,
    /// Picking order (paper 000: nearest the image centre first).
    pub pick_order: PickOrder,
}

impl Default for FruitConfig {
    fn default() -> Self {
        Self {
            homomorphic_gamma_high: 1.5,
            homomorphic_gamma_low: 0.5,
            homomorphic_c: 4.0,
            homomorphic_d0: 4.8,
            feature: ColourFeature::NormalisedRg,
            feature_gain: 256.0,
            feature_eps: 10.0,
            threshold: ThresholdMethod::Otsu,
            min_threshold_level: 128,
            grow_tolerance: 30.0,
            close_radius_px: 1,
            open_radius_px: 2,
            min_radius_px: 4.0,
            extent: 1.7,
            max_ridge: 1.0,
            min_score: 0.05,
            min_saturation: 0.15,
            grow_min_saturation: 0.2,
            calyx_dark_fraction: 0.45,
            calyx_min_px: 3,
            calyx_max_area_fraction: 0.25,
            calyx_pad_px: 0.0,
            pick_order: PickOrder::ImageCentre,
        }
    }
}

impl FruitConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`DetectError::BadConfig`] naming the first setting out of range.
    pub fn validate(&self) -> Result<(), DetectError> {
        let checks: [(&'static str, f64, bool, &'static str); 12] = [
            (
                "homomorphic_gamma_high",
                self.homomorphic_gamma_high,
                self.homomorphic_gamma_high > 0.0,
                "must be > 0",
            ),
            (
                "homomorphic_gamma_low",
                self.homomorphic_gamma_low,
                self.homomorphic_gamma_low >= 0.0,
                "must be >= 0",
            ),
            (
                "homomorphic_c",
                self.homomorphic_c,
                self.homomorphic_c > 0.0,
                "must be > 0",
            ),
            (
                "homomorphic_d0",
                self.homomorphic_d0,
                self.homomorphic_d0 > 0.0,
                "must be > 0",
            ),
            (
                "feature_gain",
                self.feature_gain,
                self.feature_gain > 0.0,
                "must be > 0",
            ),
            (
                "grow_tolerance",
                self.grow_tolerance,
                self.grow_tolerance >= 0.0,
                "must be >= 0",
            ),
            (
                "min_radius_px",
                self.min_radius_px,
                self.min_radius_px >= 1.0,
                "must be >= 1",
            ),
            ("extent", self.extent, self.extent >= 1.0, "must be >= 1"),
            (
                "calyx_dark_fraction",
                self.calyx_dark_fraction,
                (0.0..=1.0).contains(&self.calyx_dark_fraction),
                "must be in [0, 1]",
            ),
            (
                "min_saturation",
                self.min_saturation,
                (0.0..=1.0).contains(&self.min_saturation),
                "must be in [0, 1]",
            ),
            (
                "grow_min_saturation",
                self.grow_min_saturation,
                (0.0..=1.0).contains(&self.grow_min_saturation),
                "must be in [0, 1]",
            ),
            (
                "min_score",
                self.min_score,
                (0.0..=1.0).contains(&self.min_score),
                "must be in [0, 1]",
            ),
        ];
        for (field, value, ok, reason) in checks {
            if !ok || !value.is_finite() {
                return Err(DetectError::BadConfig {
                    field,
                    value,
                    reason,
                });
            }
        }
        Ok(())
    }
}
