//! Boxes over runs of Morton-consecutive points, gathering a query group's candidates.

use super::GROUP;

/// A bounding-volume hierarchy over runs of [`GROUP`] Morton-consecutive points: level 0 holds
/// each run's box, each level above the union of pairs below.
pub(super) struct GroupBoxes {
    levels: Vec<Vec<([f32; 3], [f32; 3])>>,
}

/// Squared distance between two boxes (0 where they overlap).
fn box_box_dist2(q: &([f32; 3], [f32; 3]), b: &([f32; 3], [f32; 3])) -> f32 {
    (0..3).fold(0.0, |acc, a| {
        let d = (b.0[a] - q.1[a]).max(q.0[a] - b.1[a]).max(0.0);
        acc + d * d
    })
}

/// A list whose runs in reach hold more than this many times the cap is refused before any
/// point is tested.
const LIST_BOUND_OVER_CAP: usize = 2;

/// Buffers of [`GroupBoxes::gather`], reused across groups.
#[derive(Default)]
pub(super) struct GatherScratch {
    stack: Vec<(usize, usize)>,
    /// Runs in reach, and whether each is in reach whole.
    runs: Vec<(usize, bool)>,
}

// A run's hits fit one 64-bit mask.
const _: () = assert!(GROUP <= 64);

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

    /// Appends to `out` (cleared first) every point within `reach` of the box `q` (and
    /// possibly a few just beyond it), in Morton order.
    /// Returns false, without gathering, when the runs near the box hold more than
    /// `LIST_BOUND_OVER_CAP` × `cap` points, and stops and returns false as soon as more than
    /// `cap` are found (a group too spread for one list is split; gathering its whole list
    /// first cost most of the time on clouds with scattered outliers, whose Morton runs span
    /// metres, and testing the points of runs in reach until the cap was passed still cost 60 %
    /// of the points tested on KITTI scans). Box bounds are point coordinates, so
    /// the f32 differences are exact or within a relative 2⁻²⁴, far inside the margin.
    pub(super) fn gather(
        &self,
        pts: &[[f32; 3]],
        q: &([f32; 3], [f32; 3]),
        reach: f64,
        cap: usize,
        s: &mut GatherScratch,
        out: &mut Vec<u32>,
    ) -> bool {
        out.clear();
        s.runs.clear();
        s.stack.clear();
        #[allow(clippy::cast_possible_truncation)]
        let r2 = (reach * reach * (1.0 + 1e-5)) as f32;
        let top = self.levels.len().saturating_sub(1);
        s.stack.push((top, 0usize));
        let mut bound = 0usize;
        let most = cap.saturating_mul(LIST_BOUND_OVER_CAP);
        while let Some((level, i)) = s.stack.pop() {
            let Some(b) = self.levels.get(level).and_then(|l| l.get(i)) else {
                continue;
            };
            if box_box_dist2(q, b) > r2 {
                continue;
            }
            if level > 0 {
                s.stack.push((level - 1, 2 * i + 1));
                s.stack.push((level - 1, 2 * i));
                continue;
            }
            // A run whose farthest corner is within reach is taken whole, untested.
            let far = (0..3).fold(0.0_f32, |acc, a| {
                let d = (b.1[a] - q.0[a]).max(q.1[a] - b.0[a]).max(0.0);
                acc + d * d
            });
            bound += GROUP;
            if bound > most {
                return false;
            }
            s.runs.push((i, far <= r2));
        }
        for &(i, whole) in &s.runs {
            let first = i * GROUP;
            let run = pts
                .get(first..(first + GROUP).min(pts.len()))
                .unwrap_or(&[]);
            if whole {
                #[allow(clippy::cast_possible_truncation)]
                out.extend((first..first + run.len()).map(|j| j as u32));
            } else {
                // A mask first (no store per point tested: most runs gathered this way are
                // mostly out of reach), then one push per point in reach.
                let mut mask = 0u64;
                for (j, p) in run.iter().enumerate() {
                    let gap = |a: usize| (p[a] - q.1[a]).max(q.0[a] - p[a]).max(0.0);
                    let (dx, dy, dz) = (gap(0), gap(1), gap(2));
                    mask |= u64::from((dx * dx + dy * dy) + dz * dz <= r2) << j;
                }
                while mask != 0 {
                    #[allow(clippy::cast_possible_truncation)]
                    out.push((first + mask.trailing_zeros() as usize) as u32);
                    mask &= mask - 1;
                }
            }
            if out.len() > cap {
                return false;
            }
        }
        true
    }
}
