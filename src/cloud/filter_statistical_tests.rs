use super::*;

fn line(xs: &[f32]) -> Vec<[f32; 3]> {
    xs.iter().map(|&x| [x, 1.0, 0.0]).collect()
}

fn params(k: usize, std_mul: f64, semantics: SorSemantics) -> SorParams {
    SorParams {
        k,
        std_mul,
        passes: 1,
        semantics,
    }
}

/// A seeded cloud: a unit cube of points plus far outliers.
pub(crate) fn seeded_cloud(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut s = seed;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        #[allow(clippy::cast_precision_loss)]
        let v = (s >> 40) as f32 / (1u64 << 24) as f32;
        v
    };
    (0..n)
        .map(|i| {
            let p = [next(), next(), next()];
            if i % 50 == 0 {
                p.map(|c| 5.0 * c + 3.0)
            } else {
                p
            }
        })
        .collect()
}

#[test]
fn pcl_hand_computed_line() {
    // k = 1: d = nearest-neighbour distance = [1, 1, 1, 1, 7]; μ = 2.2,
    // σ = √((4·1.2² + 4.8²)/4) = √7.2 = 2.6833; α = 1: t = 4.8833 removes x = 10 only.
    let xyz = line(&[0.0, 1.0, 2.0, 3.0, 10.0]);
    let out = statistical_outlier_removal(&xyz, &params(1, 1.0, SorSemantics::Pcl)).unwrap();
    assert_eq!(out.keep, vec![true, true, true, true, false]);
    let p = &out.report.passes[0];
    assert!((p.mean_distance_m.unwrap() - 2.2).abs() < 1e-12);
    assert!((p.std_distance_m.unwrap() - 7.2_f64.sqrt()).abs() < 1e-12);
    assert!((p.threshold_m.unwrap() - (2.2 + 7.2_f64.sqrt())).abs() < 1e-12);
    // α = −0.5: t = 2.2 − 1.3416 = 0.858 < 1: everything goes.
    let out = statistical_outlier_removal(&xyz, &params(1, -0.5, SorSemantics::Pcl)).unwrap();
    assert_eq!(out.report.kept, 0);
}

#[test]
fn open3d_hand_computed_line() {
    // nb_neighbors = 2 (self + nearest): d = [0.5, 0.5, 0.5, 0.5, 3.5]; μ = 1.1,
    // σ = √((4·0.6² + 2.4²)/4) = √1.8; α = 1: t = 2.4416.
    let xyz = line(&[0.0, 1.0, 2.0, 3.0, 10.0]);
    let out = statistical_outlier_removal(&xyz, &params(2, 1.0, SorSemantics::Open3d)).unwrap();
    assert_eq!(out.keep, vec![true, true, true, true, false]);
    let p = &out.report.passes[0];
    assert!((p.mean_distance_m.unwrap() - 1.1).abs() < 1e-12);
    assert!((p.std_distance_m.unwrap() - 1.8_f64.sqrt()).abs() < 1e-12);
}

#[test]
fn boundary_is_inclusive_for_pcl_and_strict_for_open3d() {
    // Equal spacing: every d equals μ and σ = 0, so d == t exactly.
    let xyz = line(&[0.0, 1.0, 2.0, 3.0]);
    let pcl = statistical_outlier_removal(&xyz, &params(1, 1.0, SorSemantics::Pcl)).unwrap();
    assert_eq!(pcl.report.kept, 4, "PCL keeps d <= t");
    let o3d = statistical_outlier_removal(&xyz, &params(2, 1.0, SorSemantics::Open3d)).unwrap();
    assert_eq!(o3d.report.kept, 0, "Open3D keeps d < t only");
}

#[test]
fn open3d_removes_exact_duplicates_and_pcl_keeps_them() {
    // (0,0,1) twice: with nb_neighbors = 2 its d is 0, which Open3D never keeps.
    let xyz = vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [2.0, 0.0, 1.0],
        [3.0, 0.0, 1.0],
    ];
    let o3d = statistical_outlier_removal(&xyz, &params(2, 3.0, SorSemantics::Open3d)).unwrap();
    assert_eq!(o3d.keep, vec![false, false, true, true, true]);
    let pcl = statistical_outlier_removal(&xyz, &params(1, 3.0, SorSemantics::Pcl)).unwrap();
    assert_eq!(pcl.report.kept, 5);
}

