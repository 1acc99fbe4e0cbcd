//! YOLO label files: one `.txt` per image, a line `class cx cy w h [confidence]` per object,
//! coordinates normalised by the image size (Ultralytics, LabelImg).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::{IoError, write_atomic};

const FORMAT: &str = "YOLO labels";
/// Normalised coordinates may overshoot 1 by this much, as Ultralytics' checker allows.
const COORD_SLACK: f64 = 0.01;

/// One object: a box in normalised image coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YoloLabel {
    /// Class index (0-based; `kiwi` 0, `calyx` 1 in this project).
    pub class: u32,
    /// Box centre x / image width.
    pub cx: f64,
    /// Box centre y / image height.
    pub cy: f64,
    /// Box width / image width.
    pub w: f64,
    /// Box height / image height.
    pub h: f64,
    /// Detector confidence (prediction files only).
    pub confidence: Option<f64>,
}

impl YoloLabel {
    /// The box in pixels as `(x_left, y_top, width, height)`. The pixel box spans the edges of
    /// the pixels: `[0, width] × [0, height]`, as YOLO's normalisation assumes.
    #[must_use]
    pub fn to_xywh_px(&self, width: u32, height: u32) -> [f64; 4] {
        let (iw, ih) = (f64::from(width), f64::from(height));
        [
            (self.cx - self.w / 2.0) * iw,
            (self.cy - self.h / 2.0) * ih,
            self.w * iw,
            self.h * ih,
        ]
    }

    /// A label from a pixel box `(x_left, y_top, width, height)`.
    #[must_use]
    pub fn from_xywh_px(class: u32, xywh: [f64; 4], width: u32, height: u32) -> Self {
        let (iw, ih) = (f64::from(width), f64::from(height));
        Self {
            class,
            cx: (xywh[0] + xywh[2] / 2.0) / iw,
            cy: (xywh[1] + xywh[3] / 2.0) / ih,
            w: xywh[2] / iw,
            h: xywh[3] / ih,
            confidence: None,
        }
    }

    /// A detector's box as a prediction label in a `width × height` image: the box clipped to
    /// the image (a calyx box padded past the edge would otherwise leave `[0, 1]`), the score
    /// as the confidence.
    #[must_use]
    pub fn from_fruit_box(b: &crate::detect::FruitBox, width: u32, height: u32) -> Self {
        let (iw, ih) = (f64::from(width), f64::from(height));
        let x0 = b.bbox.x.clamp(0.0, iw);
        let y0 = b.bbox.y.clamp(0.0, ih);
        let x1 = (b.bbox.x + b.bbox.w).clamp(0.0, iw);
        let y1 = (b.bbox.y + b.bbox.h).clamp(0.0, ih);
        Self {
            confidence: Some(b.score.clamp(0.0, 1.0)),
            ..Self::from_xywh_px(b.class as u32, [x0, y0, x1 - x0, y1 - y0], width, height)
        }
    }
}

/// Parses a YOLO label file's text; `path` names the file in errors. Blank lines are skipped.
///
/// # Errors
/// [`IoError::Format`] with the line number: a column count other than 5 or 6, a class that is
/// not a non-negative integer, a coordinate outside `[0, 1.01]`, a non-positive size, a
/// confidence outside `[0, 1]`.
pub fn parse_yolo_labels(text: &str, path: &Path) -> Result<Vec<YoloLabel>, IoError> {
    let mut labels = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let cols: Vec<&str> = line.split_whitespace().collect();
        if cols.is_empty() {
            continue;
        }
        let bad =
            |reason: String| IoError::format(FORMAT, path, Some(format!("line {}", i + 1)), reason);
        if cols.len() != 5 && cols.len() != 6 {
            return Err(bad(format!(
                "expected `class cx cy w h [confidence]`, found {} columns",
                cols.len()
            )));
        }
        let class: u32 = cols[0]
            .parse()
            .map_err(|_| bad(format!("class `{}` is not a non-negative integer", cols[0])))?;
        let mut v = [0.0f64; 5];
        for (k, slot) in v.iter_mut().enumerate().take(cols.len() - 1) {
            let text = cols[k + 1];
            *slot = text
                .parse()
                .map_err(|_| bad(format!("`{text}` is not a number")))?;
            if !slot.is_finite() {
                return Err(bad(format!("`{text}` is not finite")));
            }
        }
        for (name, value) in [("cx", v[0]), ("cy", v[1]), ("w", v[2]), ("h", v[3])] {
            if !(0.0..=1.0 + COORD_SLACK).contains(&value) {
                return Err(bad(format!(
                    "{name} = {value} is outside the normalised range [0, 1]"
                )));
            }
        }
        if v[2] <= 0.0 || v[3] <= 0.0 {
            return Err(bad(format!("box size {} x {} is not positive", v[2], v[3])));
        }
        let confidence = (cols.len() == 6).then_some(v[4]);
        if let Some(c) = confidence
            && !(0.0..=1.0).contains(&c)
        {
            return Err(bad(format!("confidence {c} is outside [0, 1]")));
        }
        labels.push(YoloLabel {
            class,
            cx: v[0],
            cy: v[1],
            w: v[2],
            h: v[3],
            confidence,
        });
    }
    Ok(labels)
}

