//! Stream compaction for the grouped search: a member's in-radius distances (the values at or
//! below a threshold, `f64` for Open3D's rules and `f32` for PCL's) and the listed leaves within its radius, moved to the front of a buffer
//! in their order. With AVX2 they go four at a time: the lanes that pass are packed by one
//! permutation picked by their mask, and the count moves on by the mask's population (a
//! scalar loop takes a load, a compare, a store and an add per value).

/// `all`'s values at or below `t` (`<=`: never a NaN), in order, to the front of `near`,
/// which has room for `all.len()` values; returns how many.
#[inline]
pub(super) fn keep_below_scalar<T: Copy + PartialOrd>(all: &[T], t: T, near: &mut [T]) -> usize {
    let mut len = 0usize;
    for &v in all {
        if let Some(slot) = near.get_mut(len) {
            *slot = v;
        }
        len += usize::from(v <= t);
    }
    len
}

/// [`keep_below_scalar`] with AVX2 where `arch` has it; `near` needs room for `all.len() + 4`
/// values (each group of four is stored whole).
#[inline]
pub(super) fn keep_below_packed<T: Pack4>(
    arch: pulp::Arch,
    all: &[T],
    t: T,
    near: &mut [T],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if let pulp::Arch::V3(v3) = arch {
        return pulp::Simd::vectorize(v3, KeepBelow { v3, all, t, near });
    }
    let _ = arch;
    keep_below_scalar(all, t, near)
}

/// The spans whose squared distance in `d2` (their position's) is at or below `r2`, in
/// order, to the front of `hits`, which has room for `spans.len() + 4`; returns how many.
#[inline]
pub(super) fn keep_spans_within(
    arch: pulp::Arch,
    d2: &[f32],
    r2: f32,
    spans: &[(u32, u32)],
    hits: &mut [(u32, u32)],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if let pulp::Arch::V3(v3) = arch {
        return pulp::Simd::vectorize(
            v3,
            KeepSpans {
                v3,
                d2,
                r2,
                spans,
                hits,
            },
        );
    }
    let _ = arch;
    keep_spans_scalar(d2, r2, spans, hits)
}

#[inline]
fn keep_spans_scalar(d2: &[f32], r2: f32, spans: &[(u32, u32)], hits: &mut [(u32, u32)]) -> usize {
    let mut hit = 0usize;
    for (&d, &span) in d2.iter().zip(spans) {
        if let Some(slot) = hits.get_mut(hit) {
            *slot = span;
        }
        hit += usize::from(d <= r2);
    }
    hit
}

