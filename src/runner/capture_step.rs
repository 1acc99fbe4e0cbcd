//! One capture through the loop: rectify, disparity, boxes, locate; its outputs written.

use std::path::Path;
use std::time::Instant;

use super::external_command::{fill_template, run_command};
use super::sources::{first_existing, per_capture_candidates};
use super::{
    DetectorSource, FruitRecord, RunError, SkippedRecord, StereoSource, UnlocatedRecord,
    fruit_records, fruit_rows, locate_boxes_from_yolo,
};
use crate::camera::Rig;
use crate::dataset::Capture;
use crate::detect::{FruitConfig, colour_input, detect_fruit};
use crate::image::{AnyImage, ImageBuf, LumaWeights, gray8};
use crate::io::{self, IoError, KittiOverflow, YoloLabel};
use crate::locate::{LocateFruitConfig, RectView, locate_fruits};
use crate::project::PairRectifier;
use crate::stereo::{SgmConfig, match_stereo};

/// What every capture of a run shares.
#[derive(Debug)]
pub struct RunContext {
    /// The rig.
    pub rig: Rig,
    /// Its rectification maps.
    pub rectifier: PairRectifier,
    /// Its left camera through the rectification.
    pub view: RectView,
    /// Where disparities come from.
    pub stereo: StereoSource,
    /// Where boxes come from.
    pub detector: DetectorSource,
    /// The built-in matcher's settings.
    pub sgm: SgmConfig,
    /// Localisation settings.
    pub locate: LocateFruitConfig,
    /// Timeout of each external command, s.
    pub timeout_s: f64,
}

/// Seconds spent in each step of one capture.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct StepTimes {
    /// Reading and rectifying the pair (built-in or command stereo only), s.
    pub rectify_s: f64,
    /// The disparity (matching, the command, or reading the prediction), s.
    pub stereo_s: f64,
    /// The boxes, s.
    pub detect_s: f64,
    /// Locating and writing the outputs, s.
    pub locate_s: f64,
    /// The whole capture, s.
    pub total_s: f64,
}

/// One capture's results.
#[derive(Clone, Debug)]
pub struct CaptureOutput {
    /// The capture's name.
    pub name: String,
    /// Its frame number (its place in name order).
    pub frame: u64,
    /// The raw left image.
    pub left_image: std::path::PathBuf,
    /// The disparity, rectified left frame (NaN invalid).
    pub disparity: ImageBuf<f32>,
    /// The boxes, raw left image.
    pub labels: Vec<YoloLabel>,
    /// The located fruits.
    pub fruits: Vec<FruitRecord>,
    /// Boxes that gave no position.
    pub unlocated: Vec<UnlocatedRecord>,
    /// Boxes under the score threshold, not located.
    pub skipped: Vec<SkippedRecord>,
    /// Time per step.
    pub times: StepTimes,
}

fn io_err(capture: &str) -> impl Fn(IoError) -> RunError + '_ {
    move |source| RunError::Io {
        capture: capture.into(),
        source,
    }
}

fn step<'a>(capture: &'a str, step: &'static str) -> impl Fn(String) -> RunError + 'a {
    move |reason| RunError::Step {
        capture: capture.into(),
        step,
        reason,
    }
}

fn image_of(
    cap: &Capture,
    side: Option<&Path>,
    what: &'static str,
) -> Result<std::path::PathBuf, RunError> {
    side.map(Path::to_path_buf)
        .ok_or_else(|| RunError::Missing {
            capture: cap.name.clone(),
            what,
            looked_for: cap
                .dir
                .join(format!(
                    "{}.png",
                    if what.contains("left") {
                        "left"
                    } else {
                        "right"
                    }
                ))
                .display()
                .to_string(),
        })
}

/// Runs capture `cap` (frame `frame`) and writes `out_dir/disparity.pfm labels.txt fruit.csv`;
/// external commands work in `work_dir`.
///
/// # Errors
/// [`RunError`] naming the capture: a missing or bad input, a failed or overrunning command.
pub fn process_capture(
    ctx: &RunContext,
    cap: &Capture,
    frame: u64,
    out_dir: &Path,
    work_dir: &Path,
) -> Result<CaptureOutput, RunError> {
    let name = cap.name.as_str();
    let t0 = Instant::now();
    let left_path = image_of(cap, cap.left.as_deref(), "the left image")?;
    let mut times = StepTimes::default();
    let needs_pair = !matches!(ctx.stereo, StereoSource::Dir(_));
    // The raw left image is decoded once, for rectifying and for the built-in detector.
    let needs_left = needs_pair || matches!(ctx.detector, DetectorSource::Classical);
    let right_path = if needs_pair {
        Some(image_of(cap, cap.right.as_deref(), "the right image")?)
    } else {
        None
    };
    let (l, r) = rayon::join(
        || needs_left.then(|| io::read_image(&left_path)).transpose(),
        || right_path.as_deref().map(io::read_image).transpose(),
    );
    let (left_image, right_image) = (l.map_err(io_err(name))?, r.map_err(io_err(name))?);
    let pair = match (&left_image, &right_image) {
        (Some(l), Some(r)) => Some(
            ctx.rectifier
                .rectify_pair(l, r)
                .map_err(|e| step(name, "rectifying")(e.to_string()))?,
        ),
        _ => None,
    };
    times.rectify_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    std::fs::create_dir_all(work_dir)
        .map_err(|e| io_err(name)(IoError::os("create directory", work_dir, e)))?;
    let disparity = disparity_of(ctx, cap, pair.as_ref(), work_dir)?;
    times.stereo_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let labels = labels_of(ctx, cap, &left_path, left_image, work_dir)?;
    times.detect_s = t2.elapsed().as_secs_f64();
    let t3 = Instant::now();
    let (boxes, lines) = locate_boxes_from_yolo(&labels, ctx.rig.left.width, ctx.rig.left.height);
    let outcome = locate_fruits(&ctx.view, &disparity, &boxes, &ctx.locate)
        .map_err(|e| step(name, "locating")(e.to_string()))?;
    let records = fruit_records(&outcome, &lines);
    std::fs::create_dir_all(out_dir)
        .map_err(|e| io_err(name)(IoError::os("create directory", out_dir, e)))?;
    io::write_disparity(
        &out_dir.join("disparity.pfm"),
        &disparity,
        KittiOverflow::Drop,
    )
    .map_err(io_err(name))?;
    io::write_yolo_labels(&out_dir.join("labels.txt"), &labels).map_err(io_err(name))?;
    io::write_fruit_csv(
        &out_dir.join("fruit.csv"),
        &fruit_rows(&records.fruits, frame),
    )
    .map_err(io_err(name))?;
    times.locate_s = t3.elapsed().as_secs_f64();
    times.total_s = t0.elapsed().as_secs_f64();
    Ok(CaptureOutput {
        name: name.into(),
        frame,
        left_image: left_path,
        disparity,
        labels,
        fruits: records.fruits,
        unlocated: records.unlocated,
        skipped: records.skipped,
        times,
    })
}

