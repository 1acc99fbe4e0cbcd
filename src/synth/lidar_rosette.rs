//! The Livox-style non-repetitive rosette: two counter-rotating prisms each deflect the beam by
//! a rotating vector; the beam direction is their sum. With equal deflections the pattern passes
//! through the centre on every petal (the density peak at the centre) and reaches the edge of the
//! circular field; incommensurate rates make it fill the field over time instead of repeating.
//! This first-order (thin-prism) model is also dense at the rim, where the beam turns back;
//! the mid-field is sparsest, as in Livox's published density maps.

use nalgebra::Vector3;

/// The rosette of a field of view (full angle) and two prism rates.
#[derive(Clone, Copy, Debug)]
pub struct Rosette {
    /// Deflection of each prism, radians (a quarter of the full field).
    pub deflection_rad: f64,
    /// Angular rates of the two prisms, rad/s.
    pub omega_rad_s: [f64; 2],
}

impl Rosette {
    /// The rosette filling a circular field of `fov_deg` (full angle).
    #[must_use]
    pub fn new(fov_deg: f64, prism_rev_per_s: [f64; 2]) -> Self {
        Self {
            deflection_rad: fov_deg.to_radians() / 4.0,
            omega_rad_s: prism_rev_per_s.map(|r| r * std::f64::consts::TAU),
        }
    }

    /// The deflection `(δy, δz)` of the beam at time `t_s`, radians: the angle from the
    /// sensor's x axis is `|δ|`.
    #[must_use]
    pub fn deflection(&self, t_s: f64) -> [f64; 2] {
        let (s1, c1) = (self.omega_rad_s[0] * t_s).sin_cos();
        let (s2, c2) = (self.omega_rad_s[1] * t_s).sin_cos();
        [
            self.deflection_rad * (c1 + c2),
            self.deflection_rad * (s1 + s2),
        ]
    }

    /// The unit beam direction in the LiDAR frame (x forward, y left, z up) for a deflection.
    #[must_use]
    pub fn direction(deflection: [f64; 2]) -> Vector3<f64> {
        let theta = deflection[0].hypot(deflection[1]);
        if theta < 1e-12 {
            return Vector3::x();
        }
        let k = theta.sin() / theta;
        Vector3::new(theta.cos(), k * deflection[0], k * deflection[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_the_circular_field_densest_at_the_centre() {
        let r = Rosette::new(70.4, [121.57, -77.73]);
        let half = 35.2f64.to_radians();
        let (mut inner, mut mid) = (0usize, 0usize);
        let mut max_angle = 0.0f64;
        let n = 300_000;
        for i in 0..n {
            let d = Rosette::direction(r.deflection(i as f64 * 1e-5));
            let a = d.x.acos();
            max_angle = max_angle.max(a);
            // Equal areas: the disc r < 0.1·half and the ring 0.5·half < r < √0.26·half.
            if a < 0.1 * half {
                inner += 1;
            } else if a > 0.5 * half && a < 0.26f64.sqrt() * half {
                mid += 1;
            }
        }
        assert!(
            max_angle <= half + 1e-9 && max_angle > half - 1e-3,
            "{max_angle}"
        );
        // Thin-prism model: the ratio is asin(0.1) / (asin(√0.26) − asin(0.5)) ≈ 8.7.
        assert!(inner > 6 * mid, "inner {inner} mid {mid}");
        // Coverage after 3 s: nearly every 1°×1° cell of the field holds a point.
        let mut cells = std::collections::HashSet::new();
        for i in 0..n {
            let d = r.deflection(i as f64 * 1e-5);
            cells.insert((
                (d[0].to_degrees()).floor() as i32,
                (d[1].to_degrees()).floor() as i32,
            ));
        }
        let field_cells = (std::f64::consts::PI * 35.2f64.powi(2)) as usize;
        assert!(
            cells.len() as f64 > 0.95 * field_cells as f64,
            "{} of {field_cells}",
            cells.len()
        );
    }
}