/// Reads a YOLO label file. A missing file is an error; an empty file is no objects.
///
/// # Errors
/// [`IoError::Os`] when unreadable, else as [`parse_yolo_labels`].
pub fn read_yolo_labels(path: &Path) -> Result<Vec<YoloLabel>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_yolo_labels(&text, path)
}

/// Reads a class-name list, one name per line (LabelImg's `classes.txt`, the order of
/// Ultralytics' `names`); blank lines are skipped, names are trimmed.
///
/// # Errors
/// [`IoError::Os`] when unreadable, [`IoError::Format`] when a name appears twice.
pub fn read_class_names(path: &Path) -> Result<Vec<String>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    let mut names: Vec<String> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let name = line.trim();
        if name.is_empty() {
            continue;
        }
        if names.iter().any(|n| n == name) {
            return Err(IoError::format(
                "class names",
                path,
                Some(format!("line {}", i + 1)),
                format!("class `{name}` appears twice"),
            ));
        }
        names.push(name.to_owned());
    }
    Ok(names)
}

/// The text of a YOLO label file, LabelImg's `%d %.6f %.6f %.6f %.6f` (plus ` %.6f` confidence).
#[must_use]
pub fn yolo_labels_text(labels: &[YoloLabel]) -> String {
    let mut s = String::new();
    for l in labels {
        let _ = write!(
            s,
            "{} {:.6} {:.6} {:.6} {:.6}",
            l.class, l.cx, l.cy, l.w, l.h
        );
        if let Some(c) = l.confidence {
            let _ = write!(s, " {c:.6}");
        }
        s.push('\n');
    }
    s
}

/// Writes a YOLO label file atomically.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be written.
pub fn write_yolo_labels(path: &Path, labels: &[YoloLabel]) -> Result<(), IoError> {
    write_atomic(path, yolo_labels_text(labels).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_pixel_boxes() {
        let labels = vec![
            YoloLabel::from_xywh_px(0, [100.0, 50.0, 64.0, 80.0], 1280, 720),
            YoloLabel {
                confidence: Some(0.875),
                ..YoloLabel::from_xywh_px(1, [0.0, 0.0, 12.8, 7.2], 1280, 720)
            },
        ];
        let text = yolo_labels_text(&labels);
        assert_eq!(
            text,
            "0 0.103125 0.125000 0.050000 0.111111\n1 0.005000 0.005000 0.010000 0.010000 0.875000\n"
        );
        let back = parse_yolo_labels(&text, Path::new("a.txt")).unwrap();
        assert_eq!(back.len(), 2);
        let px = back[0].to_xywh_px(1280, 720);
        // Six decimals of a normalised coordinate: better than 1e-6 · 1280 px.
        for (a, b) in px.iter().zip([100.0, 50.0, 64.0, 80.0]) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        assert_eq!(back[1].confidence, Some(0.875));
    }

    #[test]
    fn bad_lines_are_named() {
        for (text, needle) in [
            ("0 0.5 0.5 0.1\n", "4 columns"),
            ("x 0.5 0.5 0.1 0.1\n", "class"),
            ("\n0 0.5 1.5 0.1 0.1\n", "line 2"),
            ("0 0.5 0.5 0 0.1\n", "not positive"),
            ("0 0.5 0.5 0.1 0.1 2\n", "confidence"),
            ("0 nan 0.5 0.1 0.1\n", "not finite"),
        ] {
            let err = parse_yolo_labels(text, Path::new("l.txt"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(needle) && err.ends_with("l.txt"),
                "{text:?}: {err}"
            );
        }
        assert!(
            parse_yolo_labels("\n\n", Path::new("e.txt"))
                .unwrap()
                .is_empty()
        );
    }
}
