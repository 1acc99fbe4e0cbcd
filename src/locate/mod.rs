//! Fruit localisation: a disparity map and fruit / calyx boxes in, one 3D point per fruit out
//! (paper 001 §2.4.2).
//!
//! Per fruit box, the point is the centre of the calyx box that lies inside it, or the fruit
//! box's own centre where none does. Its disparity is the median of the valid disparities in
//! the central part of that box (not one pixel), the depth `z = f·B/d` and the lateral position
//! through the rectified camera (`Q` of the rig's rectification), and the point is rotated from
//! the rectified left frame into the **left camera frame** (`R1ᵀ`).
//!
//! Boxes are in the **raw left image** (the image a detector sees and `synth field` labels);
//! the disparity is in the rectified left frame. Box regions and centres are carried across by
//! the camera model and the rectification, so the located point's `(u, v)` stays in the raw left
//! image, as in `synth field`'s `fruit.csv`.

mod boxes;
mod config;
mod error;
mod locate_fruits;
mod rect_view;
mod sample;

pub use boxes::{FruitBoxClass, LocateBox, PixelBox, pair_calyx_boxes};
pub use config::{DEFAULT_MIN_SCORE, FruitDepth, LocateFruitConfig};
pub use error::LocateError;
pub use locate_fruits::{LocateOutcome, LocatedFruit, SkippedBox, UnlocatedBox, locate_fruits};
pub use rect_view::RectView;
pub use sample::{DisparitySample, sample_disparity};
