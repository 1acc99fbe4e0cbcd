//! LiDAR → disparity in the rig's rectified left frame: projection to the nearest pixel centre,
//! z-buffer, an occlusion test for background seen through gaps between sparse foreground
//! points, surface averaging, `d = fx·B/z`, the right-view visibility check (`disp_noc`) and
//! TSPFA stage 2 (disparity on the sky mask deleted).
//!
//! [`project_disparity`] runs the whole projection on one cloud; [`apply_sky_mask`] is stage 2;
//! [`densify`] fills between the kept pixels where they are one surface.

mod config;
mod densify;
mod densify_bands;
mod densify_config;
mod densify_near;
mod disparity;
mod edge;
mod error;
mod geometry;
mod occlusion;
mod photometric;
mod rectify_images;
mod report;
mod sky;
mod smooth;
mod visibility;
mod zbuffer;

pub use config::{ProjectionConfig, SurfaceFit};
pub use densify::{DensifyReport, densify, nearest_depth};
pub use densify_config::DensifyConfig;
pub use disparity::{ProjectedDisparity, project_disparity, project_disparity_behind};
pub use error::ProjectError;
pub use geometry::RectifiedGeometry;
pub use photometric::{PhotometricConfig, PhotometricPair, apply_photometric_check};
pub use rectify_images::PairRectifier;
pub use report::ProjectionReport;
pub use sky::apply_sky_mask;
