//! The loop over a capture folder.

use std::path::{Path, PathBuf};

use super::capture_step::{CaptureOutput, RunContext, process_capture};
use super::truth_eval::{CaptureTruth, RunEvaluation, evaluate_run, read_truth};
use super::{DetectorSource, RunError, StereoSource};
use crate::dataset::list_captures;
use crate::io;
use crate::locate::{LocateFruitConfig, RectView};
use crate::project::{PairRectifier, RectifiedGeometry};
use crate::stereo::SgmConfig;

/// What a run does.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The rig file.
    pub rig: PathBuf,
    /// The capture folder (a `synth field` folder with `captures/` inside is accepted).
    pub captures: PathBuf,
    /// Where disparities come from.
    pub stereo: StereoSource,
    /// Where boxes come from.
    pub detector: DetectorSource,
    /// Truth to score against, if any.
    pub truth: Option<PathBuf>,
    /// Timeout of each external command, s.
    pub timeout_s: f64,
    /// The built-in matcher's settings.
    pub sgm: SgmConfig,
    /// Localisation settings.
    pub locate: LocateFruitConfig,
    /// `eval locate`'s gate, m.
    pub max_match_m: f64,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    /// Per capture, in name order.
    pub captures: Vec<CaptureOutput>,
    /// With truth, the three evaluations.
    pub evaluation: Option<RunEvaluation>,
    /// The raw left image's size.
    pub image_size: (u32, u32),
}

/// Runs `plan`, writing `staging/<capture>/…` (external commands work in `staging/.work`, which
/// is removed at the end); `progress(done, total)` is called after each capture.
///
/// # Errors
/// [`RunError`] naming the capture that failed; the caller discards `staging`.
pub fn run_captures(
    plan: &RunPlan,
    staging: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunOutcome, RunError> {
    let rig_name = plan.rig.display().to_string();
    let bad_rig = |reason: String| RunError::BadRig {
        path: rig_name.clone(),
        reason,
    };
    let rig = io::read_rig(&plan.rig).map_err(|e| RunError::Output { source: e })?;
    let rect = RectifiedGeometry::rectification_of(&rig).map_err(|e| bad_rig(e.to_string()))?;
    let rectifier = PairRectifier::new(&rig, &rect).map_err(|e| bad_rig(e.to_string()))?;
    let view = RectView::new(&rig, &rect).map_err(|e| bad_rig(e.to_string()))?;
    plan.locate
        .validate()
        .map_err(|e| bad_rig(format!("locate settings: {e}")))?;
    let image_size = (rig.left.width, rig.left.height);
    let ctx = RunContext {
        rig,
        rectifier,
        view,
        stereo: plan.stereo.clone(),
        detector: plan.detector.clone(),
        sgm: plan.sgm.clone(),
        locate: plan.locate,
        timeout_s: plan.timeout_s,
    };
    let captures = list_captures(&plan.captures).map_err(|e| RunError::Output { source: e })?;
    let work = staging.join(".work");
    let mut outputs = Vec::with_capacity(captures.len());
    let mut truths: Vec<CaptureTruth> = Vec::new();
    for (k, cap) in captures.iter().enumerate() {
        // Truth first: a missing truth file fails before the capture's work is spent.
        if let Some(root) = &plan.truth {
            truths.push(read_truth(root, &cap.name)?);
        }
        let out = process_capture(
            &ctx,
            cap,
            k as u64,
            &staging.join(&cap.name),
            &work.join(&cap.name),
        )?;
        outputs.push(out);
        progress(k + 1, captures.len());
    }
    let _ = std::fs::remove_dir_all(&work);
    let evaluation = if plan.truth.is_some() {
        Some(evaluate_run(
            &outputs,
            &truths,
            image_size,
            plan.max_match_m,
        )?)
    } else {
        None
    };
    Ok(RunOutcome {
        captures: outputs,
        evaluation,
        image_size,
    })
}
