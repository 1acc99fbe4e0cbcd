//! The knobs of the synthetic captures, with documented defaults (the field geometry of
//! paper 001: canopy about 1.7 m high, sensors about 1 m below it, tilted up to 30°; fruit about
//! 60 mm long and 50 mm wide; Livox Mid-70: 70.4° circular field, about 100 000 points/s, 3 s
//! integration, 2 cm range noise).

use serde::{Deserialize, Serialize};

/// The orchard: a pergola-trained kiwifruit canopy seen from below. Scene frame: z up, ground at
/// z = 0, captures along +x from the origin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    /// Half-size of the canopy around the capture path, metres (4.0).
    pub half_extent_m: f64,
    /// Height of the trellis wires (the canopy's underside), metres (1.7).
    pub canopy_height_m: f64,
    /// Leaves sit from this far below to `leaf_layer_above_m` above the wires, metres (0.05).
    pub leaf_layer_below_m: f64,
    /// Thickness of the leaf layer above the wires, metres (0.25).
    pub leaf_layer_above_m: f64,
    /// Leaves per square metre of canopy (70).
    pub leaves_per_m2: f64,
    /// Leaf disc radius range, metres ([0.04, 0.08]).
    pub leaf_radius_m: [f64; 2],
    /// Largest tilt of a leaf from horizontal, degrees (50).
    pub leaf_max_tilt_deg: f64,
    /// Fruit per square metre (12).
    pub fruit_per_m2: f64,
    /// Mean fruit length (the vertical axis), metres (0.060).
    pub fruit_length_m: f64,
    /// Mean fruit width, metres (0.050).
    pub fruit_width_m: f64,
    /// Relative standard deviation of fruit size (0.08).
    pub fruit_size_rel_sd: f64,
    /// Largest tilt of a fruit's long axis from vertical, degrees (12).
    pub fruit_max_tilt_deg: f64,
    /// Calyx disc radius, metres (0.005).
    pub calyx_radius_m: f64,
    /// Branches (canes) per square metre (0.8).
    pub branches_per_m2: f64,
    /// Branch diameter range, metres ([0.010, 0.030]).
    pub branch_diameter_m: [f64; 2],
    /// Branch length range, metres ([0.4, 1.5]).
    pub branch_length_m: [f64; 2],
    /// Spacing of the trellis wires (running along x), metres (0.5).
    pub wire_spacing_m: f64,
    /// Wire diameter range, metres ([0.002, 0.004]).
    pub wire_diameter_m: [f64; 2],
    /// Post grid spacing, metres (3.0: the paper's plant spacing).
    pub post_spacing_m: f64,
    /// Post diameter, metres (0.10).
    pub post_diameter_m: f64,
    /// Height of the left camera, metres (0.7: 1 m below the canopy).
    pub camera_height_m: f64,
    /// Largest tilt of the optical axis from vertical, degrees (30).
    pub camera_max_tilt_deg: f64,
    /// Distance between consecutive captures along x, metres (0.5).
    pub capture_spacing_m: f64,
    /// Wind: sway amplitude of leaves, metres (0.012).
    pub leaf_sway_m: f64,
    /// Wind: sway amplitude of fruit (and their calyxes), metres (0.006).
    pub fruit_sway_m: f64,
    /// Wind: sway frequency range, Hz ([0.4, 1.5]).
    pub sway_freq_hz: [f64; 2],
    /// Sun elevation above the horizon, degrees (55).
    pub sun_elevation_deg: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            half_extent_m: 4.0,
            canopy_height_m: 1.7,
            leaf_layer_below_m: 0.05,
            leaf_layer_above_m: 0.25,
            leaves_per_m2: 70.0,
            leaf_radius_m: [0.04, 0.08],
            leaf_max_tilt_deg: 50.0,
            fruit_per_m2: 12.0,
            fruit_length_m: 0.060,
            fruit_width_m: 0.050,
            fruit_size_rel_sd: 0.08,
            fruit_max_tilt_deg: 12.0,
            calyx_radius_m: 0.005,
            branches_per_m2: 0.8,
            branch_diameter_m: [0.010, 0.030],
            branch_length_m: [0.4, 1.5],
            wire_spacing_m: 0.5,
            wire_diameter_m: [0.002, 0.004],
            post_spacing_m: 3.0,
            post_diameter_m: 0.10,
            camera_height_m: 0.7,
            camera_max_tilt_deg: 30.0,
            capture_spacing_m: 0.5,
            leaf_sway_m: 0.012,
            fruit_sway_m: 0.006,
            sway_freq_hz: [0.4, 1.5],
            sun_elevation_deg: 55.0,
        }
    }
}

/// The flaws of the sensors and the scene that can be switched off one by one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Camera sensor noise and LiDAR range noise.
    pub noise: bool,
    /// LiDAR mixed-pixel returns at depth edges.
    pub tailing: bool,
    /// Leaves and fruit sway during the LiDAR window.
    pub wind: bool,
}

impl Default for Effects {
    fn default() -> Self {
        Self {
            noise: true,
            tailing: true,
            wind: true,
        }
    }
}

/// How the rays of a pixel are placed (anti-aliasing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Supersample {
    /// The pixel centre (weight 1/2) and its four corners (1/8 each), the corners shared with
    /// the neighbouring pixels: about 2 rays per pixel, and the left image's centre rays are
    /// also its truth rays. Needs `blur_px = 0`.
    Quincunx,
    /// `n × n` rays on a regular grid over the pixel (widened by `blur_px`), `n` in 1..=8.
    Grid(u32),
}

/// Camera rendering.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RenderConfig {
    /// Anti-aliasing (quincunx).
    pub supersample: Supersample,
    /// Sensor noise standard deviation, 8-bit levels (2.0), when noise is on.
    pub noise_sigma_dn: f64,
    /// Exposure (gain) of the right camera relative to the left (1.0).
    pub right_exposure_gain: f64,
    /// Blur: the supersampling footprint is widened by this many pixels on each side (0).
    pub blur_px: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            supersample: Supersample::Quincunx,
            noise_sigma_dn: 2.0,
            right_exposure_gain: 1.0,
            blur_px: 0.0,
        }
    }
}

/// The LiDAR, Livox Mid-70-like.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Integration window, seconds (3.0).
    pub window_s: f64,
    /// Point rate, points per second (100 000).
    pub points_per_s: f64,
    /// Full circular field of view, degrees (70.4).
    pub fov_deg: f64,
    /// Range noise standard deviation, metres (0.02).
    pub range_sigma_m: f64,
    /// Beam footprint along its long axis, degrees (0.28: the Mid-70's 0.28° × 0.03° divergence);
    /// the footprint's ends are cast to find edges for tailing.
    pub footprint_deg: f64,
    /// Range jump between the footprint's rays that makes a mixed return, metres (0.05).
    pub tail_min_jump_m: f64,
    /// Nearest return, metres (0.05).
    pub min_range_m: f64,
    /// Farthest return, metres (90).
    pub max_range_m: f64,
    /// Rotation rates of the two prisms, revolutions per second ([121.57, −77.73]: 7294 and
    /// −4664 rpm, of the order published for Livox's prism pair); their ratio is irrational
    /// enough that the rosette does not repeat within a window.
    pub prism_rev_per_s: [f64; 2],
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            window_s: 3.0,
            points_per_s: 100_000.0,
            fov_deg: 70.4,
            range_sigma_m: 0.02,
            footprint_deg: 0.28,
            tail_min_jump_m: 0.05,
            min_range_m: 0.05,
            max_range_m: 90.0,
            prism_rev_per_s: [121.57, -77.73],
        }
    }
}
