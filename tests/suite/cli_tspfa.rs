//! `cloud filter` and `mask sky` end to end, including the peer contracts: Open3D's kept
//! points in input order with unchanged coordinates, and scikit-image's thresholds.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::{bin, repo};
use std::path::Path;

use lidarstereo::image::AnyImage;

fn gray(path: &Path) -> Vec<u8> {
    match lidarstereo::io::read_image(path).unwrap() {
        AnyImage::Gray8(g) => g.into_vec(),
        other => panic!("{other:?}"),
    }
}

/// The file indices Open3D's rules remove in a case of tests/data/tspfa/sor_reference.json.
fn reference_removed(cloud: &str, k: u64, no_returns: &str) -> Vec<u64> {
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/data/tspfa/sor_reference.json")).unwrap(),
    )
    .unwrap();
    let case = doc["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| {
            c["cloud"] == cloud
                && c["semantics"] == "open3d"
                && c["k"] == k
                && c["no_returns"] == no_returns
        })
        .unwrap();
    let removed = case["removed"].as_array().unwrap();
    removed.iter().map(|v| v.as_u64().unwrap()).collect()
}

/// `cloud filter --method sor --semantics open3d --json` with `extra` flags on `input`: its
/// report, and the points it wrote as bits.
fn sor_open3d(input: &Path, out: &Path, extra: &[&str]) -> (serde_json::Value, Vec<[u32; 3]>) {
    let run = bin()
        .args([
            "cloud",
            "filter",
            "--method",
            "sor",
            "--semantics",
            "open3d",
            "--json",
        ])
        .args(extra)
        .arg("--in")
        .arg(input)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (kept, _) = lidarstereo::io::read_cloud(out).unwrap();
    let bits = kept.xyz_m().iter().map(|p| p.map(f32::to_bits)).collect();
    (serde_json::from_slice(&run.stdout).unwrap(), bits)
}

/// The points of `input` a reference case keeps, in input order, as bits: finite, not (0, 0, 0)
/// unless `zeros_valid`, not removed.
fn reference_kept(input: &Path, removed: &[u64], zeros_valid: bool) -> Vec<[u32; 3]> {
    let (all, _) = lidarstereo::io::read_cloud(input).unwrap();
    (0u64..)
        .zip(all.xyz_m())
        .filter(|(i, p)| {
            p.iter().all(|c| c.is_finite())
                && (zeros_valid || !p.iter().all(|&c| c == 0.0))
                && !removed.contains(i)
        })
        .map(|(_, p)| p.map(f32::to_bits))
        .collect()
}

#[test]
fn sor_open3d_contract_keeps_open3ds_points_in_order() {
    let name = "tests/data/tspfa/random_outliers.pcd";
    let input = repo(name);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("kept.pcd");
    let flags = ["--k", "20", "--std-mul", "1", "--passes", "1"];
    let (report, kept) = sor_open3d(&input, &out, &flags);
    assert_eq!(report["schema"], "lidarstereo/cloud-filter/v1");
    assert_eq!(report["sor"]["dropped_no_return"], 2);
    assert_eq!(report["sor"]["dropped_non_finite"], 2);
    let removed = reference_removed(name, 20, "drop");
    assert_eq!(kept, reference_kept(&input, &removed, false));
    // The output exists now: refused without --force.
    let again = bin()
        .args(["cloud", "filter", "--method", "sor", "--in"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

#[test]
fn sor_keeping_no_returns_reproduces_open3d_on_a_raw_scan() {
    // 400 of the scan's 4 460 points are (0, 0, 0): Open3D filters them as points, which moves
    // its threshold; `--no-returns keep` gives its kept set, the default drop does not.
    let name = "tests/data/tspfa/no_returns.pcd";
    let input = repo(name);
    let dir = tempfile::tempdir().unwrap();
    for (policy, zeros_valid) in [("keep", true), ("drop", false)] {
        let out = dir.path().join(format!("{policy}.pcd"));
        let flags = ["--k", "50", "--std-mul", "0.5", "--no-returns", policy];
        let (report, kept) = sor_open3d(&input, &out, &flags);
        assert_eq!(report["sor"]["no_returns"], policy);
        let dropped = if zeros_valid { 0 } else { 400 };
        assert_eq!(report["sor"]["dropped_no_return"], dropped);
        let removed = reference_removed(name, 50, policy);
        assert_eq!(
            kept,
            reference_kept(&input, &removed, zeros_valid),
            "{policy}"
        );
    }
    let (keep, drop) = (
        reference_removed(name, 50, "keep"),
        reference_removed(name, 50, "drop"),
    );
    assert_ne!(keep.len(), drop.len() + 400);
    // TSPFA always drops them: the flag is refused there.
    let bad = bin()
        .args(["cloud", "filter", "--no-returns", "keep", "--in"])
        .arg(&input)
        .arg("--out")
        .arg(dir.path().join("t.pcd"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--method sor only"));
}

#[test]
fn tspfa_config_file_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tspfa.toml");
    std::fs::write(&cfg, "# TSPFA on the density split\nmethod = \"tspfa\"\npartition = \"range\"\nsplit-m = 4.2\ncentre-k = 30\nedge-passes = 1\n").unwrap();
    let run = bin()
        .args(["cloud", "filter", "--json", "--centre-k", "12", "--in"])
        .arg(repo("tests/data/tspfa/random_outliers.pcd"))
        .arg("--out")
        .arg(dir.path().join("o.ply"))
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let s = &r["tspfa_settings"];
    assert_eq!(s["partition"], "range");
    assert_eq!(s["split_m"], 4.2);
    assert_eq!(s["centre"]["k"], 12, "the flag wins over the file");
    assert_eq!(s["edge"]["passes"], 1);
    assert_eq!(s["edge"]["k"], 6, "default");
    assert_eq!(r["tspfa"]["edge"]["passes"].as_array().unwrap().len(), 1);
    // Unknown keys and sor-only flags with tspfa are errors.
    std::fs::write(&cfg, "centre_k = 3\n").unwrap();
    let bad = bin()
        .args(["cloud", "filter", "--in"])
        .arg(repo("tests/data/tspfa/random_outliers.pcd"))
        .arg("--out")
        .arg(dir.path().join("p.ply"))
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let bad = bin()
        .args(["cloud", "filter", "--k", "5", "--in"])
        .arg(repo("tests/data/tspfa/random_outliers.pcd"))
        .arg("--out")
        .arg(dir.path().join("q.ply"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn mask_sky_contract_writes_skimages_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    let (mask, t) = (dir.path().join("m.png"), dir.path().join("t.png"));
    let run = bin()
        .args(["mask", "sky", "--radius-px", "15", "--image"])
        .arg(repo("tests/data/tspfa/otsu_sky.png"))
        .arg("--out")
        .arg(&mask)
        .arg("--thresholds-out")
        .arg(&t)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(gray(&t), gray(&repo("tests/data/tspfa/otsu_sky_r15.png")));
    let m = gray(&mask);
    assert!(m.iter().all(|&v| v == 0 || v == 255));
    // Top rows of the sample are sky (200 ± 12), bottom rows canopy (60 ± 12).
    assert!(m[..64 * 8].iter().filter(|&&v| v == 255).count() > 64 * 7);
    assert!(m[64 * 40..].iter().filter(|&&v| v == 255).count() < 64);
}
