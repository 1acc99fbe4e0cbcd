//! External adapters: a command template with `{name}` placeholders, run through `sh -c` with a
//! timeout, its failure named.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::RunError;

/// How often a running command is polled for its end.
const POLL: Duration = Duration::from_millis(10);
/// How much of a failed command's stderr its error keeps, bytes.
const STDERR_TAIL: usize = 400;

/// `path` quoted for `sh`: inside single quotes, each `'` written as `'\''`.
fn shell_quote(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// `template` with each `{name}` replaced by its path, shell-quoted.
#[must_use]
pub fn fill_template(template: &str, values: &[(&str, &Path)]) -> String {
    let mut s = template.to_owned();
    for (name, path) in values {
        s = s.replace(&format!("{{{name}}}"), &shell_quote(path));
    }
    s
}

/// Runs `command_line` through `sh -c`, killing it after `timeout_s`; stdout is discarded
/// (a `--json` report owns ours), stderr kept for the error.
///
/// # Errors
/// [`RunError::CommandFailed`] when it cannot start or exits with a failure;
/// [`RunError::CommandTimedOut`] when it runs too long.
pub fn run_command(
    capture: &str,
    what: &'static str,
    command_line: &str,
    timeout_s: f64,
) -> Result<(), RunError> {
    let failed = |status: String, stderr: String| RunError::CommandFailed {
        capture: capture.into(),
        what,
        command: command_line.into(),
        status,
        stderr,
    };
    let mut cmd = Command::new("sh");
    // Its own process group, so a timeout ends the whole command, not only the shell.
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let mut child = cmd
        .arg("-c")
        .arg(command_line)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| failed(format!("could not start: {e}"), String::new()))?;
    // Read stderr on a thread so a chatty command never blocks on a full pipe.
    let reader = child.stderr.take().map(|mut pipe| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = pipe.read_to_end(&mut buf);
            buf
        })
    });
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s.max(0.0));
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if Instant::now() >= deadline => {
                kill_group(child.id());
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(POLL),
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(failed(format!("waiting for it failed: {e}"), String::new()));
            }
        }
    };
    // After a timeout the pipe may stay open in a stray grandchild: the reader is left to end
    // on its own rather than waited for.
    let reader = if status.is_some() { reader } else { None };
    let stderr = reader
        .and_then(|h| h.join().ok())
        .map(|b| {
            let start = b.len().saturating_sub(STDERR_TAIL);
            String::from_utf8_lossy(b.get(start..).unwrap_or_default()).into_owned()
        })
        .unwrap_or_default();
    match status {
        None => Err(RunError::CommandTimedOut {
            capture: capture.into(),
            what,
            command: command_line.into(),
            timeout_s,
        }),
        Some(s) if s.success() => Ok(()),
        Some(s) => Err(failed(
            s.code().map_or_else(
                || "killed by a signal".into(),
                |c| format!("exit status {c}"),
            ),
            stderr,
        )),
    }
}

/// Sends SIGKILL to process group `pgid` (the command's, see `process_group(0)`).
fn kill_group(pgid: u32) {
    let _ = Command::new("kill")
        .args(["-KILL", "--", &format!("-{pgid}")])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_quoted() {
        let s = fill_template(
            "cp {a} {b}",
            &[("a", Path::new("x y")), ("b", Path::new("it's"))],
        );
        assert_eq!(s, r"cp 'x y' 'it'\''s'");
    }

    #[test]
    fn failure_and_timeout_are_named() {
        let e = run_command("000003", "stereo", "echo oops >&2; exit 3", 10.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("000003") && e.contains("exit status 3") && e.contains("oops"),
            "{e}"
        );
        let e = run_command("000004", "detector", "sleep 5", 0.2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("000004") && e.contains("timeout"), "{e}");
        assert!(run_command("c", "stereo", "true", 10.0).is_ok());
    }
}
