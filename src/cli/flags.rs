//! Flags shared by every command: what to do with existing outputs, how to report, and the
//! thread count. One definition each, flattened into the commands, so every command spells and
//! documents them the same way.

use std::path::Path;

use anyhow::bail;
use clap::Args;

/// Commands that write files and print a report.
#[derive(Clone, Copy, Debug, Default, Args)]
pub struct OutputFlags {
    /// Replace existing outputs (without it an existing output is refused, exit 2).
    #[arg(long)]
    pub force: bool,
    /// Print the report as JSON (its schema id is the first key) instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// No progress display on stderr (it is shown only on a terminal anyway).
    #[arg(long)]
    pub quiet: bool,
}

/// Commands that write files and print no report.
#[derive(Clone, Copy, Debug, Default, Args)]
pub struct WriteFlags {
    /// Replace existing outputs (without it an existing output is refused, exit 2).
    #[arg(long)]
    pub force: bool,
    /// No progress display on stderr (it is shown only on a terminal anyway).
    #[arg(long)]
    pub quiet: bool,
}

/// Commands that only read and report.
#[derive(Clone, Copy, Debug, Default, Args)]
pub struct ReportFlags {
    /// Print the report as JSON (its schema id is the first key) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// No progress display on stderr (it is shown only on a terminal anyway).
    #[arg(long)]
    pub quiet: bool,
}

/// Refuses existing output files unless `force` is given, before any work is done.
///
/// # Errors
/// Naming the first of `paths` that exists, when `force` is false.
pub fn refuse_existing<'a>(
    paths: impl IntoIterator<Item = &'a Path>,
    force: bool,
) -> anyhow::Result<()> {
    if force {
        return Ok(());
    }
    if let Some(existing) = paths.into_iter().find(|p| p.exists()) {
        bail!(
            "{} exists; give --force to overwrite it",
            existing.display()
        );
    }
    Ok(())
}

/// Refuses an output folder that exists and holds anything unless `force` is given.
///
/// # Errors
/// When `dir` holds an entry and `force` is false.
pub fn refuse_nonempty_dir(dir: &Path, force: bool) -> anyhow::Result<()> {
    if !force && holds_entries(dir) {
        bail!(
            "{} is not empty (give --force to write into it)",
            dir.display()
        );
    }
    Ok(())
}

/// True when `dir` is a folder with at least one entry.
pub fn holds_entries(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some())
}

/// The command line for provenance: this process's arguments, the program named `lidarstereo`
/// (not the path it was started from) and without `-j`/`--threads`, which cannot change an
/// output's bytes. So a file's provenance depends neither on where the binary is installed nor
/// on how many cores built it, and the same inputs give the same bytes on every machine.
#[must_use]
pub fn command_line() -> Vec<String> {
    without_threads(std::env::args())
}

fn without_threads(args: impl IntoIterator<Item = String>) -> Vec<String> {
    let mut out = vec!["lidarstereo".to_owned()];
    let mut it = args.into_iter().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "-j" | "--threads" => {
                it.next();
            }
            s if s.starts_with("--threads=") => {}
            s if s.starts_with("-j")
                && s[2..].chars().all(|c| c.is_ascii_digit())
                && s.len() > 2 => {}
            _ => out.push(a),
        }
    }
    out
}

/// A progress bar on stderr drawn with indicatif's `template`, hidden with `--quiet` or off a
/// terminal.
#[must_use]
pub fn progress_bar(template: &str, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strs(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn thread_flags_are_left_out_of_the_command_line() {
        let got = without_threads(strs(&[
            "/opt/bin/lidarstereo",
            "-j",
            "3",
            "dataset",
            "build",
            "--threads=2",
            "-j4",
            "--out",
            "x",
            "--threads",
            "1",
            "-jx",
        ]));
        assert_eq!(
            got,
            strs(&["lidarstereo", "dataset", "build", "--out", "x", "-jx"])
        );
    }
}
