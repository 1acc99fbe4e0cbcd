//! Rectangles in a plane: the minimum-area bounding rectangle of 2D points (convex hull and
//! rotating calipers) and the fit of a rectangle of known size to edge points.

use nalgebra::{DVector, Point2, Vector2};

use crate::solve::{
    LeastSquares, LmConfig, NormalEquations, RobustLoss, SolveError, levenberg_marquardt,
};

/// A rectangle in a plane: centre, direction of its first side, and side lengths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect2 {
    /// Centre.
    pub centre: Point2<f64>,
    /// Angle of the first side (length `size[0]`) from the plane's first axis, radians.
    pub angle_rad: f64,
    /// Side lengths: along the first side, then the second, metres.
    pub size: [f64; 2],
}

impl Rect2 {
    /// Unit vectors along the two sides.
    #[must_use]
    pub fn axes(&self) -> (Vector2<f64>, Vector2<f64>) {
        let (s, c) = self.angle_rad.sin_cos();
        (Vector2::new(c, s), Vector2::new(-s, c))
    }

    /// The four corners, counter-clockwise from `centre − a·w/2 − b·h/2`.
    #[must_use]
    pub fn corners(&self) -> [Point2<f64>; 4] {
        let (a, b) = self.axes();
        let (hw, hh) = (self.size[0] / 2.0, self.size[1] / 2.0);
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(sa, sb)| self.centre + a * (sa * hw) + b * (sb * hh))
    }

    /// Signed distance of `p` from the nearest side (negative inside) and the unit outward
    /// normal of that side.
    #[must_use]
    pub fn side_distance(&self, p: &Point2<f64>) -> (f64, Vector2<f64>) {
        let (a, b) = self.axes();
        let d = p - self.centre;
        let (x, y) = (d.dot(&a), d.dot(&b));
        let ex = x.abs() - self.size[0] / 2.0;
        let ey = y.abs() - self.size[1] / 2.0;
        // The side the point is nearest to (for inside points the least negative excess).
        if ex.abs() < ey.abs() {
            (ex, a * x.signum())
        } else {
            (ey, b * y.signum())
        }
    }
}

/// Andrew's monotone chain: the convex hull counter-clockwise, without collinear points.
fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut pts: Vec<Point2<f64>> = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

/// The minimum-area rectangle containing the points (one side is collinear with a hull edge);
/// `None` below 3 distinct points. The first side is the longer.
#[must_use]
pub fn min_area_rect(points: &[Point2<f64>]) -> Option<Rect2> {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return None;
    }
    let mut best: Option<(f64, Rect2)> = None;
    for (i, p) in hull.iter().enumerate() {
        let q = hull.get((i + 1) % hull.len())?;
        let Some(a) = (q - p).try_normalize(1e-300) else {
            continue;
        };
        let b = Vector2::new(-a.y, a.x);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for h in &hull {
            let (x, y) = (h.coords.dot(&a), h.coords.dot(&b));
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let area = w * h;
        if best.as_ref().is_none_or(|(b_area, _)| area < *b_area) {
            let c = a * ((lo[0] + hi[0]) / 2.0) + b * ((lo[1] + hi[1]) / 2.0);
            let mut angle = a.y.atan2(a.x);
            let size = if w >= h {
                [w, h]
            } else {
                angle += std::f64::consts::FRAC_PI_2;
                [h, w]
            };
            best = Some((
                area,
                Rect2 {
                    centre: Point2::from(c),
                    angle_rad: angle,
                    size,
                },
            ));
        }
    }
    best.map(|(_, r)| r)
}

struct RectProblem<'a> {
    points: &'a [Point2<f64>],
    size: [f64; 2],
    scale_m: f64,
    start: Rect2,
}

impl RectProblem<'_> {
    fn rect(&self, p: &DVector<f64>) -> Rect2 {
        Rect2 {
            centre: Point2::new(p[0], p[1]),
            angle_rad: p[2],
            size: self.size,
        }
    }
}

