//! `stereo match` on a real pair with ground truth: a crop of Middlebury 2003 Cones (quarter
//! size, `tests/data/middlebury/SOURCE.md`), scored as `bench/peers/sgbm_middlebury.py` scores
//! the full pairs (missing pixels count as bad).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8};
use lidarstereo::io::read_image;
use lidarstereo::stereo::{SgmConfig, match_stereo};

use crate::support::repo;
use crate::support::stereo_pairs::score;

fn gray(name: &str) -> ImageBuf<u8> {
    let img = read_image(&repo(&format!("tests/data/middlebury/cones/{name}"))).unwrap();
    gray8(&img, &LumaWeights::default())
}

/// The ground truth: 4 × disparity in an 8-bit PNG, 0 unknown.
fn truth() -> ImageBuf<f32> {
    match read_image(&repo("tests/data/middlebury/cones/disp2.png")).unwrap() {
        AnyImage::Gray8(g) => g.map(|v| if v == 0 { f32::NAN } else { f32::from(v) / 4.0 }),
        other => panic!("disp2.png is not 8-bit gray: {other:?}"),
    }
}

#[test]
fn cones_crop_scores_against_its_ground_truth() {
    let (l, r, gt) = (gray("im2.png"), gray("im6.png"), truth());
    let config = SgmConfig {
        max_disp_px: 64,
        ..SgmConfig::default()
    };
    let m = match_stereo(&l, &r, &config).unwrap();
    let all = |_, _| true;
    let s1 = score(&m.disparity_px, &gt, 1.0, all);
    let s2 = score(&m.disparity_px, &gt, 2.0, all);
    eprintln!(
        "cones crop: bad-1 {:.4} bad-2 {:.4} EPE {:.4} density {:.4}",
        s1.bad, s2.bad, s2.epe_px, s2.density
    );
    // Measured with the defaults: bad-2 0.186, bad-1 0.198, EPE 0.42 px, density 0.857
    // (OpenCV SGBM on the same crop: bad-2 0.267). The bounds leave a margin for rounding
    // but not for a matcher that loses its aggregation or its left–right check.
    assert!(s2.bad < BAD2_MAX, "bad-2 {}", s2.bad);
    assert!(s1.bad < BAD1_MAX, "bad-1 {}", s1.bad);
    assert!(s2.epe_px < EPE_MAX, "EPE {}", s2.epe_px);
    assert!(s2.density > DENSITY_MIN, "density {}", s2.density);
}

const BAD2_MAX: f64 = 0.21;
const BAD1_MAX: f64 = 0.23;
const EPE_MAX: f64 = 0.55;
const DENSITY_MIN: f64 = 0.82;
