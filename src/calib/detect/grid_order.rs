//! Canonical corner order: which grid corner is board corner `(c, r)`.
//!
//! The board is never seen mirrored, so the grid is first made right-handed in the image (its
//! i axis turns clockwise onto its j axis, as the board's x axis onto its y axis seen from the
//! front). Of the four rotations of a right-handed grid, those whose size is `cols × rows`
//! remain: a grid that appears as `rows × cols` is the same board turned by 90°, as OpenCV
//! takes it. The squares' colours then pick between them: the square between corners `(c, r)`
//! and `(c+1, r+1)` is black when `c + r` is even (so the pattern's outer corner square at the
//! origin is black, as on OpenCV's printed pattern). With `cols + rows` odd and `cols ≠ rows`
//! exactly one rotation fits the colours. An odd × odd board's four corner squares are black
//! at one diagonal and white at the other, and which diagonal the board file's `cols` runs
//! along is the user's choice (OpenCV's `(5, 7)` and `(7, 5)` name the same board): when no
//! rotation puts a black square at the origin, the rotations with a white one are taken.
//! With `cols + rows` even, or a square board, several rotations fit, and an image rule
//! decides, flagging the detection `orientation_ambiguous`: corner 0 is the one whose board x
//! axis (corner 0 → corner `cols − 1`) points most nearly along the image's +u (rightwards)
//! when the rotations are 90° apart (a square board), and most nearly along the up-right
//! diagonal (+u, −v) when they are 180° apart, so that a board seen upright (x rightwards)
//! and one seen on its side (x upwards) are both far from a tie.

use nalgebra::Point2;

use crate::image::GrayF32;

/// The labelled corners.
#[derive(Clone, Debug, PartialEq)]
pub struct Ordered {
    /// Grid positions in canonical order: index `r * cols + c`.
    pub grid_ij: Vec<(usize, usize)>,
    /// Whether several orientations fit the colours and the image rule chose.
    pub orientation_ambiguous: bool,
    /// Whether the board's x axis runs nearer the image's vertical than its horizontal: a
    /// `cols × rows` board appears as a `rows × cols` grid.
    pub rotated_90: bool,
    /// Fraction of squares whose colour agrees with the labelling.
    pub colour_agreement: f64,
}

/// Why no labelling could be made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrderError {
    /// The grid is not `cols × rows` in either direction.
    Size,
    /// Too few squares have the expected colour.
    Colours {
        /// The better of the two parities' agreement.
        agreement: f64,
    },
}

/// A board-to-grid map: board `(c, r)` → grid `(i, j)` of a right-handed grid `w × h`.
#[derive(Clone, Copy, Debug)]
enum Rotation {
    R0,
    R90,
    R180,
    R270,
}

impl Rotation {
    fn map(self, c: usize, r: usize, w: usize, h: usize) -> (usize, usize) {
        match self {
            Self::R0 => (c, r),
            Self::R180 => (w - 1 - c, h - 1 - r),
            // Board x along grid +j, board y along grid −i.
            Self::R90 => (w - 1 - r, c),
            // Board x along grid −j, board y along grid +i.
            Self::R270 => (r, h - 1 - c),
        }
    }

    /// Whether it fits a `w × h` grid for a `cols × rows` board.
    fn fits(self, w: usize, h: usize, cols: usize, rows: usize) -> bool {
        match self {
            Self::R0 | Self::R180 => w == cols && h == rows,
            Self::R90 | Self::R270 => h == cols && w == rows,
        }
    }
}

