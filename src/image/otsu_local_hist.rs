//! The sliding 256-bin histogram of the local Otsu filter and its pruned, exact Otsu scan.
//!
//! Bins are grouped in 16 chunks of 16 bins ([`BINS`]; 8 or 32 bins per chunk ran 26–32 %
//! slower on a real street photo). The counts are stored by bin within chunk (see
//! [`SlidingHistogram`]): an update is one increment, and each pixel's chunk counts and sums are
//! 16 row additions in vector lanes (AVX2 where the CPU has it), which costs less than keeping
//! packed chunk totals up to date at every update (two more read-modify-writes each). Their
//! prefixes over the chunks and the mask of occupied chunks (which lets a run skip its empty
//! end chunks in one step) come from the same vector registers (`otsu_local_chunks`).
//!
//! The Otsu scan (skimage's `_kernel_otsu`, see [`crate::stats::otsu_bin`]) starts its
//! running maximum at the exact `σ` of the previous pixel's threshold (thresholds are
//! spatially coherent, so this is nearly the maximum) and scans that threshold's chunk first,
//! then skips every chunk (the far ones first as runs, halved while they may hold the
//! maximum), and inside the others every bin, whose upper bound on the
//! between-class variance is below the running maximum by a margin far above rounding. Only
//! the survivors go through [`OtsuScan::add`], whose `f64` arithmetic and tie rule are
//! skimage's.

use super::otsu_local_chunks::{Chunks, chunks_of};
use crate::stats::{OtsuScan, count_f64};

/// log2 of the bins per chunk.
const CHUNK_BITS: u32 = 4;
/// Bins per chunk.
pub(super) const BINS: usize = 1 << CHUNK_BITS;
/// Chunks of [`BINS`] bins.
pub(super) const CHUNKS: usize = 256 / BINS;
/// Windows must hold fewer values than this: the chunk sums (at most 15·2^22) fit a `u32`, and
/// every `t` of the scan and of its bounds (at most 2·255·2^44) is an exact integer in an `f64`.
pub(super) const MAX_POP: u64 = 1 << 22;
/// Relative margin of every pruning test: a skipped bin's exact `σ` is below the running
/// maximum by far more than the few ulps of rounding in the bounds and in skimage's `σ`.
const MARGIN: f64 = 1.0 - 1e-9;

/// A 256-bin histogram for windows of < [`MAX_POP`] values, stored by bin within chunk: bin
/// `v = 16·c + b` at `16·b + c` (`v` rotated right by 4 bits), so that the chunk totals are
/// sums of 16 rows of 16 lanes, one lane per chunk.
pub(super) struct SlidingHistogram {
    counts: [u32; 256],
    arch: pulp::Arch,
}

/// A window histogram that slides and gives skimage's threshold and the bimodal test.
pub(super) trait Window {
    /// The key under which value `v` is added and removed (its storage slot).
    fn key(v: u8) -> u8;
    /// Adds the value of key `k`.
    fn add(&mut self, k: u8);
    /// Removes the value of key `k`, added before.
    fn remove(&mut self, k: u8);
    /// Threshold, and whether the window's two classes' means differ by at least `min_gap`
    /// gray levels (a bimodal window); `seed`, the previous pixel's threshold, only guides the
    /// search.
    fn otsu(&self, seed: u8, min_gap: u8) -> (u8, bool);
}

/// A finished scan's threshold, and whether its class gap reaches `min_gap`.
#[inline]
pub(super) fn finish(scan: &OtsuScan, min_gap: u8) -> (u8, bool) {
    (
        u8::try_from(scan.max_i).unwrap_or(u8::MAX),
        scan.gap_at_least(min_gap),
    )
}

/// Prefix state before a run of bins: how many values lie below it and their sum.
#[derive(Clone, Copy, Debug)]
pub(super) struct Prefix {
    pub(super) q: u64,
    pub(super) m: u64,
}

impl SlidingHistogram {
    pub(super) fn new() -> Self {
        Self {
            counts: [0; 256],
            arch: pulp::Arch::new(),
        }
    }

    /// The count of bin `b` of chunk `c`.
    #[inline]
    fn count(&self, c: usize, b: usize) -> u32 {
        self.counts.get(b * CHUNKS + c).copied().unwrap_or(0)
    }

    /// The chunks' prefixes and which chunks hold values. Not inlined: inlined into the row
    /// loop, the filter ran about 20 % slower.
    #[inline(never)]
    fn chunks(&self) -> Chunks {
        chunks_of(self.arch, &self.counts)
    }
}

impl Window for SlidingHistogram {
    #[inline]
    fn key(v: u8) -> u8 {
        v.rotate_right(CHUNK_BITS)
    }

