//! Writes FileStorage YAML byte for byte as `cv2.FileStorage` 4.10 does: the `%YAML:1.0` and
//! `---` header, 3-space indentation, `!!opencv-matrix` nodes, flow lists wrapped past column 71,
//! doubles as `%.17g` (integral values below 2³¹ as `12.`), `.Nan`, `.Inf`, and strings quoted
//! exactly where OpenCV quotes them.

use std::fmt::Write as _;

use crate::io::calib::opencv_nodes::{FsMap, FsMatrix, FsNode, FsScalar};

/// OpenCV wraps a flow list once a line would pass this column.
const WRAP_MARGIN: usize = 71;
/// Indentation step of block maps.
const INDENT: usize = 3;

/// The YAML text of a FileStorage document.
#[must_use]
pub fn opencv_yaml_from_storage(map: &FsMap) -> String {
    let mut out = String::from("%YAML:1.0\n---\n");
    write_map(&mut out, map, 0);
    out
}

fn write_map(out: &mut String, map: &FsMap, indent: usize) {
    for (key, node) in &map.entries {
        write_entry(out, &format!("{}{key}:", " ".repeat(indent)), node, indent);
    }
}

/// Writes `node` after `head` (`   key:` or `   -`), whose block sits at `indent`.
fn write_entry(out: &mut String, head: &str, node: &FsNode, indent: usize) {
    match node {
        FsNode::Scalar(s) => {
            let _ = writeln!(out, "{head} {}", scalar_text(s));
        }
        FsNode::Matrix(m) => {
            let inner = " ".repeat(indent + INDENT);
            let _ = writeln!(out, "{head} !!opencv-matrix");
            let _ = writeln!(out, "{inner}rows: {}", m.rows);
            let _ = writeln!(out, "{inner}cols: {}", m.cols);
            let dt = if m.channels == 1 {
                m.depth.to_string()
            } else {
                format!("\"{}{}\"", m.channels, m.depth)
            };
            let _ = writeln!(out, "{inner}dt: {dt}");
            let values: Vec<String> = m.data.iter().map(|&v| format_value(m, v)).collect();
            write_flow(out, &format!("{inner}data:"), &values, indent + INDENT + 4);
        }
        FsNode::Seq(items) if items.iter().all(|i| matches!(i, FsNode::Scalar(_))) => {
            let values: Vec<String> = items
                .iter()
                .filter_map(FsNode::as_scalar)
                .map(scalar_text)
                .collect();
            write_flow(out, head, &values, indent + INDENT + 4);
        }
        FsNode::Seq(items) => {
            let _ = writeln!(out, "{head}");
            let dash = format!("{}-", " ".repeat(indent + INDENT));
            for item in items {
                if let FsNode::Map(m) = item {
                    let _ = writeln!(out, "{dash}");
                    write_map(out, m, indent + 2 * INDENT);
                } else {
                    write_entry(out, &dash, item, indent + INDENT);
                }
            }
        }
        FsNode::Map(m) => {
            let _ = writeln!(out, "{head}");
            write_map(out, m, indent + INDENT);
        }
    }
}

/// `head [ a, b, … ]` with OpenCV's wrapping: before an item, if the line (with its comma) plus
/// the item would pass [`WRAP_MARGIN`], the item starts a new line indented by `cont_indent`.
fn write_flow(out: &mut String, head: &str, values: &[String], cont_indent: usize) {
    let mut line = format!("{head} [");
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        let new_offset = line.len() + v.len();
        if new_offset > WRAP_MARGIN && new_offset > cont_indent + 10 {
            out.push_str(&line);
            out.push('\n');
            line = " ".repeat(cont_indent);
        } else {
            line.push(' ');
        }
        line.push_str(v);
    }
    line.push_str(" ]");
    out.push_str(&line);
    out.push('\n');
}

fn format_value(m: &FsMatrix, v: f64) -> String {
    match m.depth {
        'd' => format_opencv_double(v),
        // f32 and f16 values were widened exactly; OpenCV prints floats with 9 digits.
        'f' | 'h' => format_opencv_real(v, 9),
        _ => format!("{}", v as i64),
    }
}

/// A double as OpenCV writes it: `12.` for integral values in `[-2³¹, 2³¹)`, `.Nan`, `.Inf`,
/// `-.Inf`, else C's `%.17g` (which reads back to the same double).
#[must_use]
pub fn format_opencv_double(v: f64) -> String {
    format_opencv_real(v, 17)
}

fn format_opencv_real(v: f64, digits: usize) -> String {
    if v.is_nan() {
        return ".Nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { ".Inf" } else { "-.Inf" }.into();
    }
    if (-2_147_483_648.0..2_147_483_648.0).contains(&v) && v == v.trunc() {
        // `-0.0` prints as `0.`, as OpenCV's `%d.` of the rounded value does.
        return format!("{}.", v as i64);
    }
    format_g(v, digits)
}