/// Labels a grid. `pos(i, j)` gives grid corner positions of a `w × h` grid.
///
/// # Errors
/// [`OrderError`] when the size or the colours do not fit.
pub fn order_grid(
    smooth: &GrayF32,
    w: usize,
    h: usize,
    pos: &dyn Fn(usize, usize) -> Point2<f64>,
    cols: usize,
    rows: usize,
    min_agreement: f64,
) -> Result<Ordered, OrderError> {
    if w < 2 || h < 2 {
        return Err(OrderError::Size);
    }
    // Handedness from the sum of cell cross products (robust to one odd cell).
    let mut cross = 0.0;
    for j in 0..h - 1 {
        for i in 0..w - 1 {
            let (p, pi, pj) = (pos(i, j), pos(i + 1, j), pos(i, j + 1));
            let (a, b) = (pi - p, pj - p);
            cross += a.x * b.y - a.y * b.x;
        }
    }
    // A left-handed grid is transposed: (i, j) of the right-handed grid is (j, i) of this one.
    let transposed = cross < 0.0;
    let (gw, gh) = if transposed { (h, w) } else { (w, h) };
    let to_src = |i: usize, j: usize| if transposed { (j, i) } else { (i, j) };
    let gpos = |i: usize, j: usize| {
        let (a, b) = to_src(i, j);
        pos(a, b)
    };
    let fitting: Vec<Rotation> = [Rotation::R0, Rotation::R90, Rotation::R180, Rotation::R270]
        .into_iter()
        .filter(|r| r.fits(gw, gh, cols, rows))
        .collect();
    if fitting.is_empty() {
        return Err(OrderError::Size);
    }
    let agree0 = agree_even_dark(smooth, gw, gh, &gpos);
    let (parity, agreement) = if agree0 >= 0.5 {
        (0, agree0)
    } else {
        (1, 1.0 - agree0)
    };
    if agreement < min_agreement {
        return Err(OrderError::Colours { agreement });
    }
    // A rotation's parity: board square (c, r) black when c + r even; the grid cell at the
    // board square with top-left corner (0, 0) is dark for parity (i + j) % 2 of that cell.
    let cell_parity = |rot: Rotation| {
        let (a, b) = (rot.map(0, 0, gw, gh), rot.map(1, 1, gw, gh));
        (a.0.min(b.0) + a.1.min(b.1)) % 2
    };
    let mut matching: Vec<Rotation> = fitting
        .iter()
        .copied()
        .filter(|&r| cell_parity(r) == parity)
        .collect();
    if matching.is_empty() {
        // The board file's cols run along the white-cornered diagonal (odd × odd or even × even
        // boards): the same board, with a white square at the origin.
        matching = fitting;
    }
    let ambiguous = matching.len() > 1;
    let x_axis = |rot: Rotation| {
        let (a, b) = (rot.map(0, 0, gw, gh), rot.map(cols - 1, 0, gw, gh));
        let d = gpos(b.0, b.1) - gpos(a.0, a.1);
        d / d.norm().max(f64::MIN_POSITIVE)
    };
    // Image rule: along +u for rotations 90° apart, along the up-right diagonal for 180°.
    let score = |rot: Rotation| {
        let d = x_axis(rot);
        if matching.len() > 2 { d.x } else { d.x - d.y }
    };
    let best = matching
        .iter()
        .copied()
        .max_by(|a, b| score(*a).total_cmp(&score(*b)))
        .ok_or(OrderError::Size)?;
    let rotated_90 = {
        let d = x_axis(best);
        d.y.abs() > d.x.abs()
    };
    let grid_ij = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (c, r)))
        .map(|(c, r)| {
            let (i, j) = best.map(c, r, gw, gh);
            to_src(i, j)
        })
        .collect();
    Ok(Ordered {
        grid_ij,
        orientation_ambiguous: ambiguous,
        rotated_90,
        colour_agreement: agreement,
    })
}

/// The fraction of a `w × h` grid's squares whose darkness matches "squares with `(i + j)`
/// even are dark" (1 − that for the other parity). Square intensities are read at the cell
/// centres (mean of five samples) and split at the midpoint of the two parities' means.
#[must_use]
pub fn agree_even_dark(
    smooth: &GrayF32,
    w: usize,
    h: usize,
    gpos: &dyn Fn(usize, usize) -> Point2<f64>,
) -> f64 {
    if w < 2 || h < 2 {
        return 0.5;
    }
    let mut cells = Vec::with_capacity((w - 1) * (h - 1));
    for j in 0..h - 1 {
        for i in 0..w - 1 {
            let q = [
                gpos(i, j),
                gpos(i + 1, j),
                gpos(i, j + 1),
                gpos(i + 1, j + 1),
            ];
            let c = Point2::from((q[0].coords + q[1].coords + q[2].coords + q[3].coords) / 4.0);
            let mut acc = 0.0f64;
            let mut n = 0.0f64;
            for s in std::iter::once(c).chain(q.iter().map(|p| c + 0.3 * (p - c))) {
                if let Some(v) = smooth.bilinear(s.x, s.y) {
                    acc += f64::from(v);
                    n += 1.0;
                }
            }
            cells.push(((i + j) % 2, if n > 0.0 { acc / n } else { f64::NAN }));
        }
    }
    // Cells with (i + j) even dark is parity 0.
    let mean_of = |par: usize| {
        let v: Vec<f64> = cells
            .iter()
            .filter(|(p, v)| *p == par && v.is_finite())
            .map(|(_, v)| *v)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let mid = 0.5 * (mean_of(0) + mean_of(1));
    let n = cells.len().max(1) as f64;
    cells
        .iter()
        .filter(|(p, v)| (*v < mid) == (*p == 0))
        .count() as f64
        / n
}

/// The better parity's agreement: how checkerboard-like the grid's squares are.
#[must_use]
pub fn colour_agreement(
    smooth: &GrayF32,
    w: usize,
    h: usize,
    pos: &dyn Fn(usize, usize) -> Point2<f64>,
) -> f64 {
    let a = agree_even_dark(smooth, w, h, pos);
    a.max(1.0 - a)
}
