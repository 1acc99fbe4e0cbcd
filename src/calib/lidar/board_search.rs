//! Finds the calibration board in a whole LiDAR cloud, with no hand-drawn region: sequential
//! RANSAC planes; each plane's inliers split into connected patches (for a ring LiDAR in ring
//! space: neighbours along a ring and on the adjacent rings, so rings join at any range; for
//! other scans a grid in the plane, gaps up to `bridge_cells` cells bridged); a patch is the
//! board when its minimum-area rectangle has the backing board's size *given the sampling*
//! (across the rings the measured extent falls short by up to one ring spacing at each edge)
//! and the patch fills it. The floor and walls are too large, people and clutter are not planar
//! patches of that shape. A prior (expected centre and normal, from `--initial` or an earlier
//! estimate) restricts the search to a sphere around the expected centre and orders the
//! candidates by their distance to it.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Point2, Point3, Vector3};

use super::board_plane::{Plane, fit_plane, ransac_plane};
use super::board_rect::{Rect2, min_area_rect};
use super::ring_sampling::{RingSampling, elevation, return_m};
use crate::calib::board::BoardSpec;

/// Where the board is expected, in the LiDAR frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardPrior {
    /// Expected centre of the backing board, metres.
    pub centre_m: Point3<f64>,
    /// Expected unit normal.
    pub normal: Vector3<f64>,
    /// Points farther than this from the expected centre are ignored, metres.
    pub radius_m: f64,
    /// The expected backing board's corners (in order around it), LiDAR frame: points whose
    /// ray meets the expected plane outside this rectangle grown by `outline_margin_m` are
    /// ignored, which cuts the board from a person's arms, a stand or a wall around it.
    pub outline_m: Option<[Point3<f64>; 4]>,
    /// See `outline_m`, metres.
    pub outline_margin_m: f64,
}

/// The expected outline in its own frame: corner, unit edge directions, edge lengths, plane
/// and margin.
struct OutlineFrame {
    corner: Vector3<f64>,
    axes: [Vector3<f64>; 2],
    lengths: [f64; 2],
    plane: Plane,
    margin_m: f64,
}

/// The region a prior admits, prepared once per search (the test runs for every point).
struct PriorRegion {
    centre: Vector3<f64>,
    radius_m: f64,
    outline: Option<OutlineFrame>,
}

impl PriorRegion {
    fn new(prior: &BoardPrior) -> Self {
        let outline = prior.outline_m.and_then(|[o, a, _, b]| {
            let (ea, eb) = (a - o, b - o);
            let plane = Plane::through(&o.coords, &ea.cross(&eb))?;
            let (la, lb) = (ea.norm(), eb.norm());
            (la > 0.0 && lb > 0.0).then(|| OutlineFrame {
                corner: o.coords,
                axes: [ea / la, eb / lb],
                lengths: [la, lb],
                plane,
                margin_m: prior.outline_margin_m,
            })
        });
        Self {
            centre: prior.centre_m.coords,
            radius_m: prior.radius_m,
            outline,
        }
    }

    /// True when `p` is near enough to where the board is expected.
    fn admits(&self, p: &Vector3<f64>) -> bool {
        if (p - self.centre).norm() > self.radius_m {
            return false;
        }
        let Some(f) = &self.outline else {
            return true;
        };
        let q = f.plane.ray_intersection(p).map_or(*p, |q| q.coords) - f.corner;
        let m = f.margin_m;
        f.axes
            .iter()
            .zip(f.lengths)
            .all(|(axis, l)| (-m..=l + m).contains(&q.dot(axis)))
    }
}

