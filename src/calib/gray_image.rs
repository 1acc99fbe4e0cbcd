//! A float gray image for the board detector: conversion, separable Gaussian blur, bilinear
//! sampling. Pixel `(x, y)` holds the value at coordinate `(x, y)` (pixel centres at integers).

use rayon::prelude::*;

use crate::image::{AnyImage, ImageBuf};

/// A gray image in `f32` gray levels (0–255 for 8-bit input).
#[derive(Clone, Debug, PartialEq)]
pub struct GrayF32 {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

impl GrayF32 {
    /// From an 8-bit gray image.
    #[must_use]
    pub fn from_gray8(img: &ImageBuf<u8>) -> Self {
        Self {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_slice().iter().map(|&v| f32::from(v)).collect(),
        }
    }

    /// From any image: RGB is turned to gray with ITU-R BT.601 weights (OpenCV's
    /// `COLOR_RGB2GRAY`); 16-bit values are scaled to 0–255.
    #[must_use]
    pub fn from_any(img: &AnyImage) -> Self {
        let rgb = |r: f32, g: f32, b: f32| 0.299 * r + 0.587 * g + 0.114 * b;
        let (width, height) = (img.width() as usize, img.height() as usize);
        let data = match img {
            AnyImage::Gray8(i) => i.as_slice().iter().map(|&v| f32::from(v)).collect(),
            AnyImage::Gray16(i) => i.as_slice().iter().map(|&v| f32::from(v) / 257.0).collect(),
            AnyImage::Rgb8(i) => i
                .as_slice()
                .iter()
                .map(|p| rgb(f32::from(p[0]), f32::from(p[1]), f32::from(p[2])))
                .collect(),
            AnyImage::Rgb16(i) => i
                .as_slice()
                .iter()
                .map(|p| rgb(f32::from(p[0]), f32::from(p[1]), f32::from(p[2])) / 257.0)
                .collect(),
        };
        Self {
            width,
            height,
            data,
        }
    }

    /// Value at integer pixel `(x, y)` clamped into the image (replicated border).
    #[must_use]
    pub fn at_clamped(&self, x: isize, y: isize) -> f32 {
        if self.width == 0 || self.height == 0 {
            return 0.0;
        }
        let xc = x.clamp(0, self.width as isize - 1) as usize;
        let yc = y.clamp(0, self.height as isize - 1) as usize;
        self.data.get(yc * self.width + xc).copied().unwrap_or(0.0)
    }

    /// Bilinear value at `(x, y)`; `None` outside `[0, w-1] × [0, h-1]` or for non-finite input.
    #[must_use]
    pub fn bilinear(&self, x: f64, y: f64) -> Option<f32> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (w1, h1) = (self.width as f64 - 1.0, self.height as f64 - 1.0);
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

    /// Gaussian blur with standard deviation `sigma_px` (separable, kernel radius ⌈3σ⌉,
    /// replicated border). Rows are processed in parallel; every output value is computed the
    /// same way whatever the thread count.
    #[must_use]
    pub fn gaussian(&self, sigma_px: f64) -> Self {
        let kernel = gaussian_kernel(sigma_px);
        let r = kernel.len() / 2;
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 {
            return self.clone();
        }
        // Horizontal pass.
        let mut tmp = vec![0.0f32; w * h];
        tmp.par_chunks_mut(w)
            .zip(self.data.par_chunks(w))
            .for_each(|(out, row)| convolve_row(row, &kernel, r, out));
        // Vertical pass, one output row at a time.
        let mut data = vec![0.0f32; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            for (k, &kv) in kernel.iter().enumerate() {
                let yy = (y + k).saturating_sub(r).min(h - 1);
                if let Some(src) = tmp.get(yy * w..(yy + 1) * w) {
                    for (o, &s) in out.iter_mut().zip(src) {
                        *o += kv * s;
                    }
                }
            }
        });
        Self {
            width: w,
            height: h,
            data,
        }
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

fn convolve_row(row: &[f32], kernel: &[f32], r: usize, out: &mut [f32]) {
    let w = row.len();
    if w == 0 {
        return;
    }
    for (x, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0f32;
        if x >= r && x + r < w {
            for (&kv, &v) in kernel.iter().zip(&row[x - r..=x + r]) {
                acc += kv * v;
            }
        } else {
            for (k, &kv) in kernel.iter().enumerate() {
                let xx = (x + k).saturating_sub(r).min(w - 1);
                acc += kv * row.get(xx).copied().unwrap_or(0.0);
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
        let img = GrayF32 {
            width: 20,
            height: 10,
            data: vec![7.0; 200],
        };
        let b = img.gaussian(1.5);
        assert!(b.data.iter().all(|&v| (v - 7.0).abs() < 1e-4));
        let mut d = vec![0.0f32; 41 * 41];
        d[20 * 41 + 20] = 1.0;
        let imp = GrayF32 {
            width: 41,
            height: 41,
            data: d,
        };
        let b = imp.gaussian(2.0);
        let s: f32 = b.data.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
        // Second moment along x equals sigma².
        let m2: f32 = (0..41 * 41)
            .map(|i| {
                let x = (i % 41) as f32 - 20.0;
                x * x * b.data[i]
            })
            .sum();
        assert!((m2 - 4.0).abs() < 0.05, "{m2}");
    }

    #[test]
    fn bilinear_interpolates() {
        let img = GrayF32 {
            width: 2,
            height: 2,
            data: vec![0.0, 10.0, 20.0, 30.0],
        };
        assert_eq!(img.bilinear(0.5, 0.5), Some(15.0));
        assert_eq!(img.bilinear(1.0, 0.0), Some(10.0));
        assert_eq!(img.bilinear(1.01, 0.0), None);
    }
}
