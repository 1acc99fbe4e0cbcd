//! SOR against Open3D 0.20's `remove_statistical_outlier` and a transcription of PCL's
//! `StatisticalOutlierRemoval` (bench/peers/open3d_sor_reference.py): the kept index sets must
//! be identical, with the no-returns dropped first (ours) and kept as points (the peers' own
//! rule, `NoReturns::Keep`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;
use std::path::Path;

use lidarstereo::cloud::{
    NoReturns, PointCloud, SorParams, SorSemantics, statistical_outlier_removal_cloud,
    valid_points_with,
};

#[test]
fn kept_sets_equal_open3d_and_pcl() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("tests/data/tspfa/sor_reference.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 52);
    let mut rounding_differs = 0;
    for case in cases {
        let cloud_name = case["cloud"].as_str().unwrap();
        let (cloud, _) = lidarstereo::io::read_cloud(&root.join(cloud_name)).unwrap();
        let semantics = match case["semantics"].as_str().unwrap() {
            "open3d" => SorSemantics::Open3d,
            _ => SorSemantics::Pcl,
        };
        let params = SorParams {
            k: usize::try_from(case["k"].as_u64().unwrap()).unwrap(),
            std_mul: case["std_mul"].as_f64().unwrap(),
            passes: 1,
            semantics,
        };
        let no_returns = match case["no_returns"].as_str().unwrap() {
            "keep" => NoReturns::Keep,
            _ => NoReturns::Drop,
        };
        let out = statistical_outlier_removal_cloud(&cloud, &params, no_returns).unwrap();
        if cloud.xyz_f64().is_some() && semantics == SorSemantics::Open3d {
            // The doubles matter here: their f32 rounding keeps another set.
            let f32s = PointCloud::from_xyz(cloud.xyz_m().to_vec()).unwrap();
            let rounded = statistical_outlier_removal_cloud(&f32s, &params, no_returns);
            if rounded.unwrap().keep != out.keep {
                rounding_differs += 1;
            }
        }
        let valid = usize::try_from(case["valid"].as_u64().unwrap()).unwrap();
        let r = &out.report;
        assert_eq!(
            r.points_in - r.dropped_no_return - r.dropped_non_finite,
            valid
        );
        let removed: BTreeSet<usize> = case["removed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| usize::try_from(v.as_u64().unwrap()).unwrap())
            .collect();
        let ours: BTreeSet<usize> = valid_points_with(cloud.xyz_m(), no_returns)
            .indices
            .into_iter()
            .filter(|&i| !out.keep[i])
            .collect();
        let only_ours: Vec<_> = ours.difference(&removed).collect();
        let only_theirs: Vec<_> = removed.difference(&ours).collect();
        assert!(
            only_ours.is_empty() && only_theirs.is_empty(),
            "{cloud_name} {params:?} {no_returns:?}: removed only by us {only_ours:?}, only by the reference {only_theirs:?}"
        );
        assert_eq!(
            r.kept,
            usize::try_from(case["kept_count"].as_u64().unwrap()).unwrap()
        );
    }
    assert!(
        rounding_differs >= 3,
        "the UTM doubles (binary and ascii) should change Open3D's kept set against their f32 rounding"
    );
}
