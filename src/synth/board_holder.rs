//! What holds the calibration board: nothing (it floats, as in the plain scenes), a person
//! standing behind it with hands on its edges, or a stand in front of a wall.
//!
//! The person is of adult size (1.75 m tall, 0.45 m across the shoulders), 0.2–0.4 m behind
//! the backing, facing the cameras; the arms reach forward and the hands (small boxes) grip the
//! two edges of the backing that are leftmost and rightmost as the person sees them, overlapping
//! its outline by [`HAND_OVERLAP_M`] and standing [`HAND_FRONT_M`] proud of its front face, as
//! fingers do. The stand is an easel: a mast from the floor to the board's lowest edge, three
//! splayed legs, a clamp behind the board, and a wall 0.3–1 m behind the board, parallel to it
//! about the vertical (the co-planar background a board search must not merge with the board).

use nalgebra::{IsometryMatrix3, Point3, Rotation3, Translation3, Vector3};
use parry3d::shape::Cuboid;
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::calib_room::{aligned_box, iso_f32, matte};
use super::hash::{hash_keys, unit_f64};
use super::scene::{ObjectClass, SceneBuilder, Sway};
use super::shape::Shape;
use crate::calib::BoardSpec;

/// How far a hand reaches over the backing's edge onto its face, metres.
pub const HAND_OVERLAP_M: f64 = 0.03;
/// How far a hand stands in front of the backing's front face, metres (fingers).
pub const HAND_FRONT_M: f64 = 0.02;
/// Stream tag of the holder's draws ("HOLD").
const HOLDER: u64 = 0x484f_4c44;

/// What holds the board.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Holder {
    /// Nothing: the board floats.
    #[default]
    None,
    /// A person behind the board, hands on its edges.
    Person,
    /// An easel-like stand below the board, a wall close behind it.
    Stand,
}

impl Holder {
    /// The name on the command line (`none`, `person`, `stand`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Person => "person",
            Self::Stand => "stand",
        }
    }

    /// The holder named `s`.
    #[must_use]
    pub fn from_name(s: &str) -> Option<Self> {
        [Self::None, Self::Person, Self::Stand]
            .into_iter()
            .find(|h| h.name().eq_ignore_ascii_case(s))
    }

    /// Heights of the board's centre above the floor the holder allows, metres: a person holds
    /// it at chest height, a stand at about the same; `None` when nothing holds it.
    #[must_use]
    pub fn centre_height_m(self) -> Option<[f64; 2]> {
        match self {
            Self::None => None,
            Self::Person => Some([1.0, 1.45]),
            Self::Stand => Some([0.9, 1.4]),
        }
    }
}

/// The board's geometry in the room that the holders use.
struct BoardInRoom {
    /// Midpoints of the backing's four edges (front face).
    edge_mid: [Point3<f64>; 4],
    /// Outward in-plane direction of each edge.
    edge_out: [Vector3<f64>; 4],
    /// The backing's centre (front face).
    centre: Point3<f64>,
    /// Horizontal unit vector from the board's front to its back.
    back_h: Vector3<f64>,
    /// Horizontal unit vector to the right of someone behind the board facing the cameras.
    right_h: Vector3<f64>,
}

fn board_in_room(
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
) -> Result<BoardInRoom, SynthError> {
    let o = board.outline_board_m();
    let mid = |a: usize, b: usize| {
        let (pa, pb) = (o[a % 4], o[b % 4]);
        Point3::from((pa.coords + pb.coords) / 2.0)
    };
    let c_board = Point3::from((o[0].coords + o[2].coords) / 2.0);
    let mids = [mid(0, 1), mid(1, 2), mid(2, 3), mid(3, 0)];
    let edge_out = mids.map(|m| room_from_board.rotation * (m - c_board).normalize());
    let normal_back = room_from_board.rotation * Vector3::z();
    let back_h = Vector3::new(normal_back.x, normal_back.y, 0.0)
        .try_normalize(1e-6)
        .ok_or_else(|| SynthError::BadConfig {
            reason: "a held board must not face straight up or down".into(),
        })?;
    // Facing the cameras (−back_h) with z up, the person's right is −back_h × z.
    let right_h = (-back_h).cross(&Vector3::z());
    Ok(BoardInRoom {
        edge_mid: mids.map(|m| room_from_board * m),
        edge_out,
        centre: room_from_board * c_board,
        back_h,
        right_h,
    })
}

