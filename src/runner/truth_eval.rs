//! Scoring a run against truth: the disparity (`eval stereo`), the boxes (`eval detect`, COCO)
//! and the positions (`eval locate`), pooled over captures.
//!
//! Truth is a `synth field` folder (`DIR/truth/<capture>/disparity.pfm labels.txt fruit.csv`)
//! or any folder with `<capture>/` holding those files.

use std::path::{Path, PathBuf};

use super::sources::first_existing;
use super::{CaptureOutput, RunError};
use crate::eval::{
    Aggregation, BoxXywh, CocoResult, DetBox, DetectionSet, GtBox, LocPoint, LocateConfig,
    LocateResult, StereoEvalConfig, StereoFrame, StereoFrameCounts, StereoSummary, evaluate_coco,
    evaluate_locate, evaluate_stereo_frame, summarize_stereo,
};
use crate::io::{self, FruitRow};

/// A truth kiwi and a truth calyx are one fruit when this close, m: the calyx sits on the
/// fruit's tip, half a fruit length (≤ 39 mm for the largest `synth` fruit) from its centre.
const CALYX_OF_FRUIT_M: f64 = 0.05;

/// The truth folder of `capture` under `root`.
#[must_use]
pub fn truth_dir(root: &Path, capture: &str) -> PathBuf {
    let nested = root.join("truth");
    if nested.is_dir() {
        nested.join(capture)
    } else {
        root.join(capture)
    }
}

/// One capture's truth, as read.
#[derive(Clone, Debug)]
pub struct CaptureTruth {
    /// Disparity, rectified left frame.
    pub disparity: crate::image::ImageBuf<f32>,
    /// Boxes, raw left image.
    pub labels: Vec<io::YoloLabel>,
    /// Fruit and calyx positions, left camera frame.
    pub fruit: Vec<FruitRow>,
}

/// Reads `capture`'s truth under `root`.
///
/// # Errors
/// [`RunError::Missing`] or [`RunError::Io`] naming the capture and file.
pub fn read_truth(root: &Path, capture: &str) -> Result<CaptureTruth, RunError> {
    let dir = truth_dir(root, capture);
    let io_err = |source| RunError::Io {
        capture: capture.into(),
        source,
    };
    let disp = first_existing(
        capture,
        "the truth disparity",
        &[dir.join("disparity.pfm"), dir.join("disparity.png")],
    )?;
    let labels = first_existing(capture, "the truth labels", &[dir.join("labels.txt")])?;
    let fruit = first_existing(capture, "the truth fruit CSV", &[dir.join("fruit.csv")])?;
    Ok(CaptureTruth {
        disparity: io::read_disparity(&disp).map_err(io_err)?,
        labels: io::read_yolo_labels(&labels).map_err(io_err)?,
        fruit: io::read_fruit_csv(&fruit).map_err(io_err)?,
    })
}

/// The three evaluations of a run.
#[derive(Clone, Debug)]
pub struct RunEvaluation {
    /// Disparity per capture (all valid truth pixels, no cap).
    pub stereo_per_capture: Vec<StereoSummary>,
    /// Disparity pooled over captures.
    pub stereo: StereoSummary,
    /// Boxes (COCO, classes kiwi 0 and calyx 1; detections without a confidence score 1).
    pub detect: CocoResult,
    /// Positions (every truth row, kiwi and calyx, matched across classes within the gate).
    pub locate: LocateResult,
    /// Truth fruits (kiwi rows).
    pub truth_fruits: usize,
    /// Of those, fruits whose kiwi row or calyx row a prediction matched.
    pub fruits_located: usize,
    /// The depth (truth z, m) of each matched pair, in `locate.matches` order.
    pub match_depth_m: Vec<f64>,
    /// The truth class name of each matched pair, in `locate.matches` order.
    pub match_class: Vec<String>,
    /// The box each matched prediction came from, in `locate.matches` order.
    pub match_source: Vec<crate::locate::FruitBoxClass>,
}

fn to_box(l: &io::YoloLabel, w: u32, h: u32) -> BoxXywh {
    let [x, y, bw, bh] = l.to_xywh_px(w, h);
    BoxXywh::new(x, y, bw, bh)
}

