//! Calibration board description: the pattern and its backing board.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// The pattern printed on the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum BoardKind {
    /// A chessboard of black and white squares; corners are the inner corners.
    Checkerboard,
}

/// A board that fails its checks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BoardError {
    /// Too few inner corners.
    #[error("board must have at least 2x2 inner corners, got {cols}x{rows}")]
    TooFewCorners {
        /// Inner corners per row.
        cols: u32,
        /// Inner corners per column.
        rows: u32,
    },
    /// A length is not a positive finite number.
    #[error("{name} must be a positive length in metres, got {value}")]
    BadLength {
        /// Key name.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// The pattern does not fit on the backing board.
    #[error(
        "pattern of {pattern_w_m:.3} x {pattern_h_m:.3} m at offset ({off_x_m:.3}, {off_y_m:.3}) m does not fit on the {board_w_m:.3} x {board_h_m:.3} m backing board"
    )]
    PatternOffBoard {
        /// Pattern width (all squares), metres.
        pattern_w_m: f64,
        /// Pattern height, metres.
        pattern_h_m: f64,
        /// Offset x of the pattern's outer corner, metres.
        off_x_m: f64,
        /// Offset y, metres.
        off_y_m: f64,
        /// Backing board width, metres.
        board_w_m: f64,
        /// Backing board height, metres.
        board_h_m: f64,
    },
    /// The board file gives no backing size, and the caller needs it.
    #[error(
        "board file gives no backing size (board_width_m, board_height_m): {needed_by} needs it"
    )]
    NoBacking {
        /// What needs it (`calib lidar`).
        needed_by: &'static str,
    },
    /// Only one of the backing's two sides is given.
    #[error(
        "board file gives {given} but not {missing}: give both sides of the backing or neither"
    )]
    HalfBacking {
        /// The key given.
        given: &'static str,
        /// The key missing.
        missing: &'static str,
    },
}

/// A calibration board (`calib/boards/*.json`, schema `lidarstereo/board/v1`).
///
/// Board frame ([`crate::geom::Board`]): origin at the first inner corner (top-left as printed),
/// x along a row of corners (`cols` of them), y down the columns (`rows`), z into the board.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoardSpec {
    /// Always `lidarstereo/board/v1`.
    pub schema: String,
    /// The pattern.
    pub kind: BoardKind,
    /// Inner corners along x (OpenCV's `patternSize.width`).
    pub cols: u32,
    /// Inner corners along y (OpenCV's `patternSize.height`).
    pub rows: u32,
    /// Side of one square, metres.
    pub square_m: f64,
    /// Width of the backing board (along x), metres; the LiDAR sees this outline. Optional:
    /// camera calibration needs only the pattern; `calib lidar` needs the backing
    /// ([`BoardSpec::backing_m`]). Absent, the backing is taken as the pattern itself
    /// ([`BoardSpec::backing_or_pattern_m`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_width_m: Option<f64>,
    /// Height of the backing board (along y), metres; given with `board_width_m` or not at all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_height_m: Option<f64>,
    /// Position of the pattern's outer top-left corner (one square up-left of the first inner
    /// corner) from the backing board's top-left corner, metres; absent when the pattern is
    /// centred.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pattern_offset_m: Option<[f64; 2]>,
}

/// The schema id of board files.
pub const BOARD_SCHEMA: &str = "lidarstereo/board/v1";

