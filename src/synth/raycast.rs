//! Ray casting through the scene's BVH: distance, normal, instance and class of the first hit.

use nalgebra::{Point3, Vector3};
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

impl Scene {
    /// Casts a ray from `origin` along `dir` (any length) at time `t_s` of the wind, up to
    /// `max_toi` (in units of `dir`). The scene is cast in f32 relative to the origin given.
    #[must_use]
    pub fn cast(&self, origin: &Point3<f64>, dir: &Vector3<f64>, t_s: f64, max_toi: f64) -> RayHit {
        let ray = Ray::new(origin.cast::<f32>(), dir.cast::<f32>());
        let t = t_s as f32;
        let wind = self.has_wind && t != 0.0;
        let max = (max_toi.min(f64::from(f32::MAX))) as f32;
        let found = self.bvh.find_best(
            max,
            |node, best| node.cast_ray(&ray, best),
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
        let hit = self.cast(from, &(d / len), 0.0, len - margin_m);
        !hit.is_sky()
    }
}
