//! `lidarstereo eval detect`: box mAP of detections against ground truth, as pycocotools
//! (default), Ultralytics or the Pascal VOC devkit compute it.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, ValueEnum};
use schemars::JsonSchema;
use serde::Serialize;

use super::args::ImageSize;
use super::eval_detect_load::{Loaded, load};
use super::eval_inputs::Problems;
use super::output;
use super::pr_curve_svg::{Curve, pr_curves_svg};
use lidarstereo::eval::{CocoResult, VocMetric, evaluate_coco, evaluate_ultralytics, evaluate_voc};
use lidarstereo::io;

/// Which reference the figures follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum DetectMethod {
    /// pycocotools COCOeval: 101-point interpolation, greedy matching by score, 100 per image.
    Coco,
    /// Ultralytics val: matching by IoU, trapezoid-integrated envelope.
    Ultralytics,
    /// Pascal VOC 2010+ all-point AP at IoU > 0.5 (mAP50 only).
    Voc,
    /// Pascal VOC 2007 11-point AP at IoU > 0.5 (mAP50 only).
    Voc11,
}

/// Arguments of `eval detect`.
#[derive(Debug, Args)]
pub struct EvalDetectArgs {
    /// Detections: a folder of YOLO .txt files (6th column the confidence), a folder of VOC
    /// .xml files (with <score>), or a COCO results .json (with a COCO --gt).
    #[arg(long, value_name = "DIR|FILE")]
    pub pred: PathBuf,
    /// Ground truth: a folder of YOLO .txt or VOC .xml (LabelImg) files, or a COCO .json.
    #[arg(long, value_name = "DIR|FILE")]
    pub gt: PathBuf,
    /// Class names in class-number order (default: COCO categories, classes.txt, VOC names).
    #[arg(long, value_name = "A,B,…", value_delimiter = ',')]
    pub names: Option<Vec<String>>,
    /// Which tool's definition of mAP.
    #[arg(long, value_enum, default_value_t = DetectMethod::Coco)]
    pub method: DetectMethod,
    /// Image size for YOLO boxes (default: from the GT file or the image files' headers).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<ImageSize>,
    /// Write one SVG per class of pycocotools' interpolated precision–recall curves at IoU 0.50
    /// and 0.75 (whatever --method) into this folder.
    #[arg(long, value_name = "DIR")]
    pub pr_curves: Option<PathBuf>,
    /// Score what can be scored when prediction files are missing or unpaired (listed on
    /// stderr): a GT image without a prediction file has no detections.
    #[arg(long)]
    pub allow_missing: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// One class's AP.
#[derive(Debug, Serialize, JsonSchema)]
pub struct ClassAp {
    /// AP at IoU 0.50; `null` when the class has no ground truth.
    pub ap50: Option<f64>,
    /// AP averaged over IoU 0.50:0.05:0.95; `null` without ground truth or for VOC methods.
    pub ap50_95: Option<f64>,
}

/// Per-class figures keyed by class name, in class order.
#[derive(Debug)]
pub struct PerClass(pub Vec<(String, ClassAp)>);

impl Serialize for PerClass {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl JsonSchema for PerClass {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "PerClass".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        <std::collections::BTreeMap<String, ClassAp>>::json_schema(generator)
    }
}

/// `eval detect --json` (schema `lidarstereo/eval-detect/v1`); fractions in 0–1.
#[derive(Debug, Serialize, JsonSchema)]
pub struct EvalDetectReport {
    /// Always `lidarstereo/eval-detect/v1`.
    pub schema: &'static str,
    /// The definition used.
    pub method: DetectMethod,
    /// mAP over IoU 0.50:0.05:0.95; `null` for VOC methods or without ground truth.
    pub map50_95: Option<f64>,
    /// mAP at IoU 0.50.
    pub map50: Option<f64>,
    /// mAP at IoU 0.75; `null` for VOC methods.
    pub map75: Option<f64>,
    /// Per class, by name.
    pub per_class: PerClass,
}

fn report(
    l: &Loaded,
    method: DetectMethod,
    coco: Option<&CocoResult>,
) -> anyhow::Result<EvalDetectReport> {
    let names = &l.class_names;
    let (map50_95, map50, map75, per): (_, _, _, Vec<ClassAp>) = match method {
        DetectMethod::Coco => {
            let r = coco.context("COCO result missing")?;
            let per = r
                .per_class
                .iter()
                .map(|c| ClassAp {
                    ap50: c.ap50,
                    ap50_95: c.ap50_95,
                })
                .collect();
            (r.map50_95(), r.map50(), r.map75(), per)
        }
        DetectMethod::Ultralytics => {
            let r = evaluate_ultralytics(&l.set)?;
            let per = (0..names.len())
                .map(|k| ClassAp {
                    ap50: r.ap50(k),
                    ap50_95: r.ap50_95(k),
                })
                .collect();
            let any_gt = r.per_class.iter().any(Option::is_some);
            let some = |v: f64| any_gt.then_some(v);
            (some(r.map50_95), some(r.map50), some(r.map75), per)
        }
        DetectMethod::Voc | DetectMethod::Voc11 => {
            let metric = if method == DetectMethod::Voc {
                VocMetric::AllPoint
            } else {
                VocMetric::Voc07
            };
            let r = evaluate_voc(&l.set, metric, 0.5)?;
            let per = r
                .per_class
                .iter()
                .map(|&ap| ClassAp {
                    ap50: ap,
                    ap50_95: None,
                })
                .collect();
            (None, r.map, None, per)
        }
    };
    Ok(EvalDetectReport {
        schema: "lidarstereo/eval-detect/v1",
        method,
        map50_95,
        map50,
        map75,
        per_class: PerClass(names.iter().cloned().zip(per).collect()),
    })
}

fn write_curves(dir: &std::path::Path, l: &Loaded, r: &CocoResult) -> anyhow::Result<usize> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = 0;
    for (k, name) in l.class_names.iter().enumerate() {
        let (Some(p50), Some(p75)) = (r.pr_curve(0, k), r.pr_curve(5, k)) else {
            continue;
        };
        let ap = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
        let c = r.per_class.get(k).copied();
        let curves = [
            Curve {
                label: format!("IoU 0.50  AP {}", ap(c.and_then(|c| c.ap50))),
                colour: "#1f77b4",
                points: p50,
            },
            Curve {
                label: format!("IoU 0.75  AP {}", ap(c.and_then(|c| c.ap75))),
                colour: "#ff7f0e",
                points: p75,
            },
        ];
        let safe: String = name
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let svg = pr_curves_svg(&format!("{name}: precision–recall (pycocotools)"), &curves);
        io::write_atomic(&dir.join(format!("pr_{safe}.svg")), svg.as_bytes())?;
        written += 1;
    }
    Ok(written)
}