    #[inline]
    fn add(&mut self, k: u8) {
        let c = &mut self.counts[usize::from(k)];
        *c = c.wrapping_add(1);
    }

    /// Removes a value added before (so nothing wraps).
    #[inline]
    fn remove(&mut self, k: u8) {
        let c = &mut self.counts[usize::from(k)];
        *c = c.wrapping_sub(1);
    }

    /// skimage's `_kernel_otsu` threshold of the window, and whether its two class means
    /// differ by at least `min_gap` gray levels. `seed` (any bin; the previous pixel's threshold)
    /// gives the first running maximum: the `σ` of the last occupied bin at or below it.
    #[inline]
    fn otsu(&self, seed: u8, min_gap: u8) -> (u8, bool) {
        let ch = self.chunks();
        let (pop, mu) = (u64::from(ch.q[CHUNKS]), u64::from(ch.m[CHUNKS]));
        if pop == 0 {
            return (0, min_gap == 0);
        }
        let ctx = Ctx::new(pop, mu);
        let mut scan = OtsuScan::new(pop, mu, u64::from(self.count(0, 0)));
        // A `u8` seed's chunk is at most 15: its prefix always exists.
        let sc = usize::from(seed >> CHUNK_BITS);
        let start = Prefix {
            q: u64::from(ch.q[sc]),
            m: u64::from(ch.m[sc]),
        };
        let at_seed = self.advance(start, sc * BINS, usize::from(seed) % BINS + 1);
        // Its state is that of the last occupied bin ≤ seed, a scored bin when that bin is
        // above 0 (m > 0) and not the last (q < pop).
        if at_seed.m > 0 && at_seed.q < pop {
            scan.seed_max(ctx.sigma(at_seed));
        }
        // The seed's chunk first, unconditionally: it most often holds the maximum, which then
        // tightens every other chunk's test.
        if ch.occupied >> sc & 1 != 0 {
            self.scan_chunk(&ctx, &mut scan, sc, start);
        }
        // Then the seed's neighbours one by one, and the chunks beyond them as one run each
        // side (mostly sparse tails, pruned together), halved while their bound reaches the
        // maximum. The order of the visits does not matter (see `OtsuScan::add`'s ties).
        for c in sc.checked_sub(1).into_iter().chain(Some(sc + 1)) {
            if let (Some(lo), Some(hi)) = (ch.at(c), ch.at(c + 1))
                && ch.occupied >> c & 1 != 0
                && ctx.may_reach(lo, hi, c * BINS, c * BINS + BINS - 1, scan.max_sigma())
            {
                self.scan_chunk(&ctx, &mut scan, c, lo);
            }
        }
        self.scan_runs(&ctx, &mut scan, &ch, 0, sc.saturating_sub(1));
        self.scan_runs(&ctx, &mut scan, &ch, (sc + 2).min(CHUNKS), CHUNKS);
        finish(&scan, min_gap)
    }
}

impl SlidingHistogram {
    /// Scores the chunks `lo..hi` (prefixes in `ch`) that may hold a bin above the running
    /// maximum: the run's empty end chunks are dropped (they hold no candidate and loosen the
    /// bound), and a run whose bound reaches the maximum is halved down to single chunks.
    fn scan_runs(&self, ctx: &Ctx, scan: &mut OtsuScan, ch: &Chunks, lo: usize, hi: usize) {
        // The run's occupied chunks, from the first to the last.
        // Only the 16 low bits are chunks, so `c` is clamped to 16 (and the shift stays in
        // range).
        let below = |c: usize| (1u32 << c.min(CHUNKS)) - 1;
        let held = ch.occupied & below(hi) & !below(lo);
        if held == 0 {
            return;
        }
        let (lo, hi) = (
            held.trailing_zeros() as usize,
            (32 - held.leading_zeros()) as usize,
        );
        let (Some(p_lo), Some(p_hi)) = (ch.at(lo), ch.at(hi)) else {
            return;
        };
        if !ctx.may_reach(p_lo, p_hi, lo * BINS, hi * BINS - 1, scan.max_sigma()) {
            return;
        }
        if hi - lo == 1 {
            self.scan_chunk(ctx, scan, lo, p_lo);
        } else {
            let mid = (lo + hi) / 2;
            self.scan_runs(ctx, scan, ch, lo, mid);
            self.scan_runs(ctx, scan, ch, mid, hi);
        }
    }

    /// The prefix `p` before bin `a` moved past `len` bins.
    #[inline]
    fn advance(&self, p: Prefix, a: usize, len: usize) -> Prefix {
        let mut p = p;
        let c = a / BINS;
        for b in 0..len.min(BINS) {
            let n = u64::from(self.count(c, b));
            p.q += n;
            p.m += (a + b) as u64 * n;
        }
        p
    }