impl BoardSpec {
    /// Checks the counts and lengths and that the pattern fits on the backing board.
    ///
    /// # Errors
    /// [`BoardError`] naming the value at fault.
    pub fn validate(&self) -> Result<(), BoardError> {
        if self.cols < 2 || self.rows < 2 {
            return Err(BoardError::TooFewCorners {
                cols: self.cols,
                rows: self.rows,
            });
        }
        let lengths = [
            ("square_m", Some(self.square_m)),
            ("board_width_m", self.board_width_m),
            ("board_height_m", self.board_height_m),
        ];
        for (name, value) in lengths {
            if let Some(value) = value
                && !(value.is_finite() && value > 0.0)
            {
                return Err(BoardError::BadLength { name, value });
            }
        }
        match (self.board_width_m, self.board_height_m) {
            (Some(_), None) => {
                return Err(BoardError::HalfBacking {
                    given: "board_width_m",
                    missing: "board_height_m",
                });
            }
            (None, Some(_)) => {
                return Err(BoardError::HalfBacking {
                    given: "board_height_m",
                    missing: "board_width_m",
                });
            }
            _ => {}
        }
        let [off_x_m, off_y_m] = self.pattern_offset_m();
        let (pattern_w_m, pattern_h_m) = self.pattern_size_m();
        let [board_w_m, board_h_m] = self.backing_or_pattern_m();
        let eps = 1e-9;
        if off_x_m < -eps
            || off_y_m < -eps
            || off_x_m + pattern_w_m > board_w_m + eps
            || off_y_m + pattern_h_m > board_h_m + eps
        {
            return Err(BoardError::PatternOffBoard {
                pattern_w_m,
                pattern_h_m,
                off_x_m,
                off_y_m,
                board_w_m,
                board_h_m,
            });
        }
        Ok(())
    }

    /// The backing board's size `[width, height]` (along x, y), metres.
    ///
    /// # Errors
    /// [`BoardError::NoBacking`] when the board file gives none (`needed_by` names what needs
    /// it, for the message).
    pub fn backing_m(&self, needed_by: &'static str) -> Result<[f64; 2], BoardError> {
        match (self.board_width_m, self.board_height_m) {
            (Some(w), Some(h)) => Ok([w, h]),
            _ => Err(BoardError::NoBacking { needed_by }),
        }
    }

    /// The backing board's size, or the pattern's (all squares) when the file gives none:
    /// a pattern printed edge to edge.
    #[must_use]
    pub fn backing_or_pattern_m(&self) -> [f64; 2] {
        match (self.board_width_m, self.board_height_m) {
            (Some(w), Some(h)) => [w, h],
            _ => {
                let (w, h) = self.pattern_size_m();
                [w, h]
            }
        }
    }

    /// This board with a backing: its own, or when the file gives none the pattern plus
    /// `margin_m` on every side (centred, any `pattern_offset_m` dropped).
    #[must_use]
    pub fn with_backing_or_margin(&self, margin_m: f64) -> Self {
        if self.board_width_m.is_some() && self.board_height_m.is_some() {
            return self.clone();
        }
        let (w, h) = self.pattern_size_m();
        Self {
            board_width_m: Some(w + 2.0 * margin_m),
            board_height_m: Some(h + 2.0 * margin_m),
            pattern_offset_m: None,
            ..self.clone()
        }
    }

    /// Size of the printed pattern (all squares, `(cols + 1) × (rows + 1)` of them), metres.
    #[must_use]
    pub fn pattern_size_m(&self) -> (f64, f64) {
        (
            (f64::from(self.cols) + 1.0) * self.square_m,
            (f64::from(self.rows) + 1.0) * self.square_m,
        )
    }

    /// The pattern's offset on the backing board (centred when not given), metres.
    #[must_use]
    pub fn pattern_offset_m(&self) -> [f64; 2] {
        self.pattern_offset_m.unwrap_or_else(|| {
            let (w, h) = self.pattern_size_m();
            let [bw, bh] = self.backing_or_pattern_m();
            [(bw - w) / 2.0, (bh - h) / 2.0]
        })
    }

