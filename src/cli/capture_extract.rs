//! `lidarstereo capture extract`: a recording (MCAP, ROS 1 bag, Livox LVX) → a captures folder.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::output;
use lidarstereo::capture::{
    ExtractOptions, ExtractProgress, ExtractReport, capture_extract_with_progress,
};

/// Arguments of `capture extract`.
#[derive(Debug, Args)]
pub struct ExtractArgs {
    /// The recording: .mcap, .bag, .lvx or .lvx2 (recognised by content).
    #[arg(long)]
    pub input: PathBuf,
    /// The captures folder to write (NNNNNN/left.png right.png cloud.pcd meta.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Left image topic (Image or CompressedImage); not needed with --cloud-only or LVX input.
    #[arg(long)]
    pub left_topic: Option<String>,
    /// Right image topic, paired with the left by header stamp.
    #[arg(long)]
    pub right_topic: Option<String>,
    /// Cloud topic (PointCloud2 or Livox CustomMsg); not used for LVX input.
    #[arg(long)]
    pub cloud_topic: Option<String>,
    /// Cloud accumulation window centred on the image stamp, seconds.
    #[arg(long, default_value_t = 3.0)]
    pub window_s: f64,
    /// Largest left/right stamp difference of a pair, milliseconds.
    #[arg(long, default_value_t = 20.0)]
    pub max_skew_ms: f64,
    /// Keep one capture every this many seconds (cloud-only: the window step).
    #[arg(long)]
    pub every_s: Option<f64>,
    /// Write accumulated clouds only (implied for LVX input).
    #[arg(long)]
    pub cloud_only: bool,
    /// Keep the good messages of a recording with bad ones and report how many were skipped.
    #[arg(long)]
    pub skip_bad: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    let bar = super::flags::progress_bar(0, "", quiet);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{msg} [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn print_report(r: &ExtractReport) {
    output::line(&format!(
        "{}: {} captures written to {} ({} points)",
        r.input, r.captures, r.out, r.points
    ));
    output::line(&format!(
        "  messages: {} left, {} right, {} cloud; unpaired {} left, {} right; {} thinned",
        r.left_messages,
        r.right_messages,
        r.cloud_messages,
        r.unpaired_left,
        r.unpaired_right,
        r.thinned
    ));
    if r.bad_messages > 0 || r.captures_dropped > 0 || r.stopped_by.is_some() {
        output::line(&format!(
            "  skipped {} bad messages, dropped {} captures",
            r.bad_messages, r.captures_dropped
        ));
        for reason in &r.bad_reasons {
            output::line(&format!("    {reason}"));
        }
        if let Some(s) = &r.stopped_by {
            output::line(&format!("  read stopped early: {s}"));
        }
    }
}

/// Runs `capture extract`.
pub fn run(args: &ExtractArgs) -> anyhow::Result<ExitCode> {
    let opts = ExtractOptions {
        left_topic: args.left_topic.clone(),
        right_topic: args.right_topic.clone(),
        cloud_topic: args.cloud_topic.clone(),
        window_s: args.window_s,
        max_skew_ms: args.max_skew_ms,
        every_s: args.every_s,
        cloud_only: args.cloud_only,
        skip_bad: args.skip_bad,
        force: args.output.force,
        command_line: super::flags::command_line(),
    };
    let report = extract_with_progress_bar(&args.input, &args.out, &opts, args.output.quiet)?;
    if args.output.json {
        output::json(&report)?;
    } else {
        print_report(&report);
    }
    if report.bad_messages > 0 || report.stopped_by.is_some() {
        output::warn(&format!(
            "{} bad messages skipped, {} captures dropped",
            report.bad_messages, report.captures_dropped
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs the extraction with a progress bar on a terminal (shared with `dataset build
/// --captures FILE`).
pub(super) fn extract_with_progress_bar(
    input: &Path,
    out: &Path,
    opts: &ExtractOptions,
    quiet: bool,
) -> anyhow::Result<ExtractReport> {
    let bar = progress_bar(quiet);
    let mut on_progress = |p: &ExtractProgress| {
        bar.set_length(p.file_len);
        bar.set_position(p.bytes_read);
        bar.set_message(if p.pass == 1 {
            "planning".to_string()
        } else {
            format!("writing ({} captures)", p.captures_written)
        });
    };
    let report = capture_extract_with_progress(input, out, opts, &mut on_progress)
        .context("capture extract")?;
    bar.finish_and_clear();
    Ok(report)
}
