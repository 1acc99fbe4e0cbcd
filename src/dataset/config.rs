//! Build settings: variants, layout, split, shard.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::reframe::{Crop, FrameSize};
use crate::cloud::TspfaConfig;
use crate::image::SkyMaskParams;
use crate::project::{DensifyConfig, PhotometricConfig, ProjectionConfig};

/// The datasets of paper 001's Table 4, by the TSPFA stages they apply.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// No filtering.
    Nf,
    /// Stage 1 only (partitioned SOR on the cloud).
    Ff,
    /// Stage 2 only (the sky mask on the disparity).
    Sf,
    /// Both stages (Dataset-KS).
    Ks,
}

impl Variant {
    /// All four, in Table 4's order.
    pub const ALL: [Self; 4] = [Self::Nf, Self::Ff, Self::Sf, Self::Ks];

    /// Lower-case name (`ks`), the folder of `--variant all`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Nf => "nf",
            Self::Ff => "ff",
            Self::Sf => "sf",
            Self::Ks => "ks",
        }
    }

    /// Whether stage 1 (SOR on the cloud) runs.
    #[must_use]
    pub fn stage1(self) -> bool {
        matches!(self, Self::Ff | Self::Ks)
    }

    /// Whether stage 2 (the sky mask) runs.
    #[must_use]
    pub fn stage2(self) -> bool {
        matches!(self, Self::Sf | Self::Ks)
    }
}

/// The file layout of the output.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// KITTI 2015: `training/image_2 image_3 disp_occ_0 disp_noc_0`, `NNNNNN_10.png`, 16-bit
    /// disparity PNG (`d·256`, 0 invalid).
    #[default]
    Kitti,
    /// SceneFlow-like: `frames_cleanpass/left|right/NNNNNN.png`,
    /// `disparity/left/NNNNNN.pfm`, `disparity_noc/left/NNNNNN.pfm` (+inf invalid).
    Sceneflow,
}

/// Where each split's frames go.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum SplitLayout {
    /// One tree (`training/…` or `frames_cleanpass/…`) holding every frame; the split is in
    /// `train.txt`, `val.txt`, `test.txt` only (what loaders that read lists, like GwcNet's,
    /// expect).
    #[default]
    Lists,
    /// One tree per split (`train/training/…`, `val/training/…`, `test/training/…`), so a
    /// loader that globs a root sees exactly one split; the frames keep their numbers and file
    /// names, and the list files (their paths prefixed with the split) stay.
    Folders,
}

impl SplitLayout {
    /// Whether this is the default (then left out of the recorded settings).
    #[must_use]
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// Train : val : test weights (`7:2:1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SplitRatio(pub [u32; 3]);

impl Default for SplitRatio {
    fn default() -> Self {
        Self([7, 2, 1])
    }
}

impl FromStr for SplitRatio {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<_> = s.split(':').map(|p| p.trim().parse::<u32>()).collect();
        match parts.as_slice() {
            [Ok(a), Ok(b), Ok(c)] if a + b + c > 0 && a + b + c <= 1_000_000 => {
                Ok(Self([*a, *b, *c]))
            }
            _ => Err(format!(
                "expected TRAIN:VAL:TEST weights such as 7:2:1 (not all zero), got \"{s}\""
            )),
        }
    }
}

impl fmt::Display for SplitRatio {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.0[0], self.0[1], self.0[2])
    }
}

/// One of `count` shards (1-based `index`): frame k belongs to shard `k mod count + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Shard {
    /// 1-based shard number.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl Shard {
    /// Whether frame `frame` is this shard's.
    #[must_use]
    pub fn owns(&self, frame: u32) -> bool {
        frame % self.count + 1 == self.index
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parsed = s.split_once('/').and_then(|(k, n)| {
            Some((k.trim().parse::<u32>().ok()?, n.trim().parse::<u32>().ok()?))
        });
        match parsed {
            Some((index, count)) if index >= 1 && index <= count => Ok(Self { index, count }),
            _ => Err(format!(
                "expected K/N with 1 ≤ K ≤ N (such as 2/8), got \"{s}\""
            )),
        }
    }
}

/// Everything that decides a build's content (the manifest records it; a change rebuilds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BuildConfig {
    /// Variants to build (one tree each when more than one).
    pub variants: Vec<Variant>,
    /// Output layout.
    pub layout: Layout,
    /// Split weights.
    pub split: SplitRatio,
    /// Split seed.
    pub seed: u64,
    /// Stage 1 settings (paper 001's by default).
    pub tspfa: TspfaConfig,
    /// Stage 2 settings.
    pub sky: SkyMaskParams,
    /// Projection settings.
    pub projection: ProjectionConfig,
    /// Stage 3, the photometric check, on every variant (absent: off).
    #[serde(default)]
    pub photometric: Option<PhotometricConfig>,
    /// The densification between kept pixels (absent: off; then left out of the JSON, so
    /// builds made before it existed keep their settings hash).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub densify: Option<DensifyConfig>,
    /// Where each split's frames go. Left out of the JSON at its default, so builds made
    /// before it existed keep their settings hash (and resume).
    #[serde(default, skip_serializing_if = "SplitLayout::is_default")]
    pub split_layout: SplitLayout,
    /// Crop of the rectified images and disparity (absent: the whole image).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crop: Option<Crop>,
    /// Size the (cropped) images and disparity are resized to (absent: no resize).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resize: Option<FrameSize>,
}

impl Default for BuildConfig {
    fn default() -> Self {
        Self {
            variants: vec![Variant::Ks],
            layout: Layout::Kitti,
            split: SplitRatio::default(),
            seed: 0,
            tspfa: TspfaConfig::default(),
            sky: SkyMaskParams::default(),
            projection: ProjectionConfig::default(),
            photometric: None,
            densify: None,
            split_layout: SplitLayout::Lists,
            crop: None,
            resize: None,
        }
    }
}
