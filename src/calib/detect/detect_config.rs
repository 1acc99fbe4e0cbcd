//! Settings of the checkerboard detector. The defaults serve 8-bit images with squares of about
//! 8 px and more, under blur up to σ ≈ 3 px.

/// Settings of [`super::detect_checkerboard`].
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// Gaussian scales (σ, px) of the saddle response; candidates of all scales are pooled.
    pub response_sigmas_px: Vec<f64>,
    /// Smoothing (σ, px) of the image that the ring test, the colour check and the sub-pixel
    /// refinement read.
    pub smooth_sigma_px: f64,
    /// Least gray-level contrast (max − min around the ring) of a corner candidate.
    pub min_contrast: f32,
    /// Most candidates kept (strongest saddle responses first), bounding the time on
    /// textured images.
    pub max_candidates: usize,
    /// Largest half-size of the refinement window, px (the window also shrinks to fit well
    /// inside a square: 0.4 × the distance to the nearest grid neighbour).
    pub refine_max_radius_px: f64,
    /// Refinement stops when a step moves the corner less than this, px (OpenCV's epsilon).
    pub refine_epsilon_px: f64,
    /// Most refinement iterations.
    pub refine_max_iterations: usize,
    /// Most grid seeds tried.
    pub max_seeds: usize,
    /// Least fraction of the board's squares whose colour must agree with the labelling.
    pub min_colour_agreement: f64,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            response_sigmas_px: vec![1.5, 3.0],
            smooth_sigma_px: 1.0,
            min_contrast: 12.0,
            max_candidates: 4000,
            refine_max_radius_px: 9.0,
            refine_epsilon_px: 0.001,
            refine_max_iterations: 50,
            max_seeds: 40,
            min_colour_agreement: 0.9,
        }
    }
}
