//! `calib stereo --report DIR` on rendered pairs: the page and the rectified PNG exist, the page
//! holds every view's RMS as the rig's quality block gives it, and its SVG plots parse.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::calib_pairs;
use crate::support::repo;
use calib_pairs::{BOARD, poses, stereo_cmd, write_pairs};

#[test]
fn report_holds_the_plots_and_the_per_view_rms() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pairs");
    write_pairs(&dir, &poses(false));
    let out = tmp.path().join("rig.json");
    let report = tmp.path().join("report");
    let run = stereo_cmd(&dir, &out)
        .args(["--report", report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    let rig = lidarstereo::io::read_rig(&out).unwrap();
    let per_view = rig.quality.entries["per_view"].as_array().unwrap();
    assert_eq!(per_view.len(), 9);
    for v in per_view {
        for key in ["left_rms_px", "right_rms_px", "rms_px"] {
            let x = v[key].as_f64().unwrap();
            // Rendered without noise: sub-0.2 px, so a plot of zeros or of garbage fails.
            assert!(x > 0.0 && x < 0.2, "{key} {x}");
            let cell = format!("<td>{x:.4}</td>");
            assert!(
                html.contains(&cell),
                "{cell} missing from the per-view table"
            );
        }
    }
    let corners = lidarstereo::io::read_board(&repo(BOARD))
        .unwrap()
        .corner_count();
    let rms = rig.quality.entries["rms_px"].as_f64().unwrap();
    assert!(html.contains(&format!("<td>{rms:.4}</td>")));
    // Four inline SVG plots (scatter, bars, two heat maps), each well-formed.
    let svgs: Vec<&str> = html
        .split("<svg")
        .skip(1)
        .map(|s| &s[..s.find("</svg>").unwrap() + 6])
        .collect();
    assert_eq!(svgs.len(), 4);
    for s in &svgs {
        roxmltree::Document::parse(&format!("<svg{s}")).unwrap();
    }
    // One mark per corner of every view in both cameras: dots, or red crosses for the outliers.
    let dots = svgs[0].matches("<circle").count() + svgs[0].matches("stroke=\"red\"").count();
    assert_eq!(dots, 9 * corners * 2);
    // The heat maps count every corner of every view once: 9 × corners per camera.
    for heat in &svgs[2..] {
        let total = heat
            .split("font-size=\"9\">")
            .skip(1)
            .map(|t| t[..t.find('<').unwrap()].parse::<u32>().unwrap())
            .sum::<u32>();
        assert_eq!(total as usize, 9 * corners);
    }
    let png = lidarstereo::io::read_image(&report.join("rectified.png")).unwrap();
    let rect = rig.rectification.unwrap();
    assert_eq!(png.width(), 2 * rect.width);
    assert_eq!(png.height(), rect.height);
}
