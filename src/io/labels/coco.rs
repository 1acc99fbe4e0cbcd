//! COCO JSON: the ground-truth file (`images`, `annotations`, `categories`) and the results
//! file that detectors write for `COCO.loadRes` (a list of `{image_id, category_id, bbox,
//! score}`). Boxes are `[x, y, w, h]` in pixels, top-left corner, no `+1`.
//!
//! Only the fields box evaluation reads are kept; others (`segmentation`, `info`, `licenses`)
//! are ignored. Ids are non-negative integers. `iscrowd` may be `0`/`1` or a boolean.

use std::collections::HashSet;
use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize};

use crate::io::IoError;

const FORMAT: &str = "COCO JSON";
const RESULTS: &str = "COCO results JSON";

/// An entry of `images`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CocoImage {
    /// Image id.
    pub id: u64,
    /// File name (images are paired with other label files by its stem).
    #[serde(default)]
    pub file_name: String,
    /// Width, pixels (0 when absent).
    #[serde(default)]
    pub width: u32,
    /// Height, pixels (0 when absent).
    #[serde(default)]
    pub height: u32,
}

/// An entry of `annotations`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CocoAnnotation {
    /// Annotation id.
    #[serde(default)]
    pub id: u64,
    /// The image it belongs to.
    pub image_id: u64,
    /// Its category.
    pub category_id: u64,
    /// `[x, y, w, h]`, pixels.
    pub bbox: [f64; 4],
    /// Area used for COCO's small/medium/large ranges (the mask area in official COCO);
    /// absent: `w · h`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<f64>,
    /// A crowd region.
    #[serde(default, deserialize_with = "crowd_flag")]
    pub iscrowd: bool,
}

/// An entry of `categories`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CocoCategory {
    /// Category id.
    pub id: u64,
    /// Name.
    pub name: String,
}

/// A COCO ground-truth file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CocoGt {
    /// Every image evaluated (also those without annotations).
    pub images: Vec<CocoImage>,
    /// The boxes.
    #[serde(default)]
    pub annotations: Vec<CocoAnnotation>,
    /// The categories; evaluated in order of id, as pycocotools sorts them.
    pub categories: Vec<CocoCategory>,
}

/// One detection of a COCO results file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CocoDetection {
    /// The image.
    pub image_id: u64,
    /// The category.
    pub category_id: u64,
    /// `[x, y, w, h]`, pixels.
    pub bbox: [f64; 4],
    /// Confidence.
    pub score: f64,
}

/// `iscrowd` as `0`/`1` or `true`/`false`.
fn crowd_flag<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Flag {
        Bool(bool),
        Int(u64),
    }
    Ok(match Flag::deserialize(d)? {
        Flag::Bool(b) => b,
        Flag::Int(i) => i != 0,
    })
}

fn json_error(format: &'static str, path: &Path, e: &serde_json::Error) -> IoError {
    IoError::format(
        format,
        path,
        Some(format!("line {} column {}", e.line(), e.column())),
        e.to_string(),
    )
}

fn check_box(format: &'static str, path: &Path, key: String, b: &[f64; 4]) -> Result<(), IoError> {
    if b.iter().all(|v| v.is_finite()) && b[2] >= 0.0 && b[3] >= 0.0 {
        Ok(())
    } else {
        Err(IoError::format(
            format,
            path,
            Some(format!("key {key}")),
            format!("bbox {b:?} is not finite with non-negative size"),
        ))
    }
}

