//! One step of a semi-global path: the cost of every disparity at a pixel given the path's costs
//! at the previous pixel (Hirschmüller 2008, eq. 13), in u16 loops the compiler vectorises.

/// Value of the padding cells either side of a path's disparities: larger than any path cost
/// (at most 64 + P2 ≤ 8064) so it never wins a minimum, and small enough that adding P1 cannot
/// overflow.
pub(super) const PAD: u16 = 0x7FFF;

/// The large-jump penalty across the intensity step from `a` to `b`: `P2 · s / (|ΔI| + s)`,
/// never below `P1 + 1` (`s` = 0: constant `P2`).
#[inline]
pub(super) fn adapted_p2(p1: u16, p2: u16, scale: u16, a: u8, b: u8) -> u16 {
    if scale == 0 {
        return p2;
    }
    let di = u32::from(a.abs_diff(b));
    let s = u32::from(scale);
    let v = u32::from(p2) * s / (di + s);
    #[allow(clippy::cast_possible_truncation)] // v ≤ p2
    let v = v as u16;
    v.max(p1 + 1)
}

/// The first pixel of a path: its costs are the matching costs. `out` holds the disparities at
/// `1..=n` (its cells `0` and `n + 1` are padding); `sum` gets them written (`ADD` false) or
/// added. Returns their minimum.
#[inline]
pub(super) fn start<const ADD: bool>(cost: &[u8], out: &mut [u16], sum: &mut [u16]) -> u16 {
    let n = cost.len();
    let out = &mut out[1..=n];
    let sum = &mut sum[..n];
    let mut min = u16::MAX;
    for i in 0..n {
        let v = u16::from(cost[i]);
        out[i] = v;
        sum[i] = if ADD { sum[i] + v } else { v };
        min = min.min(v);
    }
    min
}

/// The path's costs at the next pixel: `C(d) + min(L(d), L(d ± 1) + P1, min L + P2) − min L`,
/// with `L` the previous pixel's (`prev`, padded as `out`, minimum `prev_min`). Returns the new
/// minimum.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn step<const ADD: bool>(
    prev: &[u16],
    prev_min: u16,
    cost: &[u8],
    p1: u16,
    p2: u16,
    out: &mut [u16],
    sum: &mut [u16],
) -> u16 {
    let n = cost.len();
    let (same, lower, upper) = (&prev[1..=n], &prev[..n], &prev[2..n + 2]);
    let out = &mut out[1..=n];
    let sum = &mut sum[..n];
    let jump = prev_min + p2;
    let mut min = u16::MAX;
    for i in 0..n {
        let m = same[i].min(lower[i] + p1).min(upper[i] + p1).min(jump);
        let v = u16::from(cost[i]) + m - prev_min;
        out[i] = v;
        sum[i] = if ADD { sum[i] + v } else { v };
        min = min.min(v);
    }
    min
}

/// The three paths that reach a pixel from the previous row (from the columns left of, at and
/// right of it) in one loop: the recurrence of [`step`] for each, their costs added to `sum` once.
/// A path's start is the recurrence from an all-zero predecessor with minimum 0.
#[inline]
pub(super) fn step3(
    prev: [&[u16]; 3],
    prev_min: [u16; 3],
    cost: &[u8],
    p1: u16,
    p2: [u16; 3],
    out: [&mut [u16]; 3],
    sum: &mut [u16],
) -> [u16; 3] {
    let n = cost.len();
    let [a, b, c] = prev;
    let [oa, ob, oc] = out;
    let (a_same, a_lo, a_hi) = (&a[1..=n], &a[..n], &a[2..n + 2]);
    let (b_same, b_lo, b_hi) = (&b[1..=n], &b[..n], &b[2..n + 2]);
    let (c_same, c_lo, c_hi) = (&c[1..=n], &c[..n], &c[2..n + 2]);
    let (oa, ob, oc) = (&mut oa[1..=n], &mut ob[1..=n], &mut oc[1..=n]);
    let sum = &mut sum[..n];
    let jump = [
        prev_min[0] + p2[0],
        prev_min[1] + p2[1],
        prev_min[2] + p2[2],
    ];
    let mut min = [u16::MAX; 3];
    for i in 0..n {
        let cv = u16::from(cost[i]);
        let ma = a_same[i].min(a_lo[i] + p1).min(a_hi[i] + p1).min(jump[0]);
        let mb = b_same[i].min(b_lo[i] + p1).min(b_hi[i] + p1).min(jump[1]);
        let mc = c_same[i].min(c_lo[i] + p1).min(c_hi[i] + p1).min(jump[2]);
        let (va, vb, vc) = (cv + ma - prev_min[0], cv + mb - prev_min[1], cv + mc - prev_min[2]);
        oa[i] = va;
        ob[i] = vb;
        oc[i] = vc;
        sum[i] += va + vb + vc;
        min[0] = min[0].min(va);
        min[1] = min[1].min(vb);
        min[2] = min[2].min(vc);
    }
    min
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_follows_the_recurrence() {
        // prev costs at d = 0..3: 5, 0, 9, 30 (min 0); P1 2, P2 10.
        let prev = [PAD, 5, 0, 9, 30, PAD];
        let cost = [1u8, 1, 1, 1];
        let mut out = [PAD; 6];
        let mut sum = [100u16; 4];
        let m = step::<true>(&prev, 0, &cost, 2, 10, &mut out, &mut sum);
        // d0: min(5, PAD, 0+2, 10) = 2 → 3; d1: 0 → 1; d2: min(9, 2, 32, 10) = 2 → 3;
        // d3: min(30, 11, PAD, 10) = 10 → 11.
        assert_eq!(&out[1..5], &[3, 1, 3, 11]);
        assert_eq!(sum, [103, 101, 103, 111]);
        assert_eq!(m, 1);
        assert_eq!(out[0], PAD);
    }

    #[test]
    fn p2_halves_at_the_scale_and_stays_above_p1() {
        assert_eq!(adapted_p2(10, 120, 0, 0, 255), 120);
        assert_eq!(adapted_p2(10, 120, 8, 100, 100), 120);
        assert_eq!(adapted_p2(10, 120, 8, 100, 108), 60);
        assert_eq!(adapted_p2(10, 120, 8, 0, 255), 11);
    }
}
