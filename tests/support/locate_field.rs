//! One `synth field` folder at 1280×720 (2 captures, seed 3, a short LiDAR window: localisation
//! uses the truth, not the cloud) shared by the `locate` and `run_loop` modules.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use super::field_cli::synth_field;

/// The folder, made on first use.
pub fn field_720() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let field = dir.path().join("f");
        synth_field(
            &field,
            &[
                "--captures",
                "2",
                "--seed",
                "3",
                "--window-s",
                "0.1",
                "--quiet",
            ],
        );
        (dir, field)
    })
    .1
}