/// Parses a COCO ground-truth file's text and checks it: unique image and category ids,
/// annotations naming known images and categories, finite boxes of non-negative size, finite
/// areas.
///
/// # Errors
/// [`IoError::Format`] with the line and column of a JSON error, or the key
/// (`annotations[3].image_id`) of an inconsistency.
pub fn parse_coco_gt(text: &str, path: &Path) -> Result<CocoGt, IoError> {
    let gt: CocoGt = serde_json::from_str(text).map_err(|e| json_error(FORMAT, path, &e))?;
    let bad = |key: String, reason: String| {
        IoError::format(FORMAT, path, Some(format!("key {key}")), reason)
    };
    let mut images = HashSet::new();
    for (i, im) in gt.images.iter().enumerate() {
        if !images.insert(im.id) {
            return Err(bad(
                format!("images[{i}].id"),
                format!("image id {} appears twice", im.id),
            ));
        }
    }
    let mut cats = HashSet::new();
    for (i, c) in gt.categories.iter().enumerate() {
        if !cats.insert(c.id) {
            return Err(bad(
                format!("categories[{i}].id"),
                format!("category id {} appears twice", c.id),
            ));
        }
    }
    for (i, a) in gt.annotations.iter().enumerate() {
        if !images.contains(&a.image_id) {
            return Err(bad(
                format!("annotations[{i}].image_id"),
                format!("image id {} is not in `images`", a.image_id),
            ));
        }
        if !cats.contains(&a.category_id) {
            return Err(bad(
                format!("annotations[{i}].category_id"),
                format!("category id {} is not in `categories`", a.category_id),
            ));
        }
        check_box(FORMAT, path, format!("annotations[{i}].bbox"), &a.bbox)?;
        if let Some(area) = a.area
            && !area.is_finite()
        {
            return Err(bad(
                format!("annotations[{i}].area"),
                format!("area {area} is not finite"),
            ));
        }
    }
    Ok(gt)
}

/// Reads a COCO ground-truth file.
///
/// # Errors
/// [`IoError::Os`] when unreadable, else as [`parse_coco_gt`].
pub fn read_coco_gt(path: &Path) -> Result<CocoGt, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_coco_gt(&text, path)
}

/// Parses a COCO results file's text: a list of detections with finite boxes of non-negative
/// size and finite scores.
///
/// # Errors
/// [`IoError::Format`] with the line and column of a JSON error, or the key (`[7].score`) of a
/// bad value.
pub fn parse_coco_results(text: &str, path: &Path) -> Result<Vec<CocoDetection>, IoError> {
    let dets: Vec<CocoDetection> =
        serde_json::from_str(text).map_err(|e| json_error(RESULTS, path, &e))?;
    for (i, d) in dets.iter().enumerate() {
        check_box(RESULTS, path, format!("[{i}].bbox"), &d.bbox)?;
        if !d.score.is_finite() {
            return Err(IoError::format(
                RESULTS,
                path,
                Some(format!("key [{i}].score")),
                format!("score {} is not finite", d.score),
            ));
        }
    }
    Ok(dets)
}

/// Reads a COCO results file.
///
/// # Errors
/// [`IoError::Os`] when unreadable, else as [`parse_coco_results`].
pub fn read_coco_results(path: &Path) -> Result<Vec<CocoDetection>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    parse_coco_results(&text, path)
}

