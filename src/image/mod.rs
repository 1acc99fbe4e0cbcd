//! Image buffers and image algorithms.

mod binary_components;
mod binary_morphology;
mod buffer;
mod gray;
mod otsu_local;
mod otsu_local_hist;
mod remap;
mod remap_u16;
mod sky_mask;
#[cfg(test)]
mod test_rng;

pub use buffer::{AnyImage, ImageBuf};
pub use gray::{LumaWeights, gray8};
pub use otsu_local::{local_otsu, local_otsu_with_gap};
pub use remap::{MapSizeMismatch, RemapPixel, remap_bilinear};
pub use sky_mask::{SkyMask, SkyMaskParams, sky_mask};
