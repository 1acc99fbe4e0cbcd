//! `lidarstereo dataset build|merge`: stereo training sets from field captures (layout, splits,
//! manifest in [`lidarstereo::dataset`]).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Subcommand};

use super::capture_extract::extract_with_progress_bar;
use super::dataset_settings::BuildSettings;
use super::output;
use lidarstereo::capture::{
    EXTRACTION_MARKER_NAME, ExtractOptions, ExtractionState, extraction_state,
};
use lidarstereo::dataset::{self, BuildRequest, DatasetError, Manifest, Shard};
use lidarstereo::io;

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
    /// with captures/ inside works too), or a recording (.mcap, ROS 1 .bag, Livox .lvx) that is
    /// first extracted as `capture extract` does (topic flags below).
    #[arg(long, value_name = "DIR|FILE")]
    pub captures: PathBuf,
    /// How a recording given to --captures becomes captures.
    #[command(flatten)]
    pub recording: RecordingArgs,
    /// The output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The settings (variant, layout, split and every stage's parameters).
    #[command(flatten)]
    pub settings: BuildSettings,
    /// A TOML file with the flags' names as keys (`centre-k = 50`); flags win over it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// --force (overwrite an output built otherwise, or holding other files), --json
    /// (the manifest, schema lidarstereo/dataset/v1), --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
    /// A bad capture stops the build (exit 2) instead of being skipped.
    #[arg(long)]
    pub strict: bool,
    /// Build only shard K of N (frame k goes to shard k mod N + 1); join with dataset merge.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
}

/// `dataset build --captures FILE`: the flags of `capture extract`.
#[derive(Debug, Args)]
pub struct RecordingArgs {
    /// Left image topic of the recording.
    #[arg(long, value_name = "TOPIC")]
    pub left_topic: Option<String>,
    /// Right image topic of the recording.
    #[arg(long, value_name = "TOPIC")]
    pub right_topic: Option<String>,
    /// Cloud topic of the recording (PointCloud2 or Livox CustomMsg).
    #[arg(long, value_name = "TOPIC")]
    pub cloud_topic: Option<String>,
    /// Cloud accumulation window centred on each image stamp, seconds (001 integrated 3–5 s).
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    pub window_s: f64,
    /// Largest left/right stamp difference of a pair, milliseconds.
    #[arg(long, default_value_t = 20.0, value_name = "MS")]
    pub max_skew_ms: f64,
    /// Keep one capture every this many seconds.
    #[arg(long, value_name = "S")]
    pub every_s: Option<f64>,
    /// Keep the good messages of a recording with bad ones, counting them.
    #[arg(long)]
    pub skip_bad: bool,
    /// Where the recording's captures are extracted (default: OUT-captures beside --out). An
    /// existing non-empty folder is reused as is, unless --force extracts again.
    #[arg(long, value_name = "DIR")]
    pub captures_out: Option<PathBuf>,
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
    /// --force (write into a non-empty --out), --json (the manifest), --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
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
    let args = super::flags::command_line();
    let captures = captures_folder(a, &args)?;
    let req = BuildRequest {
        rig: &rig,
        rig_path: &a.rig,
        captures: &captures,
        out: &a.out,
        config: &config,
        shard: a.shard,
        force: a.output.force,
        strict: a.strict,
        command_line: dataset::content_command_line(&args),
    };
    let bar = super::flags::progress_bar(
        "frame {pos}/{len} [{bar:40}] {elapsed} eta {eta}",
        a.output.quiet,
    );
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let outcome = dataset::build(&req, &progress).map_err(exit_error)?;
    bar.finish_and_clear();
    let m = &outcome.manifest;
    for s in &m.skipped {
        output::warn(&format!("skipped capture {}: {}", s.capture, s.reason));
    }
    // A shard may own no capture; a build that had captures to build and built none failed.
    if m.frames.is_empty() && (m.captures_found == 0 || !m.skipped.is_empty()) {
        anyhow::bail!(
            "no frame was built: {} captures found, {} skipped (reasons above): {}",
            m.captures_found,
            m.skipped.len(),
            a.captures.display()
        );
    }
    if a.output.json {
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

/// The captures folder of a build: --captures itself, or, for a recording, the folder it is
/// extracted into (reused when it already holds captures and --force is not given).
fn captures_folder(a: &BuildArgs, args: &[String]) -> anyhow::Result<PathBuf> {
    if !a.captures.is_file() {
        return Ok(a.captures.clone());
    }
    let r = &a.recording;
    let out = r.captures_out.clone().unwrap_or_else(|| {
        let mut name = a.out.file_name().unwrap_or_default().to_os_string();
        name.push("-captures");
        a.out.with_file_name(name)
    });
    // Only a completed extraction of this very recording is reused.
    match (extraction_state(&out, &a.captures)?, a.output.force) {
        (ExtractionState::Complete, false) => {
            output::warn(&format!(
                "reusing the captures extracted earlier in {} (--force extracts {} again)",
                out.display(),
                a.captures.display()
            ));
            return Ok(out);
        }
        (ExtractionState::OtherRecording, false) => anyhow::bail!(
            "the captures folder holds an extraction of another recording than {}; give \
             --force to extract again: {}",
            a.captures.display(),
            out.display()
        ),
        (ExtractionState::Incomplete, false) => anyhow::bail!(
            "the captures folder holds no completed extraction (no {EXTRACTION_MARKER_NAME}); \
             give --force to extract {} again: {}",
            a.captures.display(),
            out.display()
        ),
        _ => {}
    }
    let opts = ExtractOptions {
        left_topic: r.left_topic.clone(),
        right_topic: r.right_topic.clone(),
        cloud_topic: r.cloud_topic.clone(),
        window_s: r.window_s,
        max_skew_ms: r.max_skew_ms,
        every_s: r.every_s,
        cloud_only: false,
        keep_empty: false,
        skip_bad: r.skip_bad,
        force: a.output.force,
        command_line: args.to_vec(),
    };
    let report = extract_with_progress_bar(&a.captures, &out, &opts, a.output.quiet)?;
    if !a.output.quiet {
        output::line(&format!(
            "{}: {} captures extracted into {}",
            a.captures.display(),
            report.captures,
            out.display()
        ));
    }
    Ok(out)
}

fn run_merge(a: &MergeArgs) -> anyhow::Result<ExitCode> {
    let m = dataset::merge(&a.shards, &a.out, a.output.force).map_err(exit_error)?;
    if a.output.json {
        output::json(&m)?;
    } else {
        output::line(&format!("{}: {}", a.out.display(), summary(&m)));
    }
    Ok(ExitCode::SUCCESS)
}

fn exit_error(e: DatasetError) -> anyhow::Error {
    anyhow::Error::new(e)
}
