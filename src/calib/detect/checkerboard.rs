//! Checkerboard detection: saddle response at two scales → local maxima → ring test →
//! sub-pixel refinement → grid growth from seeds → whole-board checks → canonical order →
//! final refinement with a window sized to the squares.

use nalgebra::Point2;
use rayon::prelude::*;

use super::corner_refine::{Refined, refine_corner, window_inside, window_radius_px};
use super::corner_response::candidates;
use super::corner_ring::{ring_test, ring_test_loose};
use super::detect_config::DetectConfig;
use super::detect_error::DetectError;
use super::grid_check::{Beyond, beyond_grid};
use super::grid_grow::{CornerCandidate, Grid, GridGrower};
use super::grid_order::{OrderError, colour_agreement, order_grid};
use crate::calib::board::BoardSpec;
use crate::image::GrayF32;
use crate::image::ImageBuf;

/// How well one corner was refined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CornerQuality {
    /// Gradient-weighted RMS distance of the window's edge lines from the corner, px: about the
    /// edge width for a clean corner (≈ 1 px sharp, more with blur), higher with clutter.
    pub residual_px: f64,
    /// Distance the final refinement moved the corner, px.
    pub shift_px: f64,
    /// Refinement iterations.
    pub iterations: usize,
    /// Whether the last refinement step was below the epsilon.
    pub converged: bool,
    /// Half-size of the refinement window, px.
    pub window_radius_px: f64,
}

/// A detected board.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardDetection {
    /// Inner corners along x.
    pub cols: usize,
    /// Inner corners along y.
    pub rows: usize,
    /// Corner positions, px (pixel centres at integers), index `r * cols + c` for board
    /// corner `(c, r)` at `(c · square, r · square, 0)` in the board frame.
    pub corners_px: Vec<Point2<f64>>,
    /// Refinement quality per corner, same order.
    pub quality: Vec<CornerQuality>,
    /// The board's symmetry left several orientations (cols + rows even: an odd × odd or
    /// even × even board turned by 180° looks the same; a square board also by 90°); the order
    /// follows the image rule of [`super::grid_order`]: corner 0 is chosen so the board's x
    /// axis points most nearly rightwards in the image (square boards) or most nearly along
    /// the up-right diagonal (180° ambiguity). The choice is deterministic but not physical:
    /// across images the same index may be the board's opposite corner.
    pub orientation_ambiguous: bool,
    /// The board's x axis runs nearer the image's vertical than its horizontal: the
    /// `cols × rows` board appears as a `rows × cols` grid (the same board, turned).
    pub rotated_90: bool,
    /// Fraction of squares whose colour agrees with the labelling.
    pub colour_agreement: f64,
}

impl BoardDetection {
    /// RMS of the corners' refinement residuals, px.
    #[must_use]
    pub fn rms_residual_px(&self) -> f64 {
        let n = self.quality.len().max(1) as f64;
        (self
            .quality
            .iter()
            .map(|q| q.residual_px * q.residual_px)
            .sum::<f64>()
            / n)
            .sqrt()
    }

    /// Largest refinement residual, px.
    #[must_use]
    pub fn max_residual_px(&self) -> f64 {
        self.quality
            .iter()
            .map(|q| q.residual_px)
            .fold(0.0, f64::max)
    }
}

/// Detects the board's inner corners in an 8-bit gray image.
///
/// # Errors
/// [`DetectError`] naming why no whole board was found.
pub fn detect_checkerboard(
    image: &ImageBuf<u8>,
    board: &BoardSpec,
    config: &DetectConfig,
) -> Result<BoardDetection, DetectError> {
    detect_checkerboard_f32(&GrayF32::from_gray8(image), board, config)
}

/// Ring radius for a candidate found at scale `sigma`.
fn ring_radius(sigma_px: f64) -> f64 {
    1.0 + 1.7 * sigma_px
}

