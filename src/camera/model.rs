//! The camera model: image size, pinhole intrinsics and a lens distortion model.

use serde::{Deserialize, Serialize};

/// The lens model's family, named as in `rig.json` (`model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Pinhole with OpenCV's 5-coefficient Brown–Conrady distortion `k1 k2 p1 p2 k3`.
    BrownConrady,
    /// Pinhole with OpenCV's rational model `k1 k2 p1 p2 k3 k4 k5 k6`.
    Rational,
    /// OpenCV's fisheye (Kannala–Brandt) model `k1 k2 k3 k4`.
    Fisheye,
}

impl ModelKind {
    /// The number of distortion coefficients the model takes.
    #[must_use]
    pub fn coefficient_count(self) -> usize {
        match self {
            Self::BrownConrady => 5,
            Self::Rational => 8,
            Self::Fisheye => 4,
        }
    }

    /// The name used in files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::BrownConrady => "brown-conrady",
            Self::Rational => "rational",
            Self::Fisheye => "fisheye",
        }
    }
}

/// Lens distortion, coefficients in OpenCV's order and meaning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distortion {
    /// `k1 k2 p1 p2 k3` (OpenCV's default 5-coefficient model).
    BrownConrady {
        /// Radial coefficients k1, k2, k3.
        k: [f64; 3],
        /// Tangential coefficients p1, p2.
        p: [f64; 2],
    },
    /// `k1 k2 p1 p2 k3 k4 k5 k6` (OpenCV's `CALIB_RATIONAL_MODEL`): radial factor
    /// `(1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)`.
    Rational {
        /// Numerator radial coefficients k1, k2, k3.
        k_num: [f64; 3],
        /// Denominator radial coefficients k4, k5, k6.
        k_den: [f64; 3],
        /// Tangential coefficients p1, p2.
        p: [f64; 2],
    },
    /// OpenCV fisheye: `θd = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)`.
    Fisheye {
        /// k1..k4.
        k: [f64; 4],
    },
}

impl Distortion {
    /// No distortion (Brown–Conrady with all coefficients zero).
    pub const NONE: Self = Self::BrownConrady {
        k: [0.0; 3],
        p: [0.0; 2],
    };

    /// The model family.
    #[must_use]
    pub fn kind(&self) -> ModelKind {
        match self {
            Self::BrownConrady { .. } => ModelKind::BrownConrady,
            Self::Rational { .. } => ModelKind::Rational,
            Self::Fisheye { .. } => ModelKind::Fisheye,
        }
    }

    /// The coefficients in OpenCV's order for the model.
    #[must_use]
    pub fn coefficients(&self) -> Vec<f64> {
        match *self {
            Self::BrownConrady { k, p } => vec![k[0], k[1], p[0], p[1], k[2]],
            Self::Rational { k_num, k_den, p } => {
                vec![
                    k_num[0], k_num[1], p[0], p[1], k_num[2], k_den[0], k_den[1], k_den[2],
                ]
            }
            Self::Fisheye { k } => k.to_vec(),
        }
    }

    /// From a model and its coefficient list in OpenCV's order. Brown–Conrady accepts 4 or 5
    /// coefficients (k3 = 0 when absent) and an 8-coefficient list whose k4..k6 are zero; the
    /// rational model accepts 5 (k4..k6 = 0) to 8. OpenCV's 12- and 14-coefficient extensions
    /// (thin prism, tilt) are refused unless those terms are zero.
    ///
    /// Returns `None` when the list does not fit the model.
    #[must_use]
    pub fn from_coefficients(kind: ModelKind, c: &[f64]) -> Option<Self> {
        if c.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let get = |i: usize| c.get(i).copied().unwrap_or(0.0);
        let extra_zero = |from: usize| c.iter().skip(from).all(|&x| x == 0.0);
        match kind {
            ModelKind::BrownConrady if c.len() >= 4 && extra_zero(5) => Some(Self::BrownConrady {
                k: [get(0), get(1), get(4)],
                p: [get(2), get(3)],
            }),
            ModelKind::Rational if c.len() >= 4 && extra_zero(8) => Some(Self::Rational {
                k_num: [get(0), get(1), get(4)],
                k_den: [get(5), get(6), get(7)],
                p: [get(2), get(3)],
            }),
            ModelKind::Fisheye if c.len() == 4 => Some(Self::Fisheye {
                k: [c[0], c[1], c[2], c[3]],
            }),
            _ => None,
        }
    }

    /// Whether every coefficient is zero.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.coefficients().iter().all(|&x| x == 0.0)
    }
}

/// A calibrated camera: image size, pinhole intrinsics (pixels) and distortion.
///
/// The principal point follows the crate's pixel convention (pixel centres at integers), which is
/// OpenCV's and mrcal's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx_px: f64,
    /// Focal length along y, pixels.
    pub fy_px: f64,
    /// Principal point x, pixels.
    pub cx_px: f64,
    /// Principal point y, pixels.
    pub cy_px: f64,
    /// Lens distortion.
    pub distortion: Distortion,
}

impl CameraModel {
    /// A distortion-free pinhole camera.
    #[must_use]
    pub fn pinhole(
        width: u32,
        height: u32,
        fx_px: f64,
        fy_px: f64,
        cx_px: f64,
        cy_px: f64,
    ) -> Self {
        Self {
            width,
            height,
            fx_px,
            fy_px,
            cx_px,
            cy_px,
            distortion: Distortion::NONE,
        }
    }

    /// The 3×3 camera matrix `K` (OpenCV's `cameraMatrix`, `M1`).
    #[must_use]
    pub fn k_matrix(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::new(
            self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0,
        )
    }

    /// The model family.
    #[must_use]
    pub fn kind(&self) -> ModelKind {
        self.distortion.kind()
    }
}
