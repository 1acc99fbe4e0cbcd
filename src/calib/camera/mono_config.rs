//! Settings of mono and stereo calibration: the lens model, which parameters are held, the
//! outlier rule and the solver's limits.

use crate::camera::ModelKind;

/// Parameters held fixed during refinement (OpenCV's `CALIB_FIX_*` flags).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CalibFixes {
    /// `fy = a · fx` with this `a` (OpenCV's `CALIB_FIX_ASPECT_RATIO`; 1 for square pixels).
    pub fy_over_fx: Option<f64>,
    /// Tangential `p1 = p2 = 0` (`CALIB_ZERO_TANGENT_DIST`; no effect on fisheye).
    pub zero_tangential: bool,
    /// `k3` held at 0 (`CALIB_FIX_K3`; for fisheye the third coefficient).
    pub fix_k3: bool,
    /// The principal point held at the image centre (`CALIB_FIX_PRINCIPAL_POINT`).
    pub fix_principal_point: bool,
    /// Every intrinsic held at its start (stereo with `--fix-intrinsics`: the mono results).
    pub fix_intrinsics: bool,
}

/// How a calibration is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibConfig {
    /// The lens model (Brown–Conrady 5 by default).
    pub model: ModelKind,
    /// Parameters held fixed.
    pub fixes: CalibFixes,
    /// Corners whose residual norm exceeds `k · σ` are dropped and the fit repeated; `σ` is the
    /// per-coordinate noise estimated robustly (median residual norm / √(2 ln 2), the Rayleigh
    /// median). `None` keeps every corner. Default 5 (a Gaussian corner passes with
    /// probability 1 − e^(−k²/2) = 1 − 4e-6).
    pub outlier_k_sigma: Option<f64>,
    /// At most this many drop-and-refit rounds (default 5).
    pub max_outlier_rounds: usize,
    /// Levenberg–Marquardt iteration limit per fit (default 100).
    pub max_iterations: usize,
}

impl Default for CalibConfig {
    fn default() -> Self {
        Self {
            model: ModelKind::BrownConrady,
            fixes: CalibFixes::default(),
            outlier_k_sigma: Some(5.0),
            max_outlier_rounds: 5,
            max_iterations: 100,
        }
    }
}

impl CalibFixes {
    /// Indices (within one camera's `fx fy cx cy coefficients…` block) held fixed by these flags.
    #[must_use]
    pub fn fixed_intrinsics(&self, kind: ModelKind) -> Vec<usize> {
        let n = 4 + kind.coefficient_count();
        if self.fix_intrinsics {
            return (0..n).collect();
        }
        let mut fixed = Vec::new();
        if self.fy_over_fx.is_some() {
            fixed.push(1);
        }
        if self.fix_principal_point {
            fixed.extend([2, 3]);
        }
        let fisheye = kind == ModelKind::Fisheye;
        if self.zero_tangential && !fisheye {
            fixed.extend([6, 7]);
        }
        if self.fix_k3 {
            fixed.push(if fisheye { 6 } else { 8 });
        }
        fixed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_map_to_opencv_coefficient_positions() {
        let f = CalibFixes {
            fy_over_fx: Some(1.0),
            zero_tangential: true,
            fix_k3: true,
            fix_principal_point: true,
            fix_intrinsics: false,
        };
        assert_eq!(
            f.fixed_intrinsics(ModelKind::BrownConrady),
            vec![1, 2, 3, 6, 7, 8]
        );
        assert_eq!(f.fixed_intrinsics(ModelKind::Fisheye), vec![1, 2, 3, 6]);
        let all = CalibFixes {
            fix_intrinsics: true,
            ..CalibFixes::default()
        };
        assert_eq!(all.fixed_intrinsics(ModelKind::Rational).len(), 12);
    }
}
