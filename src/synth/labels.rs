//! Fruit and calyx labels: amodal boxes (the object's whole silhouette, clipped to the image),
//! the visible fraction (pixels where the object is the first surface / silhouette pixels),
//! and the 3D points of the fruit CSV.

use nalgebra::{IsometryMatrix3, Point2, Point3};

use super::orchard::FruitTruth;
use super::scene::Scene;
use super::truth::LeftTruth;
use crate::camera::CameraModel;

/// Which object of a fruit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelClass {
    /// The fruit (YOLO class 0, `kiwi`).
    Kiwi,
    /// The calyx (YOLO class 1, `calyx`).
    Calyx,
}

impl LabelClass {
    /// YOLO class index.
    #[must_use]
    pub fn yolo_class(self) -> u32 {
        match self {
            Self::Kiwi => 0,
            Self::Calyx => 1,
        }
    }
    /// Class name in files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Kiwi => "kiwi",
            Self::Calyx => "calyx",
        }
    }
}

/// One fruit or calyx as the left camera sees it.
#[derive(Clone, Copy, Debug)]
pub struct ObjectLabel {
    /// Instance id.
    pub instance_id: u16,
    /// Kiwi or calyx.
    pub class: LabelClass,
    /// The object's point (fruit centre, calyx centre) in the left camera frame, metres.
    pub point_left_m: Point3<f64>,
    /// Its projection in the raw left image.
    pub uv_px: Point2<f64>,
    /// Box `[x_min, y_min, x_max, y_max]` in pixel-edge coordinates (`[0, W] × [0, H]`): the
    /// silhouette's pixels (each a unit square) and the projected point, clipped to the image.
    pub box_px: [f64; 4],
    /// Silhouette pixels (the object alone).
    pub silhouette_px: u32,
    /// Pixels where it is the first surface.
    pub visible_px: u32,
}

impl ObjectLabel {
    /// `visible_px / silhouette_px`.
    #[must_use]
    pub fn visible_fraction(&self) -> f64 {
        if self.silhouette_px == 0 {
            0.0
        } else {
            f64::from(self.visible_px) / f64::from(self.silhouette_px)
        }
    }
}

/// The labels of every fruit and calyx whose point projects inside the image and whose
/// silhouette covers at least one pixel centre, in fruit order (kiwi then its calyx).
#[must_use]
pub fn label_objects(
    scene: &Scene,
    fruits: &[FruitTruth],
    camera: &CameraModel,
    scene_from_left: &IsometryMatrix3<f64>,
    truth: &LeftTruth,
) -> Vec<ObjectLabel> {
    let left_from_scene = scene_from_left.inverse();
    let origin: Point3<f64> = scene_from_left.translation.vector.into();
    let (w, h) = (camera.width, camera.height);
    let mut out = Vec::new();
    for f in fruits {
        for (class, object, point, radius) in [
            (
                LabelClass::Kiwi,
                f.fruit_object,
                f.centre_m,
                f.bound_radius_m,
            ),
            (
                LabelClass::Calyx,
                f.calyx_object,
                f.calyx_m,
                f.calyx_radius_m + 1e-3,
            ),
        ] {
            let p_left = left_from_scene * point;
            let Some(uv) = camera.project(&p_left) else {
                continue;
            };
            if !(uv.x >= -0.5
                && uv.y >= -0.5
                && uv.x < f64::from(w) - 0.5
                && uv.y < f64::from(h) - 0.5)
            {
                continue;
            }
            // Pixel window: the projections of the bounding cube's corners, plus a margin.
            let mut lo = [f64::INFINITY; 2];
            let mut hi = [f64::NEG_INFINITY; 2];
            let mut ok = true;
            for k in 0..8 {
                let c = p_left
                    + nalgebra::Vector3::new(
                        if k & 1 == 0 { -radius } else { radius },
                        if k & 2 == 0 { -radius } else { radius },
                        if k & 4 == 0 { -radius } else { radius },
                    );
                match camera.project(&c) {
                    Some(q) => {
                        lo = [lo[0].min(q.x), lo[1].min(q.y)];
                        hi = [hi[0].max(q.x), hi[1].max(q.y)];
                    }
                    None => ok = false,
                }
            }
            if !ok {
                continue;
            }
            let x0 = (lo[0] - 2.0).floor().max(0.0) as u32;
            let y0 = (lo[1] - 2.0).floor().max(0.0) as u32;
            let x1 = ((hi[0] + 2.0).ceil().max(0.0) as u32).min(w.saturating_sub(1));
            let y1 = ((hi[1] + 2.0).ceil().max(0.0) as u32).min(h.saturating_sub(1));
            let Some(obj) = scene.objects.get(object as usize) else {
                continue;
            };
            let (mut sil, mut vis) = (0u32, 0u32);
            let mut bx = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let i = y as usize * w as usize + x as usize;
                    let Some(r) = truth.rays_cam.get(i) else {
                        continue;
                    };
                    if r.z == 0.0 {
                        continue;
                    }
                    let dir = scene_from_left.rotation * r;
                    if scene.cast_object_alone(object, &origin, &dir).is_none() {
                        continue;
                    }
                    sil += 1;
                    if truth.instance.get(x, y) == Some(obj.instance_id) {
                        vis += 1;
                    }
                    let (xf, yf) = (f64::from(x), f64::from(y));
                    bx = [
                        bx[0].min(xf),
                        bx[1].min(yf),
                        bx[2].max(xf + 1.0),
                        bx[3].max(yf + 1.0),
                    ];
                }
            }
            if sil == 0 {
                continue;
            }
            // Pixel-edge coordinates: pixel x covers [x, x + 1]; the projected point u ↦ u + 0.5.
            let (pu, pv) = (uv.x + 0.5, uv.y + 0.5);
            let box_px = [
                bx[0].min(pu).max(0.0),
                bx[1].min(pv).max(0.0),
                bx[2].max(pu).min(f64::from(w)),
                bx[3].max(pv).min(f64::from(h)),
            ];
            out.push(ObjectLabel {
                instance_id: obj.instance_id,
                class,
                point_left_m: p_left,
                uv_px: uv,
                box_px,
                silhouette_px: sil,
                visible_px: vis,
            });
        }
    }
    out
}
