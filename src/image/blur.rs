//! Separable Gaussian blur of a float image.

use rayon::prelude::*;

use super::ImageBuf;

impl ImageBuf<f32> {
    /// Gaussian blur with standard deviation `sigma_px` (separable, kernel radius ⌈3σ⌉,
    /// replicated border). Rows are processed in parallel; every output value is computed the
    /// same way whatever the thread count.
    #[must_use]
    pub fn gaussian_blur(&self, sigma_px: f64) -> Self {
        let kernel = gaussian_kernel(sigma_px);
        let r = kernel.len() / 2;
        let (w, h) = (self.width() as usize, self.height() as usize);
        if w == 0 || h == 0 {
            return self.clone();
        }
        // Horizontal pass.
        let mut tmp = vec![0.0f32; w * h];
        tmp.par_chunks_mut(w)
            .zip(self.as_slice().par_chunks(w))
            .for_each(|(out, row)| convolve_row(row, &kernel, r, out));
        // Vertical pass, one output row at a time.
        let mut blurred = Self::filled(self.width(), self.height(), 0.0);
        blurred
            .as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(y, out)| {
                for (k, &kv) in kernel.iter().enumerate() {
                    let yy = (y + k).saturating_sub(r).min(h - 1);
                    for (o, &s) in out.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                        *o += kv * s;
                    }
                }
            });
        blurred
    }
}

/// A normalised Gaussian kernel of radius ⌈3σ⌉ (at least 1).
fn gaussian_kernel(sigma_px: f64) -> Vec<f32> {
    let sigma = if sigma_px.is_finite() && sigma_px > 0.05 {
        sigma_px.min(50.0)
    } else {
        0.05
    };
    let r = ((3.0 * sigma).ceil() as usize).max(1);
    let mut k: Vec<f64> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-0.5 * d * d / (sigma * sigma)).exp()
        })
        .collect();
    let s: f64 = k.iter().sum();
    for v in &mut k {
        *v /= s;
    }
    k.into_iter().map(|v| v as f32).collect()
}

/// One row convolved with `kernel` (radius `r`), the border replicated. `row` and `out` have
/// the same, non-zero length: both are rows of one image.
fn convolve_row(row: &[f32], kernel: &[f32], r: usize, out: &mut [f32]) {
    let w = row.len();
    debug_assert!(w > 0 && out.len() == w);
    for (x, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0f32;
        if x >= r && x + r < w {
            for (&kv, &v) in kernel.iter().zip(&row[x - r..=x + r]) {
                acc += kv * v;
            }
        } else {
            for (k, &kv) in kernel.iter().enumerate() {
                acc += kv * row[(x + k).saturating_sub(r).min(w - 1)];
            }
        }
        *o = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_constants_and_mass() {
        let img = ImageBuf::filled(20, 10, 7.0f32);
        let b = img.gaussian_blur(1.5);
        assert!(b.as_slice().iter().all(|&v| (v - 7.0).abs() < 1e-4));
        let mut imp = ImageBuf::filled(41, 41, 0.0f32);
        *imp.get_mut(20, 20).unwrap() = 1.0;
        let b = imp.gaussian_blur(2.0);
        let s: f32 = b.as_slice().iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
        // Second moment along x equals sigma².
        let m2: f32 = (0..41 * 41)
            .map(|i| {
                let x = (i % 41) as f32 - 20.0;
                x * x * b.as_slice()[i]
            })
            .sum();
        assert!((m2 - 4.0).abs() < 0.05, "{m2}");
    }
}
