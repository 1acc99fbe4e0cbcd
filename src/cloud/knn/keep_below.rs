//! Stream compaction for the grouped search: a member's in-radius distances (the values at or
//! below a threshold, `f64` for Open3D's rules and `f32` for PCL's) and the listed leaves
//! within its radius (point ranges keyed by their `f32` box distances), moved to the front of
//! a buffer in their order. With AVX2 they go four at a time: the keys' compare gives a 4-bit
//! mask, one permutation picked by it packs the passing values to the front, and the count
//! moves on by the mask's population (a scalar loop takes a load, a compare, a store and an
//! add per value).

/// The values of `vals` whose key in `keys` (same position) is at or below `t` (`<=`: never
/// a NaN), in order, to the front of `out`; returns how many. `out` needs room for them all,
/// plus 4 for the whole groups of four the AVX2 path (where `arch` has it) stores.
#[inline]
pub(super) fn keep_where<K: Key4, V: Lane4>(
    arch: pulp::Arch,
    keys: &[K],
    t: K,
    vals: &[V],
    out: &mut [V],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if let pulp::Arch::V3(v3) = arch {
        return pulp::Simd::vectorize(
            v3,
            KeepWhere {
                v3,
                keys,
                t,
                vals,
                out,
            },
        );
    }
    let _ = arch;
    keep_where_scalar(keys, t, vals, out)
}

/// [`keep_where`] one value at a time.
#[inline]
fn keep_where_scalar<K: Copy + PartialOrd, V: Copy>(
    keys: &[K],
    t: K,
    vals: &[V],
    out: &mut [V],
) -> usize {
    let mut len = 0usize;
    for (&k, &v) in keys.iter().zip(vals) {
        if let Some(slot) = out.get_mut(len) {
            *slot = v;
        }
        len += usize::from(k <= t);
    }
    len
}

/// A key type whose groups of four AVX2 compares (`f64` and `f32` distances).
pub(crate) trait Key4: Copy + PartialOrd {
    /// The 4-bit mask of the lanes of `four` at or below `t`.
    #[cfg(target_arch = "x86_64")]
    fn mask4(v3: pulp::x86::V3, four: [Self; 4], t: Self) -> usize;
}

/// A value type whose groups of four AVX2 packs (32- and 64-bit lanes).
pub(crate) trait Lane4: Copy {
    /// The lanes of `four` set in mask `m` moved to the front, in order (the rest do not
    /// matter).
    #[cfg(target_arch = "x86_64")]
    fn pack4(v3: pulp::x86::V3, four: [Self; 4], m: usize) -> [Self; 4];
}

impl Key4 for f64 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn mask4(v3: pulp::x86::V3, four: [f64; 4], t: f64) -> usize {
        use core::arch::x86_64::__m256d;
        let avx = v3.avx;
        let v: __m256d = pulp::bytemuck::cast(four);
        // _CMP_LE_OQ: false on NaN, as `<=`.
        #[allow(clippy::cast_sign_loss)]
        let m = (avx._mm256_movemask_pd(avx._mm256_cmp_pd::<0x12>(v, avx._mm256_set1_pd(t))) & 15)
            as usize;
        m
    }
}

impl Key4 for f32 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn mask4(v3: pulp::x86::V3, four: [f32; 4], t: f32) -> usize {
        use core::arch::x86_64::__m128;
        let (sse, avx) = (v3.sse, v3.avx);
        let v: __m128 = pulp::bytemuck::cast(four);
        // _CMP_LE_OQ: false on NaN, as `<=`.
        #[allow(clippy::cast_sign_loss)]
        let m = (sse._mm_movemask_ps(avx._mm_cmp_ps::<0x12>(v, sse._mm_set1_ps(t))) & 15) as usize;
        m
    }
}

impl Lane4 for f32 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pack4(v3: pulp::x86::V3, four: [f32; 4], m: usize) -> [f32; 4] {
        use core::arch::x86_64::{__m128, __m128i};
        let (v, idx): (__m128, __m128i) = (
            pulp::bytemuck::cast(four),
            pulp::bytemuck::cast(PACK4.get(m).copied().unwrap_or_default()),
        );
        pulp::bytemuck::cast(v3.avx._mm_permutevar_ps(v, idx))
    }
}

/// 64-bit lanes, as the pairs of 32-bit lanes that hold them.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pack4_64(v3: pulp::x86::V3, words: [u32; 8], m: usize) -> [u32; 8] {
    use core::arch::x86_64::__m256i;
    let (v, idx): (__m256i, __m256i) = (
        pulp::bytemuck::cast(words),
        pulp::bytemuck::cast(PACK.get(m).copied().unwrap_or_default()),
    );
    pulp::bytemuck::cast(v3.avx2._mm256_permutevar8x32_epi32(v, idx))
}