/// Knobs of the board search (defaults suit a Livox Mid-70 or a 16-ring LiDAR at 1–5 m).
#[derive(Clone, Debug, PartialEq)]
pub struct BoardSearchConfig {
    /// Plane inlier distance for RANSAC, metres (0.06: three times 2 cm range noise).
    pub plane_tol_m: f64,
    /// Relative tolerance on the board's measured sides (0.15).
    pub size_tol: f64,
    /// Most planes extracted (10).
    pub max_planes: usize,
    /// RANSAC triples per plane (300).
    pub iterations: usize,
    /// Grid cell of the connectivity test, metres (0.05).
    pub cell_m: f64,
    /// Gaps of up to this many empty cells still connect (3).
    pub bridge_cells: i32,
    /// Fewest points of a board (30).
    pub min_points: usize,
    /// Smallest fraction of the rectangle's cells holding points (0.25).
    pub min_fill: f64,
    /// Neighbours along a ring join across up to this many azimuth steps (4: a missed return or
    /// two on dark squares).
    pub ring_gap_steps: f64,
    /// RANSAC seed.
    pub seed: u64,
}

impl Default for BoardSearchConfig {
    fn default() -> Self {
        Self {
            plane_tol_m: 0.06,
            size_tol: 0.15,
            max_planes: 10,
            iterations: 300,
            cell_m: 0.05,
            bridge_cells: 3,
            min_points: 30,
            min_fill: 0.25,
            ring_gap_steps: 4.0,
            seed: 0,
        }
    }
}

/// The board found in a cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarBoard {
    /// The board plane (least squares on its points), LiDAR frame.
    pub plane: Plane,
    /// RMS distance of the board points from the plane, metres.
    pub plane_rms_m: f64,
    /// Indices of the board points in the cloud.
    pub indices: Vec<usize>,
    /// The minimum-area rectangle of the points (projected onto the plane along their rays),
    /// in the plane's [`Plane::basis`] coordinates.
    pub rect: Rect2,
    /// Fraction of the rectangle's grid cells holding points.
    pub fill: f64,
    /// Largest relative deviation of the measured sides from the board's.
    pub size_error: f64,
}

impl LidarBoard {
    /// The rectangle's centre in the LiDAR frame.
    #[must_use]
    pub fn centre_m(&self) -> Point3<f64> {
        to_3d(&self.plane, &self.rect.centre)
    }
}

/// The outcome of a search: the board, or why each candidate patch was refused.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardSearch {
    /// The board, when found: the first candidate.
    pub board: Option<LidarBoard>,
    /// Other patches that passed the checks, best first (the prior or the size orders them);
    /// cross-pose consistency chooses among them when there is no prior.
    pub other_candidates: Vec<LidarBoard>,
    /// Why patches were refused, in words (at most 12).
    pub refused: Vec<String>,
}

/// A ring LiDAR's scan of the cloud searched: every point's ring and the ring geometry.
#[derive(Clone, Copy, Debug)]
pub struct RingScan<'a> {
    /// Ring of every point of the cloud.
    pub ring: &'a [u16],
    /// The rings' elevations and steps.
    pub sampling: &'a RingSampling,
}

/// How far the measured rectangle may fall short of the board along each of its axes, metres:
/// one sample spacing at each edge, across the rings and along them.
fn sampling_shortfall_m(
    plane: &Plane,
    rect: &Rect2,
    scan: &RingScan<'_>,
    elevation_span: [f64; 2],
) -> [f64; 2] {
    let c = to_3d(plane, &rect.centre).coords;
    let (el, az) = (c.z.atan2(c.x.hypot(c.y)), c.y.atan2(c.x));
    let ray = |e: f64, a: f64| Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
    let step_on_plane = |(e0, a0): (f64, f64), (e1, a1): (f64, f64)| match (
        plane.ray_intersection(&ray(e0, a0)),
        plane.ray_intersection(&ray(e1, a1)),
    ) {
        (Some(p), Some(q)) => to_2d(plane, &q.coords) - to_2d(plane, &p.coords),
        _ => nalgebra::Vector2::zeros(),
    };
    let d_el = scan
        .sampling
        .max_spacing_over_rad(elevation_span[0], elevation_span[1]);
    let across = step_on_plane((el - d_el / 2.0, az), (el + d_el / 2.0, az));
    let d_az = scan.sampling.azimuth_step_rad.max(1e-4);
    let along = step_on_plane((el, az - d_az / 2.0), (el, az + d_az / 2.0));
    let (a, b) = rect.axes();
    [a, b].map(|axis| 2.0 * (across.dot(&axis).abs() + along.dot(&axis).abs()))
}

