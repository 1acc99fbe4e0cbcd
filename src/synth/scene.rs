//! The scene: objects (what a ray hits: instance id, class, material, wind sway) made of
//! primitive shapes, with a bounding volume hierarchy over the shapes.
//!
//! Acceleration: parry3d's [`Bvh`] over the analytic primitives (discs, ellipsoids, capsules,
//! boxes) rather than a triangle mesh: a fruit is one ellipsoid instead of a hundred triangles,
//! the surfaces (and so the truth) are exact, and the tree has ~10⁴ leaves instead of ~10⁶.
//! Long thin shapes (wires, branches) are cut into short capsules so that their boxes stay tight.

use nalgebra::{Isometry3, Vector3};
use parry3d::partitioning::{Bvh, BvhBuildStrategy};

use super::SynthError;
use super::shape::Shape;

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectClass {
    /// No surface: the ray leaves the scene.
    Sky,
    /// A leaf.
    Leaf,
    /// A kiwifruit.
    Fruit,
    /// The calyx at a fruit's lowest point.
    Calyx,
    /// A branch (cane).
    Branch,
    /// A trellis wire.
    Wire,
    /// A post.
    Post,
    /// A calibration board (pattern and backing).
    Board,
    /// The floor of a calibration scene.
    Floor,
    /// The wall of a calibration scene.
    Wall,
    /// A person holding the calibration board.
    Person,
    /// A stand holding the calibration board.
    Stand,
    /// Furniture in a calibration room.
    Furniture,
}

impl ObjectClass {
    /// The lower-case name used in files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Sky => "sky",
            Self::Leaf => "leaf",
            Self::Fruit => "fruit",
            Self::Calyx => "calyx",
            Self::Branch => "branch",
            Self::Wire => "wire",
            Self::Post => "post",
            Self::Board => "board",
            Self::Floor => "floor",
            Self::Wall => "wall",
            Self::Person => "person",
            Self::Stand => "stand",
            Self::Furniture => "furniture",
        }
    }
}

/// A checkerboard printed on the front face (`z = 0` of the board frame) of a board.
#[derive(Clone, Copy, Debug)]
pub struct CheckerPattern {
    /// `board_from_scene`.
    pub board_from_scene: Isometry3<f32>,
    /// Inner corners along x.
    pub cols: u32,
    /// Inner corners along y.
    pub rows: u32,
    /// Square side, metres.
    pub square_m: f32,
}

impl CheckerPattern {
    /// True where the board point (board frame, metres) is on a black square. The square that
    /// holds the outer top-left corner (`x, y < 0`) is black, as on OpenCV's pattern; `None`
    /// off the pattern.
    #[must_use]
    pub fn is_black(&self, x_m: f32, y_m: f32) -> Option<bool> {
        let i = (x_m / self.square_m + 1.0).floor();
        let j = (y_m / self.square_m + 1.0).floor();
        let inside = i >= 0.0 && j >= 0.0 && i <= self.cols as f32 && j <= self.rows as f32;
        inside.then(|| (i as i64 + j as i64) % 2 == 0)
    }
}

/// How a surface looks.
#[derive(Clone, Copy, Debug)]
pub enum Material {
    /// Base colour (linear RGB in [0, 1]) modulated by fractal noise of `freq_per_m` cycles per
    /// metre and `contrast` (0: flat).
    Textured {
        /// Base colour.
        albedo: [f32; 3],
        /// First octave's frequency, cycles per metre.
        freq_per_m: f32,
        /// Modulation depth in [0, 1].
        contrast: f32,
    },
    /// A checkerboard on a white backing board.
    Checker(CheckerPattern),
}

/// Sinusoidal sway of an object in the wind: offset `a · (sin(ωt + φ) − sin φ)`, zero at `t = 0`
/// (the camera's exposure), so the images and their truth show the rest pose.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sway {
    /// Amplitude vector, metres.
    pub amplitude_m: Vector3<f32>,
    /// Angular frequency, rad/s.
    pub omega_rad_s: f32,
    /// Phase, rad.
    pub phase_rad: f32,
}

impl Sway {
    /// The offset from the rest pose at time `t_s`.
    #[must_use]
    pub fn offset_m(&self, t_s: f32) -> Vector3<f32> {
        if self.amplitude_m == Vector3::zeros() {
            return Vector3::zeros();
        }
        self.amplitude_m * ((self.omega_rad_s * t_s + self.phase_rad).sin() - self.phase_rad.sin())
    }

    /// The largest distance the object can move from rest.
    #[must_use]
    pub fn reach_m(&self) -> f32 {
        2.0 * self.amplitude_m.norm()
    }
}

/// One object of the scene.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Instance id (1-based; 0 is the sky in instance maps).
    pub instance_id: u16,
    /// Class.
    pub class: ObjectClass,
    /// Appearance.
    pub material: Material,
    /// Wind sway.
    pub sway: Sway,
    /// LiDAR reflectivity in [0, 1] (Livox reports 0–150 for diffuse targets; see `lidar_effects`).
    pub reflectivity: f32,
}

