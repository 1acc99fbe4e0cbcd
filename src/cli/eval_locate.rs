//! `lidarstereo eval locate`: predicted fruit positions matched to true ones per frame
//! (Hungarian on 3D distance with a gate, [`lidarstereo::eval::evaluate_locate`]); error per axis, mm.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use clap::Args;
use serde::Serialize;

use super::output;
use lidarstereo::eval::{LocPoint, LocateConfig, evaluate_locate};
use lidarstereo::io::{self, FruitRow};

/// Arguments of `eval locate`.
#[derive(Debug, Args)]
pub struct EvalLocateArgs {
    /// Predicted positions, fruit CSV (`id,frame,class,u_px,v_px,x_m,y_m,z_m`).
    #[arg(long, value_name = "CSV")]
    pub pred: PathBuf,
    /// True positions, fruit CSV.
    #[arg(long, value_name = "CSV")]
    pub gt: PathBuf,
    /// Pairs farther apart than this are never matched (a miss and a false positive), mm.
    #[arg(long, value_name = "MM", default_value_t = 30.0)]
    pub max_match_mm: f64,
    /// Match only points of the same class.
    #[arg(long)]
    pub by_class: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::ReportFlags,
}

/// A figure per axis, mm.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct AxisMm {
    /// x (right), mm.
    pub x: f64,
    /// y (down), mm.
    pub y: f64,
    /// z (forward, depth), mm.
    pub z: f64,
}

impl From<[f64; 3]> for AxisMm {
    fn from(v: [f64; 3]) -> Self {
        Self {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// `eval locate --json` (schema `lidarstereo/eval-locate/v1`); per-axis figures are `null`
/// when nothing matched.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct EvalLocateReport {
    /// Always `lidarstereo/eval-locate/v1`.
    pub schema: &'static str,
    /// The gate, mm.
    pub max_match_mm: f64,
    /// Whether matching was within classes.
    pub by_class: bool,
    /// Matched pairs.
    pub matched: usize,
    /// True points left unmatched.
    pub misses: usize,
    /// Predicted points left unmatched.
    pub false_positives: usize,
    /// Mean absolute error per axis, mm.
    pub mae_mm: Option<AxisMm>,
    /// Root mean square error per axis, mm.
    pub rmse_mm: Option<AxisMm>,
    /// Median absolute error per axis, mm.
    pub median_mm: Option<AxisMm>,
    /// Mean signed error (pred − truth) per axis, mm.
    pub bias_mm: Option<AxisMm>,
    /// Mean 3D distance of matched pairs, mm.
    pub mean_3d_mm: Option<f64>,
}

fn points(rows: &[FruitRow], classes: &BTreeSet<String>) -> Vec<LocPoint> {
    rows.iter()
        .map(|r| LocPoint {
            id: r.id,
            frame: r.frame,
            class: classes.iter().position(|c| *c == r.class).unwrap_or(0) as u32,
            xyz_m: r.xyz_m,
        })
        .collect()
}

/// Runs `eval locate`.
///
/// # Errors
/// Unreadable or malformed CSV files, a gate that is not positive.
pub fn run(args: &EvalLocateArgs) -> anyhow::Result<ExitCode> {
    if !(args.max_match_mm.is_finite() && args.max_match_mm > 0.0) {
        bail!(
            "--max-match-mm must be a positive number of mm, got {}",
            args.max_match_mm
        );
    }
    let pred = io::read_fruit_csv(&args.pred)?;
    let gt = io::read_fruit_csv(&args.gt)?;
    let classes: BTreeSet<String> = pred.iter().chain(&gt).map(|r| r.class.clone()).collect();
    let cfg = LocateConfig {
        max_match_m: args.max_match_mm / 1000.0,
        by_class: args.by_class,
    };
    let r = evaluate_locate(&points(&pred, &classes), &points(&gt, &classes), &cfg)?;
    let report = EvalLocateReport {
        schema: "lidarstereo/eval-locate/v1",
        max_match_mm: args.max_match_mm,
        by_class: args.by_class,
        matched: r.matched,
        misses: r.misses,
        false_positives: r.false_positives,
        mae_mm: r.mae_mm.map(AxisMm::from),
        rmse_mm: r.rmse_mm.map(AxisMm::from),
        median_mm: r.median_abs_mm.map(AxisMm::from),
        bias_mm: r.mean_err_mm.map(AxisMm::from),
        mean_3d_mm: r.mean_3d_mm,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        print_table(&report);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(r: &EvalLocateReport) {
    output::line(&format!(
        "matched {}  misses {}  false positives {}  (gate {} mm{})",
        r.matched,
        r.misses,
        r.false_positives,
        r.max_match_mm,
        if r.by_class { ", within classes" } else { "" }
    ));
    output::line(&format!("{:<12} {:>9} {:>9} {:>9}", "mm", "x", "y", "z"));
    for (name, v) in [
        ("MAE", &r.mae_mm),
        ("RMSE", &r.rmse_mm),
        ("median |e|", &r.median_mm),
        ("bias", &r.bias_mm),
    ] {
        match v {
            Some(a) => output::line(&format!(
                "{name:<12} {:>9.3} {:>9.3} {:>9.3}",
                a.x, a.y, a.z
            )),
            None => output::line(&format!("{name:<12} {:>9} {:>9} {:>9}", "-", "-", "-")),
        }
    }
    if let Some(d) = r.mean_3d_mm {
        output::line(&format!("mean 3D distance {d:.3} mm"));
    }
}
