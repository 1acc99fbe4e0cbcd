//! Printing: results to stdout, errors to stderr. A closed pipe ends the program quietly.

use std::io::Write;

/// Prints a line to stdout; a broken pipe (`| head`) exits 0 quietly.
pub fn line(text: &str) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{text}")
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        std::process::exit(0);
    }
}

/// Prints a value as pretty JSON on stdout.
pub fn json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    line(&serde_json::to_string_pretty(value)?);
    Ok(())
}

/// Prints an error with its chain of causes to stderr.
pub fn error(err: &anyhow::Error) {
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "lidarstereo: error: {err:#}");
}

/// Prints a warning line to stderr.
pub fn warn(text: &str) {
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "lidarstereo: warning: {text}");
}
