//! `lidarstereo dataset build|merge`: stereo training sets from field captures (layout, splits,
//! manifest in [`crate::dataset`]).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Subcommand};

use super::dataset_settings::BuildSettings;
use super::output;
use crate::dataset::{self, BuildRequest, DatasetError, Manifest, Shard};
use crate::io;

/// `lidarstereo dataset …`
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Captures → rectified pairs + LiDAR disparity (KITTI 2015 or SceneFlow layout), seeded
    /// split files and manifest.json; resumes an earlier build of the same settings.
    ///
    /// Example: lidarstereo dataset build --rig rig.json --captures data-samples/orchard --out ds
    Build(Box<BuildArgs>),
    /// Joins the shards of a `--shard K/N` build into one dataset.
    ///
    /// Example: lidarstereo dataset merge ds-1 ds-2 --out ds
    Merge(MergeArgs),
}

/// Arguments of `dataset build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The rig (rig.json) with left_from_lidar.
    #[arg(long, value_name = "RIG")]
    pub rig: PathBuf,
    /// The captures: DIR/<id>/left.png right.png cloud.{pcd,ply,bin} (a synth field folder
    /// with captures/ inside works too).
    #[arg(long, value_name = "DIR")]
    pub captures: PathBuf,
    /// The output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The settings (variant, layout, split and every stage's parameters).
    #[command(flatten)]
    pub settings: BuildSettings,
    /// A TOML file with the flags' names as keys (`centre-k = 50`); flags win over it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Overwrite an output built otherwise (or holding other files).
    #[arg(long)]
    pub force: bool,
    /// A bad capture stops the build (exit 2) instead of being skipped.
    #[arg(long)]
    pub strict: bool,
    /// Build only shard K of N (frame k goes to shard k mod N + 1); join with dataset merge.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// No progress on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Print the manifest as JSON (schema lidarstereo/dataset/v1).
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `dataset merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard outputs (all N of them).
    #[arg(required = true, value_name = "SHARD_DIR")]
    pub shards: Vec<PathBuf>,
    /// The merged dataset.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write into a non-empty --out.
    #[arg(long)]
    pub force: bool,
    /// Print the manifest as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `dataset build` or `dataset merge`.
pub fn run(cmd: &DatasetCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        DatasetCommand::Build(a) => run_build(a),
        DatasetCommand::Merge(a) => run_merge(a),
    }
}

fn summary(m: &Manifest) -> String {
    let split = m
        .split
        .map(|s| format!("  split {}/{}/{}", s.train, s.val, s.test))
        .unwrap_or_default();
    format!(
        "{} of {} captures built, {} skipped{split}",
        m.frames.len(),
        m.captures_found,
        m.skipped.len()
    )
}

fn run_build(a: &BuildArgs) -> anyhow::Result<ExitCode> {
    let start = Instant::now();
    let rig = io::read_rig(&a.rig)?;
    let config = a.settings.over_file(a.config.as_deref())?.config()?;
    let args: Vec<String> = std::env::args().collect();
    let req = BuildRequest {
        rig: &rig,
        rig_path: &a.rig,
        captures: &a.captures,
        out: &a.out,
        config: &config,
        shard: a.shard,
        force: a.force,
        strict: a.strict,
        command_line: dataset::content_command_line(&args),
    };
    let show = !a.quiet && std::io::stderr().is_terminal();
    let progress = |done: usize, total: usize| {
        if show {
            output::progress(&format!("frame {done}/{total}"));
        }
    };
    let outcome = dataset::build(&req, &progress).map_err(exit_error)?;
    let m = &outcome.manifest;
    for s in &m.skipped {
        output::warn(&format!("skipped capture {}: {}", s.capture, s.reason));
    }
    if a.json {
        output::json(m)?;
    } else {
        output::line(&format!(
            "{}: {} ({} built now, {} unchanged) in {:.2} s",
            a.out.display(),
            summary(m),
            outcome.built,
            outcome.reused,
            start.elapsed().as_secs_f64()
        ));
    }
    Ok(ExitCode::SUCCESS)
}

fn run_merge(a: &MergeArgs) -> anyhow::Result<ExitCode> {
    let m = dataset::merge(&a.shards, &a.out, a.force).map_err(exit_error)?;
    if a.json {
        output::json(&m)?;
    } else {
        output::line(&format!("{}: {}", a.out.display(), summary(&m)));
    }
    Ok(ExitCode::SUCCESS)
}

fn exit_error(e: DatasetError) -> anyhow::Error {
    anyhow::Error::new(e)
}
