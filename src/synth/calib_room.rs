//! The room of a calibration session beyond the floor and far wall: side and back walls, a
//! ceiling and furniture (a table, a cabinet, a shelf), so that a full-turn LiDAR sees a closed
//! room and the board search meets clutter. Scene frame: z up, floor at z = 0, the left camera
//! at (0, 0, 1.2) looking along +y ([`super::calib_scene::room_from_left`]).

use nalgebra::{Isometry3, IsometryMatrix3, UnitQuaternion, Vector3};
use parry3d::shape::Cuboid;
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::scene::{Material, ObjectClass, SceneBuilder, Sway};
use super::shape::Shape;

/// Which room the board is shown in.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Room {
    /// A floor and one wall 6 m ahead (open elsewhere).
    #[default]
    Plain,
    /// A closed room 9 × 10 × 3 m (the far wall 7.5 m ahead, so boards fit up to 6 m with a
    /// person behind them), with a table, a cabinet and a shelf along the sides, out of the
    /// boards' way.
    Furnished,
}

impl Room {
    /// Distance of the far wall from the left camera, metres.
    #[must_use]
    pub fn far_wall_y_m(self) -> f64 {
        match self {
            Self::Plain => 6.0,
            Self::Furnished => 7.5,
        }
    }
}

/// The f32 pose the scene's shapes use.
pub(super) fn iso_f32(iso: &IsometryMatrix3<f64>) -> Isometry3<f32> {
    let q = UnitQuaternion::from_rotation_matrix(&iso.rotation.cast::<f32>());
    Isometry3::from_parts(iso.translation.cast::<f32>(), q)
}

/// A matte textured material.
pub(super) fn matte(albedo: [f32; 3], freq_per_m: f32) -> Material {
    Material::Textured {
        albedo,
        freq_per_m,
        contrast: 0.35,
    }
}

/// An axis-aligned box from its centre and half sizes.
pub(super) fn aligned_box(centre: [f32; 3], half: [f32; 3]) -> Shape {
    Shape::Cuboid {
        pose: Isometry3::translation(centre[0], centre[1], centre[2]),
        cuboid: Cuboid::new(Vector3::from(half)),
    }
}

/// Adds the furnished room's walls, ceiling and furniture (the floor and the plain room's wall
/// are [`super::calib_scene::calib_scene`]'s).
///
/// # Errors
/// [`SynthError::TooManyObjects`] never in practice.
pub(super) fn add_furnished_room(b: &mut SceneBuilder) -> Result<(), SynthError> {
    let walls = b.add_object(
        ObjectClass::Wall,
        matte([0.66, 0.66, 0.62], 5.0),
        Sway::default(),
        0.5,
    )?;
    // Far wall 7.5 m ahead, back wall 2.5 m behind, sides at ±4.5 m; ceiling at 3 m.
    for (c, h) in [
        ([0.0, 7.55, 1.5], [4.6, 0.05, 1.6]),
        ([0.0, -2.55, 1.5], [4.6, 0.05, 1.6]),
        ([-4.55, 2.5, 1.5], [0.05, 5.1, 1.6]),
        ([4.55, 2.5, 1.5], [0.05, 5.1, 1.6]),
        ([0.0, 2.5, 3.05], [4.6, 5.1, 0.05]),
    ] {
        b.add_shape(walls, aligned_box(c, h));
    }
    let furniture = b.add_object(
        ObjectClass::Furniture,
        matte([0.42, 0.30, 0.20], 12.0),
        Sway::default(),
        0.4,
    )?;
    // A table (top and four legs) to the left near the camera, a cabinet against the right
    // wall, a low shelf against the back wall: all outside the cameras' view of the boards.
    b.add_shape(furniture, aligned_box([-3.4, 1.4, 0.73], [0.7, 0.4, 0.02]));
    for (x, y) in [(-4.0, 1.05), (-2.8, 1.05), (-4.0, 1.75), (-2.8, 1.75)] {
        b.add_shape(furniture, aligned_box([x, y, 0.355], [0.03, 0.03, 0.355]));
    }
    b.add_shape(furniture, aligned_box([4.2, 5.5, 0.95], [0.25, 0.5, 0.95]));
    b.add_shape(furniture, aligned_box([1.5, -2.25, 0.45], [1.0, 0.2, 0.45]));
    Ok(())
}