/// The lane indices that move the passing 32-bit lanes of mask `m` to the front, in order.
#[cfg(target_arch = "x86_64")]
const PACK4: [[i32; 4]; 16] = {
    let mut table = [[0i32; 4]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut out, mut lane): (usize, i32) = (0, 0);
        while lane < 4 {
            if (m >> lane) & 1 == 1 {
                table[m][out] = lane;
                out += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    table
};

/// [`PACK4`] for `f64` lanes, as the `f32` lane pairs that hold them.
#[cfg(target_arch = "x86_64")]
const PACK: [[i32; 8]; 16] = {
    let mut table = [[0i32; 8]; 16];
    let mut m = 0;
    while m < 16 {
        let mut out = 0;
        while out < 4 {
            table[m][2 * out] = 2 * PACK4[m][out];
            table[m][2 * out + 1] = 2 * PACK4[m][out] + 1;
            out += 1;
        }
        m += 1;
    }
    table
};

/// Stores a packed group of four at `at` (whole, as the room allows) and returns how many of
/// them passed (mask `m`'s population).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn store_packed<T: Copy>(out: &mut [T], at: usize, packed: &[T; 4], m: usize) -> usize {
    let kept = m.count_ones() as usize;
    if let Some(slot) = out.get_mut(at..at + 4) {
        slot.copy_from_slice(packed);
    } else {
        // Less room than promised: the kept values one by one, as far as they fit.
        for (slot, &v) in out.iter_mut().skip(at).zip(&packed[..kept.min(4)]) {
            *slot = v;
        }
    }
    kept
}

/// A lane type whose groups of four AVX2 compacts (`f64` and `f32` distances).
pub(super) trait Pack4: Copy + PartialOrd {
    /// The values of `four` at or below `t` moved to the front (the rest do not matter), and
    /// the lanes' 4-bit pass mask.
    #[cfg(target_arch = "x86_64")]
    fn pack4(v3: pulp::x86::V3, four: [Self; 4], t: Self) -> ([Self; 4], usize);
}

impl Pack4 for f64 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pack4(v3: pulp::x86::V3, four: [f64; 4], t: f64) -> ([f64; 4], usize) {
        use core::arch::x86_64::{__m256d, __m256i};
        let (avx, avx2) = (v3.avx, v3.avx2);
        let v: __m256d = pulp::bytemuck::cast(four);
        // _CMP_LE_OQ: false on NaN, as `<=`.
        #[allow(clippy::cast_sign_loss)]
        let m = (avx._mm256_movemask_pd(avx._mm256_cmp_pd::<0x12>(v, avx._mm256_set1_pd(t))) & 15)
            as usize;
        let idx: __m256i = pulp::bytemuck::cast(PACK.get(m).copied().unwrap_or_default());
        let packed = avx2._mm256_permutevar8x32_ps(avx._mm256_castpd_ps(v), idx);
        (pulp::bytemuck::cast(avx._mm256_castps_pd(packed)), m)
    }
}

impl Pack4 for f32 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pack4(v3: pulp::x86::V3, four: [f32; 4], t: f32) -> ([f32; 4], usize) {
        use core::arch::x86_64::{__m128, __m128i};
        let (sse, avx) = (v3.sse, v3.avx);
        let v: __m128 = pulp::bytemuck::cast(four);
        // _CMP_LE_OQ: false on NaN, as `<=`.
        #[allow(clippy::cast_sign_loss)]
        let m = (sse._mm_movemask_ps(avx._mm_cmp_ps::<0x12>(v, sse._mm_set1_ps(t))) & 15) as usize;
        let idx: __m128i = pulp::bytemuck::cast(PACK4.get(m).copied().unwrap_or_default());
        (pulp::bytemuck::cast(avx._mm_permutevar_ps(v, idx)), m)
    }
}

/// [`keep_below_scalar`] as AVX2 work: whole groups of four by [`Pack4`], the tail by the
/// scalar loop.
#[cfg(target_arch = "x86_64")]
struct KeepBelow<'a, T> {
    v3: pulp::x86::V3,
    all: &'a [T],
    t: T,
    near: &'a mut [T],
}

#[cfg(target_arch = "x86_64")]
impl<T: Pack4> pulp::WithSimd for KeepBelow<'_, T> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        let Self { v3, all, t, near } = self;
        let mut len = 0usize;
        let fours = all.chunks_exact(4);
        let tail = fours.remainder();
        for four in fours {
            if let Ok(&four) = <&[T; 4]>::try_from(four) {
                let (packed, m) = T::pack4(v3, four, t);
                len += store_packed(near, len, &packed, m);
            }
        }
        len + keep_below_scalar(tail, t, near.get_mut(len..).unwrap_or_default())
    }
}

#[cfg(target_arch = "x86_64")]
struct KeepSpans<'a> {
    v3: pulp::x86::V3,
    d2: &'a [f32],
    r2: f32,
    spans: &'a [(u32, u32)],
    hits: &'a mut [(u32, u32)],
}

