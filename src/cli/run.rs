//! `lidarstereo run`: the full localisation loop over a capture folder
//! ([`lidarstereo::runner`]), per-capture outputs, `report.json` and `report.html`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;

use super::eval_locate::AxisMm;
use super::output;
use lidarstereo::io::{self, Provenance};
use lidarstereo::locate::{FruitBoxClass, LocateFruitConfig};
use lidarstereo::runner::{
    DetectorSource, FruitRecord, RunOutcome, RunPlan, SkippedRecord, StepTimes, StereoSource,
    UnlocatedRecord, create_staging, discard_staging, publish_staging, run_captures,
};
use lidarstereo::stereo::SgmConfig;

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The rig (rig.json).
    #[arg(long, value_name = "RIG")]
    pub rig: PathBuf,
    /// Capture folders `DIR/<id>/left.png right.png` (a `synth field` folder works as is).
    #[arg(long, value_name = "DIR")]
    pub captures: PathBuf,
    /// Output folder: `<capture>/disparity.pfm labels.txt fruit.csv`, `report.json`,
    /// `report.html`.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Disparity: `sgm` (built-in), `cmd:TEMPLATE` with {left} {right} (rectified PNGs) and
    /// {out} (a .pfm to write), or `dir:PRED_DIR` (`<capture>.pfm|.png` or
    /// `<capture>/disparity.pfm|.png`).
    #[arg(long, value_name = "SOURCE")]
    pub stereo: String,
    /// Boxes: `classical` (built-in), `cmd:TEMPLATE` with {image} (the raw left image) and
    /// {out} (YOLO labels to write), or `labels:DIR` (`<capture>.txt` or `<capture>/labels.txt`).
    #[arg(long, value_name = "SOURCE")]
    pub detector: String,
    /// Truth to score against: a `synth field` folder (`truth/<capture>/disparity.pfm
    /// labels.txt fruit.csv`) or a folder of `<capture>/` with those files.
    #[arg(long, value_name = "DIR")]
    pub truth: Option<PathBuf>,
    /// Timeout of each external command, s.
    #[arg(long, value_name = "N", default_value_t = 600.0)]
    pub timeout_s: f64,
    /// Localisation settings (TOML, the keys of `locate --json`'s `config`).
    #[arg(long, value_name = "TOML")]
    pub locate_config: Option<PathBuf>,
    /// Skip fruit boxes whose confidence is under S, with their calyx box (the locate
    /// config's `min_score`; boxes without a confidence always count).
    #[arg(long, value_name = "S")]
    pub min_score: Option<f64>,
    /// `eval locate`'s gate, mm.
    #[arg(long, value_name = "MM", default_value_t = 30.0)]
    pub max_match_mm: f64,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// Disparity figures (all valid truth pixels).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct StereoFigures {
    /// Mean |pred − truth|, px.
    pub epe_px: Option<f64>,
    /// Fraction with error above 1 px.
    pub bad1: Option<f64>,
    /// Fraction with error above 3 px.
    pub bad3: Option<f64>,
    /// KITTI D1.
    pub d1: Option<f64>,
    /// Fraction of valid truth pixels with a prediction.
    pub density: Option<f64>,
}

/// Detection figures (pycocotools' definitions).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct DetectFigures {
    /// mAP@[.50:.95] over both classes.
    pub map50_95: Option<f64>,
    /// mAP@.50 over both classes.
    pub map50: Option<f64>,
    /// AP@.50 of kiwi.
    pub kiwi_ap50: Option<f64>,
    /// AP@.50 of calyx.
    pub calyx_ap50: Option<f64>,
}

/// Localisation figures (`eval locate` over every truth row, kiwi and calyx).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct LocateFigures {
    /// The gate, mm.
    pub max_match_mm: f64,
    /// Matched pairs.
    pub matched: usize,
    /// Truth rows left unmatched (a fruit located at its calyx leaves its kiwi row unmatched).
    pub misses: usize,
    /// Predictions left unmatched.
    pub false_positives: usize,
    /// Mean absolute error per axis, mm.
    pub mae_mm: Option<AxisMm>,
    /// RMSE per axis, mm.
    pub rmse_mm: Option<AxisMm>,
    /// Median absolute error per axis, mm.
    pub median_mm: Option<AxisMm>,
    /// Mean signed error per axis, mm.
    pub bias_mm: Option<AxisMm>,
    /// MAE per axis of the fruits located at their calyx box, mm.
    pub mae_calyx_mm: Option<AxisMm>,
    /// MAE per axis of the fruits located at their fruit box (no usable calyx box), mm.
    pub mae_fruit_box_mm: Option<AxisMm>,
    /// Truth fruits (kiwi rows).
    pub truth_fruits: usize,
    /// Truth fruits whose kiwi or calyx row a prediction matched.
    pub fruits_located: usize,
    /// `fruits_located / truth_fruits`.
    pub located_share: Option<f64>,
}

