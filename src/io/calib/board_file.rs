//! Board files (`calib/boards/*.json`, schema `lidarstereo/board/v1`).

use std::path::Path;

use crate::calib::{BOARD_SCHEMA, BoardSpec};
use crate::io::IoError;

/// Reads and checks a board file.
///
/// # Errors
/// [`IoError::Format`] when the JSON is malformed, the schema id is wrong or the board fails
/// [`BoardSpec::validate`].
pub fn read_board(path: &Path) -> Result<BoardSpec, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    board_from_json(&bytes, path)
}

/// Parses and checks a board file's bytes (`path` names it in errors).
///
/// # Errors
/// As [`read_board`], less the read.
pub fn board_from_json(bytes: &[u8], path: &Path) -> Result<BoardSpec, IoError> {
    let board: BoardSpec = serde_json::from_slice(bytes).map_err(|e| {
        IoError::format(
            "board",
            path,
            Some(format!("line {} column {}", e.line(), e.column())),
            e.to_string(),
        )
    })?;
    if board.schema != BOARD_SCHEMA {
        return Err(IoError::format(
            "board",
            path,
            Some("key schema".into()),
            format!(
                "schema is \"{}\", expected \"{}\"",
                board.schema, BOARD_SCHEMA
            ),
        ));
    }
    board
        .validate()
        .map_err(|e| IoError::format("board", path, None, e.to_string()))?;
    Ok(board)
}
