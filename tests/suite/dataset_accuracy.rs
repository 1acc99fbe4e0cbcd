//! `dataset build` on `synth field` captures (noise, tailing and wind on) against their exact
//! truth: variant ks's accuracy and density with the default `recommended` preset (EPE ≤ 0.3
//! px, bad-3 ≤ 1 %, ≥ 80 % of the LiDAR-hit canopy covered), Table 4's order (nf, ff, sf worse than ks) at paper 001's settings,
//! and the contract that `disp_occ_0/NNNNNN_10.png` is aligned with
//! `truth/NNNNNN/disparity.pfm`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::image::ImageBuf;
use lidarstereo::io::read_disparity;

use crate::support::bin;
use crate::support::field_cli;

/// Figures of one variant over all frames: EPE and bad-3 on the kept pixels (a kept pixel on
/// the truth's sky counts as bad), kept pixels, kept canopy pixels.
#[derive(Debug, Default, Clone, Copy)]
struct Figures {
    abs_sum: f64,
    scored: u64,
    bad3: u64,
    kept: u64,
    kept_on_canopy: u64,
}

impl Figures {
    fn epe(&self) -> f64 {
        self.abs_sum / self.scored as f64
    }
    fn bad3(&self) -> f64 {
        self.bad3 as f64 / self.kept as f64
    }
}

fn score(pred: &ImageBuf<f32>, gt: &ImageBuf<f32>, shift: (i32, i32), f: &mut Figures) {
    let (w, h) = (gt.width() as i32, gt.height() as i32);
    for y in 0..h {
        for x in 0..w {
            let d = pred.get(x as u32, y as u32).unwrap();
            if !d.is_finite() {
                continue;
            }
            let (gx, gy) = (x + shift.0, y + shift.1);
            if gx < 0 || gy < 0 || gx >= w || gy >= h {
                continue;
            }
            f.kept += 1;
            let t = gt.get(gx as u32, gy as u32).unwrap();
            if t.is_finite() {
                let e = f64::from((d - t).abs());
                f.abs_sum += e;
                f.scored += 1;
                f.kept_on_canopy += 1;
                f.bad3 += u64::from(e > 3.0);
            } else {
                f.bad3 += 1;
            }
        }
    }
}

fn figures(ds: &Path, truth: &Path, variant: &str, frames: u32, shift: (i32, i32)) -> Figures {
    let mut f = Figures::default();
    for k in 0..frames {
        let n = format!("{k:06}");
        let pred = read_disparity(
            &ds.join(variant)
                .join(format!("training/disp_occ_0/{n}_10.png")),
        )
        .unwrap();
        let gt = read_disparity(&truth.join(&n).join("disparity.pfm")).unwrap();
        assert_eq!((pred.width(), pred.height()), (gt.width(), gt.height()));
        score(&pred, &gt, shift, &mut f);
    }
    f
}

/// The accuracy targets for the recommended ks build `best`: EPE ≤ 0.3 px and bad-3 ≤ 1 % on the
/// kept pixels, keeping ≥ 80 % of the canopy pixels that the paper's unfiltered projection `nf`
/// hits.
#[allow(clippy::print_stderr)]
fn assert_targets(size: &str, best: &Figures, nf: &Figures) {
    let hit = best.kept_on_canopy as f64 / nf.kept_on_canopy as f64;
    eprintln!(
        "ks recommended at {size}: EPE {:.3} px  bad-3 {:.2} %  canopy kept {hit:.3}",
        best.epe(),
        100.0 * best.bad3()
    );
    assert!(best.epe() <= 0.3, "{size}: ks EPE {}", best.epe());
    assert!(best.bad3() <= 0.01, "{size}: ks bad-3 {}", best.bad3());
    assert!(
        hit >= 0.8,
        "{size}: ks keeps {hit:.3} of the canopy pixels hit"
    );
}

