//! Exact Euclidean distance transform (Felzenszwalb & Huttenlocher's lower envelope of
//! parabolas, one pass per axis): each `true` pixel's distance to the nearest `false` pixel,
//! pixels outside the image counting as `false`. Its maxima are the centres of the maximum
//! inscribed circles (paper 000 step 5).

use crate::image::ImageBuf;

/// Distance of each pixel to the nearest `false` pixel or to the outside of the image, px
/// (0 on `false` pixels).
#[must_use]
pub fn distance_transform(mask: &ImageBuf<bool>) -> ImageBuf<f32> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    // Squared distances; the border acts as background one pixel outside.
    let big = ((w + h) * (w + h)) as f64;
    let mut d2: Vec<f64> = mask
        .as_slice()
        .iter()
        .map(|&m| if m { big } else { 0.0 })
        .collect();
    let mut buf = Vec::new();
    for x in 0..w {
        let col: Vec<f64> = (0..h).map(|y| d2[y * w + x]).collect();
        edt_1d(&col, &mut buf);
        for (y, &v) in buf.iter().enumerate() {
            d2[y * w + x] = v;
        }
    }
    for y in 0..h {
        let row: Vec<f64> = d2[y * w..(y + 1) * w].to_vec();
        edt_1d(&row, &mut buf);
        d2[y * w..(y + 1) * w].copy_from_slice(&buf);
    }
    let dist = d2.iter().map(|&v| v.sqrt() as f32).collect();
    ImageBuf::from_vec(mask.width(), mask.height(), dist)
        .unwrap_or_else(|| ImageBuf::filled(0, 0, 0.0))
}

/// One axis of the transform, with background at positions −1 and `f.len()` (the outside).
fn edt_1d(f: &[f64], out: &mut Vec<f64>) {
    // The sampled function with the two outside zeros at its ends.
    let n = f.len() + 2;
    let g = |q: usize| if q == 0 || q == n - 1 { 0.0 } else { f[q - 1] };
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((g(q) + (q * q) as f64) - (g(p) + (p * p) as f64)) / (2.0 * (q - p) as f64);
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    out.clear();
    k = 0;
    for q in 1..n - 1 {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        out.push(d * d + g(v[k]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_brute_force() {
        let mask = ImageBuf::from_fn(23, 17, |x, y| {
            (x as f64 - 9.0).hypot(y as f64 - 8.0) < 7.5 || (x > 15 && y % 5 != 0)
        });
        let dt = distance_transform(&mask);
        for y in 0..17i64 {
            for x in 0..23i64 {
                let want = if mask.get(x as u32, y as u32).unwrap() {
                    let mut best = f64::INFINITY;
                    for yy in -1..=17i64 {
                        for xx in -1..=23i64 {
                            let inside = (0..23).contains(&xx) && (0..17).contains(&yy);
                            if !inside || !mask.get(xx as u32, yy as u32).unwrap() {
                                best = best.min(((x - xx) as f64).hypot((y - yy) as f64));
                            }
                        }
                    }
                    best
                } else {
                    0.0
                };
                let got = f64::from(dt.get(x as u32, y as u32).unwrap());
                assert!((got - want).abs() < 1e-4, "({x}, {y}): {got} vs {want}");
            }
        }
    }
}
