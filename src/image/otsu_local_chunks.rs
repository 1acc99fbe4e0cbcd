//! A local Otsu window's chunks, from its 256 counts (stored by bin within chunk, see
//! `otsu_local_hist`): each chunk's count and value sum as 16 row additions in vector lanes,
//! then their prefixes over the chunks and the mask of occupied chunks, all from the same
//! registers on AVX2 CPUs.

use super::otsu_local_hist::{BINS, CHUNKS, Prefix};

/// The chunks of the counts `counts` (AVX2 where the CPU has it; the same values either way).
#[inline(always)]
pub(super) fn chunks_of(arch: pulp::Arch, counts: &[u32; 256]) -> Chunks {
    #[cfg(target_arch = "x86_64")]
    if let pulp::Arch::V3(v3) = arch {
        return pulp::Simd::vectorize(v3, ChunksV3 { v3, counts });
    }
    let _ = arch;
    chunks_scalar(counts)
}

/// The chunks of a window's histogram, from one pass over its counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Chunks {
    /// How many values lie below chunk `c`, for `c = 0..=CHUNKS` (the last is the population).
    /// Below `MAX_POP`, so a `u32`.
    pub(super) q: [u32; CHUNKS + 1],
    /// Their sum (below 255·`MAX_POP` < 2^30).
    pub(super) m: [u32; CHUNKS + 1],
    /// Bit `c`: chunk `c` holds a value.
    pub(super) occupied: u32,
}

impl Chunks {
    /// The prefix state before chunk `c`.
    #[inline]
    pub(super) fn at(&self, c: usize) -> Option<Prefix> {
        Some(Prefix {
            q: u64::from(*self.q.get(c)?),
            m: u64::from(*self.m.get(c)?),
        })
    }
}

/// Each chunk's count and the sum of its values' offsets in the chunk, from the counts stored
/// by bin within chunk: `Σ_b b·n_b = Σ_{b ≥ 1} (values in bins b..BINS)`, running sums from
/// the top row down.
#[inline(always)]
fn chunk_totals(counts: &[u32; 256]) -> ([u32; CHUNKS], [u32; CHUNKS]) {
    // Fixed-size rows keep both sums in registers (a zip over the flat array compiled to a
    // loop through the stack).
    let (rows, _) = counts.as_chunks::<CHUNKS>();
    let (mut above, mut rel) = ([0u32; CHUNKS], [0u32; CHUNKS]);
    for row in rows.iter().skip(1).rev() {
        for l in 0..CHUNKS {
            above[l] = above[l].wrapping_add(row[l]);
            rel[l] = rel[l].wrapping_add(above[l]);
        }
    }
    if let Some(row) = rows.first() {
        for l in 0..CHUNKS {
            above[l] = above[l].wrapping_add(row[l]);
        }
    }
    (above, rel)
}

/// [`chunks_of`] on any CPU.
#[inline(always)]
fn chunks_scalar(counts: &[u32; 256]) -> Chunks {
    let (count, rel) = chunk_totals(counts);
    let mut ch = Chunks {
        q: [0; CHUNKS + 1],
        m: [0; CHUNKS + 1],
        occupied: 0,
    };
    for (c, (&n, &r)) in count.iter().zip(&rel).enumerate() {
        #[allow(clippy::cast_possible_truncation)]
        let base = (c * BINS) as u32;
        ch.q[c + 1] = ch.q[c].wrapping_add(n);
        ch.m[c + 1] = ch.m[c].wrapping_add(r).wrapping_add(base.wrapping_mul(n));
        ch.occupied |= u32::from(n != 0) << c;
    }
    ch
}