fn disparity_of(
    ctx: &RunContext,
    cap: &Capture,
    pair: Option<&(AnyImage, AnyImage)>,
    work_dir: &Path,
) -> Result<ImageBuf<f32>, RunError> {
    let name = cap.name.as_str();
    let disparity = match (&ctx.stereo, pair) {
        (StereoSource::Sgm, Some((l, r))) => {
            let luma = LumaWeights::default();
            let (gl, gr) = rayon::join(|| gray8(l, &luma), || gray8(r, &luma));
            match_stereo(&gl, &gr, &ctx.sgm)
                .map_err(|e| step(name, "matching")(e.to_string()))?
                .disparity_px
        }
        (StereoSource::Command(template), Some((l, r))) => {
            let (lp, rp, out) = (
                work_dir.join("left.png"),
                work_dir.join("right.png"),
                work_dir.join("disparity.pfm"),
            );
            io::write_image(&lp, l).map_err(io_err(name))?;
            io::write_image(&rp, r).map_err(io_err(name))?;
            let line = fill_template(template, &[("left", &lp), ("right", &rp), ("out", &out)]);
            run_command(name, "stereo", &line, ctx.timeout_s)?;
            let out = first_existing(name, "the stereo command's output", &[out])?;
            io::read_disparity(&out).map_err(io_err(name))?
        }
        (StereoSource::Dir(dir), _) => {
            let c = per_capture_candidates(dir, name, "disparity", &["pfm", "png"]);
            let path = first_existing(name, "a disparity prediction", &c)?;
            io::read_disparity(&path).map_err(io_err(name))?
        }
        (_, None) => {
            return Err(step(name, "stereo")("the pair was not read".into()));
        }
    };
    let (w, h) = ctx.view.rectified_size();
    if (disparity.width(), disparity.height()) != (w, h) {
        return Err(step(name, "disparity")(format!(
            "it is {}x{}, the rig's rectified images are {w}x{h}",
            disparity.width(),
            disparity.height()
        )));
    }
    Ok(disparity)
}

fn labels_of(
    ctx: &RunContext,
    cap: &Capture,
    left: &Path,
    left_image: Option<AnyImage>,
    work_dir: &Path,
) -> Result<Vec<YoloLabel>, RunError> {
    let name = cap.name.as_str();
    match &ctx.detector {
        DetectorSource::Labels(dir) => {
            let c = per_capture_candidates(dir, name, "labels", &["txt"]);
            let path = first_existing(name, "labels", &c)?;
            io::read_yolo_labels(&path).map_err(io_err(name))
        }
        DetectorSource::Command(template) => {
            let out = work_dir.join("labels.txt");
            let line = fill_template(template, &[("image", left), ("out", &out)]);
            run_command(name, "detector", &line, ctx.timeout_s)?;
            let out = first_existing(name, "the detector command's output", &[out])?;
            io::read_yolo_labels(&out).map_err(io_err(name))
        }
        DetectorSource::Classical => classical_labels(name, left, left_image),
    }
}

/// The built-in classical detector's boxes for the raw left image `left` (`decoded`: that image
/// when the caller has read it already), as prediction labels
/// ([`crate::detect::detect_fruit`] with its default settings).
fn classical_labels(
    capture: &str,
    left: &Path,
    decoded: Option<AnyImage>,
) -> Result<Vec<YoloLabel>, RunError> {
    let image = match decoded {
        Some(i) => i,
        None => io::read_image(left).map_err(io_err(capture))?,
    };
    let detector = step(capture, "detect fruit");
    let rgb = colour_input(image).map_err(|e| detector(e.to_string()))?;
    let boxes = detect_fruit(&rgb, &FruitConfig::default()).map_err(|e| detector(e.to_string()))?;
    Ok(boxes
        .iter()
        .map(|b| YoloLabel::from_fruit_box(b, rgb.width(), rgb.height()))
        .collect())
}
