//! Marker types for the coordinate frames the toolkit names.

use std::fmt::Debug;

/// A coordinate frame: a zero-sized marker type used as a type parameter of
/// [`Transform`](super::Transform).
pub trait Frame: Copy + Debug + Default + Send + Sync + 'static {
    /// The frame's name as it appears in transform names (`left`, `lidar`, …).
    const NAME: &'static str;
}

macro_rules! frame {
    ($(#[$doc:meta])* $ty:ident, $name:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct $ty;
        impl Frame for $ty {
            const NAME: &'static str = $name;
        }
    };
}

frame!(
    /// The LiDAR's own frame (Livox: x forward, y left, z up).
    Lidar,
    "lidar"
);
frame!(
    /// The left camera's frame: x right, y down, z forward, origin at the optical centre.
    Left,
    "left"
);
frame!(
    /// The right camera's frame: x right, y down, z forward.
    Right,
    "right"
);
frame!(
    /// The rectified left camera frame of the rig's stereo rectification (`R1 · left`).
    LeftRect,
    "left_rect"
);
frame!(
    /// The rectified right camera frame of the rig's stereo rectification (`R2 · right`).
    RightRect,
    "right_rect"
);
frame!(
    /// A calibration board's frame: origin at the first inner corner, x along the columns,
    /// y along the rows, z into the board.
    Board,
    "board"
);
frame!(
    /// A fixed world or scene frame.
    World,
    "world"
);
