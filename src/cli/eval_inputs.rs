//! Input handling shared by the `eval` subcommands: folders or single files, and the list of
//! input problems (unpaired names, missing files, size mismatches) that ends in exit 2 unless
//! `--allow-missing`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::bail;

use super::output;
use lidarstereo::io;

/// A file's name as text (lossy for non-UTF-8 names).
pub fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The disparity files a `--pred`/`--gt` argument names: the file itself, or the folder's
/// `.png`/`.pfm` files in name order.
pub fn disparity_files(path: &Path, flag: &str) -> anyhow::Result<Vec<PathBuf>> {
    if path.is_file() {
        return Ok(vec![path.to_owned()]);
    }
    if !path.is_dir() {
        bail!("{flag}: no such file or folder: {}", path.display());
    }
    let files = io::list_files(path, &["png", "pfm"])?;
    if files.is_empty() {
        let sub: Vec<&str> = ["disp_occ_0", "disp_noc_0", "disp_occ", "disp_noc"]
            .into_iter()
            .filter(|s| path.join(s).is_dir())
            .collect();
        if !sub.is_empty() {
            bail!(
                "{flag}: {} holds no .png/.pfm files but has {}: name one of them \
                 (occ: all pixels, noc: non-occluded)",
                path.display(),
                sub.join(", ")
            );
        }
        bail!(
            "{flag}: {} holds no .png or .pfm disparity files",
            path.display()
        );
    }
    Ok(files)
}

/// Input problems by kind, in the order found.
#[derive(Debug, Default)]
pub struct Problems {
    items: Vec<(&'static str, String)>,
}

/// At most this many names are listed per kind.
const MAX_LISTED: usize = 20;

impl Problems {
    /// Adds one problem.
    pub fn push(&mut self, kind: &'static str, what: String) {
        self.items.push((kind, what));
    }

    /// Adds one problem per name.
    pub fn extend(&mut self, kind: &'static str, names: &[String]) {
        self.items.extend(names.iter().map(|n| (kind, n.clone())));
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Lists the problems on stderr, by kind. Returns exit code 2 when there are any and they
    /// are not allowed; `None` to go on.
    pub fn report(&self, allowed: bool) -> Option<ExitCode> {
        if self.items.is_empty() {
            return None;
        }
        let mut kinds: Vec<&'static str> = self.items.iter().map(|(k, _)| *k).collect();
        kinds.dedup();
        let mut seen = Vec::new();
        let mut text = format!(
            "{} input problem{}{}:",
            self.items.len(),
            if self.items.len() == 1 { "" } else { "s" },
            if allowed {
                " (left out: --allow-missing)"
            } else {
                ""
            }
        );
        for k in kinds {
            if seen.contains(&k) {
                continue;
            }
            seen.push(k);
            let names: Vec<&str> = self
                .items
                .iter()
                .filter(|(kk, _)| *kk == k)
                .map(|(_, n)| n.as_str())
                .collect();
            let shown = names
                .iter()
                .take(MAX_LISTED)
                .copied()
                .collect::<Vec<_>>()
                .join(", ");
            let more = names.len().saturating_sub(MAX_LISTED);
            text.push_str(&format!("\n  {k} ({}): {shown}", names.len()));
            if more > 0 {
                text.push_str(&format!(", … and {more} more"));
            }
        }
        if allowed {
            output::warn(&text);
            None
        } else {
            output::error(&anyhow::anyhow!(
                "{text}\n  pass --allow-missing to score what can be scored"
            ));
            Some(ExitCode::from(2))
        }
    }
}
