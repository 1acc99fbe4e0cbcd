//! Image buffers and image algorithms.

mod buffer;
mod remap;

pub use buffer::{AnyImage, ImageBuf};
pub use remap::{MapSizeMismatch, RemapPixel, remap_bilinear};
