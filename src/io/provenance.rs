//! Provenance carried by every file the toolkit writes: tool version, command line, input hashes.

use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::IoError;

/// Where a file came from. No wall-clock time: the same inputs give byte-identical files.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `lidarstereo <version>`.
    pub tool: String,
    /// The command line that wrote the file, one argument per entry.
    #[serde(default)]
    pub command_line: Vec<String>,
    /// The input files with their SHA-256, sorted by path.
    #[serde(default)]
    pub inputs: Vec<InputHash>,
}

/// An input file and its content hash.
#[derive(
    Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct InputHash {
    /// The path as given on the command line.
    pub path: String,
    /// Lower-case hex SHA-256 of the file's bytes.
    pub sha256: String,
}

impl Provenance {
    /// Provenance for this tool run, hashing `inputs`.
    ///
    /// # Errors
    /// [`IoError::Os`] when an input cannot be read.
    pub fn for_run(command_line: Vec<String>, inputs: &[&Path]) -> Result<Self, IoError> {
        let mut hashed = inputs
            .iter()
            .map(|p| {
                Ok(InputHash {
                    path: p.display().to_string(),
                    sha256: sha256_file(p)?,
                })
            })
            .collect::<Result<Vec<_>, IoError>>()?;
        hashed.sort();
        hashed.dedup();
        Ok(Self {
            tool: tool_version(),
            command_line,
            inputs: hashed,
        })
    }
}

/// `lidarstereo <crate version>`.
#[must_use]
pub fn tool_version() -> String {
    format!("lidarstereo {}", env!("CARGO_PKG_VERSION"))
}

/// Lower-case hex SHA-256 of a file, streamed.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be opened or read.
pub fn sha256_file(path: &Path) -> Result<String, IoError> {
    let mut f = std::fs::File::open(path).map_err(|e| IoError::os("open", path, e))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| IoError::os("read", path, e))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_known_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("abc");
        std::fs::write(&p, b"abc").unwrap();
        assert_eq!(
            sha256_file(&p).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let prov = Provenance::for_run(vec!["x".into()], &[&p, &p]).unwrap();
        assert_eq!(prov.inputs.len(), 1);
    }
}
