//! Structure recovery: from a seed corner, find its four neighbours along its two edge lines
//! (in a checkerboard the edge through a corner passes exactly through the neighbouring
//! corners, whatever the perspective), close the 3×3 seed, then grow the grid a whole row or
//! column at a time. Each candidate side is predicted by extrapolating the last rows
//! (quadratic, which follows perspective foreshortening); a side is added only when every one
//! of its corners is found close to its prediction, and of the sides that could be added the
//! one with the smallest prediction error goes first (Geiger et al. 2012 grow by an energy in
//! the same spirit).

use nalgebra::{Point2, Vector2};

/// A corner candidate that passed the ring test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CornerCandidate {
    /// Position, px (refined).
    pub pos: Point2<f64>,
    /// Unit direction of one edge line.
    pub edge_a: Vector2<f64>,
    /// Unit direction of the other edge line.
    pub edge_b: Vector2<f64>,
    /// Saddle response (for ordering seeds).
    pub response: f32,
}

/// A rectangular grid of candidate indices, `width × height`, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Corners along a grid row.
    pub width: usize,
    /// Grid rows.
    pub height: usize,
    /// Candidate index of grid corner `(i, j)` at `j * width + i`.
    pub idx: Vec<usize>,
}

impl Grid {
    /// Candidate index at `(i, j)`.
    #[must_use]
    pub fn at(&self, i: usize, j: usize) -> Option<usize> {
        if i < self.width && j < self.height {
            self.idx.get(j * self.width + i).copied()
        } else {
            None
        }
    }
}

/// Buckets of candidate indices on a square lattice, for radius queries.
pub struct SpatialIndex {
    cell_px: f64,
    cols: usize,
    rows: usize,
    cells: Vec<Vec<usize>>,
}

impl SpatialIndex {
    /// An index over an image of `width × height` px.
    #[must_use]
    pub fn new(width: usize, height: usize, cell_px: f64) -> Self {
        let cols = (width as f64 / cell_px).ceil().max(1.0) as usize;
        let rows = (height as f64 / cell_px).ceil().max(1.0) as usize;
        Self {
            cell_px,
            cols,
            rows,
            cells: vec![Vec::new(); cols * rows],
        }
    }

    fn cell_of(&self, p: Point2<f64>) -> (usize, usize) {
        let cx = (p.x / self.cell_px)
            .floor()
            .clamp(0.0, (self.cols - 1) as f64) as usize;
        let cy = (p.y / self.cell_px)
            .floor()
            .clamp(0.0, (self.rows - 1) as f64) as usize;
        (cx, cy)
    }

    /// Adds candidate `i` at `p`.
    pub fn insert(&mut self, i: usize, p: Point2<f64>) {
        let (cx, cy) = self.cell_of(p);
        if let Some(c) = self.cells.get_mut(cy * self.cols + cx) {
            c.push(i);
        }
    }

    /// Indices of candidates possibly within `radius` of `p` (a superset), in index order.
    #[must_use]
    pub fn near(&self, p: Point2<f64>, radius: f64) -> Vec<usize> {
        if !(p.x.is_finite() && p.y.is_finite() && radius.is_finite()) {
            return Vec::new();
        }
        let (x0, y0) = self.cell_of(Point2::new(p.x - radius, p.y - radius));
        let (x1, y1) = self.cell_of(Point2::new(p.x + radius, p.y + radius));
        let mut out = Vec::new();
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                if let Some(c) = self.cells.get(cy * self.cols + cx) {
                    out.extend_from_slice(c);
                }
            }
        }
        out.sort_unstable();
        out
    }
}

/// Grows grids from seeds. `rescue` may find a corner the candidate list lacks near a predicted
/// position (given the local spacing); it returns the new candidate to add.
pub struct GridGrower<'a> {
    /// The candidates (rescued corners are appended).
    pub corners: Vec<CornerCandidate>,
    index: SpatialIndex,
    rescue: &'a (dyn Fn(Point2<f64>, f64) -> Option<CornerCandidate> + Sync),
    max_neighbour_px: f64,
}

