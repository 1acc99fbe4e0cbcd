//! The command line: the only module that parses flags, prints or shows progress.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// lidarstereo: LiDAR + stereo-camera captures to stereo ground truth you can trust.
#[derive(Debug, Parser)]
#[command(name = "lidarstereo", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {}

/// Runs the command line and returns the process exit code (0 ok, 1 quality gate, 2 error).
#[must_use]
pub fn main() -> ExitCode {
    let _cli = Cli::parse();
    ExitCode::SUCCESS
}
