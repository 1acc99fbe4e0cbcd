//! Ray casting through the scene's BVH: distance, normal, instance and class of the first hit.

use nalgebra::{Point3, Vector3};
use parry3d::partitioning::BvhNode;
use parry3d::query::Ray;

use super::scene::{ObjectClass, Scene};
use super::shape::ShapeHit;

/// The first surface along a ray, or the sky.
#[derive(Clone, Copy, Debug)]
pub struct RayHit {
    /// Ray parameter of the hit, in units of the direction's length (`+inf` for the sky).
    pub toi: f64,
    /// Unit surface normal facing the ray (zero for the sky), scene frame.
    pub normal: Vector3<f64>,
    /// Instance id (0 for the sky).
    pub instance_id: u16,
    /// Class.
    pub class: ObjectClass,
    /// The hit point in the object's rest frame (scene frame without the wind offset), for
    /// textures; the origin for the sky.
    pub rest_point: Point3<f32>,
}

impl RayHit {
    /// The sky (no surface).
    #[must_use]
    pub fn sky() -> Self {
        Self {
            toi: f64::INFINITY,
            normal: Vector3::zeros(),
            instance_id: 0,
            class: ObjectClass::Sky,
            rest_point: Point3::origin(),
        }
    }

    /// True when the ray hit nothing.
    #[must_use]
    pub fn is_sky(&self) -> bool {
        self.instance_id == 0
    }
}

/// A ray with its inverse direction, for the BVH's box tests: parry's `BvhNode::cast_ray`
/// divides by the direction at every node; the products here are the same numbers
/// (`(min − o) · (1/d)`), so the traversal, and the hit found, are unchanged.
struct SlabRay {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    /// Which direction components are zero.
    zero: [bool; 3],
    /// No direction component is zero (the branch-free test applies).
    all_nonzero: bool,
}

/// `min`/`max` as plain compares (`minss`): the operands are never NaN here, and `f32::min`'s
/// NaN handling costs more than the rest of the box test.
#[inline(always)]
fn lesser(a: f32, b: f32) -> f32 {
    if a > b { b } else { a }
}