/// [`chunks_of`] in AVX2 lanes: the totals as in [`chunk_totals`], then the
/// prefixes over the 16 chunks by lane shifts (two registers of 8), and the occupied chunks
/// by one compare. Computed one chunk at a time, the prefixes and the mask took 207 more
/// instructions per pixel (cachegrind, a 1242×375 street photo), their values moved through
/// the stack.
#[cfg(target_arch = "x86_64")]
struct ChunksV3<'a> {
    v3: pulp::x86::V3,
    counts: &'a [u32; 256],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for ChunksV3<'_> {
    type Output = Chunks;

    #[inline(always)]
    fn call(self) -> Chunks {
        use core::arch::x86_64::__m256i;
        let (v3, avx, avx2) = (self.v3, self.v3.avx, self.v3.avx2);
        let (count, rel) = chunk_totals(self.counts);
        let (n, r): ([__m256i; 2], [__m256i; 2]) =
            (pulp::bytemuck::cast(count), pulp::bytemuck::cast(rel));
        let base_lo = avx._mm256_setr_epi32(0, 16, 32, 48, 64, 80, 96, 112);
        let base_hi = avx._mm256_setr_epi32(128, 144, 160, 176, 192, 208, 224, 240);
        let sums = [
            avx2._mm256_add_epi32(r[0], avx2._mm256_mullo_epi32(n[0], base_lo)),
            avx2._mm256_add_epi32(r[1], avx2._mm256_mullo_epi32(n[1], base_hi)),
        ];
        let q: [u32; CHUNKS] = pulp::bytemuck::cast(prefix16(v3, n));
        let m: [u32; CHUNKS] = pulp::bytemuck::cast(prefix16(v3, sums));
        let zero = avx._mm256_setzero_si256();
        let empty_lo =
            avx._mm256_movemask_ps(avx._mm256_castsi256_ps(avx2._mm256_cmpeq_epi32(n[0], zero)));
        let empty_hi =
            avx._mm256_movemask_ps(avx._mm256_castsi256_ps(avx2._mm256_cmpeq_epi32(n[1], zero)));
        #[allow(clippy::cast_sign_loss)]
        let occupied = !(empty_lo | empty_hi << 8) as u32 & 0xFFFF;
        let mut ch = Chunks {
            q: [0; CHUNKS + 1],
            m: [0; CHUNKS + 1],
            occupied,
        };
        ch.q[1..].copy_from_slice(&q);
        ch.m[1..].copy_from_slice(&m);
        ch
    }
}

/// Inclusive prefix sums over 16 `u32` lanes held as [low 8, high 8]: within each 128-bit
/// half by byte shifts, the half's last lane carried into the next half, the low register's
/// last lane into the high one. A function, not a closure: closures are not inlined into
/// the target-feature context, and each intrinsic became a call.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefix16(
    v3: pulp::x86::V3,
    x: [core::arch::x86_64::__m256i; 2],
) -> [core::arch::x86_64::__m256i; 2] {
    let (avx, avx2) = (v3.avx, v3.avx2);
    let lo = prefix8(v3, x[0]);
    let carry = avx2._mm256_permutevar8x32_epi32(lo, avx._mm256_set1_epi32(7));
    [lo, avx2._mm256_add_epi32(prefix8(v3, x[1]), carry)]
}

/// Inclusive prefix sums over 8 `u32` lanes (see [`prefix16`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefix8(v3: pulp::x86::V3, x: core::arch::x86_64::__m256i) -> core::arch::x86_64::__m256i {
    let avx2 = v3.avx2;
    let x = avx2._mm256_add_epi32(x, avx2._mm256_slli_si256::<4>(x));
    let x = avx2._mm256_add_epi32(x, avx2._mm256_slli_si256::<8>(x));
    let carry = avx2._mm256_shuffle_epi32::<0xFF>(x);
    avx2._mm256_add_epi32(x, avx2._mm256_permute2x128_si256::<0x08>(carry, carry))
}

#[cfg(test)]
mod tests {
    use super::super::otsu_local_hist::MAX_POP;
    use super::super::test_rng::Lcg;
    use super::*;

    /// Counts stored by bin within chunk: value `v` at `v` rotated right by 4 bits.
    fn slot(v: usize) -> usize {
        usize::from(u8::try_from(v).unwrap().rotate_right(4))
    }

    #[test]
    fn chunk_prefixes_equal_a_plain_sum_on_every_path() {
        let mut rng = Lcg(11);
        for case in 0..200 {
            let mut counts = [0u32; 256];
            // Sparse to dense, with empty chunks, and near the largest window.
            let (n, spread) = (rng.below(5000), 1 + rng.below(256));
            let centre = rng.below(256);
            for _ in 0..n {
                let v = (centre + rng.below(spread))
                    .saturating_sub(spread / 2)
                    .min(255);
                counts[slot(v as usize)] += 1;
            }
            if case == 0 {
                counts = [u32::try_from(MAX_POP / 256 - 1).unwrap(); 256];
            }
            let mut want = Chunks {
                q: [0; CHUNKS + 1],
                m: [0; CHUNKS + 1],
                occupied: 0,
            };
            for v in 0..256usize {
                let (c, n) = (v / BINS, counts[slot(v)]);
                for later in c + 1..=CHUNKS {
                    want.q[later] += n;
                    want.m[later] += u32::try_from(v).unwrap() * n;
                }
                want.occupied |= u32::from(n != 0) << c;
            }
            assert_eq!(chunks_scalar(&counts), want, "scalar, case {case}");
            assert_eq!(
                chunks_of(pulp::Arch::new(), &counts),
                want,
                "dispatched, case {case}"
            );
        }
    }
}
