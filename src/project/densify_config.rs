//! Settings of the surface-aware densification, with documented defaults.

use serde::{Deserialize, Serialize};

use super::ProjectError;

/// Settings of [`super::densify`]: when a Delaunay triangle of the kept pixels is one surface
/// and may be filled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DensifyConfig {
    /// Longest triangle edge in the image as an angle, milliradians (`fx·angle` pixels, so one
    /// setting fits every image size). Default 12: about three point spacings of a 3 s Mid-70
    /// rosette scan after the projection's filters (8 px at 1280 px width, 4 px at 640), so
    /// triangles close the gaps between scan lines but not the gap a leaf's missing returns
    /// leave, where a wire or branch may hide.
    pub max_edge_mrad: f64,
    /// Longest triangle edge in space, metres. Default 0.04: under half a kiwifruit leaf, so
    /// a triangle does not span two leaves that happen to lie at one depth.
    pub max_edge_m: f64,
    /// The vertices' depths must agree within this fraction of the nearest one. Default 0.05,
    /// as the projection's occlusion margin: the depth step between leaf layers, well above
    /// the Mid-70's 2 cm range noise at 1 m.
    pub depth_margin: f64,
    /// Largest angle between the triangle's normal and the line of sight, degrees. Default 75:
    /// beyond it the surface is seen grazing (a leaf edge-on, a fruit's rim) and a plane
    /// through three points says little about the pixels between them.
    pub max_incidence_deg: f64,
    /// A filled pixel passes the projection's occlusion test too: it is dropped when a LiDAR
    /// hit within this radius (an angle, milliradians: `fx·angle` pixels, at least 1) is nearer
    /// than it by more than `depth_margin`. Default 8: about two point spacings (5 px at 1280 px
    /// width), so a wire or branch in front, whose returns lie a few pixels apart along it,
    /// keeps the fill of the surface behind from bridging it between its returns.
    pub foreground_radius_mrad: f64,
}

impl Default for DensifyConfig {
    fn default() -> Self {
        Self {
            max_edge_mrad: 12.0,
            max_edge_m: 0.04,
            depth_margin: 0.05,
            max_incidence_deg: 75.0,
            foreground_radius_mrad: 8.0,
        }
    }
}

impl DensifyConfig {
    /// The longest edge in pixels for a rectified focal length `fx_px`.
    #[must_use]
    pub fn max_edge_px(&self, fx_px: f64) -> f64 {
        fx_px * self.max_edge_mrad * 1e-3
    }

    /// The foreground test's radius in pixels for a rectified focal length `fx_px` (1 to 32).
    #[must_use]
    pub fn foreground_radius_px(&self, fx_px: f64) -> usize {
        // Clamped to 1..=32, so the cast is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let r = (fx_px * self.foreground_radius_mrad * 1e-3)
            .round()
            .clamp(1.0, 32.0) as usize;
        r
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`ProjectError::BadConfig`] naming the bad value.
    pub fn validate(&self) -> Result<(), ProjectError> {
        for (what, v, hi) in [
            ("max_edge_mrad", self.max_edge_mrad, 200.0),
            ("max_edge_m", self.max_edge_m, 10.0),
            ("depth_margin", self.depth_margin, 1.0),
            ("max_incidence_deg", self.max_incidence_deg, 90.0),
            ("foreground_radius_mrad", self.foreground_radius_mrad, 50.0),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= hi) {
                return Err(ProjectError::BadConfig {
                    reason: format!("densify {what} is {v}; it must be in (0, {hi}]"),
                });
            }
        }
        Ok(())
    }
}
