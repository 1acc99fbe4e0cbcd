//! Region growing (paper 000 §2.4): seeds spread to their 4-neighbours whose value differs from
//! the region's seed mean by less than `T` (paper 000: T = 30 gray levels).
//!
//! Comparing with the seed region's mean, not with the neighbour just added, keeps a region from
//! creeping along a smooth gradient into the background.

use std::collections::VecDeque;

use crate::image::ImageBuf;

/// The seeds grown over `value`: every pixel reachable from a seed component through
/// 4-neighbours whose value lies within `tolerance` of that component's mean.
#[must_use]
pub fn region_grow(value: &ImageBuf<u8>, seeds: &ImageBuf<bool>, tolerance: f64) -> ImageBuf<bool> {
    let (w, h) = (value.width() as usize, value.height() as usize);
    let v = value.as_slice();
    let s = seeds.as_slice();
    let mut label = vec![u32::MAX; w * h];
    let mut means: Vec<f64> = Vec::new();
    let mut queue = VecDeque::new();
    let neighbours = |i: usize| {
        let (x, y) = (i % w, i / w);
        [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ]
    };
    // Seed components and their means.
    for start in 0..w * h {
        if !s.get(start).copied().unwrap_or(false) || label.get(start) != Some(&u32::MAX) {
            continue;
        }
        let id = u32::try_from(means.len()).unwrap_or(u32::MAX);
        let (mut sum, mut n) = (0.0f64, 0u64);
        queue.push_back(start);
        if let Some(l) = label.get_mut(start) {
            *l = id;
        }
        while let Some(i) = queue.pop_front() {
            sum += f64::from(v.get(i).copied().unwrap_or(0));
            n += 1;
            for j in neighbours(i).into_iter().flatten() {
                if s.get(j).copied().unwrap_or(false) && label.get(j) == Some(&u32::MAX) {
                    label[j] = id;
                    queue.push_back(j);
                }
            }
        }
        means.push(sum / n.max(1) as f64);
    }
    // Growth from all seeds at once, breadth first.
    queue.extend((0..w * h).filter(|&i| label.get(i) != Some(&u32::MAX)));
    while let Some(i) = queue.pop_front() {
        let Some(&id) = label.get(i) else { continue };
        let mean = means.get(id as usize).copied().unwrap_or(0.0);
        for j in neighbours(i).into_iter().flatten() {
            if label.get(j) == Some(&u32::MAX)
                && (f64::from(v.get(j).copied().unwrap_or(0)) - mean).abs() < tolerance
            {
                label[j] = id;
                queue.push_back(j);
            }
        }
    }
    ImageBuf::from_vec(
        value.width(),
        value.height(),
        label.iter().map(|&l| l != u32::MAX).collect(),
    )
    .unwrap_or_else(|| seeds.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_over_the_blob_and_stops_at_its_edge() {
        // A blob of 170 with a soft rim of 150 on a background of 100; the seed is its core.
        let value = ImageBuf::from_fn(40, 40, |x, y| {
            let d = ((x as f64 - 20.0).powi(2) + (y as f64 - 20.0).powi(2)).sqrt();
            if d < 8.0 {
                170
            } else if d < 10.0 {
                150
            } else {
                100
            }
        });
        let seeds = ImageBuf::from_fn(40, 40, |x, y| x.abs_diff(20) < 3 && y.abs_diff(20) < 3);
        let grown = region_grow(&value, &seeds, 30.0);
        let n = grown.as_slice().iter().filter(|&&b| b).count();
        let disk10 = (0..1600)
            .filter(|i| ((i % 40) as f64 - 20.0).hypot((i / 40) as f64 - 20.0) < 10.0)
            .count();
        assert_eq!(n, disk10);
        // A gradual ramp does not leak: each step is small, the distance to the mean is not.
        let ramp = ImageBuf::from_fn(60, 1, |x, _| 200u8.saturating_sub(x as u8 * 3));
        let grown = region_grow(&ramp, &ImageBuf::from_fn(60, 1, |x, _| x == 0), 30.0);
        assert_eq!(grown.as_slice().iter().filter(|&&b| b).count(), 10);
    }
}
