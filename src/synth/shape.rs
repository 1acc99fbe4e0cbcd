//! The scene's primitive shapes and their exact ray intersections (f32, parry3d's precision).
//!
//! Boxes use parry3d's (exact, slab) ray cast; an ellipsoid is parry's unit ball in a scaled
//! frame. Capsules and discs are solved in closed form here: parry casts capsules (and flat
//! cylinders) through GJK on the support map, which is slower and stops at a tolerance, and the
//! truth must be exact.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use parry3d::bounding_volume::Aabb;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{Ball, Capsule, Cuboid};

/// A primitive shape in the scene frame (at rest: wind offsets are applied to the ray).
#[derive(Clone, Debug)]
pub enum Shape {
    /// A flat disc: both sides visible.
    Disc {
        /// Centre, scene frame.
        centre: Point3<f32>,
        /// Unit normal.
        normal: Vector3<f32>,
        /// Radius, metres.
        radius_m: f32,
    },
    /// An ellipsoid `|S·R·(p − c)| = 1`.
    Ellipsoid {
        /// Centre.
        centre: Point3<f32>,
        /// `R`: rows are the ellipsoid's unit axes in the scene frame.
        axes: Matrix3<f32>,
        /// Semi-axis lengths along those axes, metres.
        radii_m: Vector3<f32>,
    },
    /// A capsule (branches, wires, posts).
    Capsule(Capsule),
    /// A box posed in the scene (calibration board, floor, wall).
    Cuboid {
        /// `scene_from_box`.
        pose: Isometry3<f32>,
        /// The box.
        cuboid: Cuboid,
    },
}

/// Where a ray meets a shape: the ray parameter and the outward unit normal.
#[derive(Clone, Copy, Debug)]
pub struct ShapeHit {
    /// Ray parameter (distance in units of the ray direction's length).
    pub toi: f32,
    /// Unit normal of the surface, scene frame (outward; for discs the side facing the ray).
    pub normal: Vector3<f32>,
}

impl Shape {
    /// The axis-aligned bounding box.
    #[must_use]
    pub fn aabb(&self) -> Aabb {
        match self {
            Self::Disc {
                centre,
                normal,
                radius_m,
            } => {
                // Extent of a disc along axis i is r·sqrt(1 − n_i²).
                let e = normal.map(|n| radius_m * (1.0 - n * n).max(0.0).sqrt());
                Aabb::new(centre - e, centre + e)
            }
            Self::Ellipsoid {
                centre,
                axes,
                radii_m,
            } => {
                // Half-extent along scene axis i: sqrt(Σ_j (R_ji r_j)²).
                let e = Vector3::from_fn(|i, _| {
                    (0..3)
                        .map(|j| (axes[(j, i)] * radii_m[j]).powi(2))
                        .sum::<f32>()
                        .sqrt()
                });
                Aabb::new(centre - e, centre + e)
            }
            Self::Capsule(c) => {
                let r = Vector3::repeat(c.radius);
                let lo = c.segment.a.coords.inf(&c.segment.b.coords) - r;
                let hi = c.segment.a.coords.sup(&c.segment.b.coords) + r;
                Aabb::new(lo.into(), hi.into())
            }
            Self::Cuboid { pose, cuboid } => cuboid.aabb(pose),
        }
    }

    /// The first intersection of `ray` with this shape with `toi < max_toi`.
    #[must_use]
    pub fn cast(&self, ray: &Ray, max_toi: f32) -> Option<ShapeHit> {
        match self {
            Self::Disc {
                centre,
                normal,
                radius_m,
            } => {
                let denom = normal.dot(&ray.dir);
                if denom.abs() < 1e-12 {
                    return None;
                }
                let toi = normal.dot(&(centre - ray.origin)) / denom;
                if !(toi > 0.0 && toi < max_toi) {
                    return None;
                }
                let p = ray.origin + ray.dir * toi;
                if (p - centre).norm_squared() > radius_m * radius_m {
                    return None;
                }
                let n = if denom > 0.0 { -normal } else { *normal };
                Some(ShapeHit { toi, normal: n })
            }
            Self::Ellipsoid {
                centre,
                axes,
                radii_m,
            } => {
                let inv = radii_m.map(|r| 1.0 / r);
                let to_local = |v: Vector3<f32>| (axes * v).component_mul(&inv);
                let local = Ray::new(to_local(ray.origin - centre).into(), to_local(ray.dir));
                let hit = Ball::new(1.0).cast_local_ray_and_get_normal(&local, max_toi, false)?;
                // Gradient of |S R (p − c)|²: Rᵀ S (S R (p − c)).
                let p_local = local.origin + local.dir * hit.time_of_impact;
                let n = axes.transpose() * p_local.coords.component_mul(&inv);
                Some(ShapeHit {
                    toi: hit.time_of_impact,
                    normal: n.try_normalize(0.0)?,
                })
            }
            Self::Capsule(c) => cast_capsule(c, ray, max_toi),
            Self::Cuboid { pose, cuboid } => {
                let hit = cuboid.cast_ray_and_get_normal(pose, ray, max_toi, false)?;
                Some(ShapeHit {
                    toi: hit.time_of_impact,
                    normal: hit.normal,
                })
            }
        }
    }
}

