//! Image buffers and image algorithms: the one buffer type, gray conversion (with the crate's
//! one 16-bit rule), Gaussian blur, bilinear sampling, local Otsu, the sky mask, remapping.

mod binary_components;
mod binary_morphology;
mod blur;
mod buffer;
mod gray;
mod gray_f32;
mod otsu_local;
mod otsu_local_chunks;
mod otsu_local_hist;
mod remap;
mod remap_u16;
mod sample;
mod sky_mask;
#[cfg(test)]
mod test_rng;

pub(crate) use binary_morphology::{dilate_disk, erode_disk};
pub use buffer::{AnyImage, ImageBuf};
pub use gray::{LumaWeights, U16_PER_U8_LEVEL, gray_f32, gray8};
pub use gray_f32::GrayF32;
pub use otsu_local::{local_otsu, local_otsu_bimodal};
pub use remap::{MapSizeMismatch, RemapPixel, remap_bilinear};
pub use sky_mask::{SkyMask, SkyMaskParams, sky_mask};
