//! Global thresholds of an 8-bit feature image: Otsu's (maximum between-class variance) and the
//! iterative (Ridler–Calvard, isodata) threshold, the two that paper 000's pipeline names.

/// How the feature image is thresholded.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdMethod {
    /// Otsu: the level that maximises the between-class variance.
    Otsu,
    /// Ridler–Calvard: the level halfway between the two class means, iterated to a fixed point.
    Iterative,
}

/// Otsu's threshold of the levels `lo..=255` of `hist`: pixels `> t` are the upper class.
/// `None` when fewer than two levels there hold pixels.
#[must_use]
pub fn otsu_threshold(hist: &[u64; 256], lo: u8) -> Option<u8> {
    let range = usize::from(lo)..256;
    let total: f64 = hist[range.clone()].iter().map(|&c| c as f64).sum();
    let sum: f64 = range.clone().map(|i| i as f64 * hist[i] as f64).sum();
    let (mut w0, mut s0) = (0.0, 0.0);
    // The best variance and the first and last level reaching it: an empty gap between two
    // modes is a plateau of equal variances, and its middle is the natural split.
    let mut best: Option<(f64, usize, usize)> = None;
    for t in range {
        w0 += hist[t] as f64;
        s0 += t as f64 * hist[t] as f64;
        let w1 = total - w0;
        if w0 <= 0.0 || w1 <= 0.0 {
            continue;
        }
        let d = s0 / w0 - (sum - s0) / w1;
        let between = w0 * w1 * d * d;
        match best {
            Some((b, first, _)) if (between - b).abs() <= 1e-12 * b => {
                best = Some((b, first, t));
            }
            Some((b, _, _)) if between < b => {}
            _ => best = Some((between, t, t)),
        }
    }
    best.and_then(|(_, first, last)| u8::try_from((first + last) / 2).ok())
}

/// The iterative (isodata) threshold of the levels `lo..=255`: start at the mean, move to the
/// midpoint of the two class means until it no longer changes. `None` as [`otsu_threshold`].
#[must_use]
pub fn iterative_threshold(hist: &[u64; 256], lo: u8) -> Option<u8> {
    let lo = usize::from(lo);
    let mean_of = |r: std::ops::Range<usize>| {
        let n: f64 = hist[r.clone()].iter().map(|&c| c as f64).sum();
        let s: f64 = r.map(|i| i as f64 * hist[i] as f64).sum();
        (n > 0.0).then(|| s / n)
    };
    let mut t = mean_of(lo..256)?.floor() as usize;
    // At most 256 distinct values: the fixed point is reached or cycles within that.
    for _ in 0..256 {
        let (Some(m0), Some(m1)) = (mean_of(lo..t + 1), mean_of(t + 1..256)) else {
            return None;
        };
        let next = ((m0 + m1) / 2.0).floor() as usize;
        if next == t {
            break;
        }
        t = next;
    }
    u8::try_from(t).ok()
}

/// The threshold by `method`, re-applied to the upper class while it lies below `floor`: a
/// canopy image has three colour modes (leaves, sky, fruit), and the first split falls between
/// leaves and sky; the fruit is the upper class of a later split.
#[must_use]
pub fn select_threshold(hist: &[u64; 256], method: ThresholdMethod, floor: u8) -> Option<u8> {
    let mut lo = 0u8;
    loop {
        let t = match method {
            ThresholdMethod::Otsu => otsu_threshold(hist, lo)?,
            ThresholdMethod::Iterative => iterative_threshold(hist, lo)?,
        };
        if t >= floor || t < lo {
            return Some(t.max(floor));
        }
        lo = t.checked_add(1)?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bimodal() -> [u64; 256] {
        let mut h = [0u64; 256];
        for (i, b) in h.iter_mut().enumerate() {
            let (a, c) = (i as f64 - 60.0, i as f64 - 180.0);
            *b = (1000.0 * (-a * a / 50.0).exp() + 300.0 * (-c * c / 50.0).exp()) as u64;
        }
        h
    }

    #[test]
    fn both_split_two_modes_between_them() {
        let h = bimodal();
        for t in [
            otsu_threshold(&h, 0).unwrap(),
            iterative_threshold(&h, 0).unwrap(),
        ] {
            assert!((90..150).contains(&t), "{t}");
        }
        assert_eq!(otsu_threshold(&[0; 256], 0), None);
    }

    #[test]
    fn three_modes_split_again_above_the_floor() {
        let mut h = bimodal();
        // A small third mode (the fruit) at 230.
        for (i, b) in h.iter_mut().enumerate().skip(220).take(20) {
            *b += 40 + (i % 3) as u64;
        }
        let first = otsu_threshold(&h, 0).unwrap();
        assert!(first < 150, "{first}");
        for m in [ThresholdMethod::Otsu, ThresholdMethod::Iterative] {
            let t = select_threshold(&h, m, 150).unwrap();
            assert!((195..225).contains(&t), "{m:?} {t}");
        }
    }
}