/// Adds the holder of the board at `room_from_board`; `key` draws its gaps.
///
/// # Errors
/// [`SynthError::BadConfig`] for a held board facing straight up or down;
/// [`SynthError::TooManyObjects`] never in practice.
pub(super) fn add_holder(
    b: &mut SceneBuilder,
    holder: Holder,
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    key: u64,
) -> Result<(), SynthError> {
    match holder {
        Holder::None => Ok(()),
        Holder::Person => add_person(b, board, room_from_board, key),
        Holder::Stand => add_stand(b, board, room_from_board, key),
    }
}

/// The backing edges the hands grip: the leftmost and rightmost edge midpoints.
fn gripped_edges(g: &BoardInRoom) -> [usize; 2] {
    let side = |i: usize| g.edge_mid[i].coords.dot(&g.right_h);
    let mut order = [0usize, 1, 2, 3];
    order.sort_by(|a, b| side(*a).total_cmp(&side(*b)));
    [order[0], order[3]]
}

fn capsule(a: Point3<f64>, b: Point3<f64>, r: f64) -> Shape {
    Shape::Capsule(parry3d::shape::Capsule::new(
        a.cast::<f32>(),
        b.cast::<f32>(),
        r as f32,
    ))
}

fn add_person(
    b: &mut SceneBuilder,
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    key: u64,
) -> Result<(), SynthError> {
    let g = board_in_room(board, room_from_board)?;
    let gap = 0.2 + 0.2 * unit_f64(hash_keys(key, &[HOLDER, 0]));
    // The body's front 0.2–0.4 m behind the backing's centre; the torso is 0.25 m deep.
    let centre = g.centre + g.back_h * (gap + 0.125);
    let (fx, fy) = (centre.x, centre.y);
    let p = |side: f64, fwd: f64, z: f64| {
        let v = g.right_h * side - g.back_h * fwd;
        Point3::new(fx + v.x, fy + v.y, z)
    };
    let skin = b.add_object(
        ObjectClass::Person,
        matte([0.62, 0.45, 0.36], 20.0),
        Sway::default(),
        0.45,
    )?;
    let cloth = b.add_object(
        ObjectClass::Person,
        matte([0.18, 0.24, 0.40], 15.0),
        Sway::default(),
        0.35,
    )?;
    // Legs: 0.08 m radius from the ankles to the hips (0.9 m).
    for side in [-0.11, 0.11] {
        b.add_shape(cloth, capsule(p(side, 0.0, 0.08), p(side, 0.0, 0.85), 0.08));
    }
    // Torso: 0.45 × 0.25 × 0.6 m from the hips to the shoulders (1.5 m), facing the cameras.
    let facing = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        g.right_h,
        -g.back_h,
        Vector3::z(),
    ]));
    let torso = IsometryMatrix3::from_parts(Translation3::from(p(0.0, 0.0, 1.2).coords), facing);
    b.add_shape(
        cloth,
        Shape::Cuboid {
            pose: iso_f32(&torso),
            cuboid: Cuboid::new(Vector3::new(0.225, 0.125, 0.3)),
        },
    );
    // Neck and head: the top of the head at 1.75 m.
    b.add_shape(skin, capsule(p(0.0, 0.0, 1.5), p(0.0, 0.0, 1.56), 0.055));
    b.add_shape(
        skin,
        Shape::Ellipsoid {
            centre: p(0.0, 0.0, 1.645).cast::<f32>(),
            axes: facing.matrix().transpose().cast::<f32>(),
            radii_m: Vector3::new(0.08, 0.1, 0.105),
        },
    );
    // Arms from the shoulders to the hands on the two gripped edges.
    for (edge, side) in gripped_edges(&g).into_iter().zip([-0.2, 0.2]) {
        let (mid, out) = (g.edge_mid[edge], g.edge_out[edge]);
        let normal_back = room_from_board.rotation * Vector3::z();
        // The hand box: centred so that it covers HAND_OVERLAP_M of the face inside the edge
        // and 0.06 m outside it, from HAND_FRONT_M in front of the face to 0.03 m behind it.
        let across = 0.06 + HAND_OVERLAP_M;
        let hand_c =
            mid + out * (0.06 - HAND_OVERLAP_M) / 2.0 + normal_back * ((0.03 - HAND_FRONT_M) / 2.0);
        let along = normal_back.cross(&out);
        let hand_rot = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            out,
            along,
            normal_back,
        ]));
        let hand = IsometryMatrix3::from_parts(Translation3::from(hand_c.coords), hand_rot);
        b.add_shape(
            skin,
            Shape::Cuboid {
                pose: iso_f32(&hand),
                cuboid: Cuboid::new(
                    Vector3::new(across / 2.0, 0.045, (0.03 + HAND_FRONT_M) / 2.0).cast::<f32>(),
                ),
            },
        );
        let wrist = mid + out * 0.05 + normal_back * 0.04;
        let shoulder = p(side, 0.0, 1.42);
        b.add_shape(cloth, capsule(shoulder, wrist, 0.045));
    }
    Ok(())
}

