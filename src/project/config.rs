//! The projection's settings, with documented defaults.

use serde::{Deserialize, Serialize};

/// How a kept pixel's disparity is estimated from its support points.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceFit {
    /// Mean disparity of the support points.
    #[default]
    Mean,
    /// Least-squares plane in (u, v) through them, evaluated at the pixel centre (the mean
    /// below 6 points or when they do not span a plane).
    Plane,
}

/// Settings of [`super::project_disparity`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ProjectionConfig {
    /// Points nearer than this to the rectified left camera (its z) are dropped, metres.
    /// Default 0.05: the Mid-70's nearest return.
    pub min_depth_m: f64,
    /// Disparities at or above this are dropped and counted, pixels. Default 256: a KITTI
    /// 16-bit PNG stores `d·256` and cannot hold 256 px.
    pub max_disparity_px: f64,
    /// A pixel is occluded when a point within its window is nearer by more than this fraction
    /// of its depth (`z_near < z / (1 + margin)`). Default 0.05: 2.5 σ of the Mid-70's 2 cm
    /// range noise at 1 m, well under the depth step between leaf layers.
    pub occlusion_margin: f64,
    /// The occlusion window's half-size is this many local point spacings (rounded up).
    /// Default 1.5: a gap between foreground points up to three spacings wide is closed.
    pub occlusion_window_spacings: f64,
    /// Smallest occlusion window half-size, pixels. Default 1.
    pub occlusion_min_radius_px: u32,
    /// Largest occlusion window half-size, pixels. Default 6.
    pub occlusion_max_radius_px: u32,
    /// Half-size of the box in which the local point spacing is measured, pixels. Default 4.
    pub spacing_radius_px: u32,
    /// Surface averaging: a kept pixel's disparity is the mean disparity of the points within
    /// this half-size whose depth is within `smooth_margin` of the pixel's; 0 turns it off
    /// (the z-buffer's nearest point alone). Default 2: the Mid-70's 2 cm noise is about
    /// 0.5 px of disparity at 1 m and 640 px width; a mean over a 5 × 5 box cuts it by 2–3×,
    /// and a mean of disparities is exact on planes (disparity is affine on a plane).
    pub smooth_radius_px: u32,
    /// Relative depth band of the points that enter the mean. Default 0.05, as the occlusion
    /// margin: points beyond it belong to another surface.
    pub smooth_margin: f64,
    /// A kept pixel needs at least this many points in its averaging window and depth band,
    /// else it is dropped as an uncorroborated return (a range spike, a tail point, a leaf
    /// that moved). Default 2; 1 turns it off.
    pub min_support_points: u32,
    /// The averaging half-size grows to this many local point spacings where the points are
    /// sparser (never below `smooth_radius_px`): the same number of points, so the same noise,
    /// at any image size. Default 0 (off: `smooth_radius_px` everywhere).
    pub smooth_radius_spacings: f64,
    /// Largest averaging half-size `smooth_radius_spacings` may reach, pixels. Default 6.
    pub smooth_max_radius_px: u32,
    /// The estimator. Default `mean`.
    pub surface_fit: SurfaceFit,
    /// Support points farther than this many robust standard deviations from the first fit
    /// are left out of a second one; 0 turns it off. Default 0.
    pub robust_sigmas: f64,
    /// A pixel whose own nearest point lies farther than this many robust standard deviations
    /// from the fit (and more than `consistency_min_px`) is dropped as inconsistent; 0 turns
    /// it off. Default 0.
    pub consistency_sigmas: f64,
    /// Smallest residual the consistency check acts on, pixels. Default 0.5.
    pub consistency_min_px: f64,
    /// Foreground-edge test: a kept pixel with a point farther by more than `edge_margin`
    /// within this half-size is dropped; 0 turns it off. Default 0.
    pub edge_radius_px: u32,
    /// Foreground-edge test half-size as an angle, milliradians: `round(fx·angle)` pixels
    /// (at most 16), so one setting fits every image size; 0 uses `edge_radius_px`. Default 0.
    /// 6 mrad (the `recommended` dataset preset) is the Mid-70's 4.9 mrad beam divergence
    /// and a little leaf sway: 2 px at 640 px width (rectified fx ≈ 339), 4 px at 1280.
    pub edge_radius_mrad: f64,
    /// Relative depth step of the foreground-edge test. Default 0.05, as the occlusion margin.
    pub edge_margin: f64,
    /// Where a cloud filter ran before the projection, the occlusion test also counts the
    /// returns it dropped (see [`super::project_disparity_behind`]): a filter that removes a
    /// wire's sparse returns must not let the background seen beside it through. Default
    /// false (paper 001's pipeline); the `recommended` dataset preset turns it on.
    pub occlusion_all_returns: bool,
}

