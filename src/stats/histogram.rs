//! The 256-bin histogram of 8-bit values.

/// The 256-bin histogram of an 8-bit image's pixels.
#[must_use]
pub fn histogram(pixels: &[u8]) -> [u64; 256] {
    let mut h = [0u64; 256];
    for &p in pixels {
        if let Some(b) = h.get_mut(usize::from(p)) {
            *b += 1;
        }
    }
    h
}
