//! The per-pixel pass of the stereo evaluator, branch-free so that it vectorises.
//!
//! Comparisons of an `f32` error with an `f64` threshold (`(e as f64) > t`, as C promotes) are
//! made in `f32` against the threshold rounded *down* to `f32`, which is exactly equivalent;
//! `(g as f64) < cap` likewise against the cap rounded *up*. Sums run in 8 `f64` lanes in a
//! fixed order, so a frame's figures do not depend on threads.

/// Thresholds held by the kernel; more are refused by the config check.
pub(crate) const MAX_THRESHOLDS: usize = 8;
const LANES: usize = 8;

/// The largest `f32` `x` with `x as f64 <= t`, so `e > x` ⟺ `(e as f64) > t` for `f32` `e`.
pub(crate) fn f32_below(t: f64) -> f32 {
    let x = t as f32;
    if f64::from(x) > t { x.next_down() } else { x }
}

/// The smallest `f32` `x` with `x as f64 >= t`, so `g < x` ⟺ `(g as f64) < t` for `f32` `g`.
pub(crate) fn f32_above(t: f64) -> f32 {
    let x = t as f32;
    if f64::from(x) < t { x.next_up() } else { x }
}

/// Per-frame constants.
pub(crate) struct Kernel {
    pub(crate) cap: f32,
    pub(crate) thresholds: [f32; MAX_THRESHOLDS],
    pub(crate) d1_abs: f32,
    pub(crate) d1_rel: f32,
    /// Score pixels without an original prediction (the devkit fill).
    pub(crate) fill: bool,
}

/// Raw sums of one frame.
#[derive(Default)]
pub(crate) struct Sums {
    pub(crate) valid: u64,
    pub(crate) predicted: u64,
    pub(crate) scored: u64,
    pub(crate) abs_sum: f64,
    pub(crate) sq_sum: f64,
    pub(crate) bad: [u64; MAX_THRESHOLDS],
    pub(crate) d1: u64,
    pub(crate) d1_predicted: u64,
}

#[derive(Default, Clone, Copy)]
struct Lanes {
    valid: [u32; LANES],
    predicted: [u32; LANES],
    scored: [u32; LANES],
    abs: [f64; LANES],
    sq: [f64; LANES],
    bad: [[u32; LANES]; MAX_THRESHOLDS],
    d1: [u32; LANES],
    d1p: [u32; LANES],
}

// Indexed lane loops keep the element-wise shape the vectoriser needs.
#[allow(clippy::needless_range_loop)]
impl Lanes {
    /// One chunk of `LANES` pixels, written as separate element-wise loops so that each one
    /// vectorises.
    #[inline(always)]
    fn chunk<P: Fn(f32) -> bool>(
        &mut self,
        k: &Kernel,
        present: &P,
        g: &[f32; LANES],
        p: &[f32; LANES],
        o: &[f32; LANES],
        m: &[bool; LANES],
    ) {
        let mut valid = [false; LANES];
        let mut has = [false; LANES];
        let mut scored = [false; LANES];
        let mut e = [0.0_f32; LANES];
        let mut rel = [0.0_f32; LANES];
        for l in 0..LANES {
            valid[l] = (g[l] > 0.0) & (g[l] < k.cap) & m[l];
            has[l] = present(o[l]);
            scored[l] = valid[l] & (has[l] | k.fill);
            let err = (g[l] - p[l]).abs();
            e[l] = if scored[l] { err } else { 0.0 };
            rel[l] = e[l] / g[l].abs();
        }
        for l in 0..LANES {
            self.valid[l] += u32::from(valid[l]);
            self.predicted[l] += u32::from(valid[l] & has[l]);
            self.scored[l] += u32::from(scored[l]);
        }
        for l in 0..LANES {
            let e64 = f64::from(e[l]);
            self.abs[l] += e64;
            self.sq[l] += e64 * e64;
        }
        // e is 0 where not scored, and every threshold is ≥ 0 … except a negative one, which is
        // why `scored` stays in the test.
        for (b, &t) in self.bad.iter_mut().zip(&k.thresholds) {
            for l in 0..LANES {
                b[l] += u32::from(scored[l] & (e[l] > t));
            }
        }
        for l in 0..LANES {
            let d1 = scored[l] & (e[l] > k.d1_abs) & (rel[l] > k.d1_rel);
            self.d1[l] += u32::from(d1);
            self.d1p[l] += u32::from(d1 & has[l]);
        }
    }

