//! Bit-for-bit checks of the grouped search against brute force.

use super::*;

/// xorshift in [0, 1).
fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        #[allow(clippy::cast_precision_loss)]
        let v = (s >> 40) as f32 / (1u64 << 24) as f32;
        v
    }
}

/// Clouds that stress the grouped search: a volume, a noisy plane seen by a scanner (density
/// falling with range), dense clusters among sparse outliers (Morton jumps, huge boxes),
/// exact duplicates, and coordinates 1 km from the origin (f32 rounding).
fn clouds() -> Vec<(&'static str, Vec<[f32; 3]>)> {
    let mut r = rng(7);
    let volume: Vec<[f32; 3]> = (0..2500).map(|_| [r(), r(), r()]).collect();
    let plane: Vec<[f32; 3]> = (0..2500)
        .map(|_| {
            let (a, b) = (r() - 0.5, r() - 0.5);
            let range = 1.0 + 20.0 * r() * r();
            [range, a * range, b * range * 0.3 + 0.002 * r()]
        })
        .collect();
    let clusters: Vec<[f32; 3]> = (0..2500)
        .map(|i| {
            if i % 20 == 0 {
                [r() * 50.0 - 25.0, r() * 50.0 - 25.0, r() * 50.0]
            } else {
                let c = (i % 7) as f32 * 3.0;
                [c + 0.05 * r(), 0.05 * r(), c + 0.05 * r()]
            }
        })
        .collect();
    let duplicates: Vec<[f32; 3]> = (0..2000)
        .map(|i| {
            let j = (i / 4) as f32;
            [j * 0.01, (j * 0.37).sin(), 0.0]
        })
        .collect();
    let far: Vec<[f32; 3]> = (0..2500)
        .map(|_| [1000.0 + r(), -800.0 + r(), 3.0 * r()])
        .collect();
    // Runs of exact copies on either side of every k tested (1, 2, 7, 51), 600 no-returns at
    // the origin, all interleaved with scattered points in input order.
    let mut copies: Vec<[f32; 3]> = Vec::new();
    for (n, size) in [1usize, 2, 3, 6, 7, 8, 50, 51, 52, 300, 600]
        .into_iter()
        .enumerate()
    {
        let at = if size == 600 {
            [0.0; 3]
        } else {
            [n as f32 * 0.3, 0.1, 0.2]
        };
        copies.extend(std::iter::repeat_n(at, size));
    }
    let spread = copies.len() * 2;
    for i in 0..spread {
        let at = (i * 7919) % (copies.len() + 1);
        copies.insert(at, [r() * 4.0, r() - 0.5, r()]);
    }
    vec![
        ("copies", copies),
        ("volume", volume),
        ("plane", plane),
        ("clusters", clusters),
        ("duplicates", duplicates),
        ("far", far),
    ]
}

/// The sum (in ascending order), the largest and the count of the k smallest distances,
/// by sorting all of them.
fn brute<D: Dist2>(pts: &[[f32; 3]], k: usize) -> Vec<(f64, f64, usize)>
where
    D::Out: Into<f64>,
{
    pts.iter()
        .map(|p| {
            let mut d: Vec<D::Out> = pts.iter().map(|q| D::dist2(p, q)).collect();
            d.sort_unstable_by(D::cmp);
            d.truncate(k);
            summary::<D>(&d)
        })
        .collect()
}

fn summary<D: Dist2>(d: &[D::Out]) -> (f64, f64, usize)
where
    D::Out: Into<f64>,
{
    let sum = d.iter().fold(0.0, |acc, &v| acc + v.into().sqrt());
    (sum, d.last().map_or(0.0, |&v| v.into()), d.len())
}

#[test]
fn grouped_search_equals_brute_force_bit_for_bit() {
    for (name, pts) in clouds() {
        let subset: Vec<usize> = (0..pts.len()).collect();
        let knn = Knn::new(&pts, &subset).unwrap();
        for k in [1, 2, 7, 51] {
            let got = knn.map_neighbours::<Dist2F64, _>(k, summary::<Dist2F64>);
            assert_eq!(got, brute::<Dist2F64>(&pts, k), "{name} k={k} f64");
            let got = knn.map_neighbours::<Dist2F32, _>(k, summary::<Dist2F32>);
            assert_eq!(got, brute::<Dist2F32>(&pts, k), "{name} k={k} f32");
        }
    }
}

#[test]
fn subsets_and_tiny_clouds() {
    let pts: Vec<[f32; 3]> = (0..40).map(|i| [i as f32, 0.0, 0.0]).collect();
    // Every other point: the neighbours come from the subset only, in subset order.
    let subset: Vec<usize> = (0..40).step_by(2).collect();
    let knn = Knn::new(&pts, &subset).unwrap();
    let got = knn.map_neighbours::<Dist2F64, _>(2, |d| d.get(1).copied().unwrap_or(-1.0));
    assert_eq!(got, vec![4.0; 20]);
    // k above the subset's size is clipped to it.
    let got = knn.map_neighbours::<Dist2F64, _>(100, <[f64]>::len);
    assert_eq!(got, vec![20; 20]);
    let one = Knn::new(&pts, &[3]).unwrap();
    assert_eq!(one.map_neighbours::<Dist2F64, _>(5, <[f64]>::len), vec![1]);
    let none = Knn::new(&pts, &[]).unwrap();
    assert!(
        none.map_neighbours::<Dist2F64, _>(5, <[f64]>::len)
            .is_empty()
    );
}

