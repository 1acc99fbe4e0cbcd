//! LZF (liblzf's format), as PCL uses it for `DATA binary_compressed` PCD files.
//!
//! Format: a sequence of chunks, each opened by a control byte `c`:
//! - `c < 32`: a literal run of `c + 1` bytes follows;
//! - otherwise a back reference: length `(c >> 5) + 2`, where a length field of 7 is extended by
//!   the next byte (`7 + byte + 2`), then one byte `o`; the copy starts
//!   `((c & 31) << 8) + o + 1` bytes back in the output and may overlap what it writes.
//!
//! The compressor is PCL's `pcl::lzfCompress` (liblzf 3.x with a 2^13-slot hash table, greedy
//! matching), so its output is byte-identical to PCL's and deterministic. Hand-written rather
//! than a crate: `lzf` 1.0 is deprecated by its author and `lzf-rust` 0.1 is new and unproven,
//! while the codec is about a hundred lines and the decompressor must be strictly bounds-checked.

/// LZF data cannot be decompressed to the expected size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LzfError {
    /// A chunk runs past the end of the compressed data.
    #[error("compressed data ends inside a chunk at compressed byte {at}")]
    Truncated {
        /// Offset of the chunk's control byte.
        at: usize,
    },
    /// A back reference points before the start of the output.
    #[error(
        "back reference at compressed byte {at} reaches {distance} bytes back but only {produced} bytes have been decompressed"
    )]
    BadReference {
        /// Offset of the chunk's control byte.
        at: usize,
        /// How far back it reaches.
        distance: usize,
        /// Output bytes so far.
        produced: usize,
    },
    /// The data decompresses to more or fewer bytes than expected.
    #[error("data decompresses to {produced} bytes, expected {expected}")]
    WrongSize {
        /// Bytes produced (at least, when it overran).
        produced: usize,
        /// Bytes expected.
        expected: usize,
    },
}

/// The most bytes `compressed_len` bytes of LZF can decompress to: a 3-byte back reference
/// yields at most 264 bytes.
#[must_use]
pub fn max_decompressed_len(compressed_len: usize) -> usize {
    compressed_len.saturating_mul(88)
}

/// Decompresses `input`, which must yield exactly `expected_len` bytes.
///
/// The caller bounds `expected_len` (it is allocated up front); anything above
/// [`max_decompressed_len`] is refused without allocating.
///
/// # Errors
/// [`LzfError`] for truncated chunks, references before the start, or a size other than
/// `expected_len`.
pub fn decompress(input: &[u8], expected_len: usize) -> Result<Vec<u8>, LzfError> {
    if expected_len > max_decompressed_len(input.len()) {
        return Err(LzfError::WrongSize {
            produced: max_decompressed_len(input.len()),
            expected: expected_len,
        });
    }
    let mut out: Vec<u8> = Vec::with_capacity(expected_len);
    let overrun = |produced| LzfError::WrongSize {
        produced,
        expected: expected_len,
    };
    let mut ip = 0;
    while let Some(&ctrl) = input.get(ip) {
        let at = ip;
        ip += 1;
        let ctrl = usize::from(ctrl);
        if ctrl < 32 {
            let run = ctrl + 1;
            let lit = input.get(ip..ip + run).ok_or(LzfError::Truncated { at })?;
            if out.len() + run > expected_len {
                return Err(overrun(out.len() + run));
            }
            out.extend_from_slice(lit);
            ip += run;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += usize::from(*input.get(ip).ok_or(LzfError::Truncated { at })?);
                ip += 1;
            }
            let low = usize::from(*input.get(ip).ok_or(LzfError::Truncated { at })?);
            ip += 1;
            let len = len + 2;
            let distance = ((ctrl & 0x1f) << 8) + low + 1;
            if distance > out.len() {
                return Err(LzfError::BadReference {
                    at,
                    distance,
                    produced: out.len(),
                });
            }
            if out.len() + len > expected_len {
                return Err(overrun(out.len() + len));
            }
            let start = out.len() - distance;
            if distance >= len {
                out.extend_from_within(start..start + len);
            } else {
                // Overlapping copy: each byte may be one this reference just wrote.
                for k in start..start + len {
                    let b = out.get(k).copied().unwrap_or_default();
                    out.push(b);
                }
            }
        }
    }
    if out.len() == expected_len {
        Ok(out)
    } else {
        Err(LzfError::WrongSize {
            produced: out.len(),
            expected: expected_len,
        })
    }
}