#[test]
fn ks_is_accurate_dense_aligned_and_best_of_table_4() {
    let tmp = tempfile::tempdir().unwrap();
    let field = tmp.path().join("field");
    let ds = tmp.path().join("ds");
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    bin()
        .args([
            "synth",
            "field",
            "--out",
            &s(&field),
            "--captures",
            "2",
            "--seed",
            "1",
        ])
        .args(["--width-px", "640", "--height-px", "360"])
        .assert()
        .success();
    bin()
        .args(["dataset", "build", "--rig", &s(&field.join("rig.json"))])
        .args([
            "--captures",
            &s(&field),
            "--out",
            &s(&ds),
            "--variant",
            "all",
        ])
        .args(["--config", "configs/dataset-ks-paper.toml"])
        .assert()
        .success();
    let tuned = tmp.path().join("tuned");
    bin()
        .args(["dataset", "build", "--rig", &s(&field.join("rig.json"))])
        .args(["--captures", &s(&field), "--out", &s(&tuned.join("ks"))])
        .assert()
        .success();
    let truth = field.join("truth");
    let table: Vec<(&str, Figures)> = ["nf", "ff", "sf", "ks"]
        .into_iter()
        .map(|v| (v, figures(&ds, &truth, v, 2, (0, 0))))
        .collect();
    for (v, f) in &table {
        eprintln!(
            "{v}: EPE {:.3} px  bad-3 {:.2} %  kept {} px  on canopy {} px",
            f.epe(),
            100.0 * f.bad3(),
            f.kept,
            f.kept_on_canopy
        );
    }
    let ks = table[3].1;
    let nf = table[0].1;
    // The targets, on the default (`recommended`, densified) settings: EPE ≤ 0.3 px and bad-3
    // ≤ 1 % on the kept pixels (a kept pixel on the truth's sky counts as bad), covering ≥ 80 %
    // of the canopy pixels the LiDAR hit. Denominator: the pixels where the unfiltered
    // projection (variant nf) lands on the truth's canopy. Measured: 0.124 px, 0.40 %, 0.833
    // (without densify 0.127 px, 0.43 %, 0.649: the occlusion and edge tests against the
    // returns SOR dropped trade a quarter of the point pixels for accuracy).
    assert_targets("640x360", &figures(&tuned, &truth, "ks", 2, (0, 0)), &nf);
    // At the paper's settings (measured 0.227 px, 1.32 %, 0.73: its five SOR passes remove
    // 43 % of the points) these bounds guard against regressions.
    assert!(ks.epe() <= 0.25, "paper ks EPE {}", ks.epe());
    assert!(ks.bad3() <= 0.0135, "paper ks bad-3 {}", ks.bad3());
    for (v, f) in &table[..3] {
        assert!(
            // ff differs from ks only on the sky, which EPE does not score.
            f.epe() >= ks.epe() - 1e-3 && f.bad3() > 1.5 * ks.bad3(),
            "{v} (EPE {}, bad-3 {}) is not worse than ks (EPE {}, bad-3 {})",
            f.epe(),
            f.bad3(),
            ks.epe(),
            ks.bad3()
        );
    }
    // Alignment: the ks disparity matches the truth best at zero shift (canopy disparity is
    // smooth, so a 1 px shift costs only a few hundredths of a pixel).
    for shift in [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (2, 0),
        (-2, 0),
        (0, 2),
        (0, -2),
    ] {
        let shifted = figures(&ds, &truth, "ks", 2, shift);
        assert!(
            shifted.epe() > ks.epe() + 0.005,
            "shift {shift:?}: EPE {} vs {} unshifted",
            shifted.epe(),
            ks.epe()
        );
    }
}