/// Scores `outputs` against `truths` (same order); `size` is the raw left image's.
///
/// # Errors
/// [`RunError::Step`] when an evaluator refuses its input (sizes, non-finite values).
pub fn evaluate_run(
    outputs: &[CaptureOutput],
    truths: &[CaptureTruth],
    size: (u32, u32),
    max_match_m: f64,
) -> Result<RunEvaluation, RunError> {
    let fail = |capture: &str, step: &'static str| {
        let capture = capture.to_owned();
        move |e: crate::eval::EvalError| RunError::Step {
            capture: capture.clone(),
            step,
            reason: e.to_string(),
        }
    };
    let cfg = StereoEvalConfig {
        max_disp_px: None,
        ..StereoEvalConfig::default()
    };
    let mut counts: Vec<StereoFrameCounts> = Vec::new();
    let mut set = DetectionSet {
        num_images: outputs.len(),
        num_classes: 2,
        ..DetectionSet::default()
    };
    let (mut pred, mut gt) = (Vec::new(), Vec::new());
    let (mut truth_fruits, mut fruit_of_calyx) = (0usize, Vec::new());
    for (k, (out, truth)) in outputs.iter().zip(truths).enumerate() {
        let frame = k as u64;
        counts.push(
            evaluate_stereo_frame(
                StereoFrame {
                    pred: &out.disparity,
                    gt: &truth.disparity,
                    mask: None,
                },
                &cfg,
            )
            .map_err(fail(&out.name, "scoring the disparity"))?,
        );
        for l in truth.labels.iter().filter(|l| l.class < 2) {
            set.gt.push(GtBox {
                image: k,
                class: l.class as usize,
                bbox: to_box(l, size.0, size.1),
                area: None,
                iscrowd: false,
                difficult: false,
            });
        }
        for l in out.labels.iter().filter(|l| l.class < 2) {
            set.dets.push(DetBox {
                image: k,
                class: l.class as usize,
                bbox: to_box(l, size.0, size.1),
                score: l.confidence.unwrap_or(1.0),
            });
        }
        for f in &out.fruits {
            pred.push(LocPoint {
                id: f.id,
                frame,
                class: 0,
                xyz_m: f.xyz_m,
            });
        }
        let kiwis: Vec<&FruitRow> = truth.fruit.iter().filter(|r| r.class == "kiwi").collect();
        truth_fruits += kiwis.len();
        for r in &truth.fruit {
            gt.push(LocPoint {
                id: r.id,
                frame,
                class: 0,
                xyz_m: r.xyz_m,
            });
            // Which truth fruit each row stands for: a kiwi itself, a calyx its nearest kiwi.
            let owner = if r.class == "kiwi" {
                Some(r.id)
            } else {
                kiwis
                    .iter()
                    .map(|k| (dist(&k.xyz_m, &r.xyz_m), k.id))
                    .filter(|(d, _)| *d <= CALYX_OF_FRUIT_M)
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, id)| id)
            };
            fruit_of_calyx.push(((frame, r.id), owner, r.class.clone(), r.xyz_m[2]));
        }
    }
    let name0 = outputs.first().map_or("-", |o| o.name.as_str());
    let detect = evaluate_coco(&set).map_err(fail(name0, "scoring the boxes"))?;
    let locate = evaluate_locate(
        &pred,
        &gt,
        &LocateConfig {
            max_match_m,
            by_class: false,
        },
    )
    .map_err(fail(name0, "scoring the positions"))?;
    let lookup = |frame: u64, id: u64| fruit_of_calyx.iter().find(|(key, ..)| *key == (frame, id));
    let mut located: Vec<(u64, u64)> = locate
        .matches
        .iter()
        .filter_map(|m| lookup(m.frame, m.gt_id).and_then(|(_, o, ..)| o.map(|o| (m.frame, o))))
        .collect();
    located.sort_unstable();
    located.dedup();
    let (match_depth_m, match_class) = locate
        .matches
        .iter()
        .map(|m| {
            lookup(m.frame, m.gt_id)
                .map_or((f64::NAN, String::new()), |(_, _, c, z)| (*z, c.clone()))
        })
        .unzip();
    let match_source = locate
        .matches
        .iter()
        .map(|m| {
            outputs
                .get(m.frame as usize)
                .and_then(|o| o.fruits.iter().find(|f| f.id == m.pred_id))
                .map_or(crate::locate::FruitBoxClass::Kiwi, |f| f.class)
        })
        .collect();
    Ok(RunEvaluation {
        stereo_per_capture: counts.iter().map(StereoFrameCounts::summary).collect(),
        stereo: summarize_stereo(&counts, Aggregation::Pooled),
        detect,
        locate,
        truth_fruits,
        fruits_located: located.len(),
        match_depth_m,
        match_class,
        match_source,
    })
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