#[cfg(target_arch = "x86_64")]
impl pulp::WithSimd for KeepSpans<'_> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        use core::arch::x86_64::{__m128, __m256i};
        let Self {
            v3,
            d2,
            r2,
            spans,
            hits,
        } = self;
        let (sse, avx, avx2) = (v3.sse, v3.avx, v3.avx2);
        let rv = sse._mm_set1_ps(r2);
        let mut hit = 0usize;
        let n = d2.len().min(spans.len());
        let (d_fours, s_fours) = (d2[..n].chunks_exact(4), spans[..n].chunks_exact(4));
        let (d_tail, s_tail) = (d_fours.remainder(), s_fours.remainder());
        for (d, sp) in d_fours.zip(s_fours) {
            let (Ok(&d), Ok(sp)) = (<&[f32; 4]>::try_from(d), <&[(u32, u32); 4]>::try_from(sp))
            else {
                continue;
            };
            let d: __m128 = pulp::bytemuck::cast(d);
            // _CMP_LE_OQ: false on NaN, as `<=`.
            #[allow(clippy::cast_sign_loss)]
            let m = (sse._mm_movemask_ps(avx._mm_cmp_ps::<0x12>(d, rv)) & 15) as usize;
            let Some(&pack) = PACK.get(m) else {
                continue;
            };
            let words = [
                sp[0].0, sp[0].1, sp[1].0, sp[1].1, sp[2].0, sp[2].1, sp[3].0, sp[3].1,
            ];
            let (words, idx): (__m256i, __m256i) =
                (pulp::bytemuck::cast(words), pulp::bytemuck::cast(pack));
            let w: [u32; 8] = pulp::bytemuck::cast(avx2._mm256_permutevar8x32_epi32(words, idx));
            let packed = [(w[0], w[1]), (w[2], w[3]), (w[4], w[5]), (w[6], w[7])];
            hit += store_packed(hits, hit, &packed, m);
        }
        hit + keep_spans_scalar(d_tail, r2, s_tail, hits.get_mut(hit..).unwrap_or_default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_equals_the_scalar_loop() {
        let mut state = 99u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) as f64 / f64::from(1u32 << 31)
        };
        for n in 0..70 {
            // Ties at the threshold, infinities (padding) and zeros (duplicates).
            let all: Vec<f64> = (0..n)
                .map(|i| match i % 7 {
                    0 => 0.5,
                    1 => f64::INFINITY,
                    2 => 0.0,
                    _ => next(),
                })
                .collect();
            for t in [0.0, 0.25, 0.5, 0.75, 1.0, f64::INFINITY] {
                let mut want = vec![0.0; n + 4];
                let k = keep_below_scalar(&all, t, &mut want);
                let mut got = vec![0.0; n + 4];
                let j = keep_below_packed(pulp::Arch::new(), &all, t, &mut got);
                assert_eq!(j, k, "n {n} t {t}");
                assert_eq!(got[..j], want[..k], "n {n} t {t}");
                // Without the promised room the same values still come out.
                let mut tight = vec![0.0; n];
                assert_eq!(keep_below_packed(pulp::Arch::new(), &all, t, &mut tight), k);
                assert_eq!(tight[..k], want[..k], "n {n} t {t}, no room");
                #[allow(clippy::cast_possible_truncation)]
                let (d2, r2): (Vec<f32>, f32) = (all.iter().map(|&v| v as f32).collect(), t as f32);
                let mut want = vec![0.0f32; n + 4];
                let k = keep_below_scalar(&d2, r2, &mut want);
                let mut got = vec![0.0f32; n + 4];
                let j = keep_below_packed(pulp::Arch::new(), &d2, r2, &mut got);
                assert_eq!((j, &got[..j]), (k, &want[..k]), "f32: n {n} t {t}");
                let spans: Vec<(u32, u32)> = (0..n as u32).map(|i| (i, 3 * i + 1)).collect();
                let mut want = vec![(0, 0); n + 4];
                let k = keep_spans_scalar(&d2, r2, &spans, &mut want);
                let mut got = vec![(0, 0); n + 4];
                let j = keep_spans_within(pulp::Arch::new(), &d2, r2, &spans, &mut got);
                assert_eq!(j, k, "spans: n {n} t {t}");
                assert_eq!(got[..j], want[..k], "spans: n {n} t {t}");
            }
        }
    }
}