/// The three evaluations.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct EvaluationReport {
    /// Disparity, pooled over captures.
    pub stereo: StereoFigures,
    /// Boxes.
    pub detect: DetectFigures,
    /// Positions.
    pub locate: LocateFigures,
}

/// One capture in the report.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct CaptureReport {
    /// The capture's name.
    pub name: String,
    /// Its frame number in the fruit CSVs.
    pub frame: u64,
    /// Boxes read or detected.
    pub boxes: usize,
    /// Located fruits with the disparity each was located with.
    pub fruits: Vec<FruitRecord>,
    /// Boxes without a position.
    pub unlocated: Vec<UnlocatedRecord>,
    /// How many boxes were under `min_score`.
    pub skipped_count: usize,
    /// Those boxes, not located.
    pub skipped: Vec<SkippedRecord>,
    /// Its disparity against truth.
    pub stereo: Option<StereoFigures>,
}

/// Wall-clock times (printed with `--json` only: files stay byte-identical between runs).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct Timing {
    /// Per capture, in order.
    pub captures: Vec<StepTimes>,
    /// Mean time per capture, s.
    pub mean_capture_s: f64,
}

/// `report.json` (schema `lidarstereo/run/v1`); `run --json` prints it with `timing` added.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct RunReport {
    /// Always `lidarstereo/run/v1`.
    pub schema: &'static str,
    /// Where it came from.
    pub provenance: Provenance,
    /// `--stereo` as given.
    pub stereo: String,
    /// `--detector` as given.
    pub detector: String,
    /// `--truth`, if given.
    pub truth: Option<String>,
    /// Localisation settings.
    pub locate_config: LocateFruitConfig,
    /// Boxes under `min_score` over all captures, not located.
    pub skipped_count: usize,
    /// Per capture, in name order.
    pub captures: Vec<CaptureReport>,
    /// With `--truth`.
    pub evaluation: Option<EvaluationReport>,
    /// With `--json` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<Timing>,
}

fn stereo_figures(s: &lidarstereo::eval::StereoSummary) -> StereoFigures {
    // StereoEvalConfig's default thresholds: 0.5, 1, 2, 3, 4 px.
    StereoFigures {
        epe_px: s.epe_px,
        bad1: s.bad.get(1).copied().flatten(),
        bad3: s.bad.get(3).copied().flatten(),
        d1: s.d1,
        density: s.density,
    }
}

/// MAE per axis of the matched pairs whose prediction came from a `source` box.
fn mae_of(e: &lidarstereo::runner::RunEvaluation, source: FruitBoxClass) -> Option<AxisMm> {
    let errs: Vec<[f64; 3]> = e
        .locate
        .matches
        .iter()
        .zip(&e.match_source)
        .filter(|(_, s)| **s == source)
        .map(|(m, _)| m.err_m)
        .collect();
    (!errs.is_empty()).then(|| {
        let n = errs.len() as f64;
        let mean = |a: usize| errs.iter().map(|e| (e[a] * 1000.0).abs()).sum::<f64>() / n;
        AxisMm::from([mean(0), mean(1), mean(2)])
    })
}

fn report(args: &RunArgs, plan: &RunPlan, outcome: &RunOutcome) -> anyhow::Result<RunReport> {
    let ev = outcome.evaluation.as_ref();
    let captures = outcome
        .captures
        .iter()
        .enumerate()
        .map(|(k, c)| CaptureReport {
            name: c.name.clone(),
            frame: c.frame,
            boxes: c.labels.len(),
            fruits: c.fruits.clone(),
            unlocated: c.unlocated.clone(),
            skipped_count: c.skipped.len(),
            skipped: c.skipped.clone(),
            stereo: ev
                .and_then(|e| e.stereo_per_capture.get(k))
                .map(stereo_figures),
        })
        .collect::<Vec<CaptureReport>>();
    let skipped_count = captures.iter().map(|c| c.skipped_count).sum();
    let evaluation = ev.map(|e| {
        let l = &e.locate;
        EvaluationReport {
            stereo: stereo_figures(&e.stereo),
            detect: DetectFigures {
                map50_95: e.detect.map50_95(),
                map50: e.detect.map50(),
                kiwi_ap50: e.detect.per_class.first().and_then(|c| c.ap50),
                calyx_ap50: e.detect.per_class.get(1).and_then(|c| c.ap50),
            },
            locate: LocateFigures {
                max_match_mm: plan.max_match_m * 1000.0,
                matched: l.matched,
                misses: l.misses,
                false_positives: l.false_positives,
                mae_mm: l.mae_mm.map(AxisMm::from),
                rmse_mm: l.rmse_mm.map(AxisMm::from),
                median_mm: l.median_abs_mm.map(AxisMm::from),
                bias_mm: l.mean_err_mm.map(AxisMm::from),
                mae_calyx_mm: mae_of(e, FruitBoxClass::Calyx),
                mae_fruit_box_mm: mae_of(e, FruitBoxClass::Kiwi),
                truth_fruits: e.truth_fruits,
                fruits_located: e.fruits_located,
                located_share: (e.truth_fruits > 0)
                    .then(|| e.fruits_located as f64 / e.truth_fruits as f64),
            },
        }
    });
    Ok(RunReport {
        schema: "lidarstereo/run/v1",
        provenance: Provenance::for_run(super::flags::command_line(), &[&args.rig])?,
        stereo: args.stereo.clone(),
        detector: args.detector.clone(),
        truth: args.truth.as_ref().map(|p| p.display().to_string()),
        locate_config: plan.locate,
        skipped_count,
        captures,
        evaluation,
        timing: None,
    })
}

