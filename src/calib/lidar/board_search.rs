//! Finds the calibration board in a whole LiDAR cloud, with no hand-drawn region: sequential
//! RANSAC planes; each plane's inliers split into connected patches (a grid in the plane, gaps
//! up to `bridge_cells` cells bridged so that ring LiDARs' rings join); a patch is the board
//! when its minimum-area rectangle has the backing board's size and the patch fills it. The
//! floor and walls are too large, people and clutter are not planar patches of that shape.
//! A prior (expected centre and normal, from `--initial` or an earlier estimate) restricts the
//! search to a sphere around the expected centre and picks the candidate nearest to it.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Point2, Point3, Vector3};

use super::board_plane::{Plane, fit_plane, ransac_plane};
use super::board_rect::{Rect2, min_area_rect};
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
    /// The LiDAR has rings: a side may measure up to `ring_gap_rad · range` short (0.045 rad).
    pub ring_gap_rad: Option<f64>,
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
            ring_gap_rad: None,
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
    /// The board, when found.
    pub board: Option<LidarBoard>,
    /// Other patches that passed the checks (the prior or the size decided between them).
    pub other_candidates: usize,
    /// Why patches were refused, in words (at most 12).
    pub refused: Vec<String>,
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

/// Connected groups of points (positions in `pts`) on the grid, gaps of `bridge` cells allowed.
fn components(pts: &[Point2<f64>], cell_m: f64, bridge: i32) -> Vec<Vec<usize>> {
    let mut cells: BTreeMap<Cell, Vec<usize>> = BTreeMap::new();
    for (i, q) in pts.iter().enumerate() {
        cells.entry(cell_of(q, cell_m)).or_default().push(i);
    }
    let mut seen: BTreeSet<Cell> = BTreeSet::new();
    let mut out = Vec::new();
    let keys: Vec<Cell> = cells.keys().copied().collect();
    for start in keys {
        if !seen.insert(start) {
            continue;
        }
        let mut stack = vec![start];
        let mut members = Vec::new();
        while let Some(c) = stack.pop() {
            if let Some(v) = cells.get(&c) {
                members.extend_from_slice(v);
            }
            let b = i64::from(bridge);
            for dx in -b..=b {
                for dy in -b..=b {
                    let n = (c.0 + dx, c.1 + dy);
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
    let range = plane
        .offset_m
        .max(to_3d(&plane, &rect.centre).coords.norm());
    let short_slack = cfg.ring_gap_rad.map_or(0.0, |g| g * range);
    let mut size_error = 0.0f64;
    for (m, t) in rect.size.iter().zip(want) {
        let too_big = *m > t * (1.0 + cfg.size_tol) + cfg.cell_m;
        let too_small = *m < t * (1.0 - cfg.size_tol) - short_slack;
        if too_big || too_small {
            return Err(format!(
                "{} {} points, {:.2} x {:.2} m (board {:.2} x {:.2} m)",
                if too_big { "too large:" } else { "too small:" },
                patch.len(),
                rect.size[0],
                rect.size[1],
                want[0],
                want[1]
            ));
        }
        size_error = size_error.max((m - t).abs() / t);
    }
    let fill = fill_of(&rect, &flat, cfg.cell_m);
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
/// 0.001 for millimetres) for the board. Points at the origin (no return) and non-finite points
/// are ignored.
#[must_use]
pub fn find_board(
    xyz_m: &[[f32; 3]],
    scale: f64,
    board: &BoardSpec,
    prior: Option<&BoardPrior>,
    cfg: &BoardSearchConfig,
) -> BoardSearch {
    let mut index = Vec::new();
    let mut pts = Vec::new();
    for (i, p) in xyz_m.iter().enumerate() {
        let v = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale;
        if !(v.iter().all(|c| c.is_finite()) && v.norm_squared() > 1e-12) {
            continue;
        }
        if prior.is_some_and(|pr| (v - pr.centre_m.coords).norm() > pr.radius_m) {
            continue;
        }
        index.push(i);
        pts.push(v);
    }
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
        let flat: Vec<Point2<f64>> = inl
            .iter()
            .filter_map(|&i| pts.get(i))
            .map(|p| ray_projected(&plane, p))
            .collect();
        for comp in components(&flat, cfg.cell_m, cfg.bridge_cells) {
            if comp.len() < cfg.min_points {
                continue;
            }
            let members: Vec<usize> = comp.iter().filter_map(|&j| inl.get(j)).copied().collect();
            match evaluate(&pts, &members, board, cfg) {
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
        let flat: Vec<Point2<f64>> = own
            .iter()
            .filter_map(|&i| pts.get(i))
            .map(|p| ray_projected(plane, p))
            .collect();
        for comp in components(&flat, cfg.cell_m, cfg.bridge_cells) {
            if comp.len() < cfg.min_points {
                continue;
            }
            let sub: Vec<usize> = comp.iter().filter_map(|&j| own.get(j)).copied().collect();
            if let Ok(b) = evaluate(&pts, &sub, board, cfg) {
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
    let other_candidates = found.len().saturating_sub(1);
    BoardSearch {
        board: found.into_iter().next(),
        other_candidates,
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
        let s = find_board(&pts, 1.0, &board(), None, &BoardSearchConfig::default());
        let b = s.board.expect("board found");
        assert!(
            (b.centre_m().coords - centre).norm() < 0.03,
            "{:?}",
            b.centre_m()
        );
        assert!((b.rect.size[0] - 0.88).abs() < 0.03 && (b.rect.size[1] - 0.68).abs() < 0.03);
        let mm: Vec<[f32; 3]> = pts.iter().map(|p| p.map(|c| c * 1000.0)).collect();
        assert!(
            find_board(&mm, 1.0, &board(), None, &BoardSearchConfig::default())
                .board
                .is_none()
        );
        let b = find_board(&mm, 1e-3, &board(), None, &BoardSearchConfig::default())
            .board
            .unwrap();
        assert!((b.centre_m().coords - centre).norm() < 0.03);
    }
}
