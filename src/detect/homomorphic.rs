//! Homomorphic filtering (paper 000 §2.3): in the log domain the illumination `i` and the
//! reflectance `r` of `f = i · r` add, the illumination is the low-frequency part, and a
//! high-emphasis filter `H = (rh − rl)(1 − exp(−c D²/d0²)) + rl` damps it by `rl` and keeps the
//! reflectance's detail scaled by `rh`.
//!
//! No FFT crate is in the build, so the filter is applied in the spatial domain: the paper's
//! Gaussian low-pass `exp(−c D²/d0²)` is a Gaussian of standard deviation `σ_f = d0 / √(2c)`
//! frequency samples, which in an image of `W × H` pixels is the spatial Gaussian of
//! `σ_x = W / (2π σ_f)`, `σ_y = H / (2π σ_f)` pixels (120 × 68 px at 1280 × 720 with the
//! paper's c = 4, d0 = 4.8). A low-pass that wide only holds a few cycles per image, so it is
//! computed on the image averaged over 8 × 8 blocks and interpolated back bilinearly: the
//! result differs from the full-size Gaussian by far less than a gray level, at 1/64 the cost.

use crate::image::ImageBuf;

/// Block size of the decimated low-pass.
const BLOCK: usize = 8;

/// Parameters of the homomorphic filter (paper 000 Eq. 7–8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homomorphic {
    /// Gain of the high frequencies (reflectance), `rh > 1`.
    pub gamma_high: f64,
    /// Gain of the low frequencies (illumination), `rl < 1`.
    pub gamma_low: f64,
    /// Sharpness `c` of the transfer function.
    pub c: f64,
    /// Cut-off `d0`, frequency samples.
    pub d0: f64,
}

/// The filtered gray image on the 0–255 scale: `exp(rl·L + rh·(log(1 + g) − L))` with `L` the
/// low-pass of `log(1 + g)`, then scaled so that its largest value is 255. (No `− 1` after the
/// exponential: with the gains changed it would push dark pixels below zero and clip them, and
/// the calyx is a dark pixel's contrast to a dark skin.)
#[must_use]
pub fn homomorphic_filter(gray: &ImageBuf<f32>, p: &Homomorphic) -> ImageBuf<f32> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    if w == 0 || h == 0 {
        return gray.clone();
    }
    let log = gray.map(|g| (1.0 + g.max(0.0)).ln());
    let sigma_f = p.d0 / (2.0 * p.c).sqrt();
    let two_pi = 2.0 * std::f64::consts::PI;
    let (sx, sy) = (
        w as f64 / (two_pi * sigma_f) / BLOCK as f64,
        h as f64 / (two_pi * sigma_f) / BLOCK as f64,
    );
    let small = block_mean(&log, BLOCK);
    let low_small = blur_xy(&small, sx, sy);
    let (rh, rl) = (p.gamma_high as f32, p.gamma_low as f32);
    let mut out = ImageBuf::from_fn(gray.width(), gray.height(), |x, y| {
        let low = sample_block(&low_small, x as usize, y as usize, BLOCK);
        let l = log.get(x, y).unwrap_or(0.0);
        (rl * low + rh * (l - low)).exp()
    });
    let max = out.as_slice().iter().copied().fold(0.0f32, f32::max);
    if max > 0.0 {
        let s = 255.0 / max;
        for v in out.as_mut_slice() {
            *v = (*v * s).max(0.0);
        }
    }
    out
}

/// Means over `b × b` blocks (the last, partial blocks average what they hold).
fn block_mean(img: &ImageBuf<f32>, b: usize) -> ImageBuf<f32> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (sw, sh) = (w.div_ceil(b), h.div_ceil(b));
    let mut sum = vec![0.0f64; sw * sh];
    let mut n = vec![0u32; sw * sh];
    for (y, row) in img.as_slice().chunks(w).enumerate() {
        for (x, &v) in row.iter().enumerate() {
            let i = (y / b) * sw + x / b;
            if let (Some(s), Some(c)) = (sum.get_mut(i), n.get_mut(i)) {
                *s += f64::from(v);
                *c += 1;
            }
        }
    }
    let data = sum
        .iter()
        .zip(&n)
        .map(|(&s, &c)| (s / f64::from(c.max(1))) as f32)
        .collect();
    ImageBuf::from_vec(sw as u32, sh as u32, data).unwrap_or_else(|| ImageBuf::filled(0, 0, 0.0))
}