/// A point of the plane's 2D coordinates in 3D.
#[must_use]
pub fn to_3d(plane: &Plane, q: &Point2<f64>) -> Point3<f64> {
    let (a, b) = plane.basis();
    Point3::from(plane.normal * plane.offset_m + a * q.x + b * q.y)
}

/// A 3D point's coordinates in the plane's basis.
#[must_use]
pub fn to_2d(plane: &Plane, p: &Vector3<f64>) -> Point2<f64> {
    let (a, b) = plane.basis();
    Point2::new(a.dot(p), b.dot(p))
}

/// The in-plane position of a point: where its ray meets the plane (range noise removed), or
/// its orthogonal projection when the ray runs along the plane.
fn ray_projected(plane: &Plane, p: &Vector3<f64>) -> Point2<f64> {
    let q = plane
        .ray_intersection(p)
        .map_or(*p - plane.normal * plane.distance_m(p), |q| q.coords);
    to_2d(plane, &q)
}

type Cell = (i64, i64);

fn cell_of(q: &Point2<f64>, cell_m: f64) -> Cell {
    // Coordinates are bounded by the cloud's extent; `as` saturates on the way.
    #[allow(clippy::cast_possible_truncation)]
    ((q.x / cell_m).floor() as i64, (q.y / cell_m).floor() as i64)
}

/// The point groups of connected occupied cells: cells within `reach` of each other along both
/// axes join; with `wrap` the second axis is periodic with that many cells.
fn connected(cells: &BTreeMap<Cell, Vec<usize>>, reach: i64, wrap: Option<i64>) -> Vec<Vec<usize>> {
    let mut seen: BTreeSet<Cell> = BTreeSet::new();
    let mut out = Vec::new();
    for &start in cells.keys() {
        if !seen.insert(start) {
            continue;
        }
        let mut stack = vec![start];
        let mut members = Vec::new();
        while let Some(c) = stack.pop() {
            if let Some(v) = cells.get(&c) {
                members.extend_from_slice(v);
            }
            for d0 in -reach..=reach {
                for d1 in -reach..=reach {
                    let n1 = wrap.map_or(c.1 + d1, |w| (c.1 + d1).rem_euclid(w));
                    let n = (c.0 + d0, n1);
                    if cells.contains_key(&n) && seen.insert(n) {
                        stack.push(n);
                    }
                }
            }
        }
        out.push(members);
    }
    out
}

/// Connected groups of points (positions in `pts`) on the grid, gaps of `bridge` cells allowed.
fn components(pts: &[Point2<f64>], cell_m: f64, bridge: i32) -> Vec<Vec<usize>> {
    let mut cells: BTreeMap<Cell, Vec<usize>> = BTreeMap::new();
    for (i, q) in pts.iter().enumerate() {
        cells.entry(cell_of(q, cell_m)).or_default().push(i);
    }
    connected(&cells, i64::from(bridge), None)
}

/// Connected groups of points (positions in `members`) in ring space: neighbours on one ring
/// within `col_rad` of azimuth or two, and on the adjacent rings at about the same azimuth.
/// Unlike a grid in the plane this joins a ring LiDAR's rings at any range.
fn ring_components(members: &[usize], rank: &[u16], az: &[f64], col_rad: f64) -> Vec<Vec<usize>> {
    use std::f64::consts::PI;
    // Azimuths are in [-π, π]: the columns wrap around.
    #[allow(clippy::cast_possible_truncation)]
    let cols = ((2.0 * PI / col_rad).ceil() as i64).max(1);
    #[allow(clippy::cast_possible_truncation)]
    let col = |a: f64| (((a + PI) / col_rad).floor() as i64).rem_euclid(cols);
    let mut cells: BTreeMap<Cell, Vec<usize>> = BTreeMap::new();
    for (j, &i) in members.iter().enumerate() {
        if let (Some(r), Some(a)) = (rank.get(i), az.get(i)) {
            cells.entry((i64::from(*r), col(*a))).or_default().push(j);
        }
    }
    let mut groups = connected(&cells, 1, Some(cols));
    for g in &mut groups {
        g.sort_unstable();
    }
    groups
}