    /// Scores chunk `c` (prefix `p` before it): each occupied bin above 0 whose `t²` reaches
    /// the running maximum's `σ·q1·(pop − q1)` goes through [`OtsuScan::add`] (which drops the
    /// last occupied bin); the others are below the maximum by more than rounding.
    #[inline]
    fn scan_chunk(&self, ctx: &Ctx, scan: &mut OtsuScan, c: usize, p: Prefix) {
        let mut p = p;
        let mut reach = scan.max_sigma() * MARGIN;
        for b in 0..BINS {
            let (i, n) = (c * BINS + b, self.count(c, b));
            let before = p;
            p.q += u64::from(n);
            p.m += i as u64 * u64::from(n);
            // The compiler branches on each condition. This CPU predicts them well: a
            // branch-free form (the bound forced to +∞ by bit operations) was no faster. At
            // the last occupied bin (q = pop) both sides are 0, so it passes, and
            // `OtsuScan::add` drops it.
            let candidate = (n != 0) & (i != 0) & (ctx.t(p).powi(2) >= reach * ctx.d(p.q));
            if candidate {
                scan.resume(before.q, before.m);
                let _ = scan.add(i, u64::from(n));
                reach = scan.max_sigma() * MARGIN;
            }
        }
    }
}

/// The window's population and sum, as integers and floats.
struct Ctx {
    pop: u64,
    pop_i: i64,
    mu_i: i64,
    pop_f: f64,
}

impl Ctx {
    fn new(pop: u64, mu: u64) -> Self {
        #[allow(clippy::cast_possible_wrap, clippy::cast_precision_loss)]
        Self {
            pop,
            pop_i: pop as i64,
            mu_i: mu as i64,
            pop_f: count_f64(pop),
        }
    }

    /// skimage's `t = (pop − q1)·mu1 − mu2·q1 = pop·mu1 − mu·q1` (≤ 0), exactly.
    #[inline]
    fn t_exact(&self, p: Prefix) -> i64 {
        #[allow(clippy::cast_possible_wrap)]
        let (q, m) = (p.q as i64, p.m as i64);
        self.pop_i * m - self.mu_i * q
    }