/// Ray–capsule in closed form (cylinder quadratic, then the end spheres), in f64.
fn cast_capsule(c: &Capsule, ray: &Ray, max_toi: f32) -> Option<ShapeHit> {
    // The length in f64: the quadratic below assumes |rd| = 1, and an f32 norm's 1e-7 error
    // moves grazing hits by tens of micrometres (outside the capsule's box).
    let dir = ray.dir.cast::<f64>();
    let len = dir.norm();
    if len == 0.0 {
        return None;
    }
    let rd = dir / len;
    let ro = ray.origin.cast::<f64>();
    let (pa, pb) = (c.segment.a.cast::<f64>(), c.segment.b.cast::<f64>());
    let r = f64::from(c.radius);
    let ba = pb - pa;
    let oa = ro - pa;
    let baba = ba.dot(&ba);
    let bard = ba.dot(&rd);
    let baoa = ba.dot(&oa);
    let a = baba - bard * bard;
    let mut t = None;
    if a > 1e-12 * baba {
        let b = baba * rd.dot(&oa) - baoa * bard;
        let cc = baba * oa.dot(&oa) - baoa * baoa - r * r * baba;
        let h = b * b - a * cc;
        if h >= 0.0 {
            let tc = (-b - h.sqrt()) / a;
            let y = baoa + tc * bard;
            if tc > 0.0 && y > 0.0 && y < baba {
                t = Some(tc);
            }
        }
    }
    if t.is_none() {
        // The nearer end sphere that the ray meets first.
        t = [pa, pb]
            .iter()
            .filter_map(|centre| {
                let oc = ro - centre;
                let b = rd.dot(&oc);
                let h = b * b - (oc.dot(&oc) - r * r);
                let ts = -b - h.max(0.0).sqrt();
                (h >= 0.0 && ts > 0.0).then_some(ts)
            })
            .reduce(f64::min);
    }
    let t = t?;
    let toi = (t / len) as f32;
    if toi >= max_toi {
        return None;
    }
    let p = ro + rd * t;
    let k = ((p - pa).dot(&ba) / baba.max(1e-300)).clamp(0.0, 1.0);
    let n = (p - (pa + ba * k)).try_normalize(0.0)?;
    Some(ShapeHit {
        toi,
        normal: n.cast::<f32>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray::new(Point3::from(o), Vector3::from(d))
    }

    #[test]
    fn exact_hits_on_each_shape() {
        let disc = Shape::Disc {
            centre: Point3::new(0.0, 0.0, 2.0),
            normal: Vector3::z(),
            radius_m: 0.1,
        };
        let h = disc
            .cast(&ray([0.05, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
            .unwrap();
        assert!((h.toi - 2.0).abs() < 1e-6 && h.normal.z < -0.99);
        assert!(
            disc.cast(&ray([0.11, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
                .is_none()
        );

        // Ellipsoid with its long axis (0.03 m) along scene z, seen along z: hit at z = c - 0.03.
        let ell = Shape::Ellipsoid {
            centre: Point3::new(0.0, 0.0, 1.0),
            axes: Matrix3::identity(),
            radii_m: Vector3::new(0.025, 0.025, 0.03),
        };
        let h = ell
            .cast(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 2.0]), 10.0)
            .unwrap();
        assert!((h.toi * 2.0 - 0.97).abs() < 1e-6, "{}", h.toi);
        assert!(h.normal.z < -0.999);
        // Off-axis: x = 0.02 → z = c − 0.03·sqrt(1 − (0.02/0.025)²) = 1 − 0.018.
        let h = ell
            .cast(&ray([0.02, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
            .unwrap();
        assert!((h.toi - 0.982).abs() < 1e-5, "{}", h.toi);
        let a = ell.aabb();
        assert!((a.maxs.z - 1.03).abs() < 1e-6 && (a.maxs.x - 0.025).abs() < 1e-6);

        let cap = Shape::Capsule(Capsule::new(
            Point3::new(-1.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            0.01,
        ));
        let h = cap
            .cast(&ray([0.3, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
            .unwrap();
        assert!((h.toi - 0.99).abs() < 1e-6, "{}", h.toi);
        // Off the axis: the cylinder at y = 0.006 is at z = 1 − sqrt(0.01² − 0.006²) = 0.992.
        let h = cap
            .cast(&ray([0.3, 0.006, 0.0], [0.0, 0.0, 2.0]), 10.0)
            .unwrap();
        assert!((h.toi * 2.0 - 0.992).abs() < 1e-6, "{}", h.toi);
        assert!((h.normal - Vector3::new(0.0, 0.6, -0.8)).norm() < 1e-5);
        // Beyond the end: the sphere cap at x = 1.005 is at z = 1 − sqrt(1e-4 − 0.005²).
        let h = cap
            .cast(&ray([1.005, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
            .unwrap();
        assert!((h.toi - (1.0 - (1e-4f32 - 0.005f32.powi(2)).sqrt())).abs() < 1e-6);
        assert!(
            cap.cast(&ray([1.011, 0.0, 0.0], [0.0, 0.0, 1.0]), 10.0)
                .is_none()
        );
        // A steep ray 1.8 m long meeting a thin wire near its silhouette (a case from a scene):
        // the hit lies on the surface (an f32 direction norm once put it 40 µm outside).
        let wire = Capsule::new(
            Point3::new(-1.2, -1.25, 1.7),
            Point3::new(-0.79999995, -1.25, 1.7),
            0.001_348_710_6,
        );
        let r = ray(
            [0.0, -0.034_735_866, 0.7],
            [-0.453_390_33, -0.688_604_5, 0.565_916_2],
        );
        let h = Shape::Capsule(wire).cast(&r, 10.0).unwrap();
        let p = (r.origin + r.dir * h.toi).cast::<f64>();
        let off_axis = (p.y + 1.25).hypot(p.z - 1.7);
        assert!((off_axis - 0.001_348_710_6).abs() < 2e-6, "{off_axis}");
        // Along the axis, from outside: the near cap.
        let h = cap
            .cast(&ray([-2.0, 0.0, 1.0], [1.0, 0.0, 0.0]), 10.0)
            .unwrap();
        assert!((h.toi - 0.99).abs() < 1e-6);
    }
}
