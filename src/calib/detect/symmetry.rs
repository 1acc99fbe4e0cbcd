//! A board whose symmetry left its orientation to the image rule, relabelled to agree with
//! another view of it: in a stereo pair both cameras see the board from nearly the same side,
//! so the same corner index must be the same physical corner in both images even where the
//! image rule's tie (an x axis along the rule's diagonal) falls between them.

use nalgebra::Vector2;

use super::checkerboard::BoardDetection;

/// Board index of corner `(c, r)` after turning a `cols × rows` labelling by `quarter_turns`
/// quarter turns (an odd count only for a square board).
fn turned_index(c: usize, r: usize, cols: usize, rows: usize, quarter_turns: usize) -> usize {
    let (c, r) = match quarter_turns % 4 {
        0 => (c, r),
        1 => (r, cols - 1 - c),
        2 => (cols - 1 - c, rows - 1 - r),
        _ => (rows - 1 - r, c),
    };
    r * cols + c
}

impl BoardDetection {
    /// The board's x and y axes in the image (corner 0 → corner `cols − 1`, corner 0 → corner
    /// `(rows − 1) · cols`), unit length.
    fn axes(&self) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let p0 = self.corners_px.first()?;
        let px = self.corners_px.get(self.cols.checked_sub(1)?)?;
        let py = self
            .corners_px
            .get((self.rows.checked_sub(1)?) * self.cols)?;
        let (x, y) = (px - p0, py - p0);
        (x.norm() > 0.0 && y.norm() > 0.0).then(|| (x.normalize(), y.normalize()))
    }

    /// This detection relabelled by the board's symmetry so that its axes point as nearly as
    /// possible the way `reference`'s do (a half turn, or a quarter turn on a square board
    /// with black corner squares all round). Unchanged when the orientation was not ambiguous
    /// or the two are of different boards.
    #[must_use]
    pub fn aligned_to(&self, reference: &BoardDetection) -> BoardDetection {
        let (cols, rows) = (self.cols, self.rows);
        let n = cols * rows;
        if !self.orientation_ambiguous
            || (reference.cols, reference.rows) != (cols, rows)
            || self.corners_px.len() != n
            || self.quality.len() != n
        {
            return self.clone();
        }
        let (Some((rx, ry)), Some((x, y))) = (reference.axes(), self.axes()) else {
            return self.clone();
        };
        // The candidates' axes: a half turn reverses both, a quarter turn takes x to y and y to
        // −x (the labelling's (c, r) → (r, cols − 1 − c)).
        let quarter = cols == rows && cols % 2 == 0;
        let candidates: &[(usize, Vector2<f64>, Vector2<f64>)] =
            &[(0, x, y), (2, -x, -y), (1, -y, x), (3, y, -x)];
        let best = candidates
            .iter()
            .filter(|(t, _, _)| quarter || t % 2 == 0)
            .max_by(|a, b| {
                let score = |c: &(usize, Vector2<f64>, Vector2<f64>)| c.1.dot(&rx) + c.2.dot(&ry);
                score(a).total_cmp(&score(b))
            })
            .map_or(0, |c| c.0);
        if best == 0 {
            return self.clone();
        }
        let mut out = self.clone();
        for r in 0..rows {
            for c in 0..cols {
                let from = turned_index(c, r, cols, rows, best);
                if let (Some(dst), Some(src)) = (
                    out.corners_px.get_mut(r * cols + c),
                    self.corners_px.get(from),
                ) {
                    *dst = *src;
                }
                if let (Some(dst), Some(src)) =
                    (out.quality.get_mut(r * cols + c), self.quality.get(from))
                {
                    *dst = *src;
                }
            }
        }
        out.rotated_90 = if best % 2 == 1 {
            !self.rotated_90
        } else {
            self.rotated_90
        };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::detect::CornerQuality;
    use nalgebra::Point2;

    fn grid(cols: usize, rows: usize, angle: f64) -> BoardDetection {
        let (s, c) = angle.sin_cos();
        let corners_px: Vec<Point2<f64>> = (0..rows)
            .flat_map(|r| (0..cols).map(move |k| (k as f64, r as f64)))
            .map(|(u, v)| {
                Point2::new(
                    100.0 + 20.0 * (c * u - s * v),
                    100.0 + 20.0 * (s * u + c * v),
                )
            })
            .collect();
        let quality = (0..cols * rows)
            .map(|k| CornerQuality {
                residual_px: k as f64,
                shift_px: 0.0,
                iterations: 1,
                converged: true,
                window_radius_px: 8.0,
            })
            .collect();
        BoardDetection {
            cols,
            rows,
            corners_px,
            quality,
            orientation_ambiguous: true,
            rotated_90: false,
            colour_agreement: 1.0,
        }
    }

    #[test]
    fn a_half_turned_labelling_is_turned_back() {
        let left = grid(7, 5, 1.5);
        let mut right = left.clone();
        right.corners_px.reverse();
        right.quality.reverse();
        let a = right.aligned_to(&left);
        assert_eq!(a.corners_px, left.corners_px);
        assert_eq!(a.quality, left.quality);
        // Already agreeing, or not ambiguous: unchanged.
        assert_eq!(left.aligned_to(&left), left);
        let mut unique = right.clone();
        unique.orientation_ambiguous = false;
        assert_eq!(unique.aligned_to(&left), unique);
    }

    #[test]
    fn a_square_board_is_turned_by_the_quarter_that_agrees() {
        let left = grid(6, 6, 0.3);
        for turns in 1..4 {
            let mut right = left.clone();
            for r in 0..6 {
                for c in 0..6 {
                    right.corners_px[turned_index(c, r, 6, 6, turns)] = left.corners_px[r * 6 + c];
                }
            }
            let a = right.aligned_to(&left);
            for (p, q) in a.corners_px.iter().zip(&left.corners_px) {
                assert!((p - q).norm() < 1e-9, "{turns} quarter turns");
            }
        }
    }
}
