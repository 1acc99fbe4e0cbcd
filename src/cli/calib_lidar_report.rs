//! `calib lidar --report DIR`: `index.html` with the figures and per-pose residuals, and an
//! overlay PNG per pose (the cloud projected with the solution, coloured by depth; the board
//! points marked green).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point3;

use super::calib_lidar::Capture;
use super::pr_curve_svg::escape;
use lidarstereo::calib::{ExtrinsicQuality, LidarCalibInput, LidarCalibration};
use lidarstereo::camera::CameraModel;
use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8};
use lidarstereo::io;

/// Depth colour ramp (blue near, red far) over `[near, far]` metres.
fn ramp(depth_m: f64, near: f64, far: f64) -> [u8; 3] {
    let t = ((depth_m - near) / (far - near)).clamp(0.0, 1.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [
        c(1.5 - (4.0 * t - 3.0).abs()),
        c(1.5 - (4.0 * t - 2.0).abs()),
        c(1.5 - (4.0 * t - 1.0).abs()),
    ]
}

fn overlay(
    image: &AnyImage,
    cam: &CameraModel,
    input: &LidarCalibInput,
    cal: &LidarCalibration,
) -> Option<ImageBuf<[u8; 3]>> {
    let g = gray8(image, &LumaWeights::default());
    let data: Vec<[u8; 3]> = (0..g.height())
        .flat_map(|y| (0..g.width()).map(move |x| (x, y)))
        .map(|(x, y)| {
            let v = g.get(x, y).unwrap_or(0) / 2;
            [v, v, v]
        })
        .collect();
    let mut out = ImageBuf::from_vec(g.width(), g.height(), data)?;
    let prepared = cal.prepared.iter().find(|p| p.pose.name == input.name);
    let scale = prepared.map_or(1.0, |p| p.scale);
    let mut on_board = vec![false; input.cloud.len()];
    for &i in prepared.map_or(&[][..], |p| &p.board_indices) {
        if let Some(b) = on_board.get_mut(i) {
            *b = true;
        }
    }
    let ext = cal.solution.left_from_lidar;
    for (i, p) in input.cloud.xyz_m().iter().enumerate() {
        let q = Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale;
        if q.coords.norm_squared() < 1e-12 {
            continue;
        }
        let c = ext.transform_point(&q);
        let Some(uv) = cam.project(&c) else { continue };
        let board = on_board.get(i) == Some(&true);
        let colour = if board {
            [0, 255, 0]
        } else {
            ramp(c.z, 0.5, 6.0)
        };
        #[allow(clippy::cast_possible_truncation)]
        let (u, v) = (uv.x.round() as i64, uv.y.round() as i64);
        if let (Ok(u), Ok(v)) = (u32::try_from(u), u32::try_from(v))
            && let Some(px) = out.get_mut(u, v)
        {
            *px = colour;
        }
    }
    Some(out)
}

/// Writes the report.
///
/// # Errors
/// Unreadable images, unwritable files.
pub(crate) fn write_report(
    dir: &Path,
    cam: &CameraModel,
    captures: &[Capture],
    inputs: &[LidarCalibInput],
    cal: &LidarCalibration,
    quality: &ExtrinsicQuality,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| io::IoError::os("create", dir, e))?;
    let mut html = String::from(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>calib lidar</title></head><body>\n<h1>LiDAR–camera calibration</h1>\n",
    );
    let _ = writeln!(
        html,
        "<p>{} poses used; point-to-plane RMS {:.2} mm; edge RMS {:.2} mm; board reprojection {:.3} px; rotation std {:.4}&deg;, translation std {:.2} mm; Livox metric mean |&Delta;u| {:.2} px, |&Delta;v| {:.2} px.</p>",
        quality.views_used,
        quality.point_to_plane_rms_mm,
        quality.edge_rms_mm,
        quality.board_reprojection_rms_px,
        quality.rotation_std_total_deg,
        quality.translation_std_total_mm,
        quality.livox_mean_abs_du_px.unwrap_or(f64::NAN),
        quality.livox_mean_abs_dv_px.unwrap_or(f64::NAN)
    );
    html.push_str("<table border=\"1\"><tr><th>pose</th><th>plane RMS mm</th><th>plane mean mm</th><th>edge RMS mm</th><th>reprojection px</th><th>|&Delta;u| px</th><th>|&Delta;v| px</th></tr>\n");
    for p in &quality.per_pose {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.3}</td><td>{:.2}</td><td>{:.2}</td></tr>",
            escape(&p.name),
            p.plane_rms_mm,
            p.plane_mean_mm,
            p.edge_rms_mm,
            p.reprojection_rms_px,
            p.corner_mean_abs_du_px.unwrap_or(f64::NAN),
            p.corner_mean_abs_dv_px.unwrap_or(f64::NAN)
        );
    }
    html.push_str("</table>\n<h2>Dropped</h2><ul>\n");
    for d in &quality.dropped {
        let _ = writeln!(
            html,
            "<li>{}: {} — {}</li>",
            escape(&d.name),
            d.reason,
            escape(&d.message)
        );
    }
    html.push_str("</ul>\n<h2>Overlays</h2>\n");
    for (c, input) in captures.iter().zip(inputs) {
        let img = io::read_image(&c.image)?;
        if let Some(o) = overlay(&img, cam, input, cal) {
            let name = format!("overlay_{}.png", c.name);
            io::write_image(&dir.join(&name), &AnyImage::Rgb8(o))?;
            let _ = writeln!(
                html,
                "<h3>{}</h3><img src=\"{name}\" width=\"640\">",
                c.name
            );
        }
    }
    html.push_str("</body></html>\n");
    io::write_atomic(&dir.join("index.html"), html.as_bytes())?;
    Ok(())
}
