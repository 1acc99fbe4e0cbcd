//! How hard PNG writers compress: one process-wide choice, like the thread count, because
//! every command's writers (images, masks, KITTI disparity maps, dataset frames) honour it and
//! the pixels never depend on it.

use std::sync::atomic::{AtomicU8, Ordering};

use image::codecs::png::CompressionType;

/// The deflate effort of written PNG files. The pixels are identical at every level; only the
/// file's size and the time to write it change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PngCompression {
    /// fdeflate's fast mode: on `synth field` output it writes about 5× faster than
    /// [`PngCompression::Default`] for files about 1.2× larger (README, "PNG compression"),
    /// which is where `dataset build` and `mask sky` spent most of their deflate time.
    #[default]
    Fast,
    /// zlib level 6 (miniz), the `image` crate's default.
    Default,
    /// The strongest deflate: smallest files, several times slower again.
    Best,
}

impl PngCompression {
    fn code(self) -> u8 {
        match self {
            Self::Fast => 0,
            Self::Default => 1,
            Self::Best => 2,
        }
    }

    fn from_code(code: u8) -> Self {
        match code {
            1 => Self::Default,
            2 => Self::Best,
            _ => Self::Fast,
        }
    }

    /// The `image` crate's setting.
    pub(crate) fn compression_type(self) -> CompressionType {
        match self {
            Self::Fast => CompressionType::Fast,
            Self::Default => CompressionType::Default,
            Self::Best => CompressionType::Best,
        }
    }
}

static CHOSEN: AtomicU8 = AtomicU8::new(0);

/// Sets the compression every later PNG write uses (the command line sets it once, before any
/// work; the default is [`PngCompression::Fast`]).
pub fn set_png_compression(level: PngCompression) {
    CHOSEN.store(level.code(), Ordering::Relaxed);
}

/// The compression PNG writes use now.
#[must_use]
pub fn png_compression() -> PngCompression {
    PngCompression::from_code(CHOSEN.load(Ordering::Relaxed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip() {
        for level in [
            PngCompression::Fast,
            PngCompression::Default,
            PngCompression::Best,
        ] {
            assert_eq!(PngCompression::from_code(level.code()), level);
        }
        assert_eq!(PngCompression::default(), PngCompression::Fast);
    }
}
