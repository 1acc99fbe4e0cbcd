//! Planes in a point cloud: least-squares fit (PCA of the points) and RANSAC.

use nalgebra::{Matrix3, Point3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// A plane `n · p = d` with a unit normal `n`, oriented away from the sensor (`d ≥ 0`), as the
/// board frame's z axis points into the board, away from the cameras.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Offset `d`, metres: the distance of the sensor's origin from the plane.
    pub offset_m: f64,
}

impl Plane {
    /// The plane through `point` with normal `normal` (any length), oriented away from the
    /// origin; `None` for a zero normal.
    #[must_use]
    pub fn through(point: &Vector3<f64>, normal: &Vector3<f64>) -> Option<Self> {
        let n = normal.try_normalize(1e-300)?;
        let d = n.dot(point);
        Some(if d < 0.0 {
            Self {
                normal: -n,
                offset_m: -d,
            }
        } else {
            Self {
                normal: n,
                offset_m: d,
            }
        })
    }

    /// Signed distance of `p` from the plane, metres (positive beyond it, seen from the origin).
    #[must_use]
    pub fn distance_m(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) - self.offset_m
    }

    /// Where the ray from the origin along `dir` meets the plane; `None` when it runs parallel
    /// to the plane (within 1°) or meets it behind the origin.
    #[must_use]
    pub fn ray_intersection(&self, dir: &Vector3<f64>) -> Option<Point3<f64>> {
        let u = dir.try_normalize(1e-300)?;
        let c = self.normal.dot(&u);
        if c < 0.0175 {
            return None;
        }
        Some(Point3::from(u * (self.offset_m / c)))
    }

    /// Two unit vectors spanning the plane, with `normal = a × b`.
    #[must_use]
    pub fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let n = self.normal;
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let a = helper.cross(&n).normalize();
        (a, n.cross(&a))
    }
}

/// Least-squares plane (orthogonal distances: the centroid and the scatter's least
/// eigenvector) and the RMS distance of the points from it; `None` below 3 points or for
/// collinear points.
#[must_use]
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<(Plane, f64)> {
    if points.len() < 3 {
        return None;
    }
    #[allow(clippy::cast_precision_loss)]
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector3<f64>>() / n;
    let mut scatter = Matrix3::zeros();
    for p in points {
        let d = p - centroid;
        scatter += d * d.transpose();
    }
    let eig = scatter.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (lo, mid) = (order[0], order[1]);
    if eig.eigenvalues[mid] <= 1e-12 * eig.eigenvalues[order[2]].max(1e-300) {
        return None;
    }
    let plane = Plane::through(&centroid, &eig.eigenvectors.column(lo).into_owned())?;
    let rms = (eig.eigenvalues[lo].max(0.0) / n).sqrt();
    Some((plane, rms))
}

/// The plane with the most points within `tol_m` among `iterations` random triples (scored on
/// at most 4000 of the points, drawn once), refined by least squares on its inliers twice.
/// Deterministic for a given `seed`. `None` below 3 points or when no triple spans a plane.
#[must_use]
pub fn ransac_plane(
    points: &[Vector3<f64>],
    tol_m: f64,
    iterations: usize,
    seed: u64,
) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let score_set: Vec<&Vector3<f64>> = if points.len() <= 4000 {
        points.iter().collect()
    } else {
        (0..4000)
            .filter_map(|_| points.get(rng.random_range(0..points.len())))
            .collect()
    };
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..iterations {
        let pick = |rng: &mut ChaCha8Rng| points.get(rng.random_range(0..points.len()));
        let (Some(a), Some(b), Some(c)) = (pick(&mut rng), pick(&mut rng), pick(&mut rng)) else {
            continue;
        };
        let Some(plane) = Plane::through(a, &(b - a).cross(&(c - a))) else {
            continue;
        };
        let count = score_set
            .iter()
            .filter(|p| plane.distance_m(p).abs() < tol_m)
            .count();
        if best.as_ref().is_none_or(|(n, _)| count > *n) {
            best = Some((count, plane));
        }
    }
    let (_, mut plane) = best?;
    for _ in 0..2 {
        let inliers: Vec<Vector3<f64>> = points
            .iter()
            .filter(|p| plane.distance_m(p).abs() < tol_m)
            .copied()
            .collect();
        match fit_plane(&inliers) {
            Some((p, _)) => plane = p,
            None => break,
        }
    }
    Some(plane)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ransac_finds_the_dominant_plane_among_clutter() {
        let truth =
            Plane::through(&Vector3::new(0.0, 0.0, 2.0), &Vector3::new(0.1, -0.2, 1.0)).unwrap();
        let (a, b) = truth.basis();
        let mut pts = Vec::new();
        for i in 0..900 {
            let (u, v) = (f64::from(i % 30) * 0.03, f64::from(i / 30) * 0.03);
            let noise = 0.004 * ((f64::from(i) * 12.9898).sin() * 43_758.545).fract();
            pts.push(truth.normal * (truth.offset_m + noise) + a * u + b * v);
        }
        for i in 0..600 {
            let x = f64::from(i);
            pts.push(Vector3::new(
                (x * 0.37).sin(),
                (x * 0.91).cos(),
                0.5 + (x * 0.13).sin(),
            ));
        }
        let plane = ransac_plane(&pts, 0.01, 200, 7).unwrap();
        assert!(plane.normal.angle(&truth.normal) < 0.01);
        assert!((plane.offset_m - truth.offset_m).abs() < 0.003);
        let (fit, rms) = fit_plane(&pts[..900]).unwrap();
        assert!(fit.normal.angle(&truth.normal) < 0.005 && rms < 0.003);
        let hit = truth
            .ray_intersection(&Vector3::new(0.1, 0.2, 1.0))
            .unwrap();
        assert!(truth.distance_m(&hit.coords).abs() < 1e-12);
    }
}
