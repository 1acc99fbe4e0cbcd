//! Is the grid the whole board? One step beyond each border of a complete board lies the
//! pattern's outer edge (where the outer squares meet the margin): where it is inside the
//! image it must not look like more checkerboard corners (which it does when the board goes
//! on, hidden from the grid by occlusion or by a larger board than the spec). Where it leaves
//! the image the board is cut by the border there: the caller decides whether the grid's
//! corners keep enough room for their refinement (a grid of the board's size whose outer
//! squares are cut is the board, as OpenCV takes it).

use nalgebra::Point2;

use super::corner_refine::{window_inside, window_radius_px};
use crate::image::GrayF32;

/// What lies beyond the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Beyond {
    /// The pattern ends inside the image on every side.
    Ends,
    /// The pattern's outer edge leaves the image on some side, and it ends on every other.
    OutOfView,
    /// Checkerboard corners continue beyond the named side (0: top row, 1: bottom row,
    /// 2: left column, 3: right column of the grid).
    Continues(usize),
}

/// Checks what lies one step beyond each side of a `w × h` grid; `side_support(side)` counts
/// the corners found beyond a side (hits, looked for); `max_radius_px` is the largest
/// refinement window's half-size.
#[must_use]
pub fn beyond_grid(
    smooth: &GrayF32,
    max_radius_px: f64,
    w: usize,
    h: usize,
    pos: &dyn Fn(usize, usize) -> Point2<f64>,
    side_support: &mut dyn FnMut(usize) -> (usize, usize),
) -> Beyond {
    if w < 2 || h < 2 {
        return Beyond::Ends;
    }
    // One step beyond the border, extrapolated as the grid grows (quadratic where the grid is
    // three deep, which follows perspective foreshortening).
    let out = |p: Point2<f64>, q: Point2<f64>, r: Option<Point2<f64>>| match r {
        Some(r) => Point2::from(3.0 * p.coords - 3.0 * q.coords + r.coords),
        None => Point2::from(2.0 * p.coords - q.coords),
    };
    // (outer point, spacing) per side.
    let mut sides: [Vec<(Point2<f64>, f64)>; 4] = Default::default();
    for i in 0..w {
        let (a, b, c) = (pos(i, 0), pos(i, 1), (h >= 3).then(|| pos(i, 2)));
        sides[0].push((out(a, b, c), (a - b).norm()));
        let (a, b, c) = (
            pos(i, h - 1),
            pos(i, h - 2),
            (h >= 3).then(|| pos(i, h - 3)),
        );
        sides[1].push((out(a, b, c), (a - b).norm()));
    }
    for j in 0..h {
        let (a, b, c) = (pos(0, j), pos(1, j), (w >= 3).then(|| pos(2, j)));
        sides[2].push((out(a, b, c), (a - b).norm()));
        let (a, b, c) = (
            pos(w - 1, j),
            pos(w - 2, j),
            (w >= 3).then(|| pos(w - 3, j)),
        );
        sides[3].push((out(a, b, c), (a - b).norm()));
    }
    // A side is cut where a further row of corners, were the board to go on, would have no room
    // for the refinement window (as the final refinement sizes it): nothing could be found
    // there, so the grid's end on that side is unseen.
    let room = |p: Point2<f64>, spacing: f64| {
        window_inside(smooth, p, window_radius_px(spacing, max_radius_px))
    };
    let cut = sides
        .iter()
        .map(|s| s.iter().any(|&(p, spacing)| !room(p, spacing)))
        .collect::<Vec<_>>();
    for (side, &side_cut) in cut.iter().enumerate() {
        if side_cut {
            continue;
        }
        let (hits, n) = side_support(side);
        if hits > 0 && hits * 2 >= n {
            return Beyond::Continues(side);
        }
    }
    if cut.iter().any(|&c| c) {
        Beyond::OutOfView
    } else {
        Beyond::Ends
    }
}
