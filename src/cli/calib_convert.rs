//! `lidarstereo calib convert IN --out OUT [--to FORMAT]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use super::output;
use crate::io::{self, CalibFormat, Provenance};

/// Output formats of `calib convert`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ToFormat {
    /// rig.json (schema lidarstereo/rig/v1).
    Rig,
}

impl From<ToFormat> for CalibFormat {
    fn from(t: ToFormat) -> Self {
        match t {
            ToFormat::Rig => CalibFormat::Rig,
        }
    }
}

/// Arguments of `calib convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input calibration file (format recognised from its content).
    pub input: PathBuf,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
    /// Output format (default: from the extension of --out).
    #[arg(long, value_enum)]
    pub to: Option<ToFormat>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    pub force: bool,
}

/// The output format from `--to`, else from the extension.
fn output_format(to: Option<ToFormat>, out: &Path) -> anyhow::Result<CalibFormat> {
    if let Some(t) = to {
        return Ok(t.into());
    }
    match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("json") => Ok(CalibFormat::Rig),
        _ => bail!(
            "cannot tell the output format from the name {}; give --to",
            out.display()
        ),
    }
}

/// Runs `calib convert`.
pub fn run(args: &ConvertArgs) -> anyhow::Result<ExitCode> {
    let format = output_format(args.to, &args.out)?;
    if args.out.exists() && !args.force {
        bail!(
            "{} exists; give --force to overwrite it",
            args.out.display()
        );
    }
    let (rig, from) = io::read_calibration(&args.input).context("calib convert")?;
    let provenance = Provenance::for_run(std::env::args().collect(), &[&args.input])?;
    io::write_calibration(&args.out, &rig, format, provenance)?;
    output::line(&format!(
        "Wrote {} ({} from {})",
        args.out.display(),
        format.name(),
        from.name()
    ));
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension() {
        assert_eq!(
            output_format(None, Path::new("a/b.JSON")).unwrap(),
            CalibFormat::Rig
        );
        assert_eq!(
            output_format(Some(ToFormat::Rig), Path::new("x.txt")).unwrap(),
            CalibFormat::Rig
        );
        assert!(output_format(None, Path::new("x")).is_err());
    }
}
