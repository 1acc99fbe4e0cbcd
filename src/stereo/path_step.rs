//! One step of a semi-global path: the cost of every disparity at a pixel given the path's costs
//! at the previous pixel (Hirschmüller 2008, eq. 13), in loops the compiler vectorises. Path
//! costs are stored as u8 where they fit (census bits + P2 ≤ 254: 16 lanes per SSE2 register,
//! native minimum) and as u16 otherwise; both give the same numbers.

/// A path cost's storage type.
pub(super) trait PathCost: Copy + Ord + Send + Sync + 'static {
    /// Larger than any path cost, so it never wins a minimum; adding P1 saturates.
    const PAD: Self;
    /// The cost of a path that has not started (its start is the recurrence from all zeros).
    const ZERO: Self;
    /// The largest penalty plus matching cost this type holds.
    const MAX_COST: u16;
    /// From a matching cost or a penalty (at most `MAX_COST`).
    fn from_u16(v: u16) -> Self;
    /// Widened for the sum over paths.
    fn widen(self) -> u16;
    /// Saturating sum (the padding plus P1).
    fn sat_add(self, o: Self) -> Self;
    /// Sum that cannot overflow by construction.
    fn add(self, o: Self) -> Self;
    /// Difference that cannot go negative by construction.
    fn sub(self, o: Self) -> Self;
}

/// Implements [`PathCost`] for an unsigned type with its padding value and largest cost.
macro_rules! path_cost {
    ($t:ty, $pad:expr, $max:expr) => {
        impl PathCost for $t {
            const PAD: Self = $pad;
            const ZERO: Self = 0;
            const MAX_COST: u16 = $max;
            #[inline(always)]
            #[allow(clippy::cast_possible_truncation, clippy::unnecessary_cast)] // v ≤ MAX_COST
            fn from_u16(v: u16) -> Self {
                v as $t
            }
            #[inline(always)]
            fn widen(self) -> u16 {
                u16::from(self)
            }
            #[inline(always)]
            fn sat_add(self, o: Self) -> Self {
                self.saturating_add(o)
            }
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                self.wrapping_add(o)
            }
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                self.wrapping_sub(o)
            }
        }
    };
}

path_cost!(u8, u8::MAX, 254);
path_cost!(u16, 0x7FFF, 0x7FFE);

/// The large-jump penalty across the intensity step from `a` to `b`: `P2 · s / (|ΔI| + s)`,
/// never below `P1 + 1` (`s` = 0: constant `P2`).
#[inline(always)]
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

/// The path's costs at the next pixel: `C(d) + min(L(d), L(d ± 1) + P1, min L + P2) − min L`,
/// with `L` the previous pixel's (`prev`, with padding cells at `0` and `n + 1` as `out`,
/// minimum `prev_min`); the new costs are added to `sum` (`ADD`) or written to it. A path starts
/// from a predecessor of zeros with minimum 0: the step then gives `C(d)`. Returns the new
/// minimum. The order `(m − min L) + C` keeps every intermediate within the path's bound.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn step<T: PathCost, const ADD: bool>(
    prev: &[T],
    prev_min: T,
    cost: &[u8],
    p1: T,
    p2: T,
    out: &mut [T],
    sum: &mut [u16],
) -> T {
    let n = cost.len();
    let (same, lower, upper) = (&prev[1..=n], &prev[..n], &prev[2..n + 2]);
    let out = &mut out[1..=n];
    let sum = &mut sum[..n];
    let jump = prev_min.add(p2);
    let mut min = T::PAD;
    for i in 0..n {
        let m = same[i]
            .min(lower[i].sat_add(p1))
            .min(upper[i].sat_add(p1))
            .min(jump);
        let v = m.sub(prev_min).add(T::from_u16(u16::from(cost[i])));
        out[i] = v;
        sum[i] = if ADD { sum[i] + v.widen() } else { v.widen() };
        min = min.min(v);
    }
    min
}