impl Default for ProjectionConfig {
    fn default() -> Self {
        Self {
            min_depth_m: 0.05,
            max_disparity_px: 256.0,
            occlusion_margin: 0.05,
            occlusion_window_spacings: 1.5,
            occlusion_min_radius_px: 1,
            occlusion_max_radius_px: 6,
            spacing_radius_px: 4,
            smooth_radius_px: 2,
            smooth_margin: 0.05,
            min_support_points: 2,
            smooth_radius_spacings: 0.0,
            smooth_max_radius_px: 6,
            surface_fit: SurfaceFit::Mean,
            robust_sigmas: 0.0,
            consistency_sigmas: 0.0,
            consistency_min_px: 0.5,
            edge_radius_px: 0,
            edge_radius_mrad: 0.0,
            edge_margin: 0.05,
            occlusion_all_returns: false,
        }
    }
}

impl ProjectionConfig {
    /// Sets the foreground-edge radius from the values given (`None`: not given). An angle
    /// takes precedence over a radius in pixels when both are set, so a radius in pixels given
    /// alone clears the angle: otherwise a preset's or a file's angle would silently override it.
    pub fn set_edge_radius(&mut self, px: Option<u32>, mrad: Option<f64>) {
        if let Some(px) = px {
            self.edge_radius_px = px;
            if mrad.is_none() {
                self.edge_radius_mrad = 0.0;
            }
        }
        if let Some(mrad) = mrad {
            self.edge_radius_mrad = mrad;
        }
    }

    /// The foreground-edge test's half-size in pixels for a rectified focal length `fx_px`:
    /// from `edge_radius_mrad` when it is set, else `edge_radius_px`.
    #[must_use]
    pub fn edge_radius_at(&self, fx_px: f64) -> u32 {
        if self.edge_radius_mrad > 0.0 && fx_px.is_finite() && fx_px > 0.0 {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let r = (fx_px * self.edge_radius_mrad * 1e-3)
                .round()
                .clamp(1.0, 16.0) as u32;
            r
        } else {
            self.edge_radius_px
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`super::ProjectError::BadConfig`] naming the bad value.
    pub fn validate(&self) -> Result<(), super::ProjectError> {
        let bad = |what: &str, v: f64| super::ProjectError::BadConfig {
            reason: format!("{what} is {v}"),
        };
        if !(self.min_depth_m.is_finite() && self.min_depth_m > 0.0) {
            return Err(bad("min_depth_m must be positive; it", self.min_depth_m));
        }
        if self.max_disparity_px.is_nan() || self.max_disparity_px <= 0.0 {
            return Err(bad(
                "max_disparity_px must be positive; it",
                self.max_disparity_px,
            ));
        }
        for (what, v) in [
            ("occlusion_margin", self.occlusion_margin),
            ("smooth_margin", self.smooth_margin),
            ("occlusion_window_spacings", self.occlusion_window_spacings),
            ("smooth_radius_spacings", self.smooth_radius_spacings),
            ("robust_sigmas", self.robust_sigmas),
            ("consistency_sigmas", self.consistency_sigmas),
            ("consistency_min_px", self.consistency_min_px),
            ("edge_margin", self.edge_margin),
            ("edge_radius_mrad", self.edge_radius_mrad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(&format!("{what} must be finite and ≥ 0; it"), v));
            }
        }
        if self.occlusion_min_radius_px > self.occlusion_max_radius_px
            || self.occlusion_max_radius_px > 64
            || self.spacing_radius_px > 64
            || self.smooth_radius_px > 16
            || self.smooth_max_radius_px > 16
            || self.edge_radius_px > 16
        {
            return Err(super::ProjectError::BadConfig {
                reason: format!(
                    "window radii out of range: occlusion {}..={} (≤ 64), spacing {} (≤ 64), smooth {} and max {} (≤ 16), edge {} (≤ 16) px",
                    self.occlusion_min_radius_px,
                    self.occlusion_max_radius_px,
                    self.spacing_radius_px,
                    self.smooth_radius_px,
                    self.smooth_max_radius_px,
                    self.edge_radius_px
                ),
            });
        }
        Ok(())
    }
}