/// Checks that every detection names an image and a category of `gt` (pycocotools' `loadRes`
/// asserts the images; a detection of an unknown category would silently never count there,
/// which is almost always an id mistake, so it is refused here too).
///
/// # Errors
/// [`IoError::Format`] naming the key (`[4].image_id`) and the id, in `path` (the results file).
pub fn check_coco_results(gt: &CocoGt, dets: &[CocoDetection], path: &Path) -> Result<(), IoError> {
    let images: HashSet<u64> = gt.images.iter().map(|i| i.id).collect();
    let cats: HashSet<u64> = gt.categories.iter().map(|c| c.id).collect();
    for (i, d) in dets.iter().enumerate() {
        let (key, what, id) = if !images.contains(&d.image_id) {
            ("image_id", "image", d.image_id)
        } else if !cats.contains(&d.category_id) {
            ("category_id", "category", d.category_id)
        } else {
            continue;
        };
        return Err(IoError::format(
            RESULTS,
            path,
            Some(format!("key [{i}].{key}")),
            format!("{what} id {id} is not in the ground-truth file"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const GT: &str = r#"{"info": {"year": 2024},
 "images": [{"id": 1, "file_name": "a.jpg", "width": 640, "height": 480},
            {"id": 7, "file_name": "sub/b.png", "width": 640, "height": 480}],
 "annotations": [{"id": 1, "image_id": 1, "category_id": 2, "bbox": [10, 20, 30.5, 40],
                  "area": 900.0, "iscrowd": 0, "segmentation": []},
                 {"id": 2, "image_id": 7, "category_id": 1, "bbox": [0, 0, 5, 5], "iscrowd": true}],
 "categories": [{"id": 2, "name": "calyx"}, {"id": 1, "name": "kiwi", "supercategory": "fruit"}]}"#;

    const RES: &str = r#"[{"image_id": 1, "category_id": 2, "bbox": [10, 20, 30, 40], "score": 0.9},
 {"image_id": 7, "category_id": 1, "bbox": [1.5, 0, 5, 5], "score": 0.25}]"#;

    #[test]
    fn reads_ground_truth_and_results() {
        let gt = parse_coco_gt(GT, Path::new("gt.json")).unwrap();
        assert_eq!(gt.images.len(), 2);
        assert_eq!(gt.annotations[0].bbox, [10.0, 20.0, 30.5, 40.0]);
        assert_eq!(gt.annotations[0].area, Some(900.0));
        assert!(!gt.annotations[0].iscrowd && gt.annotations[1].iscrowd);
        assert_eq!(gt.annotations[1].area, None);
        assert_eq!(gt.categories[1].name, "kiwi");
        let dets = parse_coco_results(RES, Path::new("d.json")).unwrap();
        assert_eq!(dets[1].bbox[0], 1.5);
        check_coco_results(&gt, &dets, Path::new("d.json")).unwrap();
    }

    #[test]
    fn errors_name_the_key_or_line() {
        let p = Path::new("gt.json");
        let e = parse_coco_gt(&GT.replace("\"image_id\": 7", "\"image_id\": 8"), p).unwrap_err();
        assert!(e.to_string().contains("annotations[1].image_id"), "{e}");
        let e = parse_coco_gt(&GT.replace("\"id\": 7,", "\"id\": 1,"), p).unwrap_err();
        assert!(e.to_string().contains("images[1].id"), "{e}");
        let e = parse_coco_gt(&GT.replace("[0, 0, 5, 5]", "[0, 0, -5, 5]"), p).unwrap_err();
        assert!(e.to_string().contains("annotations[1].bbox"), "{e}");
        let e = parse_coco_gt(&GT.replace("\"width\": 640,", "\"width\": \"x\","), p).unwrap_err();
        assert!(e.to_string().contains("at line 2"), "{e}");
        let gt = parse_coco_gt(GT, p).unwrap();
        let dets = parse_coco_results(&RES.replace("\"category_id\": 1", "\"category_id\": 3"), p)
            .unwrap();
        let e = check_coco_results(&gt, &dets, Path::new("d.json")).unwrap_err();
        assert!(
            e.to_string().contains("[1].category_id") && e.to_string().ends_with("d.json"),
            "{e}"
        );
        let e = parse_coco_results("[{\"image_id\": 1}]", p).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }

    #[test]
    fn truncation_at_every_byte_is_an_error() {
        for n in 0..GT.len() - 1 {
            assert!(
                parse_coco_gt(&GT[..n], Path::new("g")).is_err(),
                "cut at {n}"
            );
        }
        for n in 0..RES.len() - 1 {
            assert!(
                parse_coco_results(&RES[..n], Path::new("r")).is_err(),
                "cut at {n}"
            );
        }
    }

    proptest! {
        #[test]
        fn corruption_never_panics(edits in prop::collection::vec((0usize..GT.len(), 0u8..128), 1..8)) {
            let mut g = GT.as_bytes().to_vec();
            let mut r = RES.as_bytes().to_vec();
            for (i, b) in edits {
                g[i] = b;
                let j = i % r.len();
                r[j] = b;
            }
            if let (Ok(g), Ok(r)) = (std::str::from_utf8(&g), std::str::from_utf8(&r)) {
                let gt = parse_coco_gt(g, Path::new("g"));
                let dets = parse_coco_results(r, Path::new("r"));
                if let (Ok(gt), Ok(dets)) = (gt, dets) {
                    let _ = check_coco_results(&gt, &dets, Path::new("r"));
                }
            }
        }
    }
}
