//! `stereo match` against exact truth: procedural pairs (a textured plane at a fractional
//! disparity, a slanted plane, an occluding box), properties (mirror symmetry, brightness
//! offset), and the command line's bad-input errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use lidarstereo::image::ImageBuf;
use lidarstereo::stereo::{PathCount, SgmConfig, Subpixel, match_stereo};

use crate::support::stereo_pairs::{Texture, occluding_box_pair, score, surface_pair};

const W: u32 = 320;
const H: u32 = 160;

fn config(max_disp_px: u32) -> SgmConfig {
    SgmConfig {
        max_disp_px,
        ..SgmConfig::default()
    }
}

/// Pixels away from the borders the census window and the disparity range make unmatchable.
fn inner(margin_left: u32) -> impl Fn(u32, u32) -> bool {
    move |x, y| x >= margin_left && x + 8 < W && y >= 8 && y + 8 < H
}

#[test]
fn fronto_parallel_plane_at_a_fractional_disparity() {
    let tex = Texture::new(1, W, H, 1.6);
    let (l, r, truth) = surface_pair(&tex, W, H, |_, _| 17.3);
    let m = match_stereo(&l, &r, &config(48)).unwrap();
    let s = score(&m.disparity_px, &truth, 1.0, inner(56));
    eprintln!(
        "plane: epe {:.4} bad1 {:.4} density {:.4}",
        s.epe_px, s.bad, s.density
    );
    assert!(s.density > 0.98, "density {}", s.density);
    assert!(s.epe_px < 0.1, "EPE {} px", s.epe_px);
}

#[test]
fn slanted_plane_and_subpixel_refinement() {
    let tex = Texture::new(2, W, H, 1.6);
    let d = |x: f64, y: f64| 8.0 + 0.06 * x + 0.02 * y;
    let (l, r, truth) = surface_pair(&tex, W, H, d);
    let mut epe = Vec::new();
    for sub in [Subpixel::None, Subpixel::Parabola, Subpixel::Equiangular] {
        let cfg = SgmConfig {
            subpixel: sub,
            ..config(48)
        };
        let m = match_stereo(&l, &r, &cfg).unwrap();
        let s = score(&m.disparity_px, &truth, 2.0, inner(56));
        eprintln!(
            "slanted {sub:?}: epe {:.4} bad2 {:.4} density {:.4}",
            s.epe_px, s.bad, s.density
        );
        epe.push(s.epe_px);
        assert!(s.bad < 0.05, "{sub:?}: bad-2 {}", s.bad);
    }
    // Integer disparities on a slant err by 0.25 px on average; refinement must cut that.
    assert!(epe[0] > 0.2, "integer EPE {}", epe[0]);
    assert!(epe[1] < 0.7 * epe[0] && epe[2] < 0.7 * epe[0], "{epe:?}");
}

#[test]
fn left_right_check_invalidates_the_occluded_band() {
    let (l, r, truth, hidden) = occluding_box_pair(W, H, 10.0, 30.0, (140, 220));
    let m = match_stereo(&l, &r, &config(48)).unwrap();
    let d = &m.disparity_px;
    let (mut band, mut band_invalid) = (0, 0);
    for y in 8..H - 8 {
        // The band's inner part: its edges may snap either way by a pixel or two.
        for x in hidden.start + 3..hidden.end - 3 {
            band += 1;
            band_invalid += u32::from(d.get(x, y).unwrap().is_nan());
        }
    }
    let frac = f64::from(band_invalid) / f64::from(band);
    let visible = score(d, &truth, 2.0, |x, y| {
        inner(56)(x, y) && !(hidden.start - 3..hidden.end + 3).contains(&x)
    });
    eprintln!(
        "occlusion: band invalid {frac:.3}; visible bad2 {:.4} density {:.4}",
        visible.bad, visible.density
    );
    assert!(frac > 0.8, "only {frac} of the occluded band is invalid");
    assert!(visible.bad < 0.05, "visible bad-2 {}", visible.bad);
}

