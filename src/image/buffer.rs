//! A plain row-major image buffer, generic over the pixel type.

/// A `width × height` image stored row-major; pixel `(x, y)` is `data[y * width + x]`.
///
/// Pixel types in use: `u8` and `u16` (gray), `[u8; 3]` and `[u16; 3]` (RGB), `f32` (disparity
/// in pixels, depth in metres, NaN invalid), `bool` (masks).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageBuf<T> {
    width: u32,
    height: u32,
    data: Vec<T>,
}

impl<T: Copy> ImageBuf<T> {
    /// An image filled with `value`.
    #[must_use]
    pub fn filled(width: u32, height: u32, value: T) -> Self {
        Self {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
    }

    /// Wraps row-major pixel data; `None` when its length is not `width × height`.
    #[must_use]
    pub fn from_vec(width: u32, height: u32, data: Vec<T>) -> Option<Self> {
        (data.len() == width as usize * height as usize).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// An image whose pixel `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> T) -> Self {
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// An image whose rows `y` are written in parallel by `fill_row(y, row)` into a buffer sized
    /// here once, so no row can be missing or extra (the pixels start as `init`).
    pub fn from_rows_par(
        width: u32,
        height: u32,
        init: T,
        fill_row: impl Fn(usize, &mut [T]) + Sync,
    ) -> Self
    where
        T: Send + Sync,
    {
        Self::from_row_blocks_par(width, height, 1, init, fill_row)
    }

    /// As [`Self::from_rows_par`], by blocks of `rows` rows (the last may be shorter):
    /// `fill_rows(y, block)` writes rows `y..` of the block.
    pub fn from_row_blocks_par(
        width: u32,
        height: u32,
        rows: usize,
        init: T,
        fill_rows: impl Fn(usize, &mut [T]) + Sync,
    ) -> Self
    where
        T: Send + Sync,
    {
        use rayon::prelude::*;
        let mut img = Self::filled(width, height, init);
        let rows = rows.max(1);
        if width > 0 {
            img.data
                .par_chunks_mut((width as usize).saturating_mul(rows))
                .enumerate()
                .for_each(|(i, block)| fill_rows(i * rows, block));
        }
        img
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixel at `(x, y)`, or `None` outside the image.
    #[must_use]
    pub fn get(&self, x: u32, y: u32) -> Option<T> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// A mutable reference to the pixel at `(x, y)`, or `None` outside the image.
    pub fn get_mut(&mut self, x: u32, y: u32) -> Option<&mut T> {
        if x < self.width && y < self.height {
            Some(&mut self.data[y as usize * self.width as usize + x as usize])
        } else {
            None
        }
    }

    /// The pixels, row-major.
    #[must_use]
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// The pixels, row-major, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Row `y` (empty outside the image).
    #[must_use]
    pub fn row(&self, y: u32) -> &[T] {
        if y >= self.height {
            return &[];
        }
        let w = self.width as usize;
        &self.data[y as usize * w..(y as usize + 1) * w]
    }

    /// The pixel data, consuming the image.
    #[must_use]
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// A new image with `f` applied to every pixel.
    pub fn map<U: Copy>(&self, f: impl FnMut(T) -> U) -> ImageBuf<U> {
        ImageBuf {
            width: self.width,
            height: self.height,
            data: self.data.iter().copied().map(f).collect(),
        }
    }
}

/// An image of any of the pixel formats the toolkit reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyImage {
    /// 8-bit gray.
    Gray8(ImageBuf<u8>),
    /// 16-bit gray.
    Gray16(ImageBuf<u16>),
    /// 8-bit RGB.
    Rgb8(ImageBuf<[u8; 3]>),
    /// 16-bit RGB.
    Rgb16(ImageBuf<[u16; 3]>),
}

impl AnyImage {
    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        match self {
            Self::Gray8(i) => i.width(),
            Self::Gray16(i) => i.width(),
            Self::Rgb8(i) => i.width(),
            Self::Rgb16(i) => i.width(),
        }
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        match self {
            Self::Gray8(i) => i.height(),
            Self::Gray16(i) => i.height(),
            Self::Rgb8(i) => i.height(),
            Self::Rgb16(i) => i.height(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexing_is_row_major_x_then_y() {
        let img = ImageBuf::from_fn(3, 2, |x, y| x + 10 * y);
        assert_eq!(img.as_slice(), &[0, 1, 2, 10, 11, 12]);
        assert_eq!(img.get(2, 1), Some(12));
        assert_eq!(img.get(3, 0), None);
        assert_eq!(img.row(1), &[10, 11, 12]);
        assert!(ImageBuf::from_vec(3, 2, vec![0u8; 5]).is_none());
    }
}
