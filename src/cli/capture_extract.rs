//! `lidarstereo capture extract`: a recording (MCAP, ROS 1 bag, Livox LVX) → a captures folder.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::output;
use lidarstereo::capture::{
    ExtractOptions, ExtractProgress, ExtractReport, TopicAccount, capture_extract_with_progress,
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
    /// Cloud accumulation window, seconds. With images: centred on each left image's stamp.
    /// With --cloud-only: windows start at the first cloud and step by --every-s (default: the
    /// window, so they tile) while they start at or before the last cloud, so the recording is
    /// covered from its first to its last stamp inclusive. A window past the data is clipped to
    /// it (meta.json's extraction.cloud.window_ns is the span that holds data).
    #[arg(long, default_value_t = 3.0)]
    pub window_s: f64,
    /// Largest left/right stamp difference of a pair, milliseconds.
    #[arg(long, default_value_t = 20.0)]
    pub max_skew_ms: f64,
    /// Keep one capture every this many seconds. With --cloud-only: the step between window
    /// starts; longer than --window-s, it leaves clouds between windows out (counted and warned).
    #[arg(long)]
    pub every_s: Option<f64>,
    /// Write accumulated clouds only (implied for LVX input): one capture per --window-s window,
    /// windows placed from the first cloud to the last one inclusive (see --window-s).
    #[arg(long)]
    pub cloud_only: bool,
    /// Write captures whose window holds no cloud point too (by default they are skipped and
    /// counted as empty windows).
    #[arg(long)]
    pub keep_empty: bool,
    /// Keep the good messages of a recording with bad ones and report how many were skipped.
    #[arg(long)]
    pub skip_bad: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

fn print_report(r: &ExtractReport) {
    let empty = if r.empty_captures_written > 0 {
        format!("{} empty windows written", r.empty_captures_written)
    } else {
        format!("{} empty windows skipped", r.empty_windows_skipped)
    };
    output::line(&format!(
        "{}: {} captures written to {} ({} points); {empty}",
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
    for t in &r.topics {
        output::line(&format!("  {}: {}", topic_name(t), account_line(t)));
    }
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

fn topic_name(t: &TopicAccount) -> String {
    match &t.topic {
        Some(name) => format!("{} {name}", t.role),
        None => format!("{} frames", t.role),
    }
}

/// `N messages: U used, …`, naming only the buckets that hold messages beyond `used`.
fn account_line(t: &TopicAccount) -> String {
    let mut parts = vec![format!("{} messages: {} used", t.messages, t.used)];
    for (n, what) in [
        (t.outside_windows, "outside every window"),
        (t.unpaired, "unpaired"),
        (t.thinned, "thinned"),
        (t.in_empty_windows, "in empty windows"),
        (t.dropped, "in dropped captures"),
        (t.bad, "bad"),
    ] {
        if n > 0 {
            parts.push(format!("{n} {what}"));
        }
    }
    let mut line = parts.join(", ");
    if let Some(reason) = &t.outside_reason {
        line.push_str(&format!(" (outside: {reason})"));
    }
    line
}

/// Warns for each topic with messages in no capture, beyond those `--every-s` was asked to
/// thin out.
fn warn_lost(r: &ExtractReport) {
    for t in r.topics.iter().filter(|t| t.lost() > t.thinned) {
        output::warn(&format!(
            "{} of {} messages of {} are in no capture: {}",
            t.lost(),
            t.messages,
            topic_name(t),
            account_line(t)
        ));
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
        keep_empty: args.keep_empty,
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
    let bar = super::flags::progress_bar(
        "{msg} [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
        quiet,
    );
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
    warn_lost(&report);
    Ok(report)
}
