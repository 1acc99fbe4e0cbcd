//! Pascal VOC XML annotation files as LabelImg writes them (`libs/pascal_voc_io.py`): one
//! `<annotation>` per image with `<size>` and an `<object>` per box
//! (`<name>`, `<truncated>`, `<difficult>`, `<bndbox><xmin/><ymin/><xmax/><ymax/></bndbox>`).
//!
//! Parsed with `roxmltree`: a small, dependency-free, read-only DOM that rejects DTDs (no entity
//! expansion bombs) and reports line and column; LabelImg files are a few kB, so a DOM is the
//! simplest correct reader. Coordinates follow LabelImg's reader, `int(float(text))`
//! (truncation towards zero, so `"12.9"` is 12); `difficult` and `truncated` follow
//! py-faster-rcnn's `int(text)` (non-zero is true), and are false when absent. A detector's
//! confidence may be given per object as `<score>` (or `<confidence>`), an extension that
//! prediction files use; annotation files have none.

use std::fmt::Write as _;
use std::path::Path;

use crate::io::{IoError, write_atomic};

const FORMAT: &str = "Pascal VOC XML";
/// Coordinates beyond this magnitude are refused (they would lose integer precision in `f64`).
const MAX_COORD: f64 = 1e9;

/// One object of a VOC annotation.
#[derive(Clone, Debug, PartialEq)]
pub struct VocObject {
    /// Class name (`<name>`, trimmed).
    pub name: String,
    /// `[xmin, ymin, xmax, ymax]`, integer pixels, inclusive corners (VOC's convention).
    pub bndbox: [i64; 4],
    /// `<difficult>`: scored as neither hit nor miss by the VOC evaluator.
    pub difficult: bool,
    /// `<truncated>`: the object extends beyond the image (LabelImg: it touches the border).
    pub truncated: bool,
    /// `<score>` / `<confidence>`: a detector's confidence (prediction files only).
    pub score: Option<f64>,
}

/// One VOC annotation file.
#[derive(Clone, Debug, PartialEq)]
pub struct VocAnnotation {
    /// `<filename>` (the image's file name), empty when absent.
    pub filename: String,
    /// `<size>` `(width, height)`, pixels; `None` when absent or zero (LabelImg writes 0 when
    /// it did not know the size).
    pub size: Option<(u32, u32)>,
    /// The objects, in file order.
    pub objects: Vec<VocObject>,
}

/// Parses VOC XML text; `path` names the file in errors.
///
/// # Errors
/// [`IoError::Format`] with the line: XML that does not parse (with roxmltree's line and
/// column), a root other than `<annotation>`, an `<object>` without `<name>` or `<bndbox>`, a
/// coordinate that is not a finite number, `xmax < xmin` or `ymax < ymin`, a flag or size that
/// is not an integer, a score that is not finite.
pub fn parse_voc_xml(text: &str, path: &Path) -> Result<VocAnnotation, IoError> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| IoError::format(FORMAT, path, None, e.to_string()))?;
    let line_of =
        |n: roxmltree::Node<'_, '_>| format!("line {}", doc.text_pos_at(n.range().start).row);
    let bad = |n: roxmltree::Node<'_, '_>, reason: String| {
        IoError::format(FORMAT, path, Some(line_of(n)), reason)
    };
    let root = doc.root_element();
    if !root.has_tag_name("annotation") {
        return Err(bad(
            root,
            format!(
                "root element is <{}>, expected <annotation>",
                root.tag_name().name()
            ),
        ));
    }
    let int = |n: roxmltree::Node<'_, '_>, what: &str| -> Result<i64, IoError> {
        let t = text_of(n);
        t.parse::<i64>()
            .map_err(|_| bad(n, format!("<{what}> `{t}` is not an integer")))
    };
    let filename = child(root, "filename").map(text_of).unwrap_or_default();
    let size = match child(root, "size") {
        None => None,
        Some(s) => {
            let dim = |tag: &str| -> Result<i64, IoError> {
                child(s, tag).map_or(Ok(0), |n| int(n, tag))
            };
            let (w, h) = (dim("width")?, dim("height")?);
            match (u32::try_from(w), u32::try_from(h)) {
                (Ok(0), _) | (_, Ok(0)) => None,
                (Ok(w), Ok(h)) => Some((w, h)),
                _ => return Err(bad(s, format!("image size {w} x {h} is not a valid size"))),
            }
        }
    };
    let mut objects = Vec::new();
    for obj in root.children().filter(|c| c.has_tag_name("object")) {
        let name = child(obj, "name")
            .map(text_of)
            .filter(|n| !n.is_empty())
            .ok_or_else(|| bad(obj, "<object> has no <name>".into()))?;
        let bb = child(obj, "bndbox")
            .ok_or_else(|| bad(obj, format!("<object> `{name}` has no <bndbox>")))?;
        let mut bndbox = [0i64; 4];
        for (slot, tag) in bndbox.iter_mut().zip(["xmin", "ymin", "xmax", "ymax"]) {
            let n = child(bb, tag).ok_or_else(|| bad(bb, format!("<bndbox> has no <{tag}>")))?;
            let t = text_of(n);
            // LabelImg: int(float(text)).
            let v = t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && v.abs() < MAX_COORD)
                .ok_or_else(|| bad(n, format!("<{tag}> `{t}` is not a finite number")))?;
            *slot = v.trunc() as i64;
        }
        if bndbox[2] < bndbox[0] || bndbox[3] < bndbox[1] {
            return Err(bad(
                bb,
                format!(
                    "box of `{name}` has xmin {} ymin {} xmax {} ymax {}: max below min",
                    bndbox[0], bndbox[1], bndbox[2], bndbox[3]
                ),
            ));
        }
        let flag = |tag: &str| -> Result<bool, IoError> {
            child(obj, tag).map_or(Ok(false), |n| int(n, tag).map(|v| v != 0))
        };
        let score = match child(obj, "score").or_else(|| child(obj, "confidence")) {
            None => None,
            Some(n) => {
                let t = text_of(n);
                Some(
                    t.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(n, format!("score `{t}` is not a finite number")))?,
                )
            }
        };
        objects.push(VocObject {
            difficult: flag("difficult")?,
            truncated: flag("truncated")?,
            name,
            bndbox,
            score,
        });
    }
    Ok(VocAnnotation {
        filename,
        size,
        objects,
    })
}

