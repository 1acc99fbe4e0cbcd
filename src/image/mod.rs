//! Image buffers and image algorithms.

mod buffer;

pub use buffer::{AnyImage, ImageBuf};
