//! The image tests' seeded pseudo-random inputs (the C library's linear congruential
//! generator: a fixed seed gives the same images on every machine).

use super::ImageBuf;

/// The generator's state.
pub(super) struct Lcg(pub u32);

impl Lcg {
    /// The next value in `0..m`, from the state's high bits.
    pub(super) fn below(&mut self, m: u32) -> u32 {
        self.0 = self.0.wrapping_mul(1_103_515_245).wrapping_add(12345);
        (self.0 >> 16) % m
    }

    /// Masks of the shapes the binary operations must get right: 40 × 30 at 10, 50 and 90 %
    /// `true`, one column and one row at 70 %.
    pub(super) fn shaped_masks(&mut self) -> Vec<ImageBuf<bool>> {
        [
            (40, 30, 10),
            (40, 30, 50),
            (40, 30, 90),
            (1, 25, 70),
            (33, 1, 70),
        ]
        .into_iter()
        .map(|(w, h, percent)| self.mask(w, h, percent))
        .collect()
    }

    /// A `w × h` mask whose pixels are `true` with probability `percent` %.
    pub(super) fn mask(&mut self, w: u32, h: u32, percent: u32) -> ImageBuf<bool> {
        ImageBuf::from_fn(w, h, |_, _| self.below(100) < percent)
    }
}