/// The first child element named `tag`.
fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

/// An element's text, trimmed.
fn text_of(n: roxmltree::Node<'_, '_>) -> String {
    n.text().unwrap_or("").trim().to_owned()
}

/// Reads a VOC XML annotation file.
///
/// # Errors
/// [`IoError::Os`] when unreadable (or not UTF-8), else as [`parse_voc_xml`].
pub fn read_voc_xml(path: &Path) -> Result<VocAnnotation, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_voc_xml(&text, path)
}

/// Escapes the five XML special characters.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The text of a VOC annotation file in LabelImg's layout (tab-indented; `<score>` only for
/// objects that have one).
#[must_use]
pub fn voc_xml_text(ann: &VocAnnotation) -> String {
    let (w, h) = ann.size.unwrap_or((0, 0));
    let mut s = format!(
        "<annotation>\n\t<folder></folder>\n\t<filename>{}</filename>\n\t<source>\n\t\t<database>Unknown</database>\n\t</source>\n\t<size>\n\t\t<width>{w}</width>\n\t\t<height>{h}</height>\n\t\t<depth>3</depth>\n\t</size>\n\t<segmented>0</segmented>\n",
        escape(&ann.filename)
    );
    for o in &ann.objects {
        let [x0, y0, x1, y1] = o.bndbox;
        let _ = write!(
            s,
            "\t<object>\n\t\t<name>{}</name>\n\t\t<pose>Unspecified</pose>\n\t\t<truncated>{}</truncated>\n\t\t<difficult>{}</difficult>\n",
            escape(&o.name),
            u8::from(o.truncated),
            u8::from(o.difficult)
        );
        if let Some(c) = o.score {
            let _ = writeln!(s, "\t\t<score>{c}</score>");
        }
        let _ = write!(
            s,
            "\t\t<bndbox>\n\t\t\t<xmin>{x0}</xmin>\n\t\t\t<ymin>{y0}</ymin>\n\t\t\t<xmax>{x1}</xmax>\n\t\t\t<ymax>{y1}</ymax>\n\t\t</bndbox>\n\t</object>\n"
        );
    }
    s.push_str("</annotation>\n");
    s
}

