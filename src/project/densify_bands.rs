//! The Delaunay triangles of the kept pixels, found in horizontal bands in parallel.
//!
//! spade's bulk load is serial, and on a 1280×720 frame (60k kept pixels) it was half of
//! `densify`'s time. Each band is triangulated with the points of `margin_px` rows above and
//! below it, and keeps the triangles whose circumcentre lies in the band and whose circumcircle
//! lies within its rows and margins: such a circle is empty of the band's points, hence of all
//! points, so the triangle is a Delaunay triangle of the whole set. Every triangle of a set of
//! co-circular points (a pixel grid has many) has the same circumcentre, so one band
//! triangulates the whole polygon and the bands never overlap. The tests are exact integer
//! arithmetic on the pixel coordinates. What no band keeps are triangles with a circumradius
//! of about the margin or more: with the margin at several maximum edge lengths, those are
//! either refused as too long anyway or slivers of a few pixels' area, which are counted.

use rayon::prelude::*;
use spade::handles::FixedVertexHandle;
use spade::{DelaunayTriangulation, InsertionError, Point2, Triangulation};

use super::densify::longer;

/// Bands per frame: four tasks balance two to four cores, and the margins add a quarter of
/// the points at 720 rows with a 32-row margin.
const BANDS: u32 = 4;

/// Triangles (vertex indices) and the count of short ones left unresolved.
type Faces = (Vec<[usize; 3]>, usize);

/// The triangles of the whole set (indices into `xy`) in a fixed order (band by band, each
/// band in spade's order) and the count of triangles with a short enough edge that no band
/// could resolve. `xy`: integer pixel coordinates (x, y), row-major (sorted by y); `height`:
/// the image's rows; `margin_px`: rows each band reaches beyond its own; `max_edge_px`: the
/// longest edge a filled triangle may have (longer unresolved triangles are not counted).
///
/// # Errors
/// spade's insertion error, which finite distinct points do not raise.
pub(super) fn banded_faces(
    xy: &[(u32, u32)],
    height: u32,
    margin_px: u32,
    max_edge_px: f64,
) -> Result<Faces, InsertionError> {
    let bands = BANDS.min(height.max(1));
    let row = |b: u32| u32::try_from(u64::from(height) * u64::from(b) / u64::from(bands));
    let per_band: Vec<Result<Faces, InsertionError>> = (0..bands)
        .into_par_iter()
        .map(|b| {
            let (lo, hi) = (row(b).unwrap_or(0), row(b + 1).unwrap_or(height));
            let band = Band {
                core: (lo, hi),
                ext: (lo.saturating_sub(margin_px), hi.saturating_add(margin_px)),
                first: b == 0,
                last: b + 1 == bands,
            };
            band.faces(xy, max_edge_px)
        })
        .collect();
    let mut faces = Vec::new();
    let mut unresolved = 0;
    for r in per_band {
        let (f, u) = r?;
        faces.extend(f);
        unresolved += u;
    }
    Ok((faces, unresolved))
}

/// One band: its own rows `core` and the rows `ext` whose points it triangulates.
struct Band {
    core: (u32, u32),
    ext: (u32, u32),
    first: bool,
    last: bool,
}

impl Band {
    /// The band's triangles (global indices) and its unresolved short ones.
    fn faces(&self, xy: &[(u32, u32)], max_edge_px: f64) -> Result<Faces, InsertionError> {
        let start = xy.partition_point(|p| p.1 < self.ext.0);
        let end = xy.partition_point(|p| p.1 < self.ext.1);
        let Some(pts) = xy.get(start..end) else {
            return Ok((Vec::new(), 0));
        };
        if pts.len() < 3 {
            return Ok((Vec::new(), 0));
        }
        let points: Vec<Point2<f64>> = pts
            .iter()
            .map(|&(x, y)| Point2::new(f64::from(x), f64::from(y)))
            .collect();
        // `stable` keeps the points in input order, so a handle's index is the local index.
        let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(points)?;
        let mut kept = Vec::with_capacity(tri.num_inner_faces());
        let mut unresolved = 0;
        for f in tri.inner_faces() {
            let local = f.vertices().map(|v| FixedVertexHandle::index(&v.fix()));
            let corner = |i: usize| pts.get(local[i]).copied().unwrap_or((0, 0));
            let abc = [corner(0), corner(1), corner(2)];
            match self.owns(abc) {
                Some(true) => kept.push(local.map(|i| i + start)),
                Some(false) => {}
                None => unresolved += usize::from(short(abc, max_edge_px)),
            }
        }
        Ok((kept, unresolved))
    }

