//! Reading a float image between and beyond its pixels. Pixel `(x, y)` holds the value at
//! coordinate `(x, y)` (pixel centres at integers).

use super::ImageBuf;

impl ImageBuf<f32> {
    /// Value at integer pixel `(x, y)` clamped into the image (replicated border); 0 for an
    /// empty image.
    #[must_use]
    pub fn at_clamped(&self, x: isize, y: isize) -> f32 {
        let (w, h) = (self.width() as usize, self.height() as usize);
        if w == 0 || h == 0 {
            return 0.0;
        }
        let xc = x.clamp(0, w as isize - 1) as usize;
        let yc = y.clamp(0, h as isize - 1) as usize;
        // In range: both are clamped, and an `ImageBuf` holds exactly `w × h` values.
        self.as_slice()[yc * w + xc]
    }

    /// Bilinear value at `(x, y)`; `None` outside `[0, w-1] × [0, h-1]` or for non-finite input.
    #[must_use]
    pub fn bilinear(&self, x: f64, y: f64) -> Option<f32> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (w1, h1) = (
            f64::from(self.width()) - 1.0,
            f64::from(self.height()) - 1.0,
        );
        if x < 0.0 || y < 0.0 || x > w1 || y > h1 {
            return None;
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (xi, yi) = (x0 as isize, y0 as isize);
        let v00 = self.at_clamped(xi, yi);
        let v10 = self.at_clamped(xi + 1, yi);
        let v01 = self.at_clamped(xi, yi + 1);
        let v11 = self.at_clamped(xi + 1, yi + 1);
        let top = v00 + (v10 - v00) * fx;
        let bottom = v01 + (v11 - v01) * fx;
        Some(top + (bottom - top) * fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates() {
        let img = ImageBuf::from_vec(2, 2, vec![0.0f32, 10.0, 20.0, 30.0]).unwrap();
        assert_eq!(img.bilinear(0.5, 0.5), Some(15.0));
        assert_eq!(img.bilinear(1.0, 0.0), Some(10.0));
        assert_eq!(img.bilinear(1.01, 0.0), None);
        assert_eq!(img.at_clamped(-3, 7), 20.0);
    }
}
