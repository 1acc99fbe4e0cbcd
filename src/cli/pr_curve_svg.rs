//! Precision–recall curves as SVG text: a few polylines on a unit square, with axes, a grid,
//! a legend and a title. Hand-written: the picture is simple and fixed, so a plotting crate
//! would add build time for no gain.

use std::fmt::Write as _;

/// One curve: its label, its colour (CSS) and `(recall, precision)` points in drawing order.
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Stroke colour.
    pub colour: &'static str,
    /// `(recall, precision)`, each in 0–1.
    pub points: Vec<(f64, f64)>,
}

const W: f64 = 480.0;
const H: f64 = 400.0;
const LEFT: f64 = 60.0;
const TOP: f64 = 40.0;
const SIDE_W: f64 = 390.0;
const SIDE_H: f64 = 300.0;

/// `s` with `& < >` escaped, for SVG and HTML text.
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The opening of an SVG document `w × h` on white, with `title` centred at `title_x`.
pub(crate) fn svg_open(w: f64, h: f64, title_x: f64, title: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{title_x}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n",
        escape(title)
    )
}

/// The SVG document of `curves` under `title`.
#[must_use]
pub fn pr_curves_svg(title: &str, curves: &[Curve]) -> String {
    let px = |r: f64| LEFT + r.clamp(0.0, 1.0) * SIDE_W;
    let py = |p: f64| TOP + (1.0 - p.clamp(0.0, 1.0)) * SIDE_H;
    let mut s = svg_open(W, H, LEFT + SIDE_W / 2.0, title);
    for i in 0..=10 {
        let v = f64::from(i) / 10.0;
        let _ = writeln!(
            s,
            "<line x1=\"{x}\" y1=\"{TOP}\" x2=\"{x}\" y2=\"{b}\" stroke=\"#ddd\"/><line x1=\"{LEFT}\" y1=\"{y}\" x2=\"{r}\" y2=\"{y}\" stroke=\"#ddd\"/>\
<text x=\"{x}\" y=\"{ty}\" text-anchor=\"middle\">{v:.1}</text><text x=\"{tx}\" y=\"{y4}\" text-anchor=\"end\">{v:.1}</text>",
            x = px(v),
            y = py(v),
            b = TOP + SIDE_H,
            r = LEFT + SIDE_W,
            ty = TOP + SIDE_H + 16.0,
            tx = LEFT - 6.0,
            y4 = py(v) + 4.0,
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{SIDE_W}\" height=\"{SIDE_H}\" fill=\"none\" stroke=\"black\"/>\n\
<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">recall</text>\n\
<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">precision</text>",
        LEFT + SIDE_W / 2.0,
        TOP + SIDE_H + 34.0,
        TOP + SIDE_H / 2.0,
        TOP + SIDE_H / 2.0
    );
    for (k, c) in curves.iter().enumerate() {
        let pts: Vec<String> = c
            .points
            .iter()
            .map(|&(r, p)| format!("{:.2},{:.2}", px(r), py(p)))
            .collect();
        let ly = TOP + 16.0 + 16.0 * k as f64;
        let lx = LEFT + SIDE_W - 150.0;
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{col}\" stroke-width=\"2\" points=\"{}\"/>\n\
<line x1=\"{lx}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{col}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\">{}</text>",
            pts.join(" "),
            lx + 20.0,
            lx + 26.0,
            ly + 4.0,
            escape(&c.label),
            col = c.colour,
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_curve_in_the_square() {
        let svg = pr_curves_svg(
            "kiwi <test>",
            &[Curve {
                label: "IoU 0.50".into(),
                colour: "#1f77b4",
                points: vec![(0.0, 1.0), (1.0, 0.0)],
            }],
        );
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("kiwi &lt;test&gt;"));
        // (0, 1) is the square's top-left corner, (1, 0) its bottom-right.
        assert!(
            svg.contains("points=\"60.00,40.00 450.00,340.00\""),
            "{svg}"
        );
        assert!(roxmltree::Document::parse(&svg).is_ok());
    }
}