/// Tolerance on the direction of an edge line (radians) between neighbouring corners.
const EDGE_ANGLE_TOL: f64 = 0.25;

impl<'a> GridGrower<'a> {
    /// A grower over `corners` in an image of `width × height` px.
    #[must_use]
    pub fn new(
        corners: Vec<CornerCandidate>,
        width: usize,
        height: usize,
        rescue: &'a (dyn Fn(Point2<f64>, f64) -> Option<CornerCandidate> + Sync),
    ) -> Self {
        let mut index = SpatialIndex::new(width, height, 24.0);
        for (i, c) in corners.iter().enumerate() {
            index.insert(i, c.pos);
        }
        Self {
            corners,
            index,
            rescue,
            max_neighbour_px: 0.5 * (width.min(height) as f64),
        }
    }

    fn pos(&self, i: usize) -> Point2<f64> {
        self.corners.get(i).map_or(Point2::origin(), |c| c.pos)
    }

    /// The nearest candidate along the edge direction `dir` from corner `from`, whose own edges
    /// include one parallel to `dir`.
    fn neighbour_along(&self, from: usize, dir: Vector2<f64>) -> Option<usize> {
        let p0 = self.pos(from);
        let mut best: Option<(f64, usize)> = None;
        for j in self.index.near(p0, self.max_neighbour_px) {
            if j == from {
                continue;
            }
            let Some(c) = self.corners.get(j) else {
                continue;
            };
            let v = c.pos - p0;
            let along = v.dot(&dir);
            if along < 3.0 || along > self.max_neighbour_px {
                continue;
            }
            let perp = (v.x * dir.y - v.y * dir.x).abs();
            if perp > 0.12 * along + 1.0 {
                continue;
            }
            let parallel = |e: Vector2<f64>| (e.x * dir.y - e.y * dir.x).abs() < EDGE_ANGLE_TOL;
            if !(parallel(c.edge_a) || parallel(c.edge_b)) {
                continue;
            }
            if best.is_none_or(|(d, _)| along < d) {
                best = Some((along, j));
            }
        }
        best.map(|(_, j)| j)
    }

    /// Whether candidate `j` has an edge along the line from `from` to it (the grid line
    /// through neighbouring corners is an edge of both).
    fn continues_line(&self, from: Point2<f64>, j: usize) -> bool {
        let Some(c) = self.corners.get(j) else {
            return false;
        };
        let d = c.pos - from;
        let n = d.norm();
        if n <= 0.0 {
            return false;
        }
        let dir = d / n;
        let parallel = |e: Vector2<f64>| (e.x * dir.y - e.y * dir.x).abs() < EDGE_ANGLE_TOL;
        parallel(c.edge_a) || parallel(c.edge_b)
    }