/// [`detect_checkerboard`] on a float gray image (gray levels 0–255).
///
/// # Errors
/// [`DetectError`] naming why no whole board was found.
pub fn detect_checkerboard_f32(
    gray: &GrayF32,
    board: &BoardSpec,
    config: &DetectConfig,
) -> Result<BoardDetection, DetectError> {
    if board.cols < 2 || board.rows < 2 {
        return Err(DetectError::InvalidBoard {
            cols: board.cols,
            rows: board.rows,
        });
    }
    let (cols, rows) = (board.cols as usize, board.rows as usize);
    let (width, height) = (gray.width() as usize, gray.height() as usize);
    if width < 16 || height < 16 {
        return Err(DetectError::ImageTooSmall { width, height });
    }
    let smooth = gray.gaussian_blur(config.smooth_sigma_px);
    let cands = candidates(
        gray,
        &config.response_sigmas_px,
        config.min_contrast,
        config.max_candidates,
    );
    let accepted: Vec<Option<CornerCandidate>> = cands
        .par_iter()
        .map(|c| {
            let r = ring_radius(c.sigma_px);
            // A loose ring test, refinement, then the full ring test at the refined position:
            // point symmetry holds about the true corner only.
            ring_test_loose(&smooth, c.x as f64, c.y as f64, r, config.min_contrast)?;
            let start = Point2::new(c.x as f64, c.y as f64);
            let refined = refine_corner(
                &smooth,
                start,
                r.max(2.5),
                config.refine_epsilon_px,
                config.refine_max_iterations,
            )?;
            if !(refined.isotropy > 0.05 && refined.shift_px < r) {
                return None;
            }
            let q = refined.position;
            let ring = ring_test(&smooth, q.x, q.y, r, config.min_contrast)?;
            Some(CornerCandidate {
                pos: q,
                edge_a: ring.edge_a,
                edge_b: ring.edge_b,
                response: c.response,
            })
        })
        .collect();
    let corners = dedupe(accepted.into_iter().flatten().collect(), 2.0);
    if corners.len() < 9 {
        return Err(DetectError::NoCandidates {
            found: corners.len(),
        });
    }
    let n_candidates = corners.len();
    let rescue = |p: Point2<f64>, spacing: f64| -> Option<CornerCandidate> {
        let radius = (0.3 * spacing).clamp(2.0, config.refine_max_radius_px);
        let refined = refine_corner(
            &smooth,
            p,
            radius,
            config.refine_epsilon_px,
            config.refine_max_iterations,
        )?;
        if refined.isotropy <= 0.05 {
            return None;
        }
        let q = refined.position;
        let ring = ring_test(
            &smooth,
            q.x,
            q.y,
            (0.25 * spacing).clamp(2.5, 8.0),
            config.min_contrast,
        )?;
        Some(CornerCandidate {
            pos: q,
            edge_a: ring.edge_a,
            edge_b: ring.edge_b,
            response: 0.0,
        })
    };
    let mut grower = GridGrower::new(corners, width, height, &rescue);
    let max_side = cols.max(rows) + 1;
    let mut in_grid = vec![false; n_candidates];
    let mut best_failure: Option<(usize, DetectError)> = None;
    let mut seeds_tried = 0;
    for s in 0..n_candidates {
        if seeds_tried >= config.max_seeds {
            break;
        }
        if in_grid[s] {
            continue;
        }
        seeds_tried += 1;
        let Some(seed) = grower.seed(s) else {
            continue;
        };
        let grid = grower.grow(seed, max_side);
        for &k in &grid.idx {
            if let Some(f) = in_grid.get_mut(k) {
                *f = true;
            }
        }
        // Not checkerboard-coloured: clutter that happens to line up, not a board.
        let pos = |i: usize, j: usize| {
            grid.at(i, j)
                .and_then(|k| grower.corners.get(k))
                .map_or(Point2::origin(), |c| c.pos)
        };
        if colour_agreement(&smooth, grid.width, grid.height, &pos) < config.min_colour_agreement {
            continue;
        }
        let ev = evaluate(&mut grower, &grid, &smooth, cols, rows, config);
        match ev {
            Ok(d) => return Ok(d),
            Err(e) => {
                let size = grid.width * grid.height;
                if best_failure.as_ref().is_none_or(|(n, _)| size > *n) {
                    best_failure = Some((size, e));
                }
            }
        }
    }
    Err(best_failure.map_or(
        DetectError::NoGrid {
            candidates: n_candidates,
        },
        |(_, e)| e,
    ))
}

/// Keeps the strongest of candidates closer than `min_dist_px` (input is strongest first).
fn dedupe(corners: Vec<CornerCandidate>, min_dist_px: f64) -> Vec<CornerCandidate> {
    let mut kept: Vec<CornerCandidate> = Vec::with_capacity(corners.len());
    let cell = 8.0;
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>> =
        std::collections::HashMap::new();
    let key = |p: Point2<f64>| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    for c in corners {
        let (kx, ky) = key(c.pos);
        let close = (kx - 1..=kx + 1).any(|x| {
            (ky - 1..=ky + 1).any(|y| {
                buckets.get(&(x, y)).is_some_and(|v| {
                    v.iter().any(|&i| {
                        kept.get(i)
                            .is_some_and(|k| (k.pos - c.pos).norm() < min_dist_px)
                    })
                })
            })
        });
        if !close {
            buckets.entry((kx, ky)).or_default().push(kept.len());
            kept.push(c);
        }
    }
    kept
}