/// Runs `eval detect`.
///
/// # Errors
/// Unreadable or malformed inputs, unknown classes, images of unknown size.
pub fn run(args: &EvalDetectArgs) -> anyhow::Result<ExitCode> {
    if let Some(dir) = &args.pr_curves {
        super::flags::refuse_nonempty_dir(dir, args.output.force)?;
    }
    let mut problems = Problems::default();
    let loaded = load(
        &args.gt,
        &args.pred,
        args.names.as_deref(),
        args.image_size,
        &mut problems,
    )?;
    if let Some(code) = problems.report(args.allow_missing) {
        return Ok(code);
    }
    let coco = if args.method == DetectMethod::Coco || args.pr_curves.is_some() {
        Some(evaluate_coco(&loaded.set)?)
    } else {
        None
    };
    let rep = report(&loaded, args.method, coco.as_ref())?;
    let curves = match (&args.pr_curves, &coco) {
        (Some(dir), Some(r)) => Some((write_curves(dir, &loaded, r)?, dir)),
        _ => None,
    };
    if args.output.json {
        output::json(&rep)?;
    } else {
        print_table(&rep, &loaded);
        if let Some((n, dir)) = curves {
            output::line(&format!(
                "precision–recall curves: {n} SVG file(s) in {}",
                dir.display()
            ));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(r: &EvalDetectReport, l: &Loaded) {
    let f = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4}"));
    output::line(&format!(
        "method {}: {} images, {} GT boxes, {} detections",
        r.method
            .to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_owned()),
        l.set.num_images,
        l.set.gt.len(),
        l.set.dets.len()
    ));
    output::line(&format!(
        "{:<16} {:>7} {:>7} {:>8} {:>8}",
        "class", "GT", "dets", "AP50", "AP50-95"
    ));
    for (k, (name, ap)) in r.per_class.0.iter().enumerate() {
        output::line(&format!(
            "{name:<16} {:>7} {:>7} {:>8} {:>8}",
            l.gt_per_class.get(k).copied().unwrap_or(0),
            l.dets_per_class.get(k).copied().unwrap_or(0),
            f(ap.ap50),
            f(ap.ap50_95)
        ));
    }
    output::line(&format!(
        "mAP50 {}  mAP50-95 {}  mAP75 {}",
        f(r.map50),
        f(r.map50_95),
        f(r.map75)
    ));
}