/// C's `%.{p}g` for a finite value.
fn format_g(v: f64, p: usize) -> String {
    let p = p.max(1);
    let sci = format!("{:.*e}", p - 1, v);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci.as_str(), "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if exp < -4 || exp >= p as i32 {
        let m = strip_zeros(mantissa);
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{m}e{sign}{:02}", exp.unsigned_abs())
    } else {
        let decimals = usize::try_from(p as i32 - 1 - exp).unwrap_or(0);
        strip_zeros(&format!("{v:.decimals$}")).to_string()
    }
}

/// `%g` drops trailing zeros of the fraction, and the point when nothing follows it.
fn strip_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A scalar's text: plain ones as they are, strings quoted where OpenCV quotes them.
fn scalar_text(s: &FsScalar) -> String {
    if s.quoted {
        opencv_string(&s.text)
    } else if s.text.is_empty() {
        "\"\"".into()
    } else {
        s.text.clone()
    }
}

/// A string as OpenCV's YAML writer emits it: bare when it holds only letters, digits and
/// `_ -()/+;` and space, and does not start like a number or with a space; else double-quoted,
/// with `\` escapes for quotes, backslashes and unprintable bytes.
#[must_use]
pub fn opencv_string(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut need_quote = bytes.first().is_none_or(|&c| c == b' ');
    let mut body = String::with_capacity(s.len() + 2);
    for &c in bytes {
        if !need_quote && !c.is_ascii_alphanumeric() && !b"_ -()/+;".contains(&c) {
            need_quote = true;
        }
        let printable = (0x20..0x7f).contains(&c);
        if !c.is_ascii_alphanumeric() && (!printable || matches!(c, b'\\' | b'\'' | b'"')) {
            body.push('\\');
            match c {
                _ if printable => body.push(char::from(c)),
                b'\n' => body.push('n'),
                b'\r' => body.push('r'),
                b'\t' => body.push('t'),
                _ => {
                    let _ = write!(body, "x{c:02x}");
                }
            }
        } else {
            body.push(char::from(c));
        }
    }
    if !need_quote
        && bytes
            .first()
            .is_some_and(|&c| c.is_ascii_digit() || b"+-.".contains(&c))
    {
        need_quote = true;
    }
    if need_quote {
        format!("\"{body}\"")
    } else {
        body
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_match_cv2() {
        // Each pair: value, what cv2.FileStorage 4.10 wrote for it.
        let cases: [(f64, &str); 16] = [
            (700.123456789, "700.12345678899999"),
            (0.01, "0.01"),
            (1e-4, "0.0001"),
            (-2e-5, "-2.0000000000000002e-05"),
            (-120.0, "-120."),
            (1e-20, "9.9999999999999995e-21"),
            (1e20, "1e+20"),
            (-0.0, "0."),
            (2_147_483_647.0, "2147483647."),
            (2_147_483_648.0, "2147483648"),
            (-2_147_483_648.0, "-2147483648."),
            (5e-324, "4.9406564584124654e-324"),
            (123_456_789_012.0, "123456789012"),
            (1e16, "10000000000000000"),
            (1e17, "1e+17"),
            (0.1, "0.10000000000000001"),
        ];
        for (v, want) in cases {
            assert_eq!(format_opencv_double(v), want, "{v:e}");
        }
        assert_eq!(format_opencv_double(f64::NAN), ".Nan");
        assert_eq!(format_opencv_double(f64::NEG_INFINITY), "-.Inf");
    }

    #[test]
    fn floats_match_cv2() {
        assert_eq!(format_opencv_real(f64::from(0.21f32), 9), "0.209999993");
        assert_eq!(format_opencv_real(f64::from(1e20f32), 9), "1.00000002e+20");
        assert_eq!(format_opencv_real(f64::from(35.680_28f32), 9), "35.6802788");
    }

    #[test]
    fn strings_are_quoted_like_cv2() {
        assert_eq!(opencv_string("hello world"), "hello world");
        assert_eq!(opencv_string("fisheye"), "fisheye");
        assert_eq!(opencv_string("2d"), "\"2d\"");
        assert_eq!(opencv_string("a: b"), "\"a: b\"");
        assert_eq!(opencv_string(""), "\"\"");
        assert_eq!(opencv_string("x\"y"), "\"x\\\"y\"");
        assert_eq!(opencv_string("# hi"), "\"# hi\"");
        assert_eq!(opencv_string("Thu Jan  9\n"), "\"Thu Jan  9\\n\"");
    }

    #[test]
    fn long_lists_wrap_as_cv2() {
        let m =
            FsMatrix::doubles(1, 6, vec![700.123456789, 0.0, 640.5, 0.0, 701.1, 360.25]).unwrap();
        let mut doc = FsMap::default();
        doc.insert("M1", FsNode::Matrix(m));
        assert_eq!(
            opencv_yaml_from_storage(&doc),
            "%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 1\n   cols: 6\n   dt: d\n   data: [ 700.12345678899999, 0., 640.5, 0., 701.10000000000002, 360.25 ]\n"
        );
    }
}
