//! Is the grid the whole board? One step beyond each border of a complete board lies the
//! pattern's outer edge (where the outer squares meet the margin): it must be inside the image,
//! and it must not look like more checkerboard corners (which it does when the board goes on,
//! hidden from the grid by occlusion or by a larger board than the spec).

use nalgebra::Point2;

use crate::image::GrayF32;

/// How far (fraction of a square) the pattern's extrapolated outer edge may lie outside the
/// image.
const OUT_OF_VIEW_TOLERANCE: f64 = 0.3;

/// What lies beyond the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Beyond {
    /// The pattern ends inside the image on every side.
    Ends,
    /// The pattern's outer edge leaves the image.
    OutOfView,
    /// Checkerboard corners continue beyond the named side (0: top row, 1: bottom row,
    /// 2: left column, 3: right column of the grid).
    Continues(usize),
}

/// Checks what lies one step beyond each side of a `w × h` grid; `side_support(side)` counts
/// the corners found beyond a side (hits, looked for).
#[must_use]
pub fn beyond_grid(
    smooth: &GrayF32,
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
    // The pattern's outer edge may leave the image by a little: the extrapolation is not exact
    // under perspective and lens distortion, and nothing is hidden there that could be a
    // further row of corners (a corner that close to the border could not be detected anyway).
    let (wmax, hmax) = (
        f64::from(smooth.width()) - 1.0,
        f64::from(smooth.height()) - 1.0,
    );
    let inside = |p: Point2<f64>, spacing: f64| {
        let tol = OUT_OF_VIEW_TOLERANCE * spacing;
        p.x >= -tol && p.y >= -tol && p.x <= wmax + tol && p.y <= hmax + tol
    };
    if sides.iter().flatten().any(|&(p, s)| !inside(p, s)) {
        return Beyond::OutOfView;
    }
    for side in 0..4 {
        let (hits, n) = side_support(side);
        if hits > 0 && hits * 2 >= n {
            return Beyond::Continues(side);
        }
    }
    Beyond::Ends
}