    /// A partial chunk (the tail of the image), padded with pixels that count nowhere.
    fn tail<P: Fn(f32) -> bool>(
        &mut self,
        k: &Kernel,
        present: &P,
        g: &[f32],
        p: &[f32],
        o: &[f32],
        m: &[bool],
    ) {
        let mut gg = [f32::NAN; LANES];
        let mut pp = [f32::NAN; LANES];
        let mut oo = [f32::NAN; LANES];
        let mut mm = [false; LANES];
        for (d, s) in gg.iter_mut().zip(g) {
            *d = *s;
        }
        for (d, s) in pp.iter_mut().zip(p) {
            *d = *s;
        }
        for (d, s) in oo.iter_mut().zip(o) {
            *d = *s;
        }
        for (d, s) in mm.iter_mut().zip(m) {
            *d = *s;
        }
        self.chunk(k, present, &gg, &pp, &oo, &mm);
    }

    fn drain_into(&self, s: &mut Sums) {
        let sum_u = |a: &[u32; LANES]| a.iter().map(|&v| u64::from(v)).sum::<u64>();
        s.valid += sum_u(&self.valid);
        s.predicted += sum_u(&self.predicted);
        s.scored += sum_u(&self.scored);
        for (t, b) in s.bad.iter_mut().zip(&self.bad) {
            *t += sum_u(b);
        }
        s.d1 += sum_u(&self.d1);
        s.d1_predicted += sum_u(&self.d1p);
        for l in 0..LANES {
            s.abs_sum += self.abs[l];
            s.sq_sum += self.sq[l];
        }
    }
}

/// Counts one frame. `gt`, `pred` (filled or not), `orig` (before any fill) and `mask` have the
/// same length (checked by the caller). `u32` lane counters are drained every 2^20 chunks.
pub(crate) fn run<P: Fn(f32) -> bool>(
    gt: &[f32],
    pred: &[f32],
    orig: &[f32],
    mask: &[bool],
    k: &Kernel,
    present: P,
) -> Sums {
    let mut sums = Sums::default();
    let mut lanes = Lanes::default();
    let mut since_drain = 0_u32;
    let gc = gt.chunks_exact(LANES);
    let pc = pred.chunks_exact(LANES);
    let oc = orig.chunks_exact(LANES);
    let mc = mask.chunks_exact(LANES);
    let tails = (
        gc.remainder(),
        pc.remainder(),
        oc.remainder(),
        mc.remainder(),
    );
    for (((g, p), o), m) in gc.zip(pc).zip(oc).zip(mc) {
        let (Ok(g), Ok(p), Ok(o), Ok(m)) = (
            <&[f32; LANES]>::try_from(g),
            <&[f32; LANES]>::try_from(p),
            <&[f32; LANES]>::try_from(o),
            <&[bool; LANES]>::try_from(m),
        ) else {
            continue; // chunks_exact: never
        };
        lanes.chunk(k, &present, g, p, o, m);
        since_drain += 1;
        if since_drain == 1 << 20 {
            lanes.drain_into(&mut sums);
            lanes = Lanes::default();
            since_drain = 0;
        }
    }
    let (g, p, o, m) = tails;
    if !g.is_empty() {
        lanes.tail(k, &present, g, p, o, m);
    }
    lanes.drain_into(&mut sums);
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounded_thresholds_are_exact() {
        for t in [0.05_f64, 0.5, 3.0, 192.0, 0.1, 1.0 / 3.0] {
            let lo = f32_below(t);
            assert!(f64::from(lo) <= t && f64::from(lo.next_up()) > t);
            let hi = f32_above(t);
            assert!(f64::from(hi) >= t && f64::from(hi.next_down()) < t);
        }
        // 0.05 is not an f32: the f32 nearest to it (just above) must count as > 0.05.
        let near = 0.05_f64 as f32;
        assert!(f64::from(near) > 0.05);
        assert!(near > f32_below(0.05));
    }
}
