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

/// `n` captures made of copies of the two synth ones, in `dir/captures`.
fn many_captures(dir: &Path, n: usize) -> PathBuf {
    let root = dir.join("captures");
    for k in 0..n {
        let src = field().join("captures").join(format!("{:06}", k % 2));
        let dst = root.join(format!("cap{k:02}"));
        std::fs::create_dir_all(&dst).unwrap();
        for f in ["left.png", "right.png", "cloud.pcd"] {
            std::fs::copy(src.join(f), dst.join(f)).unwrap();
        }
    }
    root
}

#[cfg(unix)]
#[test]
fn a_killed_build_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = many_captures(tmp.path(), 8);
    let rig = field().join("rig.json");
    let args = |out: &Path| -> Vec<String> {
        [
            "--threads",
            "1",
            "dataset",
            "build",
            "--rig",
            &s(&rig),
            "--captures",
            &s(&caps),
        ]
        .iter()
        .map(|a| (*a).to_owned())
        .chain([
            "--out".into(),
            s(out),
            "--variant".into(),
            "all".into(),
            "--quiet".into(),
        ])
        .collect()
    };
    let whole = tmp.path().join("whole");
    bin().args(args(&whole)).assert().success();

    let out = tmp.path().join("killed");
    let exe = assert_cmd::cargo::cargo_bin("lidarstereo");
    let mut child = std::process::Command::new(&exe)
        .args(args(&out))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The journal's header line, then at least one frame line.
    let journal = out.join(".build-journal.jsonl");
    let started = std::time::Instant::now();
    loop {
        let lines = std::fs::read(&journal)
            .map(|b| b.iter().filter(|&&c| c == b'\n').count())
            .unwrap_or(0);
        if lines >= 2 {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the build ended ({status}) before a frame was journalled");
        }
        assert!(started.elapsed().as_secs() < 300, "no frame journalled");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !out.join("manifest.json").exists(),
        "the build finished before it was killed"
    );

    let a = bin().args(args(&out)).assert().success();
    let _ = a;
    assert!(!journal.exists(), "the journal outlived the build");
    let (w, k) = (files_under(&whole), files_under(&out));
    assert_eq!(w.keys().collect::<Vec<_>>(), k.keys().collect::<Vec<_>>());
    for (name, bytes) in &w {
        assert!(k[name] == *bytes, "{name} differs after the resume");
    }
}

#[test]
fn a_board_with_u32_max_columns_does_not_fit() {
    let json = br#"{"schema": "lidarstereo/board/v1", "kind": "checkerboard", "cols": 4294967295,
        "rows": 6, "square_m": 0.025, "board_width_m": 0.297, "board_height_m": 0.21}"#;
    let err = lidarstereo::io::board_from_json(json, Path::new("big.json")).unwrap_err();
    assert!(err.to_string().contains("big.json"), "{err}");
}

#[test]
fn merge_refuses_a_shard_count_beyond_the_shards_given() {
    let tmp = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (1..=2).map(|k| tmp.path().join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        build(d, &["--shard", &format!("{}/2", k + 1)]).success();
        edit_json(&d.join("manifest.json"), |m| {
            m["shard"]["count"] = u32::MAX.into()
        });
    }
    let a = bin()
        .args(["dataset", "merge", &s(&shards[0]), &s(&shards[1])])
        .args(["--out", &s(&tmp.path().join("m"))])
        .assert()
        .code(2);
    let err = stderr(&a);
    assert!(err.contains("4294967295 shards"), "{err}");
}

/// A change to a rig's JSON.
type Edit = fn(&mut serde_json::Value);

#[test]
fn implausible_rigs_are_refused_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let cloud = field().join("captures").join("000000").join("cloud.pcd");
    let cases: [(&str, Edit); 6] = [
        ("baseline", |r| {
            r["right_from_left"]["translation_m"] = serde_json::json!([0.0, 0.0, 0.0])
        }),
        ("baseline", |r| {
            r["right_from_left"]["translation_m"] = serde_json::json!([-1e6, 0.0, 0.0])
        }),
        ("fy_px", |r| r["cameras"]["left"]["fy_px"] = 1e-300.into()),
        ("cx_px", |r| r["cameras"]["right"]["cx_px"] = 1e300.into()),
        // A rectification made for another baseline than right_from_left's.
        ("disagree", |r| {
            let t = &mut r["right_from_left"]["translation_m"][0];
            *t = (t.as_f64().unwrap() * 2.0).into();
        }),
        ("disagree", |r| {
            r["rectification"]["R2"] =
                serde_json::json!([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        }),
    ];
    for (k, (key, edit)) in cases.iter().enumerate() {
        let rig = tmp.path().join(format!("rig{k}.json"));
        std::fs::copy(field().join("rig.json"), &rig).unwrap();
        edit_json(&rig, edit);
        let out = tmp.path().join(format!("d{k}.pfm"));
        let a = bin()
            .args([
                "project",
                "disparity",
                "--rig",
                &s(&rig),
                "--cloud",
                &s(&cloud),
            ])
            .args(["--out", &s(&out)])
            .assert()
            .code(2);
        let err = stderr(&a);
        assert!(
            err.contains(key) && err.contains(&format!("rig{k}.json")),
            "{k}: {err}"
        );
        assert!(!out.exists());
    }
}

#[test]
fn a_build_that_builds_no_frame_fails_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = many_captures(tmp.path(), 2);
    for k in 0..2 {
        std::fs::remove_file(caps.join(format!("cap{k:02}")).join("cloud.pcd")).unwrap();
    }
    let a = bin()
        .args(["dataset", "build", "--rig", &s(&field().join("rig.json"))])
        .args(["--captures", &s(&caps), "--out", &s(&tmp.path().join("ds"))])
        .assert()
        .code(2);
    let err = stderr(&a);
    assert!(
        err.contains("no frame was built") && err.contains("2 skipped"),
        "{err}"
    );
}

/// A PNG chunk: length, type, data, CRC-32 (ISO 3309, as PNG defines it).
fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut crc = 0xffff_ffff_u32;
    for &b in kind.iter().chain(data) {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    let mut v = (data.len() as u32).to_be_bytes().to_vec();
    v.extend(kind);
    v.extend(data);
    v.extend((!crc).to_be_bytes());
    v
}

#[test]
fn a_huge_png_header_is_reported_with_the_limit() {
    let tmp = tempfile::tempdir().unwrap();
    let mut ihdr = 60_000_u32.to_be_bytes().to_vec();
    ihdr.extend(60_000_u32.to_be_bytes());
    ihdr.extend([16, 6, 0, 0, 0]); // 16-bit RGBA: 28.8 GB decoded
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(png_chunk(b"IHDR", &ihdr));
    png.extend(png_chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(png_chunk(b"IEND", &[]));
    let p = tmp.path().join("huge.png");
    std::fs::write(&p, &png).unwrap();
    let err = lidarstereo::io::read_image(&p).unwrap_err().to_string();
    assert!(!err.contains("claims 0"), "{err}");
    assert!(
        err.contains("huge.png") && (err.contains("60000") || err.contains("limit")),
        "{err}"
    );
}
