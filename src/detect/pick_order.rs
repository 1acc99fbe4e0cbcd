//! The picking order: which fruit the robot takes first.

/// How fruits are ranked for picking.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PickOrder {
    /// Paper 000 (Eq. 14): the fruit whose centre is nearest the image centre first (the arm
    /// looks along the optical axis, so that fruit needs the least motion).
    ImageCentre,
    /// Nearest the camera first, by apparent size: the largest inscribed radius first (fruits
    /// are about the same size, so the largest in the image is the closest; it also hides the
    /// fewest others once removed), ties the lowest in the image (largest v) first.
    Nearest,
}

/// The rank (0 = picked first) of each fruit given its centre `(u, v)` and inscribed radius,
/// in an image of `width × height` pixels. Equal keys keep the input order.
#[must_use]
pub fn pick_ranks(
    fruits: &[([f64; 2], f64)],
    width: u32,
    height: u32,
    order: PickOrder,
) -> Vec<usize> {
    let (cu, cv) = (
        (f64::from(width) - 1.0) / 2.0,
        (f64::from(height) - 1.0) / 2.0,
    );
    let mut idx: Vec<usize> = (0..fruits.len()).collect();
    idx.sort_by(|&a, &b| {
        let ((ca, ra), (cb, rb)) = (fruits[a], fruits[b]);
        match order {
            PickOrder::ImageCentre => (ca[0] - cu)
                .hypot(ca[1] - cv)
                .total_cmp(&(cb[0] - cu).hypot(cb[1] - cv)),
            PickOrder::Nearest => rb.total_cmp(&ra).then(cb[1].total_cmp(&ca[1])),
        }
    });
    let mut rank = vec![0; fruits.len()];
    for (r, i) in idx.into_iter().enumerate() {
        rank[i] = r;
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_orders() {
        let f = [
            ([10.0, 10.0], 8.0),
            ([50.0, 30.0], 5.0),
            ([90.0, 50.0], 8.0),
        ];
        assert_eq!(
            pick_ranks(&f, 101, 61, PickOrder::ImageCentre),
            vec![1, 0, 2]
        );
        assert_eq!(pick_ranks(&f, 101, 61, PickOrder::Nearest), vec![1, 2, 0]);
    }
}