    /// The unused candidate nearest to `p` within `radius`, else a rescued one.
    fn match_near(
        &mut self,
        p: Point2<f64>,
        radius: f64,
        spacing: f64,
        used: &[usize],
        allow_rescue: bool,
    ) -> Option<(usize, f64)> {
        let mut best: Option<(f64, usize)> = None;
        for j in self.index.near(p, radius) {
            if used.contains(&j) {
                continue;
            }
            let d = (self.pos(j) - p).norm();
            if d <= radius && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, j));
            }
        }
        if let Some((d, j)) = best {
            return Some((j, d));
        }
        if !allow_rescue {
            return None;
        }
        let c = (self.rescue)(p, spacing)?;
        let d = (c.pos - p).norm();
        if d > radius {
            return None;
        }
        let j = self.corners.len();
        self.corners.push(c);
        self.index.insert(j, c.pos);
        Some((j, d))
    }

    /// The 3×3 seed around candidate `s`, or `None`.
    #[must_use]
    pub fn seed(&mut self, s: usize) -> Option<Grid> {
        let c = *self.corners.get(s)?;
        let right = self.neighbour_along(s, c.edge_a)?;
        let left = self.neighbour_along(s, -c.edge_a)?;
        let down = self.neighbour_along(s, c.edge_b)?;
        let up = self.neighbour_along(s, -c.edge_b)?;
        let p0 = c.pos;
        let d: Vec<f64> = [right, left, down, up]
            .iter()
            .map(|&k| (self.pos(k) - p0).norm())
            .collect();
        let (dmin, dmax) = d
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        if dmax > 2.5 * dmin {
            return None;
        }
        let mut used = vec![s, right, left, down, up];
        let mut diag = |a: usize, b: usize, used: &mut Vec<usize>| -> Option<usize> {
            let pred = self.pos(a) + (self.pos(b) - p0);
            let (j, _) = self.match_near(pred, 0.3 * dmin, dmin, used, false)?;
            used.push(j);
            Some(j)
        };
        let ur = diag(up, right, &mut used)?;
        let ul = diag(up, left, &mut used)?;
        let dr = diag(down, right, &mut used)?;
        let dl = diag(down, left, &mut used)?;
        Some(Grid {
            width: 3,
            height: 3,
            idx: vec![ul, up, ur, left, s, right, dl, down, dr],
        })
    }

    /// Predicted positions of a new line beyond side `side` (0: j = −1, 1: j = height,
    /// 2: i = −1, 3: i = width) with the local spacing at each.
    fn predict_side(&self, g: &Grid, side: usize) -> Vec<(Point2<f64>, f64, Point2<f64>)> {
        let (len, depth) = if side < 2 {
            (g.width, g.height)
        } else {
            (g.height, g.width)
        };
        // k-th line inward from the side, position t along it.
        let at = |t: usize, k: usize| -> Point2<f64> {
            let (i, j) = match side {
                0 => (t, k),
                1 => (t, g.height - 1 - k),
                2 => (k, t),
                _ => (g.width - 1 - k, t),
            };
            g.at(i, j).map_or(Point2::origin(), |c| self.pos(c))
        };
        (0..len)
            .map(|t| {
                let (p0, p1) = (at(t, 0), at(t, 1));
                let pred = if depth >= 3 {
                    let p2 = at(t, 2);
                    Point2::from(3.0 * p0.coords - 3.0 * p1.coords + p2.coords)
                } else {
                    Point2::from(2.0 * p0.coords - p1.coords)
                };
                (pred, (p0 - p1).norm(), p0)
            })
            .collect()
    }

    /// Tries to add side `side`; returns the new corner indices and the worst prediction error
    /// relative to the spacing. Does not modify the grid.
    fn try_side(&mut self, g: &Grid, side: usize) -> Option<(Vec<usize>, f64)> {
        let preds = self.predict_side(g, side);
        let mut used = g.idx.clone();
        let mut found = Vec::with_capacity(preds.len());
        let mut worst = 0.0f64;
        // First pass without rescue; rescue only when most of the line is already there.
        let mut missing = Vec::new();
        for (t, &(p, spacing, from)) in preds.iter().enumerate() {
            match self
                .match_near(p, 0.3 * spacing, spacing, &used, false)
                .filter(|&(j, _)| self.continues_line(from, j))
            {
                Some((j, d)) => {
                    used.push(j);
                    found.push(Some(j));
                    worst = worst.max(d / spacing);
                }
                None => {
                    found.push(None);
                    missing.push(t);
                }
            }
        }
        if missing.len() * 2 > preds.len() {
            return None;
        }
        for t in missing {
            let (p, spacing, from) = *preds.get(t)?;
            let (j, d) = self.match_near(p, 0.3 * spacing, spacing, &used, true)?;
            if !self.continues_line(from, j) {
                return None;
            }
            used.push(j);
            *found.get_mut(t)? = Some(j);
            worst = worst.max(d / spacing);
        }
        let line: Option<Vec<usize>> = found.into_iter().collect();
        Some((line?, worst))
    }

    /// How many of the corners one step beyond side `side` exist (as candidates or rescued),
    /// each continuing its grid line, and how many were looked for. A complete board has none:
    /// beyond its border lies the margin.
    pub fn side_support(&mut self, g: &Grid, side: usize) -> (usize, usize) {
        let preds = self.predict_side(g, side);
        let mut used = g.idx.clone();
        let mut hits = 0;
        for &(p, spacing, from) in &preds {
            if let Some((j, _)) = self.match_near(p, 0.3 * spacing, spacing, &used, true)
                && self.continues_line(from, j)
            {
                used.push(j);
                hits += 1;
            }
        }
        (hits, preds.len())
    }

    /// Grows `g` until no side can be added.
    pub fn grow(&mut self, mut g: Grid, max_side: usize) -> Grid {
        loop {
            let mut best: Option<(f64, usize, Vec<usize>)> = None;
            for side in 0..4 {
                let len_after = if side < 2 { g.height } else { g.width } + 1;
                if len_after > max_side {
                    continue;
                }
                if let Some((line, err)) = self.try_side(&g, side)
                    && best.as_ref().is_none_or(|(e, _, _)| err < *e)
                {
                    best = Some((err, side, line));
                }
            }
            let Some((_, side, line)) = best else {
                return g;
            };
            g = add_side(&g, side, &line);
        }
    }
}

