//! Boxes over runs of Morton-consecutive points, gathering a query group's candidates.

use super::GROUP;

/// A bounding-volume hierarchy over runs of [`GROUP`] Morton-consecutive points: level 0 holds
/// each run's box, each level above the union of pairs below.
pub(super) struct GroupBoxes {
    levels: Vec<Vec<([f32; 3], [f32; 3])>>,
}

/// Squared distance from `c` to a box (0 inside).
fn box_dist2(c: [f32; 3], b: &([f32; 3], [f32; 3])) -> f32 {
    (0..3).fold(0.0, |acc, a| {
        let d = (b.0[a] - c[a]).max(c[a] - b.1[a]).max(0.0);
        acc + d * d
    })
}

impl GroupBoxes {
    pub(super) fn new(pts: &[[f32; 3]]) -> Self {
        let leaves: Vec<([f32; 3], [f32; 3])> = pts
            .chunks(GROUP)
            .map(|run| {
                run.iter().fold(
                    ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
                    |(lo, hi), p| {
                        (
                            std::array::from_fn(|a| lo[a].min(p[a])),
                            std::array::from_fn(|a| hi[a].max(p[a])),
                        )
                    },
                )
            })
            .collect();
        let mut levels = vec![leaves];
        while levels.last().is_some_and(|l| l.len() > 1) {
            let below = levels.last().map(Vec::as_slice).unwrap_or(&[]);
            let up = below
                .chunks(2)
                .map(|pair| {
                    pair.iter().fold(
                        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
                        |(lo, hi), b| {
                            (
                                std::array::from_fn(|a| lo[a].min(b.0[a])),
                                std::array::from_fn(|a| hi[a].max(b.1[a])),
                            )
                        },
                    )
                })
                .collect();
            levels.push(up);
        }
        Self { levels }
    }

    /// Appends to `out` (cleared first) every point within `reach` of `c`, and possibly a few
    /// just beyond it (the f32 test carries a margin above its rounding), in Morton order.
    /// Stops and returns false as soon as more than `cap` are found (a group too spread for
    /// one list is split; gathering its whole list first cost most of the time on clouds with
    /// scattered outliers, whose Morton runs span metres).
    pub(super) fn gather(
        &self,
        pts: &[[f32; 3]],
        c: [f32; 3],
        reach: f64,
        cap: usize,
        out: &mut Vec<u32>,
    ) -> bool {
        out.clear();
        #[allow(clippy::cast_possible_truncation)]
        let r2 = (reach * reach * (1.0 + 1e-5)) as f32;
        let top = self.levels.len().saturating_sub(1);
        let mut stack = vec![(top, 0usize)];
        while let Some((level, i)) = stack.pop() {
            let Some(b) = self.levels.get(level).and_then(|l| l.get(i)) else {
                continue;
            };
            if box_dist2(c, b) > r2 {
                continue;
            }
            if level > 0 {
                stack.push((level - 1, 2 * i + 1));
                stack.push((level - 1, 2 * i));
                continue;
            }
            let first = i * GROUP;
            let run = pts
                .get(first..(first + GROUP).min(pts.len()))
                .unwrap_or(&[]);
            // Branch-free compaction, as in Knn::group.
            let mut len = out.len();
            out.resize(len + run.len(), 0);
            for (j, p) in run.iter().enumerate() {
                let (dx, dy, dz) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
                if let Some(slot) = out.get_mut(len) {
                    #[allow(clippy::cast_possible_truncation)]
                    let id = (first + j) as u32;
                    *slot = id;
                }
                len += usize::from((dx * dx + dy * dy) + dz * dz <= r2);
            }
            out.truncate(len);
            if len > cap {
                return false;
            }
        }
        true
    }
}