fn fill_of(rect: &Rect2, pts: &[Point2<f64>], cell_m: f64) -> f64 {
    let (a, b) = rect.axes();
    let occupied: BTreeSet<Cell> = pts
        .iter()
        .map(|q| {
            let d = q - rect.centre;
            cell_of(&Point2::new(d.dot(&a), d.dot(&b)), cell_m)
        })
        .collect();
    let total = (rect.size[0] / cell_m).ceil().max(1.0) * (rect.size[1] / cell_m).ceil().max(1.0);
    #[allow(clippy::cast_precision_loss)]
    let n = occupied.len() as f64;
    (n / total).min(1.0)
}

/// Checks one patch; the board (refined) or the reason it is not one.
fn evaluate(
    pts: &[Vector3<f64>],
    members: &[usize],
    board: &BoardSpec,
    cfg: &BoardSearchConfig,
    scan: Option<&RingScan<'_>>,
) -> Result<LidarBoard, String> {
    let patch: Vec<Vector3<f64>> = members
        .iter()
        .filter_map(|&i| pts.get(i))
        .copied()
        .collect();
    let (plane, rms) = fit_plane(&patch).ok_or_else(|| "degenerate patch".to_owned())?;
    let flat: Vec<Point2<f64>> = patch.iter().map(|p| ray_projected(&plane, p)).collect();
    let rect = min_area_rect(&flat).ok_or_else(|| "degenerate patch".to_owned())?;
    let want = {
        let [w, h] = board.backing_or_pattern_m();
        [w.max(h), w.min(h)]
    };
    let shortfall = scan.map_or([0.0; 2], |sc| {
        let els: Vec<f64> = patch.iter().map(elevation).collect();
        let lo = els.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = els.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        sampling_shortfall_m(&plane, &rect, sc, [lo, hi])
    });
    // The measured axes may be in either order: across the rings a long side can measure
    // shorter than the short one.
    let check = |order: [usize; 2]| -> Result<f64, bool> {
        let mut err = 0.0f64;
        for (axis, &w) in order.iter().enumerate() {
            let (m, t, slack) = (rect.size[axis], want[w], shortfall[axis]);
            if m > t * (1.0 + cfg.size_tol) + cfg.cell_m {
                return Err(true);
            }
            if m < t * (1.0 - cfg.size_tol) - slack {
                return Err(false);
            }
            err = err.max((m - t).abs() / t - slack / t);
        }
        Ok(err.max(0.0))
    };
    let size_error = match (check([0, 1]), check([1, 0])) {
        (Ok(a), Ok(b)) => a.min(b),
        (Ok(a), Err(_)) | (Err(_), Ok(a)) => a,
        (Err(big), Err(_)) => {
            return Err(format!(
                "{} {} points, {:.2} x {:.2} m (board {:.2} x {:.2} m{})",
                if big { "too large:" } else { "too small:" },
                patch.len(),
                rect.size[0],
                rect.size[1],
                want[0],
                want[1],
                if scan.is_some() {
                    format!(
                        "; the rings allow {:.2} and {:.2} m short",
                        shortfall[0], shortfall[1]
                    )
                } else {
                    String::new()
                }
            ));
        }
    };
    // Fill is counted in cells no finer than the sampling, so that a board seen on rings a
    // ring spacing apart fills its rectangle.
    let fill_cell = cfg.cell_m.max(1.05 * shortfall[0].max(shortfall[1]) / 2.0);
    let fill = fill_of(&rect, &flat, fill_cell);
    if fill < cfg.min_fill {
        return Err(format!(
            "{} points, board-sized but only {:.0}% filled",
            patch.len(),
            fill * 100.0
        ));
    }
    Ok(LidarBoard {
        plane,
        plane_rms_m: rms,
        indices: members.to_vec(),
        rect,
        fill,
        size_error,
    })
}