#[test]
fn invalid_points_are_dropped_first_and_counted() {
    let mut xyz = line(&[1.0, 2.0, 3.0, 4.0, 50.0]);
    xyz.insert(0, [0.0, 0.0, 0.0]);
    xyz.push([f32::NAN, 1.0, 1.0]);
    let out = statistical_outlier_removal(&xyz, &params(1, 1.0, SorSemantics::Pcl)).unwrap();
    let r = &out.report;
    assert_eq!(
        (r.points_in, r.dropped_no_return, r.dropped_non_finite),
        (7, 1, 1)
    );
    assert_eq!(r.passes[0].points_in, 5);
    assert_eq!(out.keep, vec![false, true, true, true, true, false, false]);
    assert_eq!(r.kept, 4);
}

#[test]
fn passes_recompute_statistics_on_the_survivors() {
    // Pass 1 removes 100; on [0, 1, 2, 3, 6] pass 2 (d = [1,1,1,1,3], μ = 1.4, σ = 0.894,
    // t = 2.29) removes 6; pass 3 on [0..3] removes nothing.
    let xyz = line(&[0.0, 1.0, 2.0, 3.0, 6.0, 100.0]);
    let p = SorParams {
        k: 1,
        std_mul: 1.0,
        passes: 3,
        semantics: SorSemantics::Pcl,
    };
    let out = statistical_outlier_removal(&xyz, &p).unwrap();
    let removed: Vec<usize> = out.report.passes.iter().map(|p| p.removed).collect();
    assert_eq!(removed, vec![1, 1, 0]);
    assert_eq!(out.keep, vec![true, true, true, true, false, false]);
    let t2 = out.report.passes[1].threshold_m.unwrap();
    assert!((t2 - (1.4 + 0.8_f64.sqrt())).abs() < 1e-12, "{t2}");
}

#[test]
fn small_clouds_and_bad_settings() {
    let one = line(&[1.0]);
    let pcl = statistical_outlier_removal(&one, &params(5, 1.0, SorSemantics::Pcl)).unwrap();
    assert_eq!(pcl.report.kept, 1, "PCL: NaN threshold, nothing is > it");
    assert_eq!(pcl.report.passes[0].threshold_m, None);
    let o3d = statistical_outlier_removal(&one, &params(5, 1.0, SorSemantics::Open3d)).unwrap();
    assert_eq!(o3d.report.kept, 0, "Open3D: d = 0 is never kept");
    let empty = statistical_outlier_removal(&[], &params(5, 1.0, SorSemantics::Pcl)).unwrap();
    assert_eq!(empty.report.kept, 0);
    assert!(matches!(
        statistical_outlier_removal(&one, &params(0, 1.0, SorSemantics::Pcl)),
        Err(SorError::ZeroNeighbours { .. })
    ));
    assert!(statistical_outlier_removal(&one, &params(3, f64::NAN, SorSemantics::Pcl)).is_err());
    assert!(statistical_outlier_removal(&one, &params(3, 0.0, SorSemantics::Open3d)).is_err());
}

#[test]
fn identical_at_any_thread_count_and_with_many_duplicates() {
    let mut xyz = seeded_cloud(20_000, 7);
    xyz.extend(std::iter::repeat_n([0.5_f32, 0.5, 0.5], 3000));
    for semantics in [SorSemantics::Pcl, SorSemantics::Open3d] {
        let p = SorParams {
            k: 20,
            std_mul: 0.5,
            passes: 2,
            semantics,
        };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| statistical_outlier_removal(&xyz, &p).unwrap())
        };
        let a = run(1);
        assert_eq!(a, run(3));
        assert!(
            a.report.kept > 10_000 && a.report.kept < 23_000,
            "{:?}",
            a.report
        );
        // Every far outlier (index multiple of 50 below 20 000) is removed.
        assert!((0..20_000).step_by(50).all(|i| !a.keep[i]));
    }
}