#[test]
fn aggregation_beats_local_matching_on_noisy_weak_texture() {
    // Weak texture under strong independent noise: census WTA alone fails; SGM must not.
    let tex = Texture::new(3, W, H, 3.0);
    let (l, r, truth) = surface_pair(&tex, W, H, |x, _| 12.0 + 0.03 * x);
    let mut rng = crate::support::rng::seeded(9);
    let mut noisy = |img: &ImageBuf<u8>| {
        img.map(|v| {
            let n = crate::support::rng::normal(&mut rng) * 12.0;
            (f64::from(v) * 0.3 + 90.0 + n).round().clamp(0.0, 255.0) as u8
        })
    };
    let (l, r) = (noisy(&l), noisy(&r));
    let sgm = match_stereo(&l, &r, &config(48)).unwrap();
    let s = score(&sgm.disparity_px, &truth, 2.0, inner(56));
    let local = SgmConfig {
        p1: 1,
        p2: 2,
        ..config(48)
    };
    let wta = match_stereo(&l, &r, &local).unwrap();
    let w = score(&wta.disparity_px, &truth, 2.0, inner(56));
    eprintln!(
        "noisy: sgm bad2 {:.4} epe {:.3} dens {:.3}; local bad2 {:.4}",
        s.bad, s.epe_px, s.density, w.bad
    );
    assert!(s.bad < 0.25, "SGM bad-2 {}", s.bad);
    assert!(
        w.bad > 2.0 * s.bad,
        "local bad-2 {} vs SGM {}",
        w.bad,
        s.bad
    );
}

#[test]
fn four_paths_also_match_the_plane() {
    let tex = Texture::new(4, W, H, 1.6);
    let (l, r, truth) = surface_pair(&tex, W, H, |x, _| 9.0 + 0.04 * x);
    let cfg = SgmConfig {
        paths: PathCount::Four,
        ..config(48)
    };
    let m = match_stereo(&l, &r, &cfg).unwrap();
    let s = score(&m.disparity_px, &truth, 2.0, inner(56));
    assert!(s.bad < 0.05, "bad-2 {}", s.bad);
}

#[test]
fn a_constant_brightness_offset_changes_nothing() {
    let tex = Texture::new(5, W, H, 1.6);
    let (l, r, _) = surface_pair(&tex, W, H, |x, _| 10.0 + 0.05 * x);
    let brighter = r.map(|v| v + 30);
    let a = match_stereo(&l, &r, &config(48)).unwrap();
    let b = match_stereo(&l, &brighter, &config(48)).unwrap();
    let same = |p: &ImageBuf<f32>, q: &ImageBuf<f32>| {
        p.as_slice()
            .iter()
            .zip(q.as_slice())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    };
    assert!(same(&a.disparity_px, &b.disparity_px));
}

fn mirrored<T: Copy>(img: &ImageBuf<T>) -> ImageBuf<T> {
    ImageBuf::from_fn(img.width(), img.height(), |x, y| {
        img.get(img.width() - 1 - x, y).unwrap()
    })
}

#[test]
fn mirroring_the_pair_mirrors_the_views() {
    // Flipped left-right and swapped, the right view becomes the left: its disparity must be
    // the mirror of the original right-view disparity.
    let tex = Texture::new(6, W, H, 1.6);
    let (l, r, _) = surface_pair(&tex, W, H, |x, y| 10.0 + 0.04 * x + 0.01 * y);
    let a = match_stereo(&l, &r, &config(48)).unwrap();
    let b = match_stereo(&mirrored(&r), &mirrored(&l), &config(48)).unwrap();
    let expected = mirrored(&a.right_disparity_px);
    let (mut both, mut agree) = (0, 0);
    for (p, q) in b.disparity_px.as_slice().iter().zip(expected.as_slice()) {
        if p.is_finite() && q.is_finite() {
            both += 1;
            agree += u32::from((p - q).abs() <= 1.0);
        }
    }
    let valid = a.counts.valid_px as f64;
    eprintln!("mirror: both {both} agree {agree} valid {valid}");
    assert!(f64::from(both) > 0.8 * valid, "{both} of {valid}");
    assert!(
        f64::from(agree) > 0.98 * f64::from(both),
        "{agree} of {both}"
    );
}

