//! Plane-to-image homography by the normalised DLT (Hartley & Zisserman, alg. 4.2).

use nalgebra::{DMatrix, Matrix3, Point2, SymmetricEigen};

use super::init_error::CalibInitError;

/// Hartley normalisation: centroid to the origin, mean distance √2. Returns `T` with
/// `p_normalised = T · p`.
fn normalisation(points: &[Point2<f64>]) -> Matrix3<f64> {
    #[allow(clippy::cast_precision_loss)]
    let n = points.len() as f64;
    let (cx, cy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.x / n, y + p.y / n));
    let mean_dist = points
        .iter()
        .map(|p| ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if mean_dist > 0.0 {
        std::f64::consts::SQRT_2 / mean_dist
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

/// Adds `rowᵀ · row` to the normal matrix `m`.
pub(super) fn accumulate_outer(m: &mut DMatrix<f64>, row: &[f64]) {
    for (i, a) in row.iter().enumerate() {
        for (j, b) in row.iter().enumerate() {
            m[(i, j)] += a * b;
        }
    }
}

/// The eigenvector of the smallest eigenvalue of the symmetric `m`, and the ratio of the two
/// smallest eigenvalues to the largest (how well the null space is determined).
pub(super) fn null_vector(m: DMatrix<f64>) -> (Vec<f64>, f64, f64) {
    let eig = SymmetricEigen::new(m);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let largest = eig.eigenvalues[order[order.len() - 1]]
        .abs()
        .max(f64::MIN_POSITIVE);
    let v = eig.eigenvectors.column(order[0]).iter().copied().collect();
    (
        v,
        eig.eigenvalues[order[0]].abs() / largest,
        eig.eigenvalues[order[1]].abs() / largest,
    )
}

/// The homography `H` with `(u, v, 1) ∝ H · (x, y, 1)` from plane points `(x, y)` (board frame,
/// metres) to pixels, normalised so that `H[2][2] = 1` when possible (else `‖H‖ = 1`).
///
/// # Errors
/// [`CalibInitError::TooFewPoints`] below 4 correspondences or when the lists differ in length;
/// [`CalibInitError::Degenerate`] when the points do not determine a homography (collinear).
pub fn homography_from_plane(
    plane: &[Point2<f64>],
    image: &[Point2<f64>],
) -> Result<Matrix3<f64>, CalibInitError> {
    if plane.len() != image.len() || plane.len() < 4 {
        return Err(CalibInitError::TooFewPoints {
            found: plane.len().min(image.len()),
            needed: 4,
        });
    }
    let (tp, ti) = (normalisation(plane), normalisation(image));
    let mut ata = DMatrix::<f64>::zeros(9, 9);
    for (p, q) in plane.iter().zip(image) {
        let a = tp * p.to_homogeneous();
        let b = ti * q.to_homogeneous();
        let (x, y, u, v) = (a.x, a.y, b.x, b.y);
        for row in [
            [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
            [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
        ] {
            accumulate_outer(&mut ata, &row);
        }
    }
    let (h, _, second) = null_vector(ata);
    if second < 1e-14 {
        return Err(CalibInitError::Degenerate {
            reason: "the board points do not span a plane (collinear?)".into(),
        });
    }
    let hn = Matrix3::from_row_slice(&h);
    let Some(ti_inv) = ti.try_inverse() else {
        return Err(CalibInitError::Degenerate {
            reason: "image points are all at one place".into(),
        });
    };
    let mut hm = ti_inv * hn * tp;
    let scale = if hm[(2, 2)].abs() > 1e-12 {
        hm[(2, 2)]
    } else {
        hm.norm()
    };
    hm /= scale;
    Ok(hm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_homography() {
        let h = Matrix3::new(900.0, 30.0, 600.0, -20.0, 880.0, 350.0, 0.05, -0.08, 1.0);
        let plane: Vec<Point2<f64>> = (0..6)
            .flat_map(|r| {
                (0..9).map(move |c| Point2::new(f64::from(c) * 0.025, f64::from(r) * 0.025))
            })
            .collect();
        let image: Vec<Point2<f64>> = plane
            .iter()
            .map(|p| Point2::from_homogeneous(h * p.to_homogeneous()).unwrap())
            .collect();
        let est = homography_from_plane(&plane, &image).unwrap();
        assert!((est - h).abs().max() / h.abs().max() < 1e-9, "{est}");
        let collinear: Vec<Point2<f64>> = (0..6).map(|i| Point2::new(f64::from(i), 0.0)).collect();
        assert!(matches!(
            homography_from_plane(&collinear, &collinear),
            Err(CalibInitError::Degenerate { .. })
        ));
        assert!(matches!(
            homography_from_plane(&plane[..3], &image[..3]),
            Err(CalibInitError::TooFewPoints { .. })
        ));
    }
}
