//! `calib stereo --report DIR`: `index.html` with inline SVG plots (corner residual scatter,
//! per-view RMS bars, corner coverage heat maps), the quality numbers, and `rectified.png`: the
//! first used pair rectified side by side, downscaled, with horizontal epipolar lines.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Point2;

use super::pr_curve_svg::{escape, svg_open};
use lidarstereo::calib::{BoardSpec, IntrinsicsStd, StereoCalibration};
use lidarstereo::camera::{CameraModel, rectification_maps};
use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8, remap_bilinear};
use lidarstereo::io;

const LEFT_COLOUR: &str = "#1f77b4";
const RIGHT_COLOUR: &str = "#ff7f0e";
/// Width of one rectified image in the PNG, px (larger images are box-downscaled).
const RECT_MAX_W: u32 = 640;
/// Heat map cells along the image width.
const HEAT_COLS: u32 = 16;

/// The corner detections and image names behind a calibration.
pub(crate) struct ReportInput<'a> {
    /// The board.
    pub board: &'a BoardSpec,
    /// The result.
    pub calib: &'a StereoCalibration,
    /// Left corners per used view, board order.
    pub views_left: &'a [Vec<Point2<f64>>],
    /// Right corners per used view.
    pub views_right: &'a [Vec<Point2<f64>>],
    /// The image pairs of the used views.
    pub pairs: &'a [(PathBuf, PathBuf)],
}

/// One corner's residual `detected − projected`, px.
struct Residual {
    camera: usize,
    dx: f64,
    dy: f64,
    outlier: bool,
}

fn residuals(inp: &ReportInput) -> Vec<Residual> {
    let c = inp.calib;
    let outliers: HashSet<(usize, usize, usize)> = c
        .outliers
        .iter()
        .map(|o| (o.view, o.camera, o.corner))
        .collect();
    let board_m = inp.board.corners_board_m();
    let mut out = Vec::new();
    for (v, pose) in c.left_from_board.iter().enumerate() {
        let right_pose = c.right_from_left * *pose;
        let sides = [
            (0, &c.left, inp.views_left.get(v)),
            (1, &c.right, inp.views_right.get(v)),
        ];
        for (camera, cam, seen) in sides {
            for (k, (obj, got)) in board_m
                .iter()
                .zip(seen.map_or(&[][..], Vec::as_slice))
                .enumerate()
            {
                let p = if camera == 0 {
                    pose.transform_point(obj)
                } else {
                    right_pose.transform_point(obj)
                };
                if let Some(uv) = cam.project(&p) {
                    out.push(Residual {
                        camera,
                        dx: got.x - uv.x,
                        dy: got.y - uv.y,
                        outlier: outliers.contains(&(v, camera, k)),
                    });
                }
            }
        }
    }
    out
}

/// Scatter of `(dx, dy)`: left blue, right orange, outliers as red crosses (clamped to the
/// frame); the range is set by the inliers.
fn scatter_svg(res: &[Residual]) -> String {
    let (w, h, left, top, side) = (440.0, 460.0, 60.0, 40.0, 360.0);
    let span = res
        .iter()
        .filter(|r| !r.outlier)
        .map(|r| r.dx.abs().max(r.dy.abs()))
        .fold(0.0_f64, f64::max)
        .max(1e-3)
        * 1.1;
    let px = |d: f64| left + (d.clamp(-span, span) / span + 1.0) * 0.5 * side;
    let py = |d: f64| top + (1.0 - d.clamp(-span, span) / span) * 0.5 * side;
    let mut s = svg_open(
        w,
        h,
        left + side / 2.0,
        "corner residuals (detected − projected)",
    );
    let _ = writeln!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{side}\" height=\"{side}\" fill=\"none\" stroke=\"black\"/>\
<line x1=\"{left}\" y1=\"{m}\" x2=\"{r}\" y2=\"{m}\" stroke=\"#ccc\"/><line x1=\"{mx}\" y1=\"{top}\" x2=\"{mx}\" y2=\"{b}\" stroke=\"#ccc\"/>\
<text x=\"{left}\" y=\"{ty}\">{neg:.3}</text><text x=\"{r}\" y=\"{ty}\" text-anchor=\"end\">{span:.3}</text>\
<text x=\"{mx}\" y=\"{ty}\" text-anchor=\"middle\">dx px</text><text x=\"{tx}\" y=\"{m}\" text-anchor=\"end\">dy px</text>",
        m = top + side / 2.0,
        mx = left + side / 2.0,
        r = left + side,
        b = top + side,
        ty = top + side + 16.0,
        tx = left - 6.0,
        neg = -span,
    );
    for r in res {
        let (x, y) = (px(r.dx), py(r.dy));
        if r.outlier {
            let _ = write!(
                s,
                "<path d=\"M{} {}L{} {}M{} {}L{} {}\" stroke=\"red\" stroke-width=\"1.5\"/>",
                x - 3.0,
                y - 3.0,
                x + 3.0,
                y + 3.0,
                x - 3.0,
                y + 3.0,
                x + 3.0,
                y - 3.0
            );
        } else {
            let colour = if r.camera == 0 {
                LEFT_COLOUR
            } else {
                RIGHT_COLOUR
            };
            let _ = write!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1.5\" fill=\"{colour}\" fill-opacity=\"0.6\"/>"
            );
        }
    }
    let _ = writeln!(
        s,
        "\n<text x=\"{left}\" y=\"{y}\" fill=\"{LEFT_COLOUR}\">● left</text><text x=\"{x2}\" y=\"{y}\" fill=\"{RIGHT_COLOUR}\">● right</text><text x=\"{x3}\" y=\"{y}\" fill=\"red\">× outlier</text>",
        y = top + side + 40.0,
        x2 = left + 80.0,
        x3 = left + 160.0,
    );
    s.push_str("</svg>\n");
    s
}