fn add_stand(
    b: &mut SceneBuilder,
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    key: u64,
) -> Result<(), SynthError> {
    let g = board_in_room(board, room_from_board)?;
    let metal = b.add_object(
        ObjectClass::Stand,
        matte([0.25, 0.25, 0.27], 30.0),
        Sway::default(),
        0.3,
    )?;
    let lowest = g
        .edge_mid
        .iter()
        .copied()
        .min_by(|a, c| a.z.total_cmp(&c.z))
        .unwrap_or(g.centre);
    // The mast 3 cm behind the board, from the floor to its lowest edge, then up behind it.
    let behind = g.back_h * 0.03;
    let foot = Point3::new(lowest.x + behind.x, lowest.y + behind.y, 0.0);
    let top = Point3::new(g.centre.x + behind.x, g.centre.y + behind.y, g.centre.z);
    b.add_shape(
        metal,
        capsule(
            foot + Vector3::z() * 0.25,
            Point3::new(foot.x, foot.y, lowest.z),
            0.018,
        ),
    );
    b.add_shape(
        metal,
        capsule(Point3::new(foot.x, foot.y, lowest.z), top, 0.015),
    );
    // The ledge the board's lower edge sits on.
    let ledge = Point3::new(lowest.x, lowest.y, lowest.z - 0.02);
    b.add_shape(
        metal,
        aligned_box(ledge.cast::<f32>().into(), [0.12, 0.12, 0.015]),
    );
    // Three legs splayed 0.45 m from the mast's foot.
    for i in 0..3 {
        let a = f64::from(i) * std::f64::consts::TAU / 3.0;
        let dir = g.back_h * a.cos() + g.right_h * a.sin();
        let end = Point3::new(foot.x + 0.45 * dir.x, foot.y + 0.45 * dir.y, 0.02);
        b.add_shape(metal, capsule(foot + Vector3::z() * 0.25, end, 0.012));
    }
    // A wall 0.3–1 m behind the board's centre, vertical, facing the cameras.
    let dist = 0.3 + 0.7 * unit_f64(hash_keys(key, &[HOLDER, 1]));
    let wall = b.add_object(
        ObjectClass::Wall,
        matte([0.72, 0.70, 0.66], 6.0),
        Sway::default(),
        0.5,
    )?;
    let wc = g.centre + g.back_h * (dist + 0.05);
    let rot = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        g.right_h,
        Vector3::z(),
        g.back_h,
    ]));
    let pose = IsometryMatrix3::from_parts(Translation3::new(wc.x, wc.y, 1.5), rot);
    b.add_shape(
        wall,
        Shape::Cuboid {
            pose: iso_f32(&pose),
            cuboid: Cuboid::new(Vector3::new(1.5, 1.5, 0.05)),
        },
    );
    Ok(())
}