/// A separable Gaussian with its own σ per axis, border replicated.
fn blur_xy(img: &ImageBuf<f32>, sx: f64, sy: f64) -> ImageBuf<f32> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let kx = kernel(sx);
    let ky = kernel(sy);
    let (rx, ry) = (kx.len() / 2, ky.len() / 2);
    let src = img.as_slice();
    let mut tmp = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kx.iter().enumerate() {
                let xx = (x + k).saturating_sub(rx).min(w - 1);
                acc += kv * src.get(y * w + xx).copied().unwrap_or(0.0);
            }
            if let Some(t) = tmp.get_mut(y * w + x) {
                *t = acc;
            }
        }
    }
    ImageBuf::from_fn(img.width(), img.height(), |x, y| {
        let (x, y) = (x as usize, y as usize);
        ky.iter()
            .enumerate()
            .map(|(k, &kv)| {
                let yy = (y + k).saturating_sub(ry).min(h - 1);
                kv * tmp.get(yy * w + x).copied().unwrap_or(0.0)
            })
            .sum()
    })
}

/// A normalised Gaussian kernel of radius ⌈3σ⌉.
fn kernel(sigma: f64) -> Vec<f32> {
    let sigma = sigma.max(0.1);
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|d| (-0.5 * (d * d) as f64 / (sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|v| (v / s) as f32).collect()
}

/// Bilinear sample of the block image at full-resolution pixel `(x, y)` (block centres at
/// `b·i + (b − 1)/2`).
fn sample_block(small: &ImageBuf<f32>, x: usize, y: usize, b: usize) -> f32 {
    let (sw, sh) = (small.width() as usize, small.height() as usize);
    let half = (b as f32 - 1.0) / 2.0;
    let fx = ((x as f32 - half) / b as f32).clamp(0.0, (sw - 1) as f32);
    let fy = ((y as f32 - half) / b as f32).clamp(0.0, (sh - 1) as f32);
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(sw - 1), (y0 + 1).min(sh - 1));
    let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
    let g = |x: usize, y: usize| small.as_slice().get(y * sw + x).copied().unwrap_or(0.0);
    let top = g(x0, y0) * (1.0 - ax) + g(x1, y0) * ax;
    let bottom = g(x0, y1) * (1.0 - ax) + g(x1, y1) * ax;
    top * (1.0 - ay) + bottom * ay
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattens_a_slow_illumination_and_keeps_detail() {
        let p = Homomorphic {
            gamma_high: 1.5,
            gamma_low: 0.5,
            c: 4.0,
            d0: 4.8,
        };
        // Reflectance: a checker of 8-px cells, 0.4 / 0.8; illumination rises 8× left to right.
        let (w, h) = (320u32, 180u32);
        let img = ImageBuf::from_fn(w, h, |x, y| {
            let r = if (x / 8 + y / 8) % 2 == 0 { 0.4 } else { 0.8 };
            let i = 20.0 * 8f32.powf(x as f32 / (w - 1) as f32);
            r * i
        });
        let out = homomorphic_filter(&img, &p);
        let band_mean = |im: &ImageBuf<f32>, x0: u32| {
            let mut s = 0.0;
            for y in 40..140 {
                for x in x0..x0 + 32 {
                    s += im.get(x, y).unwrap();
                }
            }
            s / (100.0 * 32.0)
        };
        let ratio_in = band_mean(&img, 280) / band_mean(&img, 8);
        let ratio_out = band_mean(&out, 280) / band_mean(&out, 8);
        assert!(ratio_in > 5.0, "{ratio_in}");
        // rl = 0.5 would take the square root of the illumination ratio with an ideal
        // low-pass; the replicated border flattens the Gaussian's estimate near the edges and
        // leaves a little more (3.0 of 5.9 here, against 2.4).
        assert!(ratio_out < 0.6 * ratio_in, "{ratio_out} vs {ratio_in}");
        // The checker's contrast survives on the dark side.
        let (a, b) = (out.get(20, 60).unwrap(), out.get(28, 60).unwrap());
        assert!((a - b).abs() > 0.2 * a.max(b), "{a} {b}");
        assert!(out.as_slice().iter().all(|v| (0.0..=255.0).contains(v)));
    }
}