const HLOG: u32 = 13;
const HSIZE: usize = 1 << HLOG;
const MAX_LIT: usize = 1 << 5;
const MAX_OFF: usize = 1 << 13;
const MAX_REF: usize = (1 << 8) + (1 << 3);

/// PCL's hash of the three bytes ending at the current position (`IDX` in lzf.cpp).
fn hash_slot(h: u32) -> usize {
    ((h >> (3 * 8 - HLOG)).wrapping_sub(h) & (HSIZE as u32 - 1)) as usize
}

/// Compresses `input` exactly as PCL's `lzfCompress` does (empty input gives empty output).
#[must_use]
pub fn compress(input: &[u8]) -> Vec<u8> {
    let n = input.len();
    let mut out = Vec::with_capacity(n + n / MAX_LIT + 8);
    if n == 0 {
        return out;
    }
    let mut htab = vec![0_u32; HSIZE];
    // `out[lit_ctrl]` is the control byte of the literal run being built, `lit` its length.
    let mut lit = 0_usize;
    out.push(0);
    let mut ip = 0_usize;
    if n >= 3 {
        let byte = |i: usize| u32::from(input[i]);
        let mut hval = (byte(0) << 8) | byte(1);
        while ip < n - 2 {
            hval = (hval << 8) | byte(ip + 2);
            let slot = hash_slot(hval);
            let r = htab[slot] as usize;
            htab[slot] = ip as u32;
            if r < ip
                && ip - r - 1 < MAX_OFF
                && r > 0
                && input[r + 2] == input[ip + 2]
                && input[r] == input[ip]
                && input[r + 1] == input[ip + 1]
            {
                let off = ip - r - 1;
                let maxlen = (n - ip - 2).min(MAX_REF);
                // Close the literal run, or drop its control byte when it is empty.
                let ctrl = out.len() - lit - 1;
                out[ctrl] = (lit as u8).wrapping_sub(1);
                if lit == 0 {
                    out.pop();
                }
                // liblzf's match extension, unrolled by 16 as in the original; the unrolled
                // part may run past `maxlen` by two bytes, which stays in bounds and is kept for
                // byte-identical output.
                let mut len = 2_usize;
                let mut done = false;
                if maxlen > 16 {
                    for _ in 0..16 {
                        len += 1;
                        if input[r + len] != input[ip + len] {
                            done = true;
                            break;
                        }
                    }
                }
                if !done {
                    loop {
                        len += 1;
                        if !(len < maxlen && input[r + len] == input[ip + len]) {
                            break;
                        }
                    }
                }
                let len = len - 2; // octets - 2, as encoded
                ip += 1;
                if len < 7 {
                    out.push(((off >> 8) + (len << 5)) as u8);
                } else {
                    out.push(((off >> 8) + (7 << 5)) as u8);
                    out.push((len - 7) as u8);
                }
                out.push(off as u8);
                lit = 0;
                out.push(0);
                ip += len + 1;
                if ip >= n - 2 {
                    break;
                }
                ip -= 1;
                hval = (byte(ip) << 8) | byte(ip + 1);
                hval = (hval << 8) | byte(ip + 2);
                htab[hash_slot(hval)] = ip as u32;
                ip += 1;
            } else {
                lit += 1;
                out.push(input[ip]);
                ip += 1;
                if lit == MAX_LIT {
                    let ctrl = out.len() - lit - 1;
                    out[ctrl] = (MAX_LIT - 1) as u8;
                    lit = 0;
                    out.push(0);
                }
            }
        }
    }
    while ip < n {
        lit += 1;
        out.push(input[ip]);
        ip += 1;
        if lit == MAX_LIT {
            let ctrl = out.len() - lit - 1;
            out[ctrl] = (MAX_LIT - 1) as u8;
            lit = 0;
            out.push(0);
        }
    }
    let ctrl = out.len() - lit - 1;
    out[ctrl] = (lit as u8).wrapping_sub(1);
    if lit == 0 {
        out.pop();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    #[test]
    fn decodes_liblzf_output() {
        // python-lzf 0.2.6 (liblzf 3.6): lzf.compress(b"abcabcabcabcabcabc" * 10).
        let c = hex("0361626361e0a502016263");
        assert_eq!(
            decompress(&c, 180).unwrap(),
            b"abcabcabcabcabcabc".repeat(10)
        );
    }

    #[test]
    fn small_inputs_are_literal_runs() {
        assert_eq!(compress(b""), b"");
        assert_eq!(compress(b"a"), b"\x00a");
        assert_eq!(compress(b"ab"), b"\x01ab");
        assert_eq!(compress(b"abc"), b"\x02abc");
        assert_eq!(decompress(b"", 0).unwrap(), b"");
        // A 40-byte literal needs two runs: 32 + 8.
        let data: Vec<u8> = (0..40).map(|i| (i * 37 % 251) as u8).collect();
        let c = compress(&data);
        assert_eq!(c.len(), 42);
        assert_eq!((c[0], c[33]), (31, 7));
    }

    #[test]
    fn long_runs_compress_and_use_extended_lengths() {
        let data = vec![7_u8; 100_000];
        let c = compress(&data);
        assert!(c.len() < 1200, "{}", c.len());
        assert_eq!(decompress(&c, data.len()).unwrap(), data);
    }

    #[test]
    fn corrupt_input_is_an_error() {
        // A reference with nothing decompressed yet.
        assert!(matches!(
            decompress(&[0x20, 0x00], 3),
            Err(LzfError::BadReference { distance: 1, .. })
        ));
        // A literal run cut short.
        assert_eq!(
            decompress(&[0x05, 1, 2], 6),
            Err(LzfError::Truncated { at: 0 })
        );
        // A long reference missing its length byte.
        assert!(decompress(&[0x00, 9, 0xe0], 20).is_err());
        // Output longer or shorter than expected.
        assert!(matches!(
            decompress(&[0x02, 1, 2, 3], 2),
            Err(LzfError::WrongSize { .. })
        ));
        assert!(matches!(
            decompress(&[0x02, 1, 2, 3], 4),
            Err(LzfError::WrongSize { produced: 3, .. })
        ));
        // An absurd claimed size is refused before allocating.
        assert!(decompress(&[0x00, 1], usize::MAX).is_err());
    }

    /// Deterministic inputs of every kind the compressor meets: random, runs, float planes.
    fn corpus() -> Vec<Vec<u8>> {
        let mut v = Vec::new();
        let mut s = 0x2545_f491_u32;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s
        };
        for len in [1, 2, 3, 4, 5, 17, 18, 19, 20, 33, 100, 1000, 5000, 70000] {
            v.push((0..len).map(|_| rnd() as u8).collect());
            v.push((0..len).map(|_| (rnd() % 3) as u8).collect());
            v.push((0..len).map(|i| (i / 7) as u8).collect());
            v.push(vec![9; len]);
            let floats: Vec<u8> = (0..len)
                .flat_map(|i| ((i as f32) * 0.01 + (rnd() % 4) as f32).to_le_bytes())
                .collect();
            v.push(floats);
        }
        v
    }

    /// Our compressor against PCL's `lzfCompress`: with LZF_DUMP_DIR set, writes `k.in` and our
    /// `k.lzf` there for an external harness built from PCL's io/src/lzf.cpp to compare.
    #[test]
    #[ignore = "writes files for an external comparison with PCL"]
    fn dump_corpus_for_pcl_comparison() {
        let Some(dir) = std::env::var_os("LZF_DUMP_DIR") else {
            return;
        };
        let dir = std::path::PathBuf::from(dir);
        for (k, input) in corpus().iter().enumerate() {
            std::fs::write(dir.join(format!("{k}.in")), input).unwrap();
            std::fs::write(dir.join(format!("{k}.lzf")), compress(input)).unwrap();
        }
    }

    #[test]
    fn corpus_round_trips() {
        for input in corpus() {
            assert_eq!(decompress(&compress(&input), input.len()).unwrap(), input);
        }
    }

    proptest! {
        #[test]
        fn round_trip_random(data in proptest::collection::vec(any::<u8>(), 0..3000)) {
            let c = compress(&data);
            prop_assert_eq!(decompress(&c, data.len()).unwrap(), data);
        }

        #[test]
        fn round_trip_repetitive(
            unit in proptest::collection::vec(0_u8..4, 1..40),
            reps in 1_usize..400,
            noise in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..20),
        ) {
            let mut data = unit.repeat(reps);
            for (i, b) in noise {
                if !data.is_empty() {
                    let k = i % data.len();
                    data[k] = b;
                }
            }
            let c = compress(&data);
            prop_assert_eq!(decompress(&c, data.len()).unwrap(), data);
        }

        #[test]
        fn garbage_never_panics(data in proptest::collection::vec(any::<u8>(), 0..200), len in 0_usize..5000) {
            let _ = decompress(&data, len);
        }
    }
}