    /// Number of inner corners.
    #[must_use]
    pub fn corner_count(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// The inner corners in the board frame (z = 0), row by row: index `r * cols + c` is at
    /// `(c · square, r · square, 0)`.
    #[must_use]
    pub fn corners_board_m(&self) -> Vec<Point3<f64>> {
        (0..self.rows)
            .flat_map(|r| {
                (0..self.cols).map(move |c| {
                    Point3::new(
                        f64::from(c) * self.square_m,
                        f64::from(r) * self.square_m,
                        0.0,
                    )
                })
            })
            .collect()
    }

    /// The backing board's four outline corners in the board frame (z = 0), clockwise from the
    /// top-left as printed (the pattern's outline when the file gives no backing).
    #[must_use]
    pub fn outline_board_m(&self) -> [Point3<f64>; 4] {
        let [ox, oy] = self.pattern_offset_m();
        // Board-frame origin is one square right and down of the pattern's outer corner.
        let x0 = -(ox + self.square_m);
        let y0 = -(oy + self.square_m);
        let [bw, bh] = self.backing_or_pattern_m();
        let (x1, y1) = (x0 + bw, y0 + bh);
        [
            Point3::new(x0, y0, 0.0),
            Point3::new(x1, y0, 0.0),
            Point3::new(x1, y1, 0.0),
            Point3::new(x0, y1, 0.0),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn board() -> BoardSpec {
        BoardSpec {
            schema: BOARD_SCHEMA.into(),
            kind: BoardKind::Checkerboard,
            cols: 9,
            rows: 6,
            square_m: 0.025,
            board_width_m: Some(0.3),
            board_height_m: Some(0.2),
            pattern_offset_m: None,
        }
    }

    #[test]
    fn corners_and_outline() {
        let b = board();
        b.validate().unwrap();
        let c = b.corners_board_m();
        assert_eq!(c.len(), 54);
        assert!((c[53] - Point3::new(0.2, 0.125, 0.0)).norm() < 1e-12);
        // Pattern 0.25 x 0.175 centred on 0.3 x 0.2: outer corner at (0.025, 0.0125) on the board,
        // so the board's top-left is at (-0.05, -0.0375) in the board frame.
        let o = b.outline_board_m();
        assert!((o[0] - Point3::new(-0.05, -0.0375, 0.0)).norm() < 1e-12);
        assert!((o[2] - Point3::new(0.25, 0.1625, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn a_board_without_backing_is_its_pattern() {
        let mut b = board();
        b.board_width_m = None;
        b.board_height_m = None;
        b.validate().unwrap();
        assert_eq!(b.pattern_offset_m(), [0.0, 0.0]);
        let o = b.outline_board_m();
        assert!((o[0] - Point3::new(-0.025, -0.025, 0.0)).norm() < 1e-12);
        assert!((o[2] - Point3::new(0.225, 0.15, 0.0)).norm() < 1e-12);
        let e = b.backing_m("calib lidar").unwrap_err().to_string();
        assert!(
            e.contains("board_width_m, board_height_m") && e.contains("calib lidar"),
            "{e}"
        );
        let m = b.with_backing_or_margin(0.025);
        let [w, h] = m.backing_m("x").unwrap();
        assert!(
            (w - 0.3).abs() < 1e-12 && (h - 0.225).abs() < 1e-12,
            "{w} {h}"
        );
        assert_eq!(board().with_backing_or_margin(1.0), board());
    }

    #[test]
    fn rejects_bad_boards() {
        let mut b = board();
        b.board_width_m = Some(0.2);
        assert!(matches!(
            b.validate(),
            Err(BoardError::PatternOffBoard { .. })
        ));
        let mut b = board();
        b.square_m = f64::NAN;
        assert!(matches!(
            b.validate(),
            Err(BoardError::BadLength {
                name: "square_m",
                ..
            })
        ));
        let mut b = board();
        b.board_height_m = None;
        assert!(matches!(b.validate(), Err(BoardError::HalfBacking { .. })));
        let mut b = board();
        b.rows = 1;
        assert!(matches!(
            b.validate(),
            Err(BoardError::TooFewCorners { .. })
        ));
    }
}
