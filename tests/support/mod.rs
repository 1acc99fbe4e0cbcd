//! Helpers shared by the test modules: the binary, paths in the repository, a seeded RNG, and
//! the fixtures several modules build on.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod calib_pairs;
pub mod calib_views;
pub mod chessboard_render;
pub mod field_cli;
pub mod locate_field;
pub mod lvx_fixtures;
pub mod recording_fixtures;
pub mod rng;
pub mod stereo_pairs;
pub mod workdir;

use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// `p` in the repository (the crate root), absolute.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The binary, run from the repository root (cargo runs tests there too, so relative paths in
/// arguments mean the same whichever way a test is started).
pub fn bin() -> Command {
    let mut c = Command::cargo_bin("lidarstereo").unwrap();
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}