    /// Whether this band keeps triangle `abc`: Some(true) when its circumcentre is in the
    /// band's rows and its circumcircle within the band's points; Some(false) when the centre
    /// lies in another band; None when the centre is here but the circle reaches past the
    /// margin (or the triangle is degenerate).
    fn owns(&self, abc: [(u32, u32); 3]) -> Option<bool> {
        let c = Circle::through(abc)?;
        let (lo, hi) = (i128::from(self.core.0), i128::from(self.core.1));
        let above = !self.first && c.y_below(lo);
        let below = !self.last && !c.y_below(hi);
        if above || below {
            return Some(false);
        }
        let fits_top = self.first || c.clear_above(i128::from(self.ext.0));
        let fits_bottom = self.last || c.clear_below(i128::from(self.ext.1));
        (fits_top && fits_bottom).then_some(true)
    }
}

/// Whether no edge of `abc` is longer than `max` pixels, by the triangle tests' own edge test.
fn short(abc: [(u32, u32); 3], max: f64) -> bool {
    let [a, b, c] = abc.map(|(x, y)| (f64::from(x), f64::from(y)));
    [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(p, q)| !longer(p.0 - q.0, p.1 - q.1, max))
}

/// A circumcircle in exact rationals: centre `(ax + nx / den, ay + ny / den)`, radius
/// `√(nx² + ny²) / den`, `den > 0`.
struct Circle {
    ay: i128,
    nx: i128,
    ny: i128,
    den: i128,
}

impl Circle {
    /// The circle through three integer points; None when they are collinear.
    fn through(abc: [(u32, u32); 3]) -> Option<Self> {
        let [a, b, c] = abc.map(|(x, y)| (i128::from(x), i128::from(y)));
        let (bx, by) = (b.0 - a.0, b.1 - a.1);
        let (cx, cy) = (c.0 - a.0, c.1 - a.1);
        let den = 2 * (bx * cy - by * cx);
        if den == 0 {
            return None;
        }
        let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
        let (nx, ny) = (cy * b2 - by * c2, bx * c2 - cx * b2);
        let s = den.signum();
        Some(Self {
            ay: a.1,
            nx: nx * s,
            ny: ny * s,
            den: den * s,
        })
    }

    /// Whether the centre's y is below (less than) `row`.
    fn y_below(&self, row: i128) -> bool {
        self.ny < (row - self.ay) * self.den
    }

    /// Whether the whole circle lies at or below `row` (centre y − radius ≥ row).
    fn clear_above(&self, row: i128) -> bool {
        let t = (self.ay - row) * self.den + self.ny;
        t >= 0 && t * t >= self.nx * self.nx + self.ny * self.ny
    }