/// Left and right RMS per view as paired bars.
fn bars_svg(calib: &StereoCalibration) -> String {
    let n = calib.per_view.len().max(1);
    let (left, top, plot_h) = (60.0, 40.0, 240.0);
    let group = 24.0_f64.max(480.0 / n as f64).min(60.0);
    let w = left + group * n as f64 + 20.0;
    let h = top + plot_h + 60.0;
    let top_v = calib
        .per_view
        .iter()
        .map(|q| q.left_rms_px.max(q.right_rms_px))
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max)
        .max(1e-3)
        * 1.1;
    let y = |v: f64| top + plot_h * (1.0 - (v / top_v).clamp(0.0, 1.0));
    let mut s = svg_open(
        w.max(300.0),
        h,
        left + group * n as f64 / 2.0,
        "RMS per view, px",
    );
    let _ = writeln!(
        s,
        "<line x1=\"{left}\" y1=\"{b}\" x2=\"{r}\" y2=\"{b}\" stroke=\"black\"/><line x1=\"{left}\" y1=\"{top}\" x2=\"{left}\" y2=\"{b}\" stroke=\"black\"/>\
<text x=\"{tx}\" y=\"{t4}\" text-anchor=\"end\">{top_v:.3}</text><text x=\"{tx}\" y=\"{b}\" text-anchor=\"end\">0</text>",
        b = top + plot_h,
        r = left + group * n as f64,
        tx = left - 4.0,
        t4 = top + 4.0,
    );
    let bar = group * 0.35;
    for (i, q) in calib.per_view.iter().enumerate() {
        let x0 = left + group * i as f64 + group * 0.15;
        for (k, (v, colour)) in [(q.left_rms_px, LEFT_COLOUR), (q.right_rms_px, RIGHT_COLOUR)]
            .into_iter()
            .enumerate()
        {
            let v = if v.is_finite() { v } else { 0.0 };
            let _ = write!(
                s,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{bar:.1}\" height=\"{:.1}\" fill=\"{colour}\"><title>view {i} {}: {v:.4} px</title></rect>",
                x0 + bar * k as f64,
                y(v),
                top + plot_h - y(v),
                if k == 0 { "left" } else { "right" },
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{i}</text>",
            x0 + bar,
            top + plot_h + 16.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{left}\" y=\"{ly}\" fill=\"{LEFT_COLOUR}\">■ left</text><text x=\"{x2}\" y=\"{ly}\" fill=\"{RIGHT_COLOUR}\">■ right</text>",
        ly = top + plot_h + 40.0,
        x2 = left + 70.0,
    );
    s.push_str("</svg>\n");
    s
}

/// Counts of detected corners per grid cell over one camera's image, white (none) to red.
fn heat_svg(title: &str, cam: &CameraModel, views: &[Vec<Point2<f64>>]) -> String {
    let (iw, ih) = (f64::from(cam.width.max(1)), f64::from(cam.height.max(1)));
    let cols = HEAT_COLS;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let rows = ((f64::from(cols) * ih / iw).round() as u32).max(1);
    let mut counts = vec![0_u32; (cols * rows) as usize];
    for p in views.iter().flatten() {
        if p.x >= 0.0 && p.y >= 0.0 && p.x < iw && p.y < ih {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let (c, r) = (
                ((p.x / iw * f64::from(cols)) as u32).min(cols - 1),
                ((p.y / ih * f64::from(rows)) as u32).min(rows - 1),
            );
            if let Some(n) = counts.get_mut((r * cols + c) as usize) {
                *n += 1;
            }
        }
    }
    let max = counts.iter().copied().max().unwrap_or(0).max(1);
    let (left, top, plot_w) = (20.0, 40.0, 400.0);
    let cell = plot_w / f64::from(cols);
    let plot_h = cell * f64::from(rows);
    let mut s = svg_open(
        left * 2.0 + plot_w,
        top + plot_h + 20.0,
        left + plot_w / 2.0,
        title,
    );
    for r in 0..rows {
        for c in 0..cols {
            let n = counts.get((r * cols + c) as usize).copied().unwrap_or(0);
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let fade = (255.0 * (1.0 - f64::from(n) / f64::from(max))).round() as u8;
            let _ = write!(
                s,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{cell:.1}\" height=\"{cell:.1}\" fill=\"rgb(255,{fade},{fade})\" stroke=\"#eee\"/>",
                left + cell * f64::from(c),
                top + cell * f64::from(r)
            );
            if n > 0 {
                let _ = write!(
                    s,
                    "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"9\">{n}</text>",
                    left + cell * (f64::from(c) + 0.5),
                    top + cell * (f64::from(r) + 0.5) + 3.0
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\n<rect x=\"{left}\" y=\"{top}\" width=\"{plot_w}\" height=\"{plot_h:.1}\" fill=\"none\" stroke=\"black\"/></svg>"
    );
    s
}

/// `img` shrunk by the integer `factor` (box average).
fn box_downscale(img: &ImageBuf<u8>, factor: u32) -> ImageBuf<u8> {
    let f = factor.max(1);
    let (w, h) = ((img.width() / f).max(1), (img.height() / f).max(1));
    ImageBuf::from_fn(w, h, |x, y| {
        let (mut sum, mut n) = (0_u32, 0_u32);
        for dy in 0..f {
            for dx in 0..f {
                if let Some(v) = img.get(x * f + dx, y * f + dy) {
                    sum += u32::from(v);
                    n += 1;
                }
            }
        }
        u8::try_from(sum / n.max(1)).unwrap_or(u8::MAX)
    })
}

/// The first pair rectified, side by side, downscaled, with a green line every 24 rows.
fn rectified_pair(inp: &ReportInput) -> anyhow::Result<Option<ImageBuf<[u8; 3]>>> {
    let (Some(rect), Some((lp, rp))) = (&inp.calib.rectification, inp.pairs.first()) else {
        return Ok(None);
    };
    let [(lx, ly), (rx, ry)] = rectification_maps(&inp.calib.left, &inp.calib.right, rect)?;
    let weights = LumaWeights::default();
    let gl = gray8(&io::read_image(lp)?, &weights);
    let gr = gray8(&io::read_image(rp)?, &weights);
    let left = remap_bilinear(&gl, &lx, &ly)?;
    let right = remap_bilinear(&gr, &rx, &ry)?;
    let factor = rect.width.div_ceil(RECT_MAX_W).max(1);
    let (left, right) = (box_downscale(&left, factor), box_downscale(&right, factor));
    let (w, h) = (left.width(), left.height());
    Ok(Some(ImageBuf::from_fn(2 * w, h, |x, y| {
        if y % 24 == 12 {
            return [0, 220, 0];
        }
        let v = if x < w {
            left.get(x, y)
        } else {
            right.get(x - w, y)
        }
        .unwrap_or(0);
        [v, v, v]
    })))
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "n/a".into(), |x| format!("{x:.digits$}"))
}

fn intrinsics_row(html: &mut String, name: &str, cam: &CameraModel, std: &IntrinsicsStd) {
    let _ = writeln!(
        html,
        "<tr><td>{name} fx fy cx cy, px</td><td>{:.3} ± {:.3}, {:.3} ± {:.3}, {:.3} ± {:.3}, {:.3} ± {:.3}</td></tr>",
        cam.fx_px, std.fx_px, cam.fy_px, std.fy_px, cam.cx_px, std.cx_px, cam.cy_px, std.cy_px
    );
}

fn quality_table(html: &mut String, c: &StereoCalibration) {
    html.push_str("<h2>Quality</h2><table border=\"1\">\n");
    let rows = [
        ("stereo RMS, px", format!("{:.4}", c.rms_px)),
        (
            "mean reprojection error (MATLAB), px",
            format!("{:.4}", c.mean_error_px),
        ),
        ("left RMS, px", format!("{:.4}", c.left_rms_px)),
        ("right RMS, px", format!("{:.4}", c.right_rms_px)),
        (
            "left RMS alone (mono), px",
            format!("{:.4}", c.mono_left_rms_px),
        ),
        (
            "right RMS alone (mono), px",
            format!("{:.4}", c.mono_right_rms_px),
        ),
        (
            "residual σ per coordinate, px",
            format!("{:.4}", c.sigma_px),
        ),
        (
            "baseline, m",
            format!("{:.6} ± {:.2e}", c.baseline_m, c.baseline_std_m),
        ),
        ("epipolar RMS, px", fmt_opt(c.epipolar_rms_px, 4)),
        ("views used", c.per_view.len().to_string()),
        ("outlier corners", c.outliers.len().to_string()),
        (
            "intrinsics held (OpenCV recipe)",
            c.fix_intrinsics.to_string(),
        ),
        ("LM iterations", c.iterations.to_string()),
    ];
    for (k, v) in rows {
        let _ = writeln!(html, "<tr><td>{k}</td><td>{v}</td></tr>");
    }
    intrinsics_row(html, "left", &c.left, &c.left_std);
    intrinsics_row(html, "right", &c.right, &c.right_std);
    html.push_str("</table>\n");
}

fn per_view_table(html: &mut String, inp: &ReportInput) {
    html.push_str("<h2>Per view</h2><table border=\"1\"><tr><th>view</th><th>images</th><th>left RMS px</th><th>right RMS px</th><th>RMS px</th></tr>\n");
    for (i, q) in inp.calib.per_view.iter().enumerate() {
        let names = inp.pairs.get(i).map_or_else(String::new, |(l, r)| {
            format!("{} + {}", l.display(), r.display())
        });
        let _ = writeln!(
            html,
            "<tr><td>{i}</td><td>{}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td></tr>",
            escape(&names),
            q.left_rms_px,
            q.right_rms_px,
            q.rms_px
        );
    }
    html.push_str("</table>\n");
}

/// Writes `dir/index.html` and `dir/rectified.png` (when the rig has a rectification).
///
/// # Errors
/// Unreadable images, maps that cannot be built, unwritable files.
pub(crate) fn write_report(dir: &Path, inp: &ReportInput) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| io::IoError::os("create", dir, e))?;
    let c = inp.calib;
    let mut html = String::from(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>calib stereo</title></head><body>\n<h1>Stereo calibration</h1>\n",
    );
    quality_table(&mut html, c);
    html.push_str("<h2>Residuals</h2>\n");
    html.push_str(&scatter_svg(&residuals(inp)));
    html.push_str(&bars_svg(c));
    per_view_table(&mut html, inp);
    html.push_str("<h2>Corner coverage</h2>\n");
    html.push_str(&heat_svg("left corners per cell", &c.left, inp.views_left));
    html.push_str(&heat_svg(
        "right corners per cell",
        &c.right,
        inp.views_right,
    ));
    if let Some(pair) = rectified_pair(inp)? {
        io::write_image(&dir.join("rectified.png"), &AnyImage::Rgb8(pair))?;
        let view = inp.pairs.first().map_or_else(String::new, |(l, r)| {
            format!("{} + {}", l.display(), r.display())
        });
        let _ = writeln!(
            html,
            "<h2>Rectified pair</h2><p>{}: rows should meet the same board corners in both images.</p><img src=\"rectified.png\">",
            escape(&view)
        );
    }
    html.push_str("</body></html>\n");
    io::write_atomic(&dir.join("index.html"), html.as_bytes())?;
    Ok(())
}
