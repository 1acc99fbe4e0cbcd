//! Where disparities and boxes come from: the built-in algorithms, an external command, or a
//! folder of files named by capture.

use std::path::{Path, PathBuf};

use super::RunError;

/// Where each capture's disparity comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum StereoSource {
    /// The built-in matcher ([`crate::stereo::match_stereo`], default settings).
    Sgm,
    /// A command line with `{left}`, `{right}` (rectified PNGs) and `{out}` (the PFM or KITTI
    /// PNG to write, by extension: `disparity.pfm`) placeholders, run once per capture.
    Command(String),
    /// A folder of predictions: `<capture>.pfm`, `<capture>.png`, or `<capture>/disparity.pfm`
    /// / `.png` (the `synth field` truth layout).
    Dir(PathBuf),
}

/// Where each capture's boxes come from.
#[derive(Clone, Debug, PartialEq)]
pub enum DetectorSource {
    /// The built-in classical detector.
    Classical,
    /// A command line with `{image}` (the raw left image) and `{out}` (the YOLO label file to
    /// write) placeholders, run once per capture.
    Command(String),
    /// A folder of YOLO label files: `<capture>.txt` or `<capture>/labels.txt`.
    Labels(PathBuf),
}

fn bad(what: &'static str, value: &str, reason: &str) -> RunError {
    RunError::BadSource {
        what,
        value: value.into(),
        reason: reason.into(),
    }
}

fn command(what: &'static str, value: &str, t: &str, needs: &[&str]) -> Result<String, RunError> {
    let missing: Vec<&str> = needs.iter().copied().filter(|p| !t.contains(p)).collect();
    if !missing.is_empty() {
        return Err(bad(
            what,
            value,
            &format!("the command lacks the placeholder(s) {}", missing.join(" ")),
        ));
    }
    Ok(t.to_owned())
}

impl StereoSource {
    /// Parses `sgm`, `cmd:TEMPLATE` or `dir:PRED_DIR`.
    ///
    /// # Errors
    /// [`RunError::BadSource`] for anything else or a template without `{left} {right} {out}`.
    pub fn parse(value: &str) -> Result<Self, RunError> {
        const FORMS: &str =
            "expected sgm, 'cmd:TEMPLATE' (with {left} {right} {out}) or 'dir:PRED_DIR'";
        if value == "sgm" {
            Ok(Self::Sgm)
        } else if let Some(t) = value.strip_prefix("cmd:") {
            command("--stereo", value, t, &["{left}", "{right}", "{out}"]).map(Self::Command)
        } else if let Some(d) = value.strip_prefix("dir:") {
            if d.is_empty() {
                return Err(bad("--stereo", value, FORMS));
            }
            Ok(Self::Dir(PathBuf::from(d)))
        } else {
            Err(bad("--stereo", value, FORMS))
        }
    }
}

impl DetectorSource {
    /// Parses `classical`, `cmd:TEMPLATE` or `labels:DIR`.
    ///
    /// # Errors
    /// [`RunError::BadSource`] for anything else or a template without `{image} {out}`.
    pub fn parse(value: &str) -> Result<Self, RunError> {
        const FORMS: &str =
            "expected classical, 'cmd:TEMPLATE' (with {image} {out}) or 'labels:DIR'";
        if value == "classical" {
            Ok(Self::Classical)
        } else if let Some(t) = value.strip_prefix("cmd:") {
            command("--detector", value, t, &["{image}", "{out}"]).map(Self::Command)
        } else if let Some(d) = value.strip_prefix("labels:") {
            if d.is_empty() {
                return Err(bad("--detector", value, FORMS));
            }
            Ok(Self::Labels(PathBuf::from(d)))
        } else {
            Err(bad("--detector", value, FORMS))
        }
    }
}

/// The first existing file among `candidates`, or [`RunError::Missing`] listing them.
///
/// # Errors
/// [`RunError::Missing`] when none exists.
pub fn first_existing(
    capture: &str,
    what: &'static str,
    candidates: &[PathBuf],
) -> Result<PathBuf, RunError> {
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| RunError::Missing {
            capture: capture.into(),
            what,
            looked_for: candidates
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The files a folder of per-capture `stem` files may hold for `capture`, in the order tried:
/// `DIR/<capture>.<ext>`, then `DIR/<capture>/<stem>.<ext>`.
#[must_use]
pub fn per_capture_candidates(
    dir: &Path,
    capture: &str,
    stem: &str,
    exts: &[&str],
) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = exts
        .iter()
        .map(|e| dir.join(format!("{capture}.{e}")))
        .collect();
    out.extend(
        exts.iter()
            .map(|e| dir.join(capture).join(format!("{stem}.{e}"))),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse_and_refuse() {
        assert_eq!(StereoSource::parse("sgm").unwrap(), StereoSource::Sgm);
        assert_eq!(
            StereoSource::parse("dir:/p").unwrap(),
            StereoSource::Dir("/p".into())
        );
        assert!(StereoSource::parse("cmd:run {left} {right}").is_err());
        assert!(StereoSource::parse("raft").is_err());
        assert_eq!(
            DetectorSource::parse("cmd:det {image} {out}").unwrap(),
            DetectorSource::Command("det {image} {out}".into())
        );
        let e = DetectorSource::parse("yolo").unwrap_err().to_string();
        assert!(e.contains("--detector") && e.contains("labels:DIR"), "{e}");
    }
}