/// Runs `run`.
///
/// # Errors
/// Bad adapters or inputs (named), a failed or overrunning command (the capture named); the
/// output folder is then left as it was.
pub fn run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    super::flags::refuse_existing([args.out.as_path()], args.output.force)?;
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0) {
        anyhow::bail!(
            "--timeout-s must be a positive number of seconds, got {}",
            args.timeout_s
        );
    }
    if !(args.max_match_mm.is_finite() && args.max_match_mm > 0.0) {
        anyhow::bail!(
            "--max-match-mm must be a positive number of mm, got {}",
            args.max_match_mm
        );
    }
    let mut locate: LocateFruitConfig = match &args.locate_config {
        Some(path) => super::args::read_toml(path)?,
        None => LocateFruitConfig::default(),
    };
    if let Some(s) = args.min_score {
        locate.min_score = s;
    }
    locate.validate()?;
    let plan = RunPlan {
        rig: args.rig.clone(),
        captures: args.captures.clone(),
        stereo: StereoSource::parse(&args.stereo)?,
        detector: DetectorSource::parse(&args.detector)?,
        truth: args.truth.clone(),
        timeout_s: args.timeout_s,
        sgm: SgmConfig::default(),
        locate,
        max_match_m: args.max_match_mm / 1000.0,
    };
    let staging = create_staging(&args.out)?;
    let result = (|| -> anyhow::Result<RunReport> {
        let bar = super::flags::progress_bar(
            "{prefix} [{bar:30}] {pos}/{len} captures {elapsed}",
            args.output.quiet,
        );
        bar.set_prefix("run");
        let outcome = run_captures(&plan, &staging, &mut |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })?;
        bar.finish_and_clear();
        let report = report(args, &plan, &outcome)?;
        io::write_atomic(
            &staging.join("report.json"),
            format!("{}\n", serde_json::to_string_pretty(&report)?).as_bytes(),
        )?;
        let html = super::run_report_html::report_html(&report, &outcome)?;
        io::write_atomic(&staging.join("report.html"), html.as_bytes())?;
        publish_staging(&staging, &args.out)?;
        let times: Vec<StepTimes> = outcome.captures.iter().map(|c| c.times).collect();
        let mean = times.iter().map(|t| t.total_s).sum::<f64>() / times.len().max(1) as f64;
        Ok(RunReport {
            timing: Some(Timing {
                captures: times,
                mean_capture_s: mean,
            }),
            ..report
        })
    })();
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            discard_staging(&staging);
            return Err(e);
        }
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        print_summary(&report, &args.out);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(r: &RunReport, out: &std::path::Path) {
    let fruits: usize = r.captures.iter().map(|c| c.fruits.len()).sum();
    output::line(&format!(
        "{} captures, {fruits} fruits located, {} boxes under the score skipped; wrote {}",
        r.captures.len(),
        r.skipped_count,
        out.display()
    ));
    if let Some(t) = &r.timing {
        output::line(&format!("{:.2} s per capture", t.mean_capture_s));
    }
    let Some(e) = &r.evaluation else { return };
    let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.3}"));
    output::line(&format!(
        "stereo: EPE {} px, bad-3 {}, density {}",
        f(e.stereo.epe_px),
        f(e.stereo.bad3),
        f(e.stereo.density)
    ));
    output::line(&format!(
        "detect: mAP50 {} (kiwi {}, calyx {}), mAP50-95 {}",
        f(e.detect.map50),
        f(e.detect.kiwi_ap50),
        f(e.detect.calyx_ap50),
        f(e.detect.map50_95)
    ));
    let l = &e.locate;
    output::line(&format!(
        "locate: {} of {} truth fruits located ({}); matched {}, false positives {}",
        l.fruits_located,
        l.truth_fruits,
        f(l.located_share),
        l.matched,
        l.false_positives
    ));
    for (what, v) in [
        ("all", &l.mae_mm),
        ("at the calyx", &l.mae_calyx_mm),
        ("at the fruit box", &l.mae_fruit_box_mm),
    ] {
        if let Some(m) = v {
            output::line(&format!(
                "locate MAE x/y/z ({what}) {:.2} / {:.2} / {:.2} mm",
                m.x, m.y, m.z
            ));
        }
    }
}