impl LeastSquares for RectProblem<'_> {
    fn param_count(&self) -> usize {
        3
    }

    fn normal_equations(&self, params: &DVector<f64>) -> Result<NormalEquations, SolveError> {
        let rect = self.rect(params);
        let mut ne = NormalEquations::new(3);
        let inv = 1.0 / self.scale_m;
        for p in self.points {
            let (d, n) = rect.side_distance(p);
            // d = n · (p − c) − half side: ∂d/∂c = −n, ∂d/∂θ = n · ∂(p−c)/∂θ in the rotating
            // frame: the side's normal turns with θ, ∂n/∂θ = n⊥ = (−n.y, n.x).
            let rel = p - rect.centre;
            let dn = Vector2::new(-n.y, n.x);
            let jac = [-n.x * inv, -n.y * inv, rel.dot(&dn) * inv];
            ne.add_block(
                &[d * inv],
                &[0, 1, 2],
                &jac,
                RobustLoss::Huber { delta: 2.0 },
            )?;
        }
        // A weak pull to the start keeps sides without edge points (ring LiDARs' top and
        // bottom) where the points put them.
        let w = 1e-3;
        for (i, v) in [self.start.centre.x, self.start.centre.y]
            .iter()
            .enumerate()
        {
            ne.add_block(
                &[(params[i] - v) * w * inv],
                &[i],
                &[w * inv],
                RobustLoss::None,
            )?;
        }
        Ok(ne)
    }
}

/// Fits a rectangle of the given size to edge points, starting from `start` (its angle and
/// centre); `noise_m` scales the robust loss. Returns the fitted rectangle and the RMS of the
/// edge points' distances from its sides.
///
/// # Errors
/// The solver's errors.
pub fn fit_rect(
    points: &[Point2<f64>],
    size: [f64; 2],
    start: &Rect2,
    noise_m: f64,
) -> Result<(Rect2, f64), SolveError> {
    let problem = RectProblem {
        points,
        size,
        scale_m: noise_m.max(1e-4),
        start: *start,
    };
    let x0 = DVector::from_vec(vec![start.centre.x, start.centre.y, start.angle_rad]);
    let sol = levenberg_marquardt(&problem, x0, &LmConfig::default())?;
    let rect = problem.rect(&sol.params);
    let d: Vec<f64> = points.iter().map(|p| rect.side_distance(p).0).collect();
    Ok((rect, crate::stats::rms(&d).unwrap_or(0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_area_rect_and_fit_recover_a_rotated_rectangle() {
        let truth = Rect2 {
            centre: Point2::new(0.3, -0.2),
            angle_rad: 0.4,
            size: [0.9, 0.7],
        };
        let (a, b) = truth.axes();
        let mut inside = Vec::new();
        let mut edges = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (s, t) = (f64::from(i) / 39.0 - 0.5, f64::from(j) / 39.0 - 0.5);
                inside.push(truth.centre + a * (s * 0.9) + b * (t * 0.7));
            }
            let s = f64::from(i) / 39.0 - 0.5;
            let jitter = 0.002 * (f64::from(i) * 1.7).sin();
            edges.push(truth.centre + a * (s * 0.9) + b * (0.35 + jitter));
            edges.push(truth.centre + a * (s * 0.9) - b * (0.35 - jitter));
            edges.push(truth.centre + b * (s * 0.7) + a * (0.45 + jitter));
            edges.push(truth.centre + b * (s * 0.7) - a * (0.45 + jitter));
        }
        let r = min_area_rect(&inside).unwrap();
        assert!((r.centre - truth.centre).norm() < 1e-9);
        assert!((r.size[0] - 0.9).abs() < 1e-9 && (r.size[1] - 0.7).abs() < 1e-9);
        let start = Rect2 {
            centre: r.centre + Vector2::new(0.02, -0.015),
            angle_rad: r.angle_rad + 0.03,
            size: [0.9, 0.7],
        };
        let (fit, rms) = fit_rect(&edges, [0.9, 0.7], &start, 0.003).unwrap();
        assert!((fit.centre - truth.centre).norm() < 1e-3, "{fit:?}");
        let da = (fit.angle_rad - 0.4).rem_euclid(std::f64::consts::PI);
        assert!(da.min(std::f64::consts::PI - da) < 2e-3);
        assert!(rms < 0.003);
    }
}
