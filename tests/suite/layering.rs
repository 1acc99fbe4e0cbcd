//! Enforces DESIGN.md's module layers: each module may `use crate::` only the modules its row of
//! the table allows. A violation names the file, the line and the forbidden edge.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::collections::BTreeMap;
use std::path::Path;

/// DESIGN.md's "may use" column (plus `error`-free modules). `io` may use the algorithm
/// modules' types; `cli` belongs to the binary and reaches the library as `lidarstereo::`.
fn allowed() -> BTreeMap<&'static str, &'static [&'static str]> {
    BTreeMap::from([
        ("geom", &[][..]),
        ("stats", &[][..]),
        ("solve", &["geom", "stats"][..]),
        // camera writes its undistort-rectify maps into image buffers (DESIGN.md lists geom, solve).
        ("camera", &["geom", "solve", "stats", "image"][..]),
        ("image", &["stats"][..]),
        ("cloud", &["geom", "stats"][..]),
        (
            "calib",
            &["geom", "stats", "solve", "camera", "image", "cloud"][..],
        ),
        (
            "project",
            &["geom", "camera", "cloud", "image", "stats"][..],
        ),
        ("stereo", &["image", "camera", "stats"][..]),
        // detect returns its boxes as the evaluator's box type, so `run` scores them unchanged.
        ("detect", &["image", "stats", "eval"][..]),
        ("locate", &["geom", "camera", "image", "stats"][..]),
        ("eval", &["geom", "image", "stats"][..]),
        (
            "io",
            &[
                "geom", "stats", "solve", "camera", "image", "cloud", "calib", "project", "stereo",
                "detect", "locate", "eval",
            ][..],
        ),
        (
            "capture",
            &["geom", "stats", "camera", "image", "cloud", "io"][..],
        ),
        (
            "dataset",
            &[
                "geom", "stats", "solve", "camera", "image", "cloud", "calib", "project", "stereo",
                "detect", "eval", "io", "capture",
            ][..],
        ),
        (
            "synth",
            &[
                "geom", "stats", "solve", "camera", "image", "cloud", "calib", "project", "io",
                "capture",
            ][..],
        ),
        // The full loop over captures: composition of everything above, nothing of the cli.
        (
            "runner",
            &[
                "geom", "stats", "solve", "camera", "image", "cloud", "calib", "project", "stereo",
                "detect", "locate", "eval", "io", "capture", "dataset", "synth",
            ][..],
        ),
    ])
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn modules_use_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let table = allowed();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut violations = Vec::new();
    for file in files {
        let rel = file.strip_prefix(&src).unwrap();
        let Some(module) = rel.iter().next().and_then(|m| m.to_str()) else {
            continue;
        };
        let module = module.trim_end_matches(".rs");
        if module == "cli" || module == "lib" || module == "main" {
            continue;
        }
        let Some(ok) = table.get(module) else {
            violations.push(format!(
                "{}: module `{module}` is not in the layer table",
                rel.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            // Doc links name other modules without depending on them.
            if line.trim_start().starts_with("//") {
                continue;
            }
            for (pos, _) in line.match_indices("crate::") {
                let rest = &line[pos + "crate::".len()..];
                let used: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if used.is_empty() || used == module || ok.contains(&used.as_str()) {
                    continue;
                }
                // `crate::{a, b}` groups: check each name.
                violations.push(format!(
                    "{}:{}: `{module}` uses `{used}`",
                    rel.display(),
                    i + 1
                ));
            }
            if let Some(pos) = line.find("crate::{") {
                let group = &line[pos + "crate::{".len()..];
                for name in group
                    .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .filter(|s| !s.is_empty())
                {
                    if table.contains_key(name) && name != module && !ok.contains(&name) {
                        violations.push(format!(
                            "{}:{}: `{module}` uses `{name}`",
                            rel.display(),
                            i + 1
                        ));
                    }
                }
            }
        }
    }
    assert!(
        violations.is_empty(),
        "layering violations:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_library_does_not_export_the_command_line() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    assert!(
        !lib.lines()
            .any(|l| l.trim_start().starts_with("pub mod cli")),
        "src/lib.rs exports cli: clap types would be library API"
    );
    let main =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/main.rs")).unwrap();
    assert!(
        main.lines().any(|l| l.trim() == "mod cli;"),
        "src/main.rs owns cli"
    );
}
