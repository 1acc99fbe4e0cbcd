//! `run`'s `report.html`: one self-contained page (tables, inline SVG plots, crops as inline
//! base64 PNGs), no scripts and no external files.

use std::fmt::Write as _;

use super::pr_curve_svg::{Curve, escape, pr_curves_svg, svg_open};
use super::run::RunReport;
use lidarstereo::io;
use lidarstereo::runner::{RunOutcome, crop_png};

/// Worst fruits shown with crops.
const WORST: usize = 8;
/// Half the crop side, px (a 65 px square: a fruit at 1 m and its surroundings).
const CROP_HALF_PX: u32 = 32;

fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if k <= c.len() {
                s.push(char::from(T[((n >> shift) & 63) as usize]));
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// One scatter series: legend, colour, points.
type Series<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

/// A scatter plot of `(x, y)` series on shared axes.
fn scatter_svg(title: &str, x_label: &str, y_label: &str, series: &[Series<'_>]) -> String {
    let (w, h, left, top, sw, sh) = (520.0, 360.0, 60.0, 40.0, 420.0, 260.0);
    let pts = series.iter().flat_map(|s| s.2.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
        (x0, x1) = (x0.min(0.0), x0.max(0.0) + 1.0);
    }
    if y0.partial_cmp(&y1) != Some(std::cmp::Ordering::Less) {
        y1 = y0 + 1.0;
    }
    let px = |x: f64| left + (x - x0) / (x1 - x0) * sw;
    let py = |y: f64| top + (1.0 - (y - y0) / (y1 - y0)) * sh;
    let mut s = svg_open(w, h, left + sw / 2.0, title);
    let _ = writeln!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{sw}\" height=\"{sh}\" fill=\"none\" stroke=\"#888\"/>"
    );
    if y0 < 0.0 && y1 > 0.0 {
        let _ = writeln!(
            s,
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{1:.1}\" y2=\"{1:.1}\" stroke=\"#ccc\"/>",
            left + sw,
            py(0.0)
        );
    }
    for (k, (x, y)) in [(x0, y0), (x1, y1)].into_iter().enumerate() {
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{x:.2}</text>",
            px(x),
            top + sh + 16.0
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{y:.1}</text>",
            left - 4.0,
            py(y) + if k == 0 { 0.0 } else { 10.0 }
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
        left + sw / 2.0,
        h - 12.0,
        escape(x_label)
    );
    let _ = writeln!(
        s,
        "<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {0})\" text-anchor=\"middle\">{}</text>",
        top + sh / 2.0,
        escape(y_label)
    );
    for (i, (label, colour, points)) in series.iter().enumerate() {
        for &(x, y) in points {
            if x.is_finite() && y.is_finite() {
                let _ = writeln!(
                    s,
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"{colour}\" fill-opacity=\"0.7\"/>",
                    px(x),
                    py(y)
                );
            }
        }
        let ly = top + 14.0 + 16.0 * i as f64;
        let _ = writeln!(
            s,
            "<circle cx=\"{}\" cy=\"{}\" r=\"4\" fill=\"{colour}\"/><text x=\"{}\" y=\"{}\">{}</text>",
            left + sw - 70.0,
            ly - 4.0,
            left + sw - 60.0,
            ly,
            escape(label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// A histogram of `values` in `bins` equal bins from 0 to their maximum.
fn histogram_svg(title: &str, x_label: &str, values: &[f64], bins: usize) -> String {
    let (w, h, left, top, sw, sh) = (520.0, 320.0, 60.0, 40.0, 420.0, 220.0);
    let max = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let mut counts = vec![0usize; bins.max(1)];
    for &v in values.iter().filter(|v| v.is_finite()) {
        let b = ((v / max) * bins as f64).floor() as usize;
        if let Some(c) = counts.get_mut(b.min(bins - 1)) {
            *c += 1;
        }
    }
    let top_count = counts.iter().copied().max().unwrap_or(0).max(1);
    let mut s = svg_open(w, h, left + sw / 2.0, title);
    let bw = sw / bins as f64;
    for (i, &c) in counts.iter().enumerate() {
        let bh = c as f64 / top_count as f64 * sh;
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"#4477aa\"/>",
            left + i as f64 * bw,
            top + sh - bh,
            bw - 1.0
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{sw}\" height=\"{sh}\" fill=\"none\" stroke=\"#888\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{left}\" y=\"{}\" text-anchor=\"middle\">0</text><text x=\"{}\" y=\"{0}\" text-anchor=\"middle\">{max:.1}</text>",
        top + sh + 16.0,
        left + sw
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{top_count}</text>",
        left - 4.0,
        top + 10.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
        left + sw / 2.0,
        h - 12.0,
        escape(x_label)
    );
    s.push_str("</svg>\n");
    s
}

/// The page.
///
/// # Errors
/// When a left image cannot be read for the crops.
pub fn report_html(report: &RunReport, outcome: &RunOutcome) -> anyhow::Result<String> {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>lidarstereo run</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1100px}table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}td:first-child{text-align:left}</style></head><body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>lidarstereo run</h1>\n<p>stereo <code>{}</code>, detector <code>{}</code>, truth <code>{}</code>; {}</p>",
        escape(&report.stereo),
        escape(&report.detector),
        escape(report.truth.as_deref().unwrap_or("none")),
        escape(&report.provenance.tool)
    );
    if let Some(e) = &report.evaluation {
        let l = &e.locate;
        h.push_str("<h2>Summary</h2>\n<table><tr><th>figure</th><th>value</th></tr>\n");
        let rows = [
            ("disparity EPE, px", opt(e.stereo.epe_px, 3)),
            ("disparity bad-3", opt(e.stereo.bad3, 4)),
            ("disparity density", opt(e.stereo.density, 3)),
            ("mAP50 (kiwi + calyx)", opt(e.detect.map50, 3)),
            ("AP50 kiwi", opt(e.detect.kiwi_ap50, 3)),
            ("AP50 calyx", opt(e.detect.calyx_ap50, 3)),
            ("mAP50-95", opt(e.detect.map50_95, 3)),
            ("truth fruits", l.truth_fruits.to_string()),
            (
                "fruits located (share)",
                format!("{} ({})", l.fruits_located, opt(l.located_share, 3)),
            ),
            (
                "matched / false positives",
                format!("{} / {}", l.matched, l.false_positives),
            ),
        ];
        for (k, v) in rows {
            let _ = writeln!(h, "<tr><td>{k}</td><td>{v}</td></tr>");
        }
        h.push_str("</table>\n<table><tr><th>mm</th><th>x</th><th>y</th><th>z</th></tr>\n");
        for (name, v) in [
            ("MAE", &l.mae_mm),
            ("RMSE", &l.rmse_mm),
            ("median |e|", &l.median_mm),
            ("bias", &l.bias_mm),
        ] {
            match v {
                Some(a) => {
                    let _ = writeln!(
                        h,
                        "<tr><td>{name}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td></tr>",
                        a.x, a.y, a.z
                    );
                }
                None => {
                    let _ = writeln!(h, "<tr><td>{name}</td><td>–</td><td>–</td><td>–</td></tr>");
                }
            }
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Captures</h2>\n<table><tr><th>capture</th><th>boxes</th><th>located</th><th>at calyx</th><th>unlocated</th><th>under min score</th><th>EPE px</th><th>bad-3</th></tr>\n");
    for c in &report.captures {
        let calyx = c
            .fruits
            .iter()
            .filter(|f| f.class == lidarstereo::locate::FruitBoxClass::Calyx)
            .count();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{calyx}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&c.name),
            c.boxes,
            c.fruits.len(),
            c.unlocated.len(),
            c.skipped.len(),
            opt(c.stereo.as_ref().and_then(|s| s.epe_px), 3),
            opt(c.stereo.as_ref().and_then(|s| s.bad3), 4)
        );
    }
    h.push_str("</table>\n");
    if let Some(ev) = &outcome.evaluation {
        let m = &ev.locate.matches;
        let axis = |a: usize| -> Vec<(f64, f64)> {
            m.iter()
                .zip(&ev.match_depth_m)
                .map(|(p, &z)| (z, p.err_m[a] * 1000.0))
                .collect()
        };
        h.push_str("<h2>Localisation error</h2>\n");
        h.push_str(&scatter_svg(
            "error per axis against depth",
            "truth depth z, m",
            "pred − truth, mm",
            &[
                ("x", "#cc3311", axis(0)),
                ("y", "#009988", axis(1)),
                ("z", "#0077bb", axis(2)),
            ],
        ));
        let d: Vec<f64> = m.iter().map(|p| p.dist_m * 1000.0).collect();
        h.push_str(&histogram_svg(
            "3D error of matched fruits",
            "3D error, mm",
            &d,
            20,
        ));
        let curves: Vec<Curve> = [("kiwi", "#cc3311"), ("calyx", "#0077bb")]
            .iter()
            .enumerate()
            .filter_map(|(k, (name, colour))| {
                ev.detect.pr_curve(0, k).map(|points| Curve {
                    label: format!("{name} (IoU 0.50)"),
                    colour,
                    points,
                })
            })
            .collect();
        if !curves.is_empty() {
            h.push_str("<h2>Detection</h2>\n");
            h.push_str(&pr_curves_svg("precision–recall (pycocotools)", &curves));
        }
        // Worst fruits: the matched pairs with the largest 3D error, with a crop of the raw left image.
        let mut order: Vec<usize> = (0..m.len()).collect();
        order.sort_by(|&a, &b| m[b].dist_m.total_cmp(&m[a].dist_m).then(a.cmp(&b)));
        h.push_str("<h2>Worst fruits</h2>\n<table><tr><th>capture</th><th>prediction id</th><th>truth class</th><th>3D error, mm</th><th>x / y / z error, mm</th><th>depth, m</th><th>crop (raw left, centred on the prediction)</th></tr>\n");
        for &i in order.iter().take(WORST) {
            let p = &m[i];
            let Some(cap) = outcome.captures.iter().find(|c| c.frame == p.frame) else {
                continue;
            };
            let Some(f) = cap.fruits.iter().find(|f| f.id == p.pred_id) else {
                continue;
            };
            let image = io::read_image(&cap.left_image)?;
            let png = crop_png(&image, [f.u_px, f.v_px], CROP_HALF_PX)?;
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2} / {:.2} / {:.2}</td><td>{:.3}</td><td><img width=\"130\" height=\"130\" style=\"image-rendering:pixelated\" src=\"data:image/png;base64,{}\"></td></tr>",
                escape(&cap.name),
                p.pred_id,
                escape(ev.match_class.get(i).map_or("", String::as_str)),
                p.dist_m * 1000.0,
                p.err_m[0] * 1000.0,
                p.err_m[1] * 1000.0,
                p.err_m[2] * 1000.0,
                ev.match_depth_m.get(i).copied().unwrap_or(f64::NAN),
                base64(&png)
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(super::base64(b"fooba"), "Zm9vYmE=");
        assert_eq!(super::base64(b"f"), "Zg==");
    }
}
