//! Which camera of a stereo pair.

/// Which camera of the pair: the rig's left (reference) camera or its right one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The left (reference) camera.
    Left,
    /// The right camera.
    Right,
}
