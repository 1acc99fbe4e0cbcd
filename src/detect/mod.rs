//! The classical kiwifruit detector (paper 000's pipeline, for fruit seen from below a
//! canopy): homomorphic filtering, a colour feature, Otsu or the iterative threshold, region
//! growing, morphology, touching fruits split at their inscribed circles, the calyx inside
//! each fruit, a confidence per box, the picking order, and NCC tracking over a sequence.
//!
//! Each stage is a small pure function of its own file; [`detect_fruit`] chains them.

mod calyx;
mod colour_feature;
mod colour_input;
mod config;
mod detect_fruit;
mod disc_saturation;
mod distance_transform;
mod error;
mod fruit_split;
mod homomorphic;
mod mask_cleanup;
mod ncc_track;
mod pick_order;
mod region_grow;
mod threshold;

pub use crate::stats::histogram;
pub use calyx::{Calyx, find_calyx, refine_calyx};
pub use colour_feature::{ColourFeature, colour_feature};
pub use colour_input::colour_input;
pub use config::FruitConfig;
pub use detect_fruit::{
    FruitBox, FruitClass, MIN_SIDE_PX, assign_track_ids, detect_fruit, fruit_luma,
};
pub use disc_saturation::{disc_saturation, saturation};
pub use distance_transform::distance_transform;
pub use error::DetectError;
pub use fruit_split::{
    FruitRegion, inscribed_circle_peaks, label_components, ridge_ratio, split_regions,
};
pub use homomorphic::{Homomorphic, homomorphic_filter};
pub use mask_cleanup::{clean_mask, fill_holes};
pub use ncc_track::{TrackConfig, TrackInput, patch_ncc, track_fruits};
pub use pick_order::{PickOrder, pick_ranks};
pub use region_grow::region_grow;
pub use threshold::{ThresholdMethod, iterative_threshold, otsu_threshold, select_threshold};
