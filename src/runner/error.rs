//! What can go wrong in a run: bad adapter specs, a capture's missing or bad input, an external
//! command that fails or overruns. Every message names the capture or the file.

use crate::io::IoError;

/// Errors of [`crate::runner`].
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A `--stereo` / `--detector` value that is none of the accepted forms.
    #[error("bad {what} `{value}`: {reason}")]
    BadSource {
        /// `--stereo` or `--detector`.
        what: &'static str,
        /// The value given.
        value: String,
        /// The accepted forms.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("capture {capture}: {source}")]
    Io {
        /// The capture.
        capture: String,
        /// The failure (it names the file).
        source: IoError,
    },
    /// A capture lacks an input.
    #[error("capture {capture}: {what} not found (looked for {looked_for})")]
    Missing {
        /// The capture.
        capture: String,
        /// `the left image`, `a disparity prediction`, `labels`, …
        what: &'static str,
        /// The paths tried.
        looked_for: String,
    },
    /// An external command exited with a failure.
    #[error(
        "capture {capture}: the {what} command `{command}` failed ({status}){}",
        stderr_tail(stderr)
    )]
    CommandFailed {
        /// The capture.
        capture: String,
        /// `stereo` or `detector`.
        what: &'static str,
        /// The command line run.
        command: String,
        /// `exit status 3`, `killed by a signal`, `could not start: …`.
        status: String,
        /// The end of its standard error.
        stderr: String,
    },
    /// An external command ran past the timeout and was killed.
    #[error(
        "capture {capture}: the {what} command `{command}` ran past the {timeout_s} s timeout and was killed"
    )]
    CommandTimedOut {
        /// The capture.
        capture: String,
        /// `stereo` or `detector`.
        what: &'static str,
        /// The command line run.
        command: String,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// A step of the library failed on a capture (rectify, match, locate, evaluate).
    #[error("capture {capture}: {step}: {reason}")]
    Step {
        /// The capture.
        capture: String,
        /// The step.
        step: &'static str,
        /// The library's message.
        reason: String,
    },
    /// The rig cannot serve a run.
    #[error("rig {path}: {reason}")]
    BadRig {
        /// The rig file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The output folder cannot be set up or published.
    #[error("{source}")]
    Output {
        /// The failure (it names the folder).
        source: IoError,
    },
}

fn stderr_tail(stderr: &str) -> String {
    let t = stderr.trim();
    if t.is_empty() {
        String::new()
    } else {
        format!("; its stderr ends: {}", t)
    }
}
