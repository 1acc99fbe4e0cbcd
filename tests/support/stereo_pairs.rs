//! Procedural rectified stereo pairs with exact disparity: a band-limited random texture
//! sampled at `x` in the left image and at `x − d(x)` in the right one.
#![allow(dead_code)]

use lidarstereo::image::ImageBuf;
use rand::RngExt;

use super::rng::seeded;

/// A smooth random texture: value noise on a grid of `cell_px` with a cubic (smoothstep)
/// blend, so it can be sampled at any real `x` and shifts by a fraction of a pixel are exact.
pub struct Texture {
    cols: usize,
    rows: usize,
    cell_px: f64,
    values: Vec<f64>,
}

impl Texture {
    /// A texture covering `width × height` pixels (plus a margin) with gray levels 40–210.
    pub fn new(seed: u64, width: u32, height: u32, cell_px: f64) -> Self {
        let mut rng = seeded(seed);
        let cols = (f64::from(width) * 2.0 / cell_px) as usize + 4;
        let rows = (f64::from(height) / cell_px) as usize + 4;
        let values = (0..cols * rows)
            .map(|_| 40.0 + 170.0 * rng.random::<f64>())
            .collect();
        Self {
            cols,
            rows,
            cell_px,
            values,
        }
    }

    /// The gray level at real `(x, y)` (x may be negative down to −width/2).
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let gx = x / self.cell_px + (self.cols as f64) / 4.0;
        let gy = y / self.cell_px + 1.0;
        let (ix, iy) = (gx.floor(), gy.floor());
        let (fx, fy) = (gx - ix, gy - iy);
        let s = |t: f64| t * t * (3.0 - 2.0 * t);
        let (sx, sy) = (s(fx), s(fy));
        let ix = (ix as usize).min(self.cols - 2);
        let iy = (iy as usize).min(self.rows - 2);
        let v = |c: usize, r: usize| self.values[r * self.cols + c];
        let top = v(ix, iy) * (1.0 - sx) + v(ix + 1, iy) * sx;
        let bottom = v(ix, iy + 1) * (1.0 - sx) + v(ix + 1, iy + 1) * sx;
        top * (1.0 - sy) + bottom * sy
    }
}

fn gray(v: f64) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// A pair seeing one textured surface with left disparity `d(x, y)` (the right image samples
/// the texture where the left pixel that lands on it came from: solved by fixed-point
/// iteration, exact for planes).
pub fn surface_pair(
    tex: &Texture,
    width: u32,
    height: u32,
    disparity: impl Fn(f64, f64) -> f64,
) -> (ImageBuf<u8>, ImageBuf<u8>, ImageBuf<f32>) {
    let left = ImageBuf::from_fn(width, height, |x, y| tex.at(f64::from(x), f64::from(y)));
    let right = ImageBuf::from_fn(width, height, |xr, y| {
        let (xr, y) = (f64::from(xr), f64::from(y));
        // x − d(x) = xr → x = xr + d(x).
        let mut x = xr + disparity(xr, y);
        for _ in 0..20 {
            x = xr + disparity(x, y);
        }
        tex.at(x, y)
    });
    let truth = ImageBuf::from_fn(width, height, |x, y| {
        disparity(f64::from(x), f64::from(y)) as f32
    });
    (left.map(gray), right.map(gray), truth)
}

/// A background plane at `d_back` with a box (columns `box_x0..box_x1`, all rows) at `d_front`
/// in front of it, each with its own texture. Returns left, right, truth, and the left
/// columns of background that the box hides from the right camera.
pub fn occluding_box_pair(
    width: u32,
    height: u32,
    d_back: f64,
    d_front: f64,
    box_x: (u32, u32),
) -> (
    ImageBuf<u8>,
    ImageBuf<u8>,
    ImageBuf<f32>,
    std::ops::Range<u32>,
) {
    let back = Texture::new(21, width, height, 1.6);
    let front = Texture::new(22, width, height, 1.6);
    let (x0, x1) = (f64::from(box_x.0), f64::from(box_x.1));
    let left = ImageBuf::from_fn(width, height, |x, y| {
        let (x, y) = (f64::from(x), f64::from(y));
        gray(if x >= x0 && x < x1 {
            front.at(x, y)
        } else {
            back.at(x, y)
        })
    });
    let right = ImageBuf::from_fn(width, height, |xr, y| {
        let (xr, y) = (f64::from(xr), f64::from(y));
        gray(if xr + d_front >= x0 && xr + d_front < x1 {
            front.at(xr + d_front, y)
        } else {
            back.at(xr + d_back, y)
        })
    });
    let truth = ImageBuf::from_fn(width, height, |x, _| {
        let x = f64::from(x);
        (if x >= x0 && x < x1 { d_front } else { d_back }) as f32
    });
    let hidden = (box_x.0 - (d_front - d_back) as u32)..box_x.0;
    (left, right, truth, hidden)
}

/// Scores of a disparity map against truth over `mask` pixels: EPE over the predicted ones,
/// bad-`t` with missing pixels counted as bad, and density.
pub struct Scores {
    /// Mean |pred − truth| over predicted pixels, px.
    pub epe_px: f64,
    /// Fraction with error > t or no prediction.
    pub bad: f64,
    /// Fraction predicted.
    pub density: f64,
}

/// Scores `pred` against `truth` where `mask(x, y)`.
pub fn score(
    pred: &ImageBuf<f32>,
    truth: &ImageBuf<f32>,
    t_px: f64,
    mask: impl Fn(u32, u32) -> bool,
) -> Scores {
    let (mut n, mut predicted, mut bad, mut sum) = (0u64, 0u64, 0u64, 0.0f64);
    for y in 0..truth.height() {
        for x in 0..truth.width() {
            let g = truth.get(x, y).unwrap();
            if !g.is_finite() || !mask(x, y) {
                continue;
            }
            n += 1;
            let p = pred.get(x, y).unwrap();
            if p.is_finite() {
                predicted += 1;
                let e = f64::from((p - g).abs());
                sum += e;
                if e > t_px {
                    bad += 1;
                }
            } else {
                bad += 1;
            }
        }
    }
    Scores {
        epe_px: sum / predicted.max(1) as f64,
        bad: bad as f64 / n.max(1) as f64,
        density: predicted as f64 / n.max(1) as f64,
    }
}