/// Searches the cloud `xyz_m` (each coordinate multiplied by `scale` first: 1 for metres,
/// 0.001 for millimetres) for the board; `scan`: the cloud's rings, for a ring LiDAR. Points at
/// the origin (no return) and non-finite points are ignored.
#[must_use]
pub fn find_board(
    xyz_m: &[[f32; 3]],
    scale: f64,
    board: &BoardSpec,
    prior: Option<&BoardPrior>,
    scan: Option<&RingScan<'_>>,
    cfg: &BoardSearchConfig,
) -> BoardSearch {
    let region = prior.map(PriorRegion::new);
    let mut index = Vec::new();
    let mut pts = Vec::new();
    for (i, p) in xyz_m.iter().enumerate() {
        let Some(v) = return_m(p, scale) else {
            continue;
        };
        if region.as_ref().is_some_and(|r| !r.admits(&v)) {
            continue;
        }
        index.push(i);
        pts.push(v);
    }
    // Ring space: each kept point's ring by elevation order and its azimuth.
    let ring_space = scan.map(|sc| {
        let rank: Vec<u16> = pts
            .iter()
            .map(|p| u16::try_from(sc.sampling.nearest_ring(elevation(p))).unwrap_or(u16::MAX))
            .collect();
        let az: Vec<f64> = pts.iter().map(|p| p.y.atan2(p.x)).collect();
        let col = (sc.sampling.azimuth_step_rad * cfg.ring_gap_steps).max(1e-3);
        (rank, az, col)
    });
    let patches = |members: &[usize], plane: &Plane| -> Vec<Vec<usize>> {
        match &ring_space {
            Some((rank, az, col)) => ring_components(members, rank, az, *col),
            None => {
                let flat: Vec<Point2<f64>> = members
                    .iter()
                    .filter_map(|&i| pts.get(i))
                    .map(|p| ray_projected(plane, p))
                    .collect();
                components(&flat, cfg.cell_m, cfg.bridge_cells)
            }
        }
    };
    let mut remaining: Vec<usize> = (0..pts.len()).collect();
    let mut found: Vec<LidarBoard> = Vec::new();
    let mut refused = Vec::new();
    let mut planes: Vec<Plane> = Vec::new();
    // Patches too large for the board: kept to be split once every plane is known.
    let mut oversize: Vec<(usize, Vec<usize>)> = Vec::new();
    for k in 0..cfg.max_planes {
        if remaining.len() < cfg.min_points {
            break;
        }
        let sub: Vec<Vector3<f64>> = remaining
            .iter()
            .filter_map(|&i| pts.get(i))
            .copied()
            .collect();
        let Some(plane) = ransac_plane(&sub, cfg.plane_tol_m, cfg.iterations, cfg.seed + k as u64)
        else {
            break;
        };
        let (inl, rest): (Vec<usize>, Vec<usize>) = remaining.iter().partition(|&&i| {
            pts.get(i)
                .is_some_and(|p| plane.distance_m(p).abs() < cfg.plane_tol_m)
        });
        remaining = rest;
        if inl.len() < cfg.min_points {
            break;
        }
        planes.push(plane);
        for comp in patches(&inl, &plane) {
            if comp.len() < cfg.min_points {
                continue;
            }
            let members: Vec<usize> = comp.iter().filter_map(|&j| inl.get(j)).copied().collect();
            match evaluate(&pts, &members, board, cfg, scan) {
                Ok(b) => found.push(b),
                Err(why) => {
                    if why.starts_with("too large") {
                        oversize.push((k, members));
                    }
                    if refused.len() < 12 {
                        refused.push(format!("plane {k}: {why}"));
                    }
                }
            }
        }
    }
    // A board near the floor or a wall takes the strip of that surface within the tolerance
    // of its own plane: without the points that also fit another plane, it stands alone.
    for (k, members) in oversize {
        let own: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&i| {
                pts.get(i).is_some_and(|p| {
                    planes
                        .iter()
                        .enumerate()
                        .all(|(j, q)| j == k || q.distance_m(p).abs() >= cfg.plane_tol_m)
                })
            })
            .collect();
        if own.len() == members.len() || own.len() < cfg.min_points {
            continue;
        }
        let Some(plane) = planes.get(k) else { continue };
        for comp in patches(&own, plane) {
            if comp.len() < cfg.min_points {
                continue;
            }
            let sub: Vec<usize> = comp.iter().filter_map(|&j| own.get(j)).copied().collect();
            if let Ok(b) = evaluate(&pts, &sub, board, cfg, scan) {
                found.push(b);
            }
        }
    }
    // Cloud indices instead of positions among the kept points.
    for b in &mut found {
        b.indices = b
            .indices
            .iter()
            .filter_map(|&i| index.get(i))
            .copied()
            .collect();
    }
    let key = |b: &LidarBoard| match prior {
        Some(pr) => {
            let angle = b.plane.normal.angle(&pr.normal);
            (b.centre_m() - pr.centre_m).norm() + angle
        }
        None => b.size_error,
    };
    found.sort_by(|a, b| key(a).total_cmp(&key(b)));
    let mut found = found.into_iter();
    BoardSearch {
        board: found.next(),
        other_candidates: found.collect(),
        refused,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::{BOARD_SCHEMA, BoardKind};

    fn board() -> BoardSpec {
        BoardSpec {
            schema: BOARD_SCHEMA.into(),
            kind: BoardKind::Checkerboard,
            cols: 8,
            rows: 5,
            square_m: 0.08,
            board_width_m: Some(0.9),
            board_height_m: Some(0.7),
            pattern_offset_m: None,
        }
    }

    /// A floor, a wall, a person-like column and a tilted 0.9 × 0.7 board, in metres.
    fn scene() -> (Vec<[f32; 3]>, Vector3<f64>) {
        let mut pts = Vec::new();
        let mut k = 0u32;
        let mut jit = || {
            k += 1;
            0.01 * ((f64::from(k) * 12.9898).sin() * 43_758.545).fract()
        };
        for i in 0..120 {
            for j in 0..120 {
                let (x, y) = (f64::from(i) * 0.05, f64::from(j) * 0.05 - 3.0);
                pts.push([x as f32, y as f32, (-1.2 + jit()) as f32]);
                pts.push([6.0 + jit() as f32, y as f32, (x * 0.5 - 1.2) as f32]);
            }
        }
        for i in 0..400 {
            let a = f64::from(i) * 0.7;
            pts.push([
                2.0 + 0.15 * a.cos() as f32,
                1.0 + 0.15 * a.sin() as f32,
                -1.2 + f64::from(i % 40) as f32 * 0.045,
            ]);
        }
        let centre = Vector3::new(2.5, -0.3, 0.1);
        let n = Vector3::new(-1.0, 0.3, 0.2).normalize();
        let plane = Plane::through(&centre, &n).unwrap();
        let (a, b) = plane.basis();
        for i in 0..45 {
            for j in 0..35 {
                let (u, v) = (f64::from(i) * 0.02 - 0.44, f64::from(j) * 0.02 - 0.34);
                let p = centre + a * u + b * v + plane.normal * jit();
                pts.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
        (pts, centre)
    }

    #[test]
    fn finds_the_board_among_floor_wall_and_clutter_in_metres_and_millimetres() {
        let (pts, centre) = scene();
        let s = find_board(
            &pts,
            1.0,
            &board(),
            None,
            None,
            &BoardSearchConfig::default(),
        );
        let b = s.board.expect("board found");
        assert!(
            (b.centre_m().coords - centre).norm() < 0.03,
            "{:?}",
            b.centre_m()
        );
        assert!((b.rect.size[0] - 0.88).abs() < 0.03 && (b.rect.size[1] - 0.68).abs() < 0.03);
        let mm: Vec<[f32; 3]> = pts.iter().map(|p| p.map(|c| c * 1000.0)).collect();
        assert!(
            find_board(
                &mm,
                1.0,
                &board(),
                None,
                None,
                &BoardSearchConfig::default()
            )
            .board
            .is_none()
        );
        let b = find_board(
            &mm,
            1e-3,
            &board(),
            None,
            None,
            &BoardSearchConfig::default(),
        )
        .board
        .unwrap();
        assert!((b.centre_m().coords - centre).norm() < 0.03);
    }
}