    #[inline]
    fn t(&self, p: Prefix) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let t = self.t_exact(p) as f64;
        t
    }

    #[inline]
    fn d(&self, q: u64) -> f64 {
        let q = count_f64(q);
        q * (self.pop_f - q)
    }

    /// Whether an upper bound on `σ = t²/(q1·(pop − q1))` over the scored bins of
    /// `a..=last`, which hold `hi − lo` values, reaches `sigma` (less the margin).
    ///
    /// Through a bin `i` holding `n`, `−t` grows by `n·(mu − pop·i)`, so at a bin of the run
    /// whose prefix holds `q` values, `−t ≤ u(q) = −t(lo) + (q − lo.q)·(mu − pop·a)` and
    /// `−t ≤ v(q) = −t(hi) + (hi.q − q)·(pop·last − mu)`. Over real `q ∈ [lo.q + 1,
    /// min(hi.q, pop − 1)]`, `u⁺²/(q·(pop − q))` and `v⁺²/(q·(pop − q))` are quasi-convex
    /// (a nonnegative convex function over a concave positive one), so the bound
    /// `min(u, v)⁺²/(q·(pop − q))` is largest at an end or where the lines `u` and `v` cross
    /// (on either side of it, it is one of the two).
    #[inline(always)]
    fn may_reach(&self, lo: Prefix, hi: Prefix, a: usize, last: usize, sigma: f64) -> bool {
        let q_lo = lo.q + 1;
        let q_hi = hi.q.min(self.pop - 1);
        if q_lo > q_hi {
            return false;
        }
        #[allow(clippy::cast_possible_wrap)]
        let (a, last, lo_q, hi_q) = (a as i64, last as i64, lo.q as i64, hi.q as i64);
        #[allow(clippy::cast_possible_wrap)]
        let (q_lo_i, q_hi_i) = (q_lo as i64, q_hi as i64);
        let (u0, us) = (-self.t_exact(lo), self.mu_i - self.pop_i * a);
        let (v0, vs) = (-self.t_exact(hi), self.pop_i * last - self.mu_i);
        let bound = |q: i64| (u0 + (q - lo_q) * us).min(v0 + (hi_q - q) * vs).max(0);
        #[allow(clippy::cast_precision_loss)]
        let reach = |t: i64, q: u64| {
            let t = t as f64;
            t * t >= sigma * self.d(q) * MARGIN
        };
        if reach(bound(q_lo_i), q_lo) || reach(bound(q_hi_i), q_hi) {
            return true;
        }
        // u = v at q·(us + vs) = v0 + hi.q·vs − u0 + lo.q·us, with us + vs = pop·(last − a) > 0
        // (a < last). The crossing q = num / den and the test there are multiplied through by
        // den, without a division; in f64 they are off by far less than the den (1 before the
        // multiplication) added to the bound.
        #[allow(clippy::cast_precision_loss)]
        let (num, den) = ((v0 + hi_q * vs - u0 + lo_q * us) as f64, (us + vs) as f64);
        #[allow(clippy::cast_precision_loss)]
        let (q_lo_f, q_hi_f, lo_f, us_f, u0_f) = (
            count_f64(q_lo),
            count_f64(q_hi),
            count_f64(lo.q),
            us as f64,
            u0 as f64,
        );
        if den <= 0.0 || !(num > q_lo_f * den && num < q_hi_f * den) {
            return false;
        }
        let t = (u0_f * den + (num - lo_f * den) * us_f).max(0.0) + den;
        t * t >= sigma * (num * (self.pop_f * den - num)) * MARGIN
    }

    /// skimage's `σ` at a prefix state (`0 < q < pop`): [`OtsuScan::add`]'s `f64` operations
    /// on the same exact `t`.
    #[inline]
    fn sigma(&self, p: Prefix) -> f64 {
        let t = self.t(p);
        t * t / self.d(p.q)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_rng::Lcg;
    use super::*;
    use crate::stats::otsu_scan;

    /// The pruned scan from every seed equals the full scan of the same histogram.
    fn check(hist: &SlidingHistogram, what: &str) {
        let full: Vec<u64> = (0..=255u8)
            .map(|v| u64::from(hist.counts[usize::from(SlidingHistogram::key(v))]))
            .collect();
        let scan = otsu_scan(&full);
        let threshold = u8::try_from(scan.max_i).unwrap();
        // The gap test at a few sizes, one per seed in turn.
        let gaps = [0, 1, 7, 32, 100, 255];
        for seed in 0..=255u8 {
            let g = gaps[usize::from(seed) % gaps.len()];
            let want = (threshold, scan.gap_at_least(g));
            assert_eq!(hist.otsu(seed, g), want, "{what}, seed {seed}, gap {g}");
        }
    }

    fn of(values: &[u8]) -> SlidingHistogram {
        let mut h = SlidingHistogram::new();
        for &v in values {
            h.add(SlidingHistogram::key(v));
        }
        h
    }

    #[test]
    fn pruned_scan_equals_full_scan_from_every_seed() {
        // Exact ties (symmetric histograms: σ at 1 and at 5 are equal; the first wins).
        check(&of(&[1, 1, 5, 5, 9, 9]), "tie 1/5");
        check(&of(&[0, 0, 100, 100, 200, 200]), "tie 0/100");
        check(&of(&[10, 20, 30, 40, 50, 60, 70, 80]), "ramp");
        // Two levels, extremes, bin 0 and 255, one value, nothing.
        check(&of(&[0, 255]), "0/255");
        check(&of(&[0, 0, 0, 255]), "0/255 unbalanced");
        check(&of(&[0, 9, 9, 9]), "0/9");
        check(&of(&[77; 5]), "uniform");
        check(&of(&[]), "empty");
        check(&of(&[15, 16]), "chunk edge");
        check(&of(&[255, 254]), "top");
        // Sparse and dense pseudo-random histograms, bimodal and unimodal.
        let mut rng = Lcg(7);
        let mut next = |m: u32| rng.below(m);
        for case in 0..300 {
            let n = 1 + next(700);
            let (spread, modes) = (1 + next(80), 1 + next(3));
            let centres: Vec<u32> = (0..modes).map(|_| next(256)).collect();
            let mut h = SlidingHistogram::new();
            for k in 0..n {
                let c = centres[k as usize % centres.len()];
                let v = (c + next(spread)).saturating_sub(spread / 2).min(255);
                h.add(SlidingHistogram::key(u8::try_from(v).unwrap()));
            }
            check(&h, &format!("random {case}"));
        }
        // Removal undoes addition exactly.
        let mut h = of(&[3, 3, 200, 17, 17, 17, 90]);
        h.add(SlidingHistogram::key(250));
        h.add(SlidingHistogram::key(3));
        h.remove(SlidingHistogram::key(250));
        h.remove(SlidingHistogram::key(3));
        h.remove(SlidingHistogram::key(200));
        check(&h, "after removals");
        assert_eq!(h.otsu(0, 32), of(&[3, 3, 17, 17, 17, 90]).otsu(0, 32));
    }
}
