//! Label files to locate boxes, and located fruits to fruit CSV rows and report records.

use serde::Serialize;

use crate::io::{FruitRow, YoloLabel};
use crate::locate::{FruitBoxClass, LocateBox, LocateOutcome, PixelBox};

/// The boxes of a YOLO label file for [`crate::locate::locate_fruits`] (raw left image of
/// `width × height`), with the 0-based line each came from. Classes other than 0 (kiwi) and
/// 1 (calyx) are left out.
#[must_use]
pub fn locate_boxes_from_yolo(
    labels: &[YoloLabel],
    width: u32,
    height: u32,
) -> (Vec<LocateBox>, Vec<usize>) {
    let mut boxes = Vec::new();
    let mut lines = Vec::new();
    for (line, l) in labels.iter().enumerate() {
        let Some(class) = FruitBoxClass::from_yolo(l.class) else {
            continue;
        };
        let [x, y, w, h] = l.to_xywh_px(width, height);
        boxes.push(LocateBox {
            class,
            bbox: PixelBox {
                x_min: x,
                y_min: y,
                x_max: x + w,
                y_max: y + h,
            },
            score: l.confidence,
        });
        lines.push(line);
    }
    (boxes, lines)
}

/// One located fruit with what it was located from (the facts the fruit CSV has no columns
/// for: its reader takes exactly DESIGN.md's eight).
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FruitRecord {
    /// The fruit CSV id: the 0-based line of the fruit box in the label file.
    pub id: u64,
    /// `calyx` (the calyx box's centre) or `kiwi` (the fruit box's, the fallback).
    pub class: FruitBoxClass,
    /// Pixel in the raw left image, pixel-centre convention.
    pub u_px: f64,
    /// Pixel row in the raw left image.
    pub v_px: f64,
    /// The same pixel in the rectified left image `[u, v]`.
    pub uv_rect_px: [f64; 2],
    /// Position in the left camera frame `[x, y, z]`, m.
    pub xyz_m: [f64; 3],
    /// The disparity used (median over the box's central part), px.
    pub disparity_px: f64,
    /// Median absolute deviation of the disparities used, px.
    pub disparity_mad_px: f64,
    /// Valid disparities used.
    pub valid_px: usize,
    /// Pixels in the sampled region.
    pub region_px: usize,
    /// Line of the fruit box in the label file.
    pub fruit_line: usize,
    /// Line of its calyx box, if one was paired with it.
    pub calyx_line: Option<usize>,
    /// Radius added behind the seen surface (fruit-box fallback located at the centre), m.
    pub radius_m: Option<f64>,
}

/// A box that gave no position.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct UnlocatedRecord {
    /// Its 0-based line in the label file.
    pub line: usize,
    /// Why.
    pub reason: String,
}

/// A box under the score threshold, not located.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SkippedRecord {
    /// Its 0-based line in the label file.
    pub line: usize,
    /// Its confidence.
    pub score: Option<f64>,
}

/// The records of a [`LocateOutcome`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocateRecords {
    /// Located fruits.
    pub fruits: Vec<FruitRecord>,
    /// Boxes that gave no position.
    pub unlocated: Vec<UnlocatedRecord>,
    /// Boxes under the score threshold.
    pub skipped: Vec<SkippedRecord>,
}

/// The records of `outcome`; `lines` maps box indices to label-file lines.
#[must_use]
pub fn fruit_records(outcome: &LocateOutcome, lines: &[usize]) -> LocateRecords {
    let line = |i: usize| lines.get(i).copied().unwrap_or(i);
    let located = outcome
        .located
        .iter()
        .map(|f| FruitRecord {
            id: line(f.fruit_box) as u64,
            class: f.source,
            u_px: f.uv_px[0],
            v_px: f.uv_px[1],
            uv_rect_px: f.uv_rect_px,
            xyz_m: f.xyz_m,
            disparity_px: f.sample.disparity_px,
            disparity_mad_px: f.sample.mad_px,
            valid_px: f.sample.valid_px,
            region_px: f.sample.region_px,
            fruit_line: line(f.fruit_box),
            calyx_line: f.calyx_box.map(line),
            radius_m: f.radius_m,
        })
        .collect();
    let unlocated = outcome
        .unlocated
        .iter()
        .map(|u| UnlocatedRecord {
            line: line(u.box_index),
            reason: u.reason.clone(),
        })
        .collect();
    let skipped = outcome
        .skipped
        .iter()
        .map(|s| SkippedRecord {
            line: line(s.box_index),
            score: s.score,
        })
        .collect();
    LocateRecords {
        fruits: located,
        unlocated,
        skipped,
    }
}

/// Fruit CSV rows of `records` in frame `frame`.
#[must_use]
pub fn fruit_rows(records: &[FruitRecord], frame: u64) -> Vec<FruitRow> {
    records
        .iter()
        .map(|r| FruitRow {
            id: r.id,
            frame,
            class: r.class.name().into(),
            u_px: r.u_px,
            v_px: r.v_px,
            xyz_m: r.xyz_m,
        })
        .collect()
}