/// Writes a VOC annotation file atomically.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be written.
pub fn write_voc_xml(path: &Path, ann: &VocAnnotation) -> Result<(), IoError> {
    write_atomic(path, voc_xml_text(ann).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const P: &str = "a.xml";

    /// A file as LabelImg 1.8 writes it (with `verified`, a float coordinate, a missing flag).
    const LABELIMG: &str = r#"<annotation verified="yes">
	<folder>images</folder>
	<filename>kiwi_001.jpg</filename>
	<path>/data/images/kiwi_001.jpg</path>
	<source>
		<database>Unknown</database>
	</source>
	<size>
		<width>1280</width>
		<height>720</height>
		<depth>3</depth>
	</size>
	<segmented>0</segmented>
	<object>
		<name>kiwi</name>
		<pose>Unspecified</pose>
		<truncated>1</truncated>
		<difficult>0</difficult>
		<bndbox>
			<xmin>1</xmin>
			<ymin>20</ymin>
			<xmax>120.9</xmax>
			<ymax>140</ymax>
		</bndbox>
	</object>
	<object>
		<name> calyx </name>
		<difficult>1</difficult>
		<bndbox><xmin>300</xmin><ymin>301</ymin><xmax>310</xmax><ymax>311</ymax></bndbox>
	</object>
</annotation>
"#;

    #[test]
    fn reads_labelimg_files() {
        let a = parse_voc_xml(LABELIMG, Path::new(P)).unwrap();
        assert_eq!(a.filename, "kiwi_001.jpg");
        assert_eq!(a.size, Some((1280, 720)));
        assert_eq!(a.objects.len(), 2);
        assert_eq!(a.objects[0].bndbox, [1, 20, 120, 140]);
        assert!(a.objects[0].truncated && !a.objects[0].difficult);
        assert_eq!(a.objects[1].name, "calyx");
        assert!(a.objects[1].difficult && !a.objects[1].truncated);
        assert_eq!(a.objects[1].score, None);
    }

    #[test]
    fn round_trip_with_scores() {
        let a = VocAnnotation {
            filename: "a&b.png".into(),
            size: Some((640, 480)),
            objects: vec![VocObject {
                name: "kiwi".into(),
                bndbox: [3, 4, 50, 60],
                difficult: true,
                truncated: false,
                score: Some(0.875),
            }],
        };
        let back = parse_voc_xml(&voc_xml_text(&a), Path::new(P)).unwrap();
        assert_eq!(back, a);
    }

    #[test]
    fn bad_files_name_the_line() {
        for (text, needle) in [
            (
                "<annotation><object><name>k</name></object></annotation>",
                "no <bndbox>",
            ),
            ("<a/>", "expected <annotation>"),
            (
                "<annotation>\n<object><name>k</name><bndbox><xmin>x</xmin></bndbox></object></annotation>",
                "line 2",
            ),
            (
                "<annotation><object><name>k</name><bndbox><xmin>5</xmin><ymin>0</ymin><xmax>4</xmax><ymax>1</ymax></bndbox></object></annotation>",
                "max below min",
            ),
            (
                "<annotation><object><name>k</name><difficult>yes</difficult><bndbox><xmin>0</xmin><ymin>0</ymin><xmax>4</xmax><ymax>1</ymax></bndbox></object></annotation>",
                "<difficult>",
            ),
            ("<annotation><object>", "never closed"),
            ("<!DOCTYPE a [<!ENTITY x \"y\">]><annotation/>", "DTD"),
        ] {
            let err = parse_voc_xml(text, Path::new(P)).unwrap_err().to_string();
            assert!(err.contains(needle) && err.ends_with(P), "{text:?}: {err}");
        }
    }

    #[test]
    fn truncation_at_every_byte_is_an_error_or_a_value() {
        for n in 0..LABELIMG.len() {
            if let Some(t) = LABELIMG.get(..n) {
                // Cut inside the closing tag or after it may still parse; it must not panic,
                // and a cut before the last </object> must fail.
                let r = parse_voc_xml(t, Path::new(P));
                if n < LABELIMG.rfind("</object>").unwrap_or(0) {
                    assert!(r.is_err(), "cut at {n} parsed");
                }
            }
        }
    }

    proptest! {
        #[test]
        fn corruption_never_panics(edits in prop::collection::vec((0usize..LABELIMG.len(), 0u8..128), 1..8)) {
            let mut bytes = LABELIMG.as_bytes().to_vec();
            for (i, b) in edits {
                bytes[i] = b;
            }
            if let Ok(text) = std::str::from_utf8(&bytes) {
                let _ = parse_voc_xml(text, Path::new(P));
            }
        }
    }
}
