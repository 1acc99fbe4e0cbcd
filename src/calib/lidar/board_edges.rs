//! The board's edge points: where consecutive samples of a scan line leave the board. The scan
//! lines are the rings, sorted by azimuth, for ring LiDARs (Velodyne-like: the points of one
//! ring share an elevation); otherwise the points in time order (Livox rosette: consecutive
//! samples are a few millimetres apart). The edge lies between the last sample on the board
//! and the first one behind it: its estimate is where the mean of their two rays meets the
//! board plane, which removes range noise and is unbiased within half a sample spacing.
//! When the cloud is in no scan order, the ray-projected board points within one grid cell of
//! the board's rectangle are used instead (biased inwards by about half a cell, the same on
//! opposite sides).

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};

use super::board_search::{LidarBoard, to_2d};
use super::ring_sampling::{elevation, return_m};
use crate::cloud::PointCloud;

/// How the scan lines were found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ScanOrder {
    /// Per ring, by azimuth.
    Rings,
    /// By the points' time (or file order when there is no time field).
    Time,
    /// No scan order: points near the rectangle's sides.
    Outline,
}

/// Edge points of a board, LiDAR frame, on the board plane.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardEdges {
    /// The edge points, metres.
    pub points_m: Vec<Point3<f64>>,
    /// How they were found.
    pub order: ScanOrder,
}

fn point(cloud: &PointCloud, i: usize, scale: f64) -> Option<Vector3<f64>> {
    return_m(cloud.xyz_m().get(i)?, scale)
}

/// True when the cloud has rings and the board's points of each ring share one elevation
/// (within 0.5°), as a spinning LiDAR's do (Livox `line` numbers do not).
fn has_horizontal_rings(cloud: &PointCloud, board: &LidarBoard, scale: f64) -> bool {
    let Some(ring) = cloud.ring() else {
        return false;
    };
    let mut per_ring: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    for &i in &board.indices {
        if let (Some(r), Some(p)) = (ring.get(i), point(cloud, i, scale)) {
            per_ring.entry(*r).or_default().push(elevation(&p));
        }
    }
    if per_ring.len() < 2 {
        return false;
    }
    per_ring.values().all(|e| {
        let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        hi - lo < 0.5f64.to_radians()
    })
}

/// The scan lines: lists of cloud indices in scan order.
fn scan_lines(cloud: &PointCloud, rings: bool, scale: f64) -> Vec<Vec<usize>> {
    let n = cloud.len();
    if rings && let Some(ring) = cloud.ring() {
        let mut per_ring: BTreeMap<u16, Vec<(f64, usize)>> = BTreeMap::new();
        for i in 0..n {
            if let (Some(r), Some(p)) = (ring.get(i), point(cloud, i, scale)) {
                per_ring.entry(*r).or_default().push((p.y.atan2(p.x), i));
            }
        }
        return per_ring
            .into_values()
            .map(|mut v| {
                v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                v.into_iter().map(|(_, i)| i).collect()
            })
            .collect();
    }
    let mut order: Vec<usize> = (0..n).collect();
    if let Some(t) = cloud.time_s() {
        order.sort_by(|&a, &b| {
            // `PointCloud` checks once that every column has one value per point.
            t[a].total_cmp(&t[b]).then(a.cmp(&b))
        });
    }
    vec![order]
}

/// Edge points of `board` in `cloud` (coordinates times `scale`). `off_plane_m`: a sample this
/// far from the plane (behind it) is off the board.
#[must_use]
pub fn board_edge_points(
    cloud: &PointCloud,
    board: &LidarBoard,
    scale: f64,
    off_plane_m: f64,
) -> BoardEdges {
    let mut on = vec![false; cloud.len()];
    for &i in &board.indices {
        if let Some(o) = on.get_mut(i) {
            *o = true;
        }
    }
    let rings = has_horizontal_rings(cloud, board, scale);
    let plane = &board.plane;
    let range = board.centre_m().coords.norm();
    // An edge point must lie near the rectangle's outline (holes and stray samples are not
    // edges); the slack covers the measured rectangle's own error.
    let near_outline = |q: &Point3<f64>| {
        let d = board.rect.side_distance(&to_2d(plane, &q.coords)).0;
        d.abs() < 0.05 + 0.02 * range
    };
    let mut edges = Vec::new();
    let mut gaps = Vec::new();
    for line in scan_lines(cloud, rings, scale) {
        for w in line.windows(2) {
            let &[a, b] = w else { continue };
            let (Some(pa), Some(pb)) = (point(cloud, a, scale), point(cloud, b, scale)) else {
                continue;
            };
            let (oa, ob) = (on.get(a) == Some(&true), on.get(b) == Some(&true));
            let gap = pa.angle(&pb);
            if oa && ob {
                gaps.push(gap);
                continue;
            }
            if oa == ob {
                continue;
            }
            let (p_on, p_off) = if oa { (pa, pb) } else { (pb, pa) };
            // The other sample must be clearly behind the plane or off its side, not in front.
            let behind =
                plane.distance_m(&p_off) > off_plane_m || plane.ray_intersection(&p_off).is_none();
            if !behind {
                continue;
            }
            let mid = p_on.normalize() + p_off.normalize();
            if let Some(q) = plane.ray_intersection(&mid) {
                edges.push((gap, q));
            }
        }
    }
    let typical_gap = crate::stats::median(&gaps).unwrap_or(f64::INFINITY);
    // Scan order holds when neighbours on the board are much closer than the board is wide.
    let board_angle = board.rect.size[1] / range.max(1e-9);
    if typical_gap < board_angle / 10.0 {
        let points_m: Vec<Point3<f64>> = edges
            .into_iter()
            .filter(|(gap, q)| *gap < 4.0 * typical_gap && near_outline(q))
            .map(|(_, q)| q)
            .collect();
        return BoardEdges {
            points_m,
            order: if rings {
                ScanOrder::Rings
            } else {
                ScanOrder::Time
            },
        };
    }
    let cell = 0.02 + 0.005 * range;
    let points_m = board
        .indices
        .iter()
        .filter_map(|&i| point(cloud, i, scale))
        .filter_map(|p| plane.ray_intersection(&p))
        .filter(|q| board.rect.side_distance(&to_2d(plane, &q.coords)).0 > -cell)
        .collect();
    BoardEdges {
        points_m,
        order: ScanOrder::Outline,
    }
}