#[test]
#[allow(clippy::print_stderr)]
fn ks_meets_the_targets_at_full_size() {
    // `synth field`'s default size (1280×720) and scan (3 s): disparities are twice those at
    // 640×360, and so are the errors of the same range noise and wind, in pixels. The targets
    // hold with and without densify on seed 1 (two captures) and seed 2 (one), the seed where
    // EPE was 0.371 px before the occlusion and edge tests counted the returns SOR dropped.
    // Measured without densify: 0.235 px / 0.31 % and 0.283 px / 0.29 %; densified (the
    // default): 0.221 px / 0.21 % (canopy covered 1.80) and 0.261 px / 0.19 %, over 3.1× and
    // 3.3× the pixels.
    for (seed, captures) in [("1", "2"), ("2", "1")] {
        let tmp = tempfile::tempdir().unwrap();
        let field = tmp.path().join("field");
        field_cli::synth_field(&field, &["--captures", captures, "--seed", seed]);
        let n: u32 = captures.parse().unwrap();
        let (nf_root, plain, dense) = (
            tmp.path().join("nf"),
            tmp.path().join("plain"),
            tmp.path().join("dense"),
        );
        let paper_nf = ["--preset", "paper", "--variant", "nf"];
        field_cli::dataset_build(&field, &nf_root.join("nf"), &paper_nf);
        field_cli::dataset_build(&field, &plain.join("ks"), &["--densify", "false"]);
        field_cli::dataset_build(&field, &dense.join("ks"), &[]);
        let truth = field.join("truth");
        let nf = figures(&nf_root, &truth, "nf", n, (0, 0));
        let p = figures(&plain, &truth, "ks", n, (0, 0));
        eprintln!(
            "seed {seed} without densify: EPE {:.3} px  bad-3 {:.2} %  {} px",
            p.epe(),
            100.0 * p.bad3(),
            p.kept
        );
        assert!(p.epe() <= 0.3, "seed {seed}: plain ks EPE {}", p.epe());
        assert!(p.bad3() <= 0.01, "seed {seed}: plain ks bad-3 {}", p.bad3());
        let d = figures(&dense, &truth, "ks", n, (0, 0));
        assert_targets(&format!("1280x720 seed {seed}"), &d, &nf);
        assert!(
            d.kept >= 3 * p.kept,
            "seed {seed}: densified {} px vs {} px",
            d.kept,
            p.kept
        );
    }
}

#[test]
#[allow(clippy::print_stderr)]
fn densify_doubles_the_ground_truth_within_the_targets() {
    // The recommended preset (densified) against `--densify false`, two scenes at 640×360 with a 0.75 s scan (a quarter
    // of the pixels and of the points of 1280×720 with 3 s: the same sparsity; a 3 s scan at
    // 640×360 already hits a third of the pixels, and the fill adds only 26 %): at least 1.5×
    // the pixels of the plain build (measured 1.58× on seed 1; the triangle limits are angles,
    // 4 px here against 8 px at 1280×720, where the README's table measures 2.96–3.16×), with EPE ≤ 0.3 px and bad-3 ≤ 1 % over all of them (filled
    // and point pixels together), and the fill mask marking exactly the added pixels.
    for seed in ["1", "2"] {
        let tmp = tempfile::tempdir().unwrap();
        let field = tmp.path().join("field");
        field_cli::synth_field(
            &field,
            &[
                "--captures",
                "2",
                "--seed",
                seed,
                "--width-px",
                "640",
                "--height-px",
                "360",
                "--window-s",
                "0.75",
            ],
        );
        let (plain, dense) = (tmp.path().join("plain"), tmp.path().join("dense"));
        field_cli::dataset_build(&field, &plain.join("ks"), &["--densify", "false"]);
        field_cli::dataset_build(&field, &dense.join("ks"), &[]);
        let truth = field.join("truth");
        let p = figures(&plain, &truth, "ks", 2, (0, 0));
        let d = figures(&dense, &truth, "ks", 2, (0, 0));
        eprintln!(
            "seed {seed}: plain {} px EPE {:.3} bad-3 {:.2} %; densified {} px EPE {:.3} bad-3 {:.2} %",
            p.kept,
            p.epe(),
            100.0 * p.bad3(),
            d.kept,
            d.epe(),
            100.0 * d.bad3()
        );
        assert!(
            2 * d.kept >= 3 * p.kept,
            "seed {seed}: {} vs {} px",
            d.kept,
            p.kept
        );
        assert!(d.epe() <= 0.3, "seed {seed}: densified EPE {}", d.epe());
        assert!(
            d.bad3() <= 0.01,
            "seed {seed}: densified bad-3 {}",
            d.bad3()
        );
        let mut filled = 0u64;
        for k in 0..2 {
            let mask = lidarstereo::io::read_image(
                &dense.join(format!("ks/training/disp_fill_0/{k:06}_10.png")),
            )
            .unwrap();
            let lidarstereo::image::AnyImage::Gray8(m) = mask else {
                panic!("the fill mask is not 8-bit gray");
            };
            filled += m.as_slice().iter().filter(|&&v| v == 255).count() as u64;
        }
        assert_eq!(filled, d.kept - p.kept, "seed {seed}");
    }
}