fn add_side(g: &Grid, side: usize, line: &[usize]) -> Grid {
    let (w, h) = (g.width, g.height);
    let get = |i: usize, j: usize| g.at(i, j).unwrap_or(0);
    let lin = |t: usize| line.get(t).copied().unwrap_or(0);
    match side {
        0 | 1 => {
            let mut idx = Vec::with_capacity(w * (h + 1));
            if side == 0 {
                idx.extend((0..w).map(lin));
            }
            idx.extend_from_slice(&g.idx);
            if side == 1 {
                idx.extend((0..w).map(lin));
            }
            Grid {
                width: w,
                height: h + 1,
                idx,
            }
        }
        _ => {
            let mut idx = Vec::with_capacity((w + 1) * h);
            for j in 0..h {
                if side == 2 {
                    idx.push(lin(j));
                }
                idx.extend((0..w).map(|i| get(i, j)));
                if side == 3 {
                    idx.push(lin(j));
                }
            }
            Grid {
                width: w + 1,
                height: h,
                idx,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ideal grid of candidates under a mild projective warp, plus clutter.
    fn lattice(w: usize, h: usize) -> Vec<CornerCandidate> {
        let warp = |x: f64, y: f64| {
            let d = 1.0 + 0.0015 * x + 0.0008 * y;
            Point2::new(
                (100.0 + 30.0 * x + 4.0 * y) / d,
                (80.0 + 2.0 * x + 28.0 * y) / d,
            )
        };
        let mut v = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let (x, y) = (i as f64, j as f64);
                let p = warp(x, y);
                let ea = (warp(x + 1.0, y) - p).normalize();
                let eb = (warp(x, y + 1.0) - p).normalize();
                v.push(CornerCandidate {
                    pos: p,
                    edge_a: ea,
                    edge_b: eb,
                    response: 1.0,
                });
            }
        }
        v.push(CornerCandidate {
            pos: Point2::new(20.0, 20.0),
            edge_a: Vector2::x(),
            edge_b: Vector2::y(),
            response: 5.0,
        });
        v
    }

    #[test]
    fn grows_the_whole_lattice_from_an_inner_seed() {
        let corners = lattice(9, 6);
        let none = |_: Point2<f64>, _: f64| None;
        let mut g = GridGrower::new(corners, 640, 480, &none);
        assert!(g.seed(54).is_none(), "clutter is no seed");
        let seed = g.seed(2 * 9 + 4).unwrap();
        let grid = g.grow(seed, 20);
        assert_eq!((grid.width * grid.height), 54);
        assert!((grid.width == 9 && grid.height == 6) || (grid.width == 6 && grid.height == 9));
        let mut all = grid.idx.clone();
        all.sort_unstable();
        assert_eq!(all, (0..54).collect::<Vec<_>>());
    }

    #[test]
    fn a_missing_corner_stops_growth_short() {
        let mut corners = lattice(9, 6);
        corners[8].pos = Point2::new(600.0, 20.0); // corner (8, 0) gone
        let none = |_: Point2<f64>, _: f64| None;
        let mut g = GridGrower::new(corners, 640, 480, &none);
        let seed = g.seed(2 * 9 + 4).unwrap();
        let grid = g.grow(seed, 20);
        assert!(grid.width * grid.height < 54);
    }
}