    /// Whether the whole circle lies above `row` (centre y + radius < row).
    fn clear_below(&self, row: i128) -> bool {
        let t = (row - self.ay) * self.den - self.ny;
        t > 0 && t * t > self.nx * self.nx + self.ny * self.ny
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic scatter of distinct pixels, row-major, with grid runs (co-circular
    /// quads) and scan-line-like rows.
    fn pixels(w: u32, h: u32, seed: u64) -> Vec<(u32, u32)> {
        let mut s = seed;
        let mut next = move || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            s >> 33
        };
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let keep = match y % 7 {
                    0 => x % 3 == 0,
                    3 => next() % 4 == 0,
                    _ => next() % 23 == 0,
                };
                if keep {
                    out.push((x, y));
                }
            }
        }
        out
    }

    /// Triangles as sorted vertex triples, for comparing triangulations.
    fn sorted(faces: &[[usize; 3]]) -> Vec<[usize; 3]> {
        let mut v: Vec<[usize; 3]> = faces
            .iter()
            .map(|f| {
                let mut f = *f;
                f.sort_unstable();
                f
            })
            .collect();
        v.sort_unstable();
        v
    }

    fn whole(xy: &[(u32, u32)]) -> Vec<[usize; 3]> {
        let pts: Vec<Point2<f64>> = xy
            .iter()
            .map(|&(x, y)| Point2::new(f64::from(x), f64::from(y)))
            .collect();
        let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(pts).unwrap();
        tri.inner_faces()
            .map(|f| f.vertices().map(|v| FixedVertexHandle::index(&v.fix())))
            .collect()
    }

    fn area2(xy: &[(u32, u32)], f: &[usize; 3]) -> i64 {
        let p = |i: usize| (i64::from(xy[f[i]].0), i64::from(xy[f[i]].1));
        let (a, b, c) = (p(0), p(1), p(2));
        ((b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)).abs()
    }

    /// Samples at offsets no edge between pixel centres passes through: none is inside two
    /// triangles.
    fn assert_no_overlap(xy: &[(u32, u32)], faces: &[[usize; 3]], w: u32, h: u32) {
        let mut hits = vec![0u8; (4 * w * h) as usize];
        for f in faces {
            let p = |i: usize| (f64::from(xy[f[i]].0), f64::from(xy[f[i]].1));
            let (a, b, c) = (p(0), p(1), p(2));
            let side = |p: (f64, f64), q: (f64, f64), s: (f64, f64)| {
                (q.0 - p.0) * (s.1 - p.1) - (q.1 - p.1) * (s.0 - p.0)
            };
            for y in 0..h {
                for x in 0..w {
                    for (k, (ox, oy)) in [
                        (0.137, 0.611),
                        (0.593, 0.289),
                        (0.311, 0.173),
                        (0.779, 0.853),
                    ]
                    .into_iter()
                    .enumerate()
                    {
                        let s = (f64::from(x) + ox, f64::from(y) + oy);
                        let (d1, d2, d3) = (side(a, b, s), side(b, c, s), side(c, a, s));
                        let inside = (d1 > 0.0 && d2 > 0.0 && d3 > 0.0)
                            || (d1 < 0.0 && d2 < 0.0 && d3 < 0.0);
                        if inside {
                            let i = (4 * (y * w + x)) as usize + k;
                            hits[i] += 1;
                            assert!(hits[i] < 2, "sample {k} of ({x}, {y}) in two triangles");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn bands_tile_the_delaunay_triangulation() {
        for seed in [1, 2, 3] {
            let xy = pixels(160, 96, seed);
            let (bands, unresolved) = banded_faces(&xy, 96, 12, 3.0).unwrap();
            let all = whole(&xy);
            // Every band triangle is Delaunay: its circle holds no other point.
            for f in &bands {
                let c = Circle::through([xy[f[0]], xy[f[1]], xy[f[2]]]).unwrap();
                for (i, &(x, y)) in xy.iter().enumerate() {
                    if f.contains(&i) {
                        continue;
                    }
                    let dx = (i128::from(x) - i128::from(xy[f[0]].0)) * c.den - c.nx;
                    let dy = (i128::from(y) - c.ay) * c.den - c.ny;
                    assert!(
                        dx * dx + dy * dy >= c.nx * c.nx + c.ny * c.ny,
                        "seed {seed}: point {i} inside the circle of {f:?}"
                    );
                }
            }
            // No two band triangles overlap: their areas sum to at most the whole one's, and
            // all triangles of the whole set but the big-circle ones are covered.
            let sum: i64 = bands.iter().map(|f| area2(&xy, f)).sum();
            let total: i64 = all.iter().map(|f| area2(&xy, f)).sum();
            assert!(sum <= total, "seed {seed}: {sum} > {total}");
            assert_no_overlap(&xy, &bands, 160, 96);
            let missing = sorted(&all).len() as i64 - sorted(&bands).len() as i64;
            assert!(missing >= 0);
            // The triangles no band keeps are big-circle ones: few, and counted when short.
            assert!(
                (missing as usize) < all.len() / 20,
                "seed {seed}: {missing} of {}",
                all.len()
            );
            assert!(unresolved <= missing as usize);
        }
    }

    #[test]
    fn a_grid_is_split_consistently() {
        // A full grid: every quad is co-circular, and its two triangles come from one band.
        let xy: Vec<(u32, u32)> = (0..40).flat_map(|y| (0..30).map(move |x| (x, y))).collect();
        let (bands, unresolved) = banded_faces(&xy, 40, 4, 2.0).unwrap();
        assert_eq!(bands.len(), 2 * 29 * 39);
        assert_eq!(unresolved, 0);
        let sum: i64 = bands.iter().map(|f| area2(&xy, f)).sum();
        assert_eq!(sum, 2 * 29 * 39);
        assert_no_overlap(&xy, &bands, 30, 40);
    }

    #[test]
    fn the_result_is_the_same_at_any_thread_count() {
        let xy = pixels(200, 120, 9);
        let run = |t: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| banded_faces(&xy, 120, 16, 4.0).unwrap())
        };
        let one = run(1);
        assert_eq!(run(3), one);
    }

    #[test]
    fn exact_circle_tests() {
        // The circle through (0,0), (2,0), (0,2): centre (1,1), radius √2.
        let c = Circle::through([(0, 0), (2, 0), (0, 2)]).unwrap();
        assert!(c.y_below(2) && !c.y_below(1));
        assert!(!c.clear_above(0));
        assert!(c.clear_below(3) && !c.clear_below(2));
        assert!(Circle::through([(0, 0), (1, 1), (2, 2)]).is_none());
    }
}
