//! Why a checkerboard was not detected.

/// Why [`super::detect_checkerboard`] found no board. Every variant carries the numbers behind
/// the decision; [`DetectError::code`] is a stable kebab-case name for reports.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DetectError {
    /// The board spec has fewer than 2×2 inner corners.
    #[error("board must have at least 2x2 inner corners, got {cols}x{rows}")]
    InvalidBoard {
        /// Inner corners along x.
        cols: u32,
        /// Inner corners along y.
        rows: u32,
    },
    /// The image is too small to hold a board.
    #[error("image of {width}x{height} px is too small for a board")]
    ImageTooSmall {
        /// Width, px.
        width: usize,
        /// Height, px.
        height: usize,
    },
    /// Too few checkerboard-like corners in the image.
    #[error("no board: only {found} checkerboard-like corners in the image")]
    NoCandidates {
        /// Corners that passed the ring test.
        found: usize,
    },
    /// Corners exist but none has a 3×3 neighbourhood of corners along its edges.
    #[error("no board: {candidates} corners but no 3x3 grid of them")]
    NoGrid {
        /// Corners that passed the ring test.
        candidates: usize,
    },
    /// The largest grid found is smaller than the board: the board is partly hidden, partly
    /// out of view, or too blurred or dark in places.
    #[error(
        "grid of {found_cols}x{found_rows} corners is smaller than the {cols}x{rows} board (partly hidden or out of view)"
    )]
    GridTooSmall {
        /// Grid corners along its first axis.
        found_cols: usize,
        /// Grid corners along its second axis.
        found_rows: usize,
        /// Board inner corners along x.
        cols: usize,
        /// Board inner corners along y.
        rows: usize,
    },
    /// The pattern's outer edge leaves the image: the board is cut by the image border.
    #[error(
        "board cut by the image border: the {found_cols}x{found_rows} grid's outer squares leave the image"
    )]
    PartlyOutOfView {
        /// Grid corners along its first axis.
        found_cols: usize,
        /// Grid corners along its second axis.
        found_rows: usize,
    },
    /// Checkerboard corners continue beyond a complete-looking grid: a larger board, or part of
    /// the board hidden from the grid.
    #[error(
        "checkerboard corners continue beyond the {found_cols}x{found_rows} grid (larger board than the spec, or occlusion)"
    )]
    BoardContinues {
        /// Grid corners along its first axis.
        found_cols: usize,
        /// Grid corners along its second axis.
        found_rows: usize,
    },
    /// The grid has more corners than the board in some direction.
    #[error("grid of {found_cols}x{found_rows} corners does not match the {cols}x{rows} board")]
    WrongGridSize {
        /// Grid corners along its first axis.
        found_cols: usize,
        /// Grid corners along its second axis.
        found_rows: usize,
        /// Board inner corners along x.
        cols: usize,
        /// Board inner corners along y.
        rows: usize,
    },
    /// The squares' colours do not alternate as on a checkerboard.
    #[error("square colours agree with a checkerboard for only {:.0}% of the squares", agreement * 100.0)]
    ColourCheckFailed {
        /// Fraction of squares of the expected colour.
        agreement: f64,
    },
    /// A corner of the grid could not be refined (no corner structure in its window).
    #[error("corner {index} could not be refined to sub-pixel accuracy")]
    RefinementFailed {
        /// Canonical index of the corner.
        index: usize,
    },
}

impl DetectError {
    /// A stable kebab-case name of the reason (`no-candidates`, `grid-too-small`, …).
    #[must_use]
    pub fn code(&self) -> &'static str {
        match self {
            Self::InvalidBoard { .. } => "invalid-board",
            Self::ImageTooSmall { .. } => "image-too-small",
            Self::NoCandidates { .. } => "no-candidates",
            Self::NoGrid { .. } => "no-grid",
            Self::GridTooSmall { .. } => "grid-too-small",
            Self::PartlyOutOfView { .. } => "partly-out-of-view",
            Self::BoardContinues { .. } => "board-continues",
            Self::WrongGridSize { .. } => "wrong-grid-size",
            Self::ColourCheckFailed { .. } => "colour-check-failed",
            Self::RefinementFailed { .. } => "refinement-failed",
        }
    }
}
