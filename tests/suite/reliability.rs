//! Reliability: paths read from manifests stay under their folder (merge, --force cleanup),
//! image sizes from rigs and flags are bounded before anything is allocated, and an
//! interrupted build resumes to the same bytes.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use crate::support::workdir::files_under;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_owned()
}

/// Two small synth captures, rendered once per test binary.
fn field() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let f = tmp.path().join("f");
        bin()
            .args(["synth", "field", "--out", &s(&f), "--captures", "2"])
            .args([
                "--width-px",
                "320",
                "--height-px",
                "180",
                "--window-s",
                "0.3",
            ])
            .assert()
            .success();
        tmp
    })
    .path()
    .join("f")
    .leak()
}

fn build(out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    bin()
        .args(["dataset", "build", "--rig", &s(&field().join("rig.json"))])
        .args(["--captures", &s(field()), "--out", &s(out), "--quiet"])
        .args(extra)
        .assert()
}

fn stderr(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8_lossy(&a.get_output().stderr).into_owned()
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(path, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
}

#[test]
fn merge_refuses_a_manifest_path_outside_its_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let pkg = tmp.path().join("work").join("pkg");
    let shards: Vec<PathBuf> = (1..=2).map(|k| pkg.join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        build(d, &["--shard", &format!("{}/2", k + 1)]).success();
    }
    // A file beside the shards, listed with its true hash: merging must neither copy it in nor
    // write it outside --out.
    let evil = b"not a dataset file\n";
    let outside = tmp.path().join("work").join("OUTSIDE");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("evil.txt"), evil).unwrap();
    let manifest = shards[0].join("manifest.json");
    edit_json(&manifest, |m| {
        let o = &mut m["frames"][0]["variants"][0]["outputs"][0];
        o["path"] = "../../OUTSIDE/evil.txt".into();
        o["sha256"] = sha256_hex(evil).into();
    });
    std::fs::remove_file(outside.join("evil.txt")).unwrap();
    let out = tmp.path().join("work").join("deep").join("merged");
    let a = bin()
        .args(["dataset", "merge", &s(&shards[0]), &s(&shards[1])])
        .args(["--out", &s(&out)])
        .assert()
        .code(2);
    let err = stderr(&a);
    assert!(err.contains("\"../../OUTSIDE/evil.txt\""), "{err}");
    assert!(err.contains(&s(&manifest)), "{err}");
    assert!(!outside.join("evil.txt").exists(), "written outside --out");
    assert!(
        !tmp.path()
            .join("work")
            .join("OUTSIDE")
            .join("evil.txt")
            .exists()
    );
    assert!(
        !out.exists() || files_under(&out).is_empty(),
        "merge wrote before checking"
    );
}

#[test]
fn force_rebuild_deletes_nothing_outside_the_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    build(&out, &[]).success();
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, b"keep me").unwrap();
    for bad in ["../victim.txt", "/etc/hostname", "training//x.png"] {
        edit_json(&out.join("manifest.json"), |m| {
            m["frames"][0]["variants"][0]["outputs"][0]["path"] = bad.into();
        });
        let a = build(&out, &["--force"]).code(2);
        let err = stderr(&a);
        assert!(err.contains(&format!("{bad:?}")), "{err}");
        assert!(err.contains("manifest.json"), "{err}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep me");
    }
}

/// The synth rig with its rectified size set to `w × h`.
fn rig_with_rectified_size(dir: &Path, w: u64, h: u64) -> PathBuf {
    let p = dir.join("big-rig.json");
    std::fs::copy(field().join("rig.json"), &p).unwrap();
    edit_json(&p, |r| {
        r["rectification"]["width"] = w.into();
        r["rectification"]["height"] = h.into();
    });
    p
}

/// `cmd` under a 3 GB address-space limit: a command that allocated the size a rig claims
/// before checking it would be killed or abort instead of exiting 2.
#[cfg(unix)]
fn limited(args: &[String]) -> std::process::Output {
    let exe = assert_cmd::cargo::cargo_bin("lidarstereo");
    std::process::Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 3000000; exec \"$0\" \"$@\"")
        .arg(exe)
        .args(args)
        .output()
        .unwrap()
}

#[cfg(unix)]
#[test]
fn a_huge_rectified_size_is_refused_before_allocating() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = rig_with_rectified_size(tmp.path(), 65536, 65536);
    let cloud = field().join("captures").join("000000").join("cloud.pcd");
    let disp = tmp.path().join("d.pfm");
    let conv = tmp.path().join("conv.json");
    let runs: [Vec<String>; 4] = [
        [
            "project",
            "disparity",
            "--rig",
            &s(&rig),
            "--cloud",
            &s(&cloud),
            "--out",
            &s(&disp),
        ]
        .map(String::from)
        .to_vec(),
        ["inspect", &s(&rig)].map(String::from).to_vec(),
        ["calib", "convert", &s(&rig), "--out", &s(&conv)]
            .map(String::from)
            .to_vec(),
        [
            "dataset",
            "build",
            "--rig",
            &s(&rig),
            "--captures",
            &s(field()),
            "--out",
            &s(&tmp.path().join("ds")),
        ]
        .map(String::from)
        .to_vec(),
    ];
    for args in &runs {
        let o = limited(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("65536x65536"), "{args:?}: {err}");
        assert!(err.contains("big-rig.json"), "{args:?}: {err}");
    }
    assert!(!disp.exists() && !conv.exists());
    // The same bound on a size given as a flag.
    let kitti = crate::support::repo("tests/data/kitti/2011_09_26/calib_cam_to_cam.txt");
    let o = limited(
        &[
            "calib",
            "convert",
            &s(&kitti),
            "--image-size",
            "65536x65536",
            "--out",
            &s(&conv),
        ]
        .map(String::from),
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!conv.exists());
}