/// The three paths that reach a pixel from the previous row (from the columns left of, at and
/// right of it) in one loop: the recurrence of [`step`] for each, their costs added to `sum` once.
#[inline(always)]
pub(super) fn step3<T: PathCost>(
    prev: [&[T]; 3],
    prev_min: [T; 3],
    cost: &[u8],
    p1: T,
    p2: [T; 3],
    out: [&mut [T]; 3],
    sum: &mut [u16],
) -> [T; 3] {
    let n = cost.len();
    let [a, b, c] = prev;
    let [oa, ob, oc] = out;
    let (a_same, a_lo, a_hi) = (&a[1..=n], &a[..n], &a[2..n + 2]);
    let (b_same, b_lo, b_hi) = (&b[1..=n], &b[..n], &b[2..n + 2]);
    let (c_same, c_lo, c_hi) = (&c[1..=n], &c[..n], &c[2..n + 2]);
    let (oa, ob, oc) = (&mut oa[1..=n], &mut ob[1..=n], &mut oc[1..=n]);
    let sum = &mut sum[..n];
    let [ma0, mb0, mc0] = prev_min;
    let (ja, jb, jc) = (ma0.add(p2[0]), mb0.add(p2[1]), mc0.add(p2[2]));
    let mut min = [T::PAD; 3];
    for i in 0..n {
        let cv = T::from_u16(u16::from(cost[i]));
        let ma = a_same[i]
            .min(a_lo[i].sat_add(p1))
            .min(a_hi[i].sat_add(p1))
            .min(ja);
        let mb = b_same[i]
            .min(b_lo[i].sat_add(p1))
            .min(b_hi[i].sat_add(p1))
            .min(jb);
        let mc = c_same[i]
            .min(c_lo[i].sat_add(p1))
            .min(c_hi[i].sat_add(p1))
            .min(jc);
        let va = ma.sub(ma0).add(cv);
        let vb = mb.sub(mb0).add(cv);
        let vc = mc.sub(mc0).add(cv);
        oa[i] = va;
        ob[i] = vb;
        oc[i] = vc;
        sum[i] += va.widen() + vb.widen() + vc.widen();
        min[0] = min[0].min(va);
        min[1] = min[1].min(vb);
        min[2] = min[2].min(vc);
    }
    min
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step_follows_the_recurrence_in<T: PathCost + std::fmt::Debug>() {
        // prev costs at d = 0..3: 5, 0, 9, 30 (min 0); P1 2, P2 10.
        let t = |v: u16| T::from_u16(v);
        let prev = [T::PAD, t(5), t(0), t(9), t(30), T::PAD];
        let cost = [1u8, 1, 1, 1];
        let mut out = [T::PAD; 6];
        let mut sum = [100u16; 4];
        let m = step::<T, true>(&prev, t(0), &cost, t(2), t(10), &mut out, &mut sum);
        // d0: min(5, PAD, 0+2, 10) = 2 → 3; d1: 0 → 1; d2: min(9, 2, 32, 10) = 2 → 3;
        // d3: min(30, 11, PAD, 10) = 10 → 11.
        assert_eq!(&out[1..5], &[t(3), t(1), t(3), t(11)]);
        assert_eq!(sum, [103, 101, 103, 111]);
        assert_eq!(m, t(1));
        assert_eq!(out[0], T::PAD);
        // From zeros the step is the start: the matching costs themselves.
        let zeros = [T::ZERO; 6];
        let cost = [7u8, 3, 62, 0];
        let m = step::<T, false>(&zeros, T::ZERO, &cost, t(2), t(10), &mut out, &mut sum);
        assert_eq!(sum, [7, 3, 62, 0]);
        assert_eq!(m, t(0));
    }

    #[test]
    fn step_follows_the_recurrence() {
        step_follows_the_recurrence_in::<u8>();
        step_follows_the_recurrence_in::<u16>();
    }

    #[test]
    fn the_fused_step_equals_three_single_steps() {
        let prev: Vec<u16> = (0..34u16).map(|i| (i * 37 % 50) + 5).collect();
        let prevs = [&prev[0..34], &prev[0..34], &prev[0..34]];
        let cost: Vec<u8> = (0..32u8).map(|i| i * 7 % 40).collect();
        let (mut o1, mut o2, mut o3) = (vec![0u16; 34], vec![0u16; 34], vec![0u16; 34]);
        let mut sum3 = vec![5u16; 32];
        let m3 = step3(
            prevs,
            [3, 4, 5],
            &cost,
            6,
            [20, 30, 40],
            [&mut o1, &mut o2, &mut o3],
            &mut sum3,
        );
        let mut sum1 = vec![5u16; 32];
        for (j, o) in [&o1, &o2, &o3].into_iter().enumerate() {
            let mut out = vec![0u16; 34];
            #[allow(clippy::cast_possible_truncation)]
            let m = step::<u16, true>(
                &prev,
                3 + j as u16,
                &cost,
                6,
                20 + 10 * j as u16,
                &mut out,
                &mut sum1,
            );
            assert_eq!(&out[1..33], &o[1..33]);
            assert_eq!(m, m3[j]);
        }
        assert_eq!(sum1, sum3);
    }

    #[test]
    fn p2_halves_at_the_scale_and_stays_above_p1() {
        assert_eq!(adapted_p2(10, 120, 0, 0, 255), 120);
        assert_eq!(adapted_p2(10, 120, 8, 100, 100), 120);
        assert_eq!(adapted_p2(10, 120, 8, 100, 108), 60);
        assert_eq!(adapted_p2(10, 120, 8, 0, 255), 11);
    }
}