#[test]
fn bad_ranges_and_sizes_are_refused() {
    let img = ImageBuf::filled(64, 32, 100u8);
    let small = ImageBuf::filled(60, 32, 100u8);
    let e = match_stereo(&img, &small, &config(16))
        .unwrap_err()
        .to_string();
    assert!(e.contains("64x32") && e.contains("60x32"), "{e}");
    let e = match_stereo(&img, &img, &config(65))
        .unwrap_err()
        .to_string();
    assert!(e.contains("65") && e.contains("width 64"), "{e}");
    let cfg = SgmConfig {
        min_disp_px: 16,
        ..config(16)
    };
    assert!(match_stereo(&img, &img, &cfg).is_err());
}

mod cli {
    use crate::support::{bin, workdir};

    fn field(cwd: &std::path::Path) {
        bin()
            .current_dir(cwd)
            .args([
                "synth",
                "field",
                "--out",
                "field",
                "--captures",
                "1",
                "--seed",
                "1",
                "--width-px",
                "640",
                "--height-px",
                "360",
                "--window-s",
                "0.2",
            ])
            .assert()
            .success();
    }

    #[test]
    fn a_synth_capture_matches_its_exact_truth() {
        let tmp = workdir::with_samples();
        let cwd = tmp.path();
        field(cwd);
        let out = bin()
            .current_dir(cwd)
            .args([
                "stereo",
                "match",
                "--rig",
                "field/rig.json",
                "--left",
                "field/captures/000000/left.png",
                "--right",
                "field/captures/000000/right.png",
                "--out",
                "d.pfm",
                "--max-disp-px",
                "128",
                "--json",
            ])
            .assert()
            .success();
        let report: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        assert_eq!(report["schema"], "lidarstereo/stereo-match/v1");
        let pred = lidarstereo::io::read_disparity(&cwd.join("d.pfm")).unwrap();
        let truth =
            lidarstereo::io::read_disparity(&cwd.join("field/truth/000000/disparity_noc.pfm"))
                .unwrap();
        let s = crate::support::stereo_pairs::score(&pred, &truth, 3.0, |_, _| true);
        eprintln!(
            "synth: epe {:.3} bad3 {:.4} density {:.3}",
            s.epe_px, s.bad, s.density
        );
        assert!(s.epe_px < 0.7, "EPE {}", s.epe_px);
        assert!(s.density > 0.85, "density {}", s.density);
        assert!(s.bad < 0.15, "bad-3 {}", s.bad);
    }

    fn refused(args: &[&str], names: &[&str]) {
        let tmp = workdir::with_samples();
        let out = bin().current_dir(tmp.path()).args(args).assert().code(2);
        let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
        for n in names {
            assert!(err.contains(n), "{err} lacks {n}");
        }
    }

    #[test]
    fn bad_inputs_exit_2_naming_the_file() {
        let left = "samples/orchard/captures/000000/left.png";
        // A right image of another size (a 640x360 calibration view).
        refused(
            &[
                "stereo",
                "match",
                "--left",
                left,
                "--right",
                "samples/calib/captures/000000/left.png",
                "--out",
                "d.pfm",
            ],
            &[left],
        );
        refused(
            &[
                "stereo",
                "match",
                "--left",
                left,
                "--right",
                left,
                "--out",
                "d.pfm",
                "--min-disp-px",
                "64",
                "--max-disp-px",
                "32",
            ],
            &["[64, 32)"],
        );
        refused(
            &[
                "stereo",
                "match",
                "--left",
                left,
                "--right",
                left,
                "--out",
                "d.pfm",
                "--max-disp-px",
                "5000",
            ],
            &[left, "5000", "width 1280"],
        );
        refused(
            &[
                "stereo", "match", "--left", left, "--right", left, "--out", "d.txt",
            ],
            &["d.txt"],
        );
    }
}