impl Lane4 for f64 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pack4(v3: pulp::x86::V3, four: [f64; 4], m: usize) -> [f64; 4] {
        pulp::bytemuck::cast(pack4_64(v3, pulp::bytemuck::cast(four), m))
    }
}

impl Lane4 for (u32, u32) {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn pack4(v3: pulp::x86::V3, four: [(u32, u32); 4], m: usize) -> [(u32, u32); 4] {
        let words = [
            four[0].0, four[0].1, four[1].0, four[1].1, four[2].0, four[2].1, four[3].0, four[3].1,
        ];
        let w = pack4_64(v3, words, m);
        [(w[0], w[1]), (w[2], w[3]), (w[4], w[5]), (w[6], w[7])]
    }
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

/// [`PACK4`] for 64-bit lanes, as the 32-bit lane pairs that hold them.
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

/// [`keep_where`] as AVX2 work: whole groups of four by [`Key4`] and [`Lane4`], the tail by
/// the scalar loop.
#[cfg(target_arch = "x86_64")]
struct KeepWhere<'a, K, V> {
    v3: pulp::x86::V3,
    keys: &'a [K],
    t: K,
    vals: &'a [V],
    out: &'a mut [V],
}

#[cfg(target_arch = "x86_64")]
impl<K: Key4, V: Lane4> pulp::WithSimd for KeepWhere<'_, K, V> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        let Self {
            v3,
            keys,
            t,
            vals,
            out,
        } = self;
        let n = keys.len().min(vals.len());
        let ((k_fours, k_tail), (v_fours, v_tail)) =
            (keys[..n].as_chunks::<4>(), vals[..n].as_chunks::<4>());
        let mut len = 0usize;
        for (&k, &v) in k_fours.iter().zip(v_fours) {
            let m = K::mask4(v3, k, t);
            let packed = V::pack4(v3, v, m);
            let kept = m.count_ones() as usize;
            if let Some(slot) = out.get_mut(len..len + 4) {
                slot.copy_from_slice(&packed);
            } else {
                // Less room than promised: the kept values one by one, as far as they fit.
                for (slot, &p) in out.iter_mut().skip(len).zip(&packed[..kept.min(4)]) {
                    *slot = p;
                }
            }
            len += kept;
        }
        len + keep_where_scalar(k_tail, t, v_tail, out.get_mut(len..).unwrap_or_default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_equals_the_scalar_loop() {
        for n in 0..70 {
            // Ties at the threshold, infinities (padding), zeros (duplicates) and values spread
            // over 0..1 in no order.
            let all: Vec<f64> = (0..n)
                .map(|i| match i % 7 {
                    0 => 0.5,
                    1 => f64::INFINITY,
                    2 => 0.0,
                    _ => f64::from((i * 37 % 101) as u32) / 100.0,
                })
                .collect();
            for t in [0.0, 0.25, 0.5, 0.75, 1.0, f64::INFINITY] {
                let mut want = vec![0.0; n + 4];
                let k = keep_where_scalar(&all, t, &all, &mut want);
                let filtered: Vec<f64> = all.iter().copied().filter(|&v| v <= t).collect();
                assert_eq!(want[..k], filtered, "scalar: n {n} t {t}");
                let mut got = vec![0.0; n + 4];
                let j = keep_where(pulp::Arch::new(), &all, t, &all, &mut got);
                assert_eq!(j, k, "n {n} t {t}");
                assert_eq!(got[..j], want[..k], "n {n} t {t}");
                // Without the promised room the same values still come out.
                let mut tight = vec![0.0; n];
                assert_eq!(keep_where(pulp::Arch::new(), &all, t, &all, &mut tight), k);
                assert_eq!(tight[..k], want[..k], "n {n} t {t}, no room");
                #[allow(clippy::cast_possible_truncation)]
                let (d2, r2): (Vec<f32>, f32) = (all.iter().map(|&v| v as f32).collect(), t as f32);
                let mut want = vec![0.0f32; n + 4];
                let k = keep_where_scalar(&d2, r2, &d2, &mut want);
                let mut got = vec![0.0f32; n + 4];
                let j = keep_where(pulp::Arch::new(), &d2, r2, &d2, &mut got);
                assert_eq!((j, &got[..j]), (k, &want[..k]), "f32: n {n} t {t}");
                let spans: Vec<(u32, u32)> = (0..n as u32).map(|i| (i, 3 * i + 1)).collect();
                let mut want = vec![(0, 0); n + 4];
                let k = keep_where_scalar(&d2, r2, &spans, &mut want);
                let mut got = vec![(0, 0); n + 4];
                let j = keep_where(pulp::Arch::new(), &d2, r2, &spans, &mut got);
                assert_eq!(j, k, "spans: n {n} t {t}");
                assert_eq!(got[..j], want[..k], "spans: n {n} t {t}");
            }
        }
    }
}
