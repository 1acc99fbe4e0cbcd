//! Settings of [`super::locate_fruits`].

use super::LocateError;

/// Which point of a fruit a fruit box (one without a calyx box inside) stands for.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum FruitDepth {
    /// The fruit's centre: the surface seen at the box centre pushed one radius farther along
    /// the ray, the radius from the box's mean half-size at that depth. Fruit CSV truth
    /// (`synth field`, hand-measured centres) holds fruit centres, so this is the default.
    #[default]
    Centre,
    /// The surface seen at the box centre, as paper 001 takes it.
    Surface,
}

/// [`LocateFruitConfig::min_score`]'s default.
pub const DEFAULT_MIN_SCORE: f64 = 0.2;

/// Settings of fruit localisation.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(default, deny_unknown_fields)]
pub struct LocateFruitConfig {
    /// Side of the sampled region as a fraction of a calyx box's sides, centred (0.5). A calyx
    /// seen from below is a small disc; its box's corners hold the fruit behind it, which the
    /// central half leaves out while keeping enough pixels for a median (a 6 px box gives ~9).
    pub calyx_central_fraction: f64,
    /// Side of the sampled region as a fraction of a fruit box's sides, centred (0.5: the
    /// central ~50 % that paper 001's fallback samples, clear of the silhouette's edges where
    /// leaves and background mix in).
    pub fruit_central_fraction: f64,
    /// Fewest valid disparities a box needs to be located (3: a median of fewer is one pixel).
    pub min_valid_px: usize,
    /// What a fruit box without a calyx stands for.
    pub fruit_depth: FruitDepth,
    /// A calyx box belongs to a fruit box when at least this fraction of its area lies inside
    /// it (0.5): the calyx sits just beyond the fruit's tip, so its box pokes out of the fruit's.
    pub calyx_inside_fraction: f64,
    /// Fruit boxes whose detector confidence is under this are skipped, with their calyx box
    /// (reported, not located); boxes without a confidence (labels) always count. 0.2,
    /// measured with the built-in detector on `synth field`'s loop captures: 23 unmatched
    /// positions left of 532, 302 truth fruits located of 305 (README, "Fruit localisation").
    pub min_score: f64,
}

impl Default for LocateFruitConfig {
    fn default() -> Self {
        Self {
            calyx_central_fraction: 0.5,
            fruit_central_fraction: 0.5,
            min_valid_px: 3,
            fruit_depth: FruitDepth::Centre,
            calyx_inside_fraction: 0.5,
            min_score: DEFAULT_MIN_SCORE,
        }
    }
}

impl LocateFruitConfig {
    /// Checks every setting's range.
    ///
    /// # Errors
    /// [`LocateError::BadConfig`] naming the setting.
    pub fn validate(&self) -> Result<(), LocateError> {
        let frac = |key, value: f64| {
            if value > 0.0 && value <= 1.0 {
                Ok(())
            } else {
                Err(LocateError::BadConfig {
                    key,
                    value,
                    reason: "must be in (0, 1]",
                })
            }
        };
        frac("calyx_central_fraction", self.calyx_central_fraction)?;
        frac("fruit_central_fraction", self.fruit_central_fraction)?;
        frac("calyx_inside_fraction", self.calyx_inside_fraction)?;
        if !(0.0..=1.0).contains(&self.min_score) {
            return Err(LocateError::BadConfig {
                key: "min_score",
                value: self.min_score,
                reason: "must be in [0, 1]",
            });
        }
        if self.min_valid_px == 0 {
            return Err(LocateError::BadConfig {
                key: "min_valid_px",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}