/// A shape and the object it belongs to.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// The shape at rest.
    pub shape: Shape,
    /// Index into [`Scene::objects`].
    pub object: u32,
}

/// Lighting of a scene.
#[derive(Clone, Copy, Debug)]
pub struct Lighting {
    /// Unit vector towards the sun (scene frame).
    pub sun_dir: Vector3<f32>,
    /// Ambient (sky) light level.
    pub ambient: f32,
    /// Direct light level.
    pub direct: f32,
    /// Sky: true for an outdoor sky, false for an indoor scene (dark background).
    pub outdoor: bool,
    /// A point light that makes the illumination uneven (indoor): position and strength.
    pub lamp: Option<(nalgebra::Point3<f32>, f32)>,
}

/// A scene ready for ray casting.
#[derive(Debug)]
pub struct Scene {
    /// The objects, by index (`instance_id − 1`).
    pub objects: Vec<SceneObject>,
    /// The primitives, by BVH leaf index.
    pub primitives: Vec<Primitive>,
    /// Boxes grown by each object's sway reach (casts during the wind).
    pub(super) bvh: Bvh,
    /// Tight boxes of the rest pose (casts at wind time 0: the cameras and the truth); the
    /// same as `bvh` when nothing sways.
    pub(super) bvh_rest: Option<Bvh>,
    /// Lighting.
    pub lighting: Lighting,
    /// Seed of the textures.
    pub texture_seed: u64,
    /// True when any object sways.
    pub(super) has_wind: bool,
    /// The primitive indices of each object.
    pub(super) by_object: Vec<Vec<u32>>,
}

/// Collects objects and shapes, then builds the [`Scene`].
#[derive(Debug, Default)]
pub struct SceneBuilder {
    objects: Vec<SceneObject>,
    primitives: Vec<Primitive>,
}

impl SceneBuilder {
    /// Adds an object and returns its index (its instance id is the index + 1).
    ///
    /// # Errors
    /// [`SynthError::TooManyObjects`] beyond 65 535 objects (ids are 16-bit).
    pub fn add_object(
        &mut self,
        class: ObjectClass,
        material: Material,
        sway: Sway,
        reflectivity: f32,
    ) -> Result<u32, SynthError> {
        let index = self.objects.len();
        let instance_id = u16::try_from(index + 1)
            .map_err(|_| SynthError::TooManyObjects { count: index + 1 })?;
        self.objects.push(SceneObject {
            instance_id,
            class,
            material,
            sway,
            reflectivity,
        });
        Ok(index as u32)
    }

    /// Adds a shape to object `object`.
    pub fn add_shape(&mut self, object: u32, shape: Shape) {
        self.primitives.push(Primitive { shape, object });
    }

    /// Adds a capsule from `a` to `b`, cut into pieces no longer than `max_piece_m`.
    pub fn add_capsule_pieces(
        &mut self,
        object: u32,
        a: nalgebra::Point3<f32>,
        b: nalgebra::Point3<f32>,
        radius_m: f32,
        max_piece_m: f32,
    ) {
        let n = ((b - a).norm() / max_piece_m).ceil().max(1.0) as u32;
        for k in 0..n {
            let p0 = a + (b - a) * (k as f32 / n as f32);
            let p1 = a + (b - a) * ((k + 1) as f32 / n as f32);
            self.add_shape(
                object,
                Shape::Capsule(parry3d::shape::Capsule::new(p0, p1, radius_m)),
            );
        }
    }

    /// Builds the BVH (boxes grown by each object's sway reach).
    #[must_use]
    pub fn build(self, lighting: Lighting, texture_seed: u64) -> Scene {
        let objects = self.objects;
        let boxes = |with_sway: bool| {
            let aabbs = self.primitives.iter().map(|p| {
                let reach = objects
                    .get(p.object as usize)
                    .filter(|_| with_sway)
                    .map_or(0.0, |o| o.sway.reach_m());
                let aabb = p.shape.aabb();
                parry3d::bounding_volume::BoundingVolume::loosened(&aabb, reach + 1e-5)
            });
            Bvh::from_iter(BvhBuildStrategy::Binned, aabbs.enumerate())
        };
        let has_wind = objects.iter().any(|o| o.sway.reach_m() > 0.0);
        let bvh = boxes(true);
        let bvh_rest = has_wind.then(|| boxes(false));
        let mut by_object = vec![Vec::new(); objects.len()];
        for (i, p) in self.primitives.iter().enumerate() {
            if let Some(list) = by_object.get_mut(p.object as usize) {
                list.push(i as u32);
            }
        }
        Scene {
            by_object,
            objects,
            primitives: self.primitives,
            bvh,
            bvh_rest,
            lighting,
            texture_seed,
            has_wind,
        }
    }
}