fn evaluate(
    grower: &mut GridGrower<'_>,
    grid: &Grid,
    smooth: &GrayF32,
    cols: usize,
    rows: usize,
    config: &DetectConfig,
) -> Result<BoardDetection, DetectError> {
    let (w, h) = (grid.width, grid.height);
    let beyond = {
        let snapshot = grower.corners.clone();
        let pos = |i: usize, j: usize| {
            grid.at(i, j)
                .and_then(|k| snapshot.get(k))
                .map_or(Point2::origin(), |c| c.pos)
        };
        let mut support = |side: usize| grower.side_support(grid, side);
        beyond_grid(
            smooth,
            config.refine_max_radius_px,
            w,
            h,
            &pos,
            &mut support,
        )
    };
    let pos = |i: usize, j: usize| {
        grid.at(i, j)
            .and_then(|k| grower.corners.get(k))
            .map_or(Point2::origin(), |c| c.pos)
    };
    let fits = (w == cols && h == rows) || (w == rows && h == cols);
    let smaller = (w <= cols && h <= rows) || (w <= rows && h <= cols);
    if !fits {
        return Err(if !smaller {
            DetectError::WrongGridSize {
                found_cols: w,
                found_rows: h,
                cols,
                rows,
            }
        } else if beyond == Beyond::OutOfView {
            DetectError::PartlyOutOfView {
                found_cols: w,
                found_rows: h,
            }
        } else {
            DetectError::GridTooSmall {
                found_cols: w,
                found_rows: h,
                cols,
                rows,
            }
        });
    }
    // The final refinement's window per grid corner, fitting well inside the squares around it.
    let radius_at = |i: usize, j: usize| {
        let p = pos(i, j);
        let mut nearest = f64::INFINITY;
        for (di, dj) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
            let (ni, nj) = (i as i64 + di, j as i64 + dj);
            if ni >= 0 && nj >= 0 && (ni as usize) < w && (nj as usize) < h {
                nearest = nearest.min((pos(ni as usize, nj as usize) - p).norm());
            }
        }
        (
            window_radius_px(nearest, config.refine_max_radius_px),
            nearest,
        )
    };
    match beyond {
        // Only the outer squares are cut: the board, when every corner can still be refined.
        Beyond::OutOfView
            if (0..h)
                .all(|j| (0..w).all(|i| window_inside(smooth, pos(i, j), radius_at(i, j).0))) => {}
        Beyond::OutOfView => {
            return Err(DetectError::PartlyOutOfView {
                found_cols: w,
                found_rows: h,
            });
        }
        Beyond::Continues(_) => {
            return Err(DetectError::BoardContinues {
                found_cols: w,
                found_rows: h,
            });
        }
        Beyond::Ends => {}
    }
    let ordered = order_grid(smooth, w, h, &pos, cols, rows, config.min_colour_agreement).map_err(
        |e| match e {
            OrderError::Size => DetectError::WrongGridSize {
                found_cols: w,
                found_rows: h,
                cols,
                rows,
            },
            OrderError::Colours { agreement } => DetectError::ColourCheckFailed { agreement },
        },
    )?;
    // Final refinement, the window fitting well inside the squares around each corner.
    let refined: Vec<Option<(Refined, f64)>> = ordered
        .grid_ij
        .par_iter()
        .map(|&(i, j)| {
            let p = pos(i, j);
            let (radius, nearest) = radius_at(i, j);
            let r = refine_corner(
                smooth,
                p,
                radius,
                config.refine_epsilon_px,
                config.refine_max_iterations,
            )?;
            (r.shift_px < 0.25 * nearest).then_some((r, radius))
        })
        .collect();
    let mut corners_px = Vec::with_capacity(refined.len());
    let mut quality = Vec::with_capacity(refined.len());
    for (index, r) in refined.into_iter().enumerate() {
        let (r, radius) = r.ok_or(DetectError::RefinementFailed { index })?;
        corners_px.push(r.position);
        quality.push(CornerQuality {
            residual_px: r.residual_px,
            shift_px: r.shift_px,
            iterations: r.iterations,
            converged: r.converged,
            window_radius_px: radius,
        });
    }
    Ok(BoardDetection {
        cols,
        rows,
        corners_px,
        quality,
        orientation_ambiguous: ordered.orientation_ambiguous,
        rotated_90: ordered.rotated_90,
        colour_agreement: ordered.colour_agreement,
    })
}