/// A spinning scan: 16 rings of `per_ring` returns at 5–40 m, a few cm of noise.
fn rings(per_ring: usize) -> Vec<[f32; 3]> {
    let mut r = rng(11);
    (0..16 * per_ring)
        .map(|i| {
            let (ring, step) = (i / per_ring, i % per_ring);
            let elev = -0.3 + 0.02 * ring as f32;
            let az = step as f32 * std::f32::consts::TAU / per_ring as f32;
            let range = 5.0 + 35.0 * (1.0 + (az * 3.0).sin()) * 0.5 + 0.03 * r();
            [range * az.cos(), range * az.sin(), range * elev.sin()]
        })
        .collect()
}

#[test]
fn both_searches_equal_brute_force() {
    let mut all = clouds();
    all.push(("rings", rings(360)));
    for (name, pts) in all {
        let subset: Vec<usize> = (0..pts.len()).collect();
        let knn = Knn::new(&pts, &subset).unwrap();
        for k in [1, 2, 7, 51] {
            for search in [Search::Leaves, Search::PerPoint] {
                let got = knn.map_neighbours_with::<Dist2F64, _>(search, k, summary::<Dist2F64>);
                assert_eq!(
                    got,
                    brute::<Dist2F64>(&pts, k),
                    "{name} k={k} {search:?} f64"
                );
                let got = knn.map_neighbours_with::<Dist2F32, _>(search, k, summary::<Dist2F32>);
                assert_eq!(
                    got,
                    brute::<Dist2F32>(&pts, k),
                    "{name} k={k} {search:?} f32"
                );
            }
        }
    }
}

#[test]
fn many_exact_copies_are_answered_without_reading_them_all() {
    // 60k no-returns kept as points at the origin among scattered returns: a search reading
    // every copy for every copy would take minutes; the answers are k zeros for each copy.
    let mut r = rng(5);
    let mut pts: Vec<[f32; 3]> = vec![[0.0; 3]; 60_000];
    pts.extend((0..3000).map(|_| [r() * 10.0 + 1.0, r() * 10.0, r()]));
    let subset: Vec<usize> = (0..pts.len()).collect();
    let knn = Knn::new(&pts, &subset).unwrap();
    for k in [7, 51] {
        for search in [Search::Leaves, Search::PerPoint] {
            let got = knn.map_neighbours_with::<Dist2F64, _>(search, k, summary::<Dist2F64>);
            assert!(
                got.iter()
                    .take(60_000)
                    .all(|&(sum, last, n)| sum == 0.0 && last == 0.0 && n == k),
                "k={k} {search:?}"
            );
            let scattered: Vec<[f32; 3]> = pts.get(60_000..).unwrap().to_vec();
            // The scattered points' neighbours: brute force over all points.
            for (i, p) in scattered.iter().enumerate().step_by(97) {
                let mut d: Vec<f64> = pts.iter().map(|q| Dist2F64::dist2(p, q)).collect();
                d.sort_unstable_by(f64::total_cmp);
                d.truncate(k);
                assert_eq!(
                    got[60_000 + i],
                    summary::<Dist2F64>(&d),
                    "k={k} {search:?} {i}"
                );
            }
        }
    }
}

mod props {
    use proptest::prelude::*;

    use super::*;

    /// A cloud from a coarse lattice (ties and exact copies are common) stretched per axis
    /// (rings, planes, lines), optionally far from the origin (f32 rounding).
    fn cloud() -> impl Strategy<Value = Vec<[f32; 3]>> {
        (
            prop::collection::vec((0u8..12, 0u8..12, 0u8..4), 1..300),
            (0.001f32..5.0, 0.001f32..5.0, 0.0f32..2.0),
            prop::bool::ANY,
        )
            .prop_map(|(cells, (sx, sy, sz), far)| {
                let base = if far { 500.0 } else { 0.0 };
                cells
                    .into_iter()
                    .map(|(x, y, z)| {
                        [
                            base + f32::from(x) * sx,
                            -base + f32::from(y) * sy,
                            f32::from(z) * sz,
                        ]
                    })
                    .collect()
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]
        #[test]
        fn leaves_and_per_point_equal_brute_force(pts in cloud(), k in 1usize..60) {
            let subset: Vec<usize> = (0..pts.len()).collect();
            let knn = Knn::new(&pts, &subset).unwrap();
            for search in [Search::Leaves, Search::PerPoint] {
                let got = knn.map_neighbours_with::<Dist2F64, _>(search, k, summary::<Dist2F64>);
                prop_assert_eq!(got, brute::<Dist2F64>(&pts, k), "{:?} f64", search);
                let got = knn.map_neighbours_with::<Dist2F32, _>(search, k, summary::<Dist2F32>);
                prop_assert_eq!(got, brute::<Dist2F32>(&pts, k), "{:?} f32", search);
            }
        }
    }
}