#[inline(always)]
fn greater(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

impl SlabRay {
    fn new(ray: &Ray) -> Self {
        Self {
            origin: ray.origin.coords.into(),
            inv_dir: ray.dir.map(|d| 1.0 / d).into(),
            zero: ray.dir.map(|d| d == 0.0).into(),
            all_nonzero: ray.dir.iter().all(|d| *d != 0.0),
        }
    }

    /// The ray parameter where the ray enters the node's box (0 inside it), or `f32::MAX`
    /// when it misses the box before `max_toi` (parry's `cast_ray` with `solid`).
    #[inline(always)]
    fn entry(&self, node: &BvhNode, max_toi: f32) -> f32 {
        let (lo, hi) = (node.mins(), node.maxs());
        if !self.all_nonzero {
            return self.entry_with_zero_components(&lo.coords.into(), &hi.coords.into(), max_toi);
        }
        let (o, inv) = (&self.origin, &self.inv_dir);
        let (ax, bx) = ((lo.x - o[0]) * inv[0], (hi.x - o[0]) * inv[0]);
        let (ay, by) = ((lo.y - o[1]) * inv[1], (hi.y - o[1]) * inv[1]);
        let (az, bz) = ((lo.z - o[2]) * inv[2], (hi.z - o[2]) * inv[2]);
        let t_near = greater(
            greater(greater(0.0, lesser(ax, bx)), lesser(ay, by)),
            lesser(az, bz),
        );
        let t_far = lesser(
            lesser(lesser(max_toi, greater(ax, bx)), greater(ay, by)),
            greater(az, bz),
        );
        if t_near > t_far { f32::MAX } else { t_near }
    }

    /// [`Self::entry`] when a direction component is zero: the origin must then lie in that
    /// slab (parry's test).
    #[cold]
    fn entry_with_zero_components(&self, lo: &[f32; 3], hi: &[f32; 3], max_toi: f32) -> f32 {
        let mut t_near = 0.0f32;
        let mut t_far = max_toi;
        for k in 0..3 {
            if self.zero[k] {
                if self.origin[k] < lo[k] || self.origin[k] > hi[k] {
                    return f32::MAX;
                }
                continue;
            }
            let a = (lo[k] - self.origin[k]) * self.inv_dir[k];
            let b = (hi[k] - self.origin[k]) * self.inv_dir[k];
            t_near = greater(t_near, lesser(a, b));
            t_far = lesser(t_far, greater(a, b));
        }
        if t_near > t_far { f32::MAX } else { t_near }
    }
}

impl Scene {
    /// Casts a ray from `origin` along `dir` (any length) at time `t_s` of the wind, up to
    /// `max_toi` (in units of `dir`). The scene is cast in f32 relative to the origin given.
    #[must_use]
    pub fn cast(&self, origin: &Point3<f64>, dir: &Vector3<f64>, t_s: f64, max_toi: f64) -> RayHit {
        let ray = Ray::new(origin.cast::<f32>(), dir.cast::<f32>());
        let t = t_s as f32;
        let wind = self.has_wind && t != 0.0;
        let max = (max_toi.min(f64::from(f32::MAX))) as f32;
        let slab = SlabRay::new(&ray);
        let bvh = match (&self.bvh_rest, wind) {
            (Some(rest), false) => rest,
            _ => &self.bvh,
        };
        let found = bvh.find_best(
            max,
            |node, best| slab.entry(node, best),
            |leaf, best| {
                self.cast_primitive(leaf, &ray, t, wind, best)
                    .map(|h| (h.toi, h.normal))
            },
        );
        let Some((leaf, (toi, normal))) = found else {
            return RayHit::sky();
        };
        let Some(prim) = self.primitives.get(leaf as usize) else {
            return RayHit::sky();
        };
        let Some(obj) = self.objects.get(prim.object as usize) else {
            return RayHit::sky();
        };
        let offset = if wind {
            obj.sway.offset_m(t)
        } else {
            Vector3::zeros()
        };
        let rest_point = ray.origin + ray.dir * toi - offset;
        RayHit {
            toi: f64::from(toi),
            normal: normal.cast::<f64>(),
            instance_id: obj.instance_id,
            class: obj.class,
            rest_point,
        }
    }

    /// Casts against one primitive, the ray moved by minus the object's wind offset.
    fn cast_primitive(
        &self,
        leaf: u32,
        ray: &Ray,
        t: f32,
        wind: bool,
        max: f32,
    ) -> Option<ShapeHit> {
        let prim = self.primitives.get(leaf as usize)?;
        if wind {
            let obj = self.objects.get(prim.object as usize)?;
            let moved = Ray::new(ray.origin - obj.sway.offset_m(t), ray.dir);
            prim.shape.cast(&moved, max)
        } else {
            prim.shape.cast(ray, max)
        }
    }

    /// Casts against the shapes of one object only (at rest), ignoring everything else: the
    /// object's unoccluded silhouette. Returns the ray parameter of the hit.
    #[must_use]
    pub fn cast_object_alone(
        &self,
        object: u32,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
    ) -> Option<f64> {
        let ray = Ray::new(origin.cast::<f32>(), dir.cast::<f32>());
        self.by_object
            .get(object as usize)?
            .iter()
            .filter_map(|&i| self.primitives.get(i as usize)?.shape.cast(&ray, f32::MAX))
            .map(|h| f64::from(h.toi))
            .reduce(f64::min)
    }

    /// True when a surface lies on the segment from `from` to `to`, more than `margin_m` before
    /// `to` (the surface at `to` itself does not count), at wind time 0.
    #[must_use]
    pub fn occluded(&self, from: &Point3<f64>, to: &Point3<f64>, margin_m: f64) -> bool {
        let d = to - from;
        let len = d.norm();
        if len <= margin_m {
            return false;
        }
        let dir = d / len;
        let ray = Ray::new(from.cast::<f32>(), dir.cast::<f32>());
        let max = (len - margin_m) as f32;
        let slab = SlabRay::new(&ray);
        let bvh = self.bvh_rest.as_ref().unwrap_or(&self.bvh);
        // Any hit will do: a hit scores 0, which prunes every other box at once.
        bvh.find_best(
            max,
            |node, best| slab.entry(node, best),
            |leaf, best| {
                let prim = self.primitives.get(leaf as usize)?;
                let hit = prim.shape.cast(&ray, best)?;
                (hit.toi < best).then_some(0.0f32)
            },
        )
        .is_some()
    }
}
