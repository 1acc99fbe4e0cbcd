//! Reading OpenCV `cv::FileStorage` files: the text with a size limit, the YAML or XML parser
//! chosen by the first characters, and a cheap content sniffer.

use std::path::Path;

use crate::io::IoError;
use crate::io::calib::opencv_nodes::{FsMap, OPENCV_YAML};
use crate::io::calib::opencv_xml_parse::parse_opencv_xml;
use crate::io::calib::opencv_yaml_parse::parse_opencv_yaml;

/// The largest calibration file read: calibration files are a few kB, so anything bigger is not
/// one (and is not read into memory).
pub const MAX_CALIBRATION_FILE_BYTES: u64 = 64 << 20;

/// Parses a FileStorage document, YAML or XML, recognised by its first characters.
///
/// # Errors
/// [`IoError::Format`] naming the line (or key) and what is wrong.
pub fn parse_opencv_storage(text: &str, path: &Path) -> Result<FsMap, IoError> {
    let start = text.trim_start_matches('\u{feff}').trim_start();
    if start.starts_with('<') {
        parse_opencv_xml(text, path)
    } else if start.starts_with('{') {
        Err(IoError::format(
            OPENCV_YAML,
            path,
            None,
            "OpenCV FileStorage JSON is not supported; save it as YAML",
        ))
    } else {
        parse_opencv_yaml(text, path)
    }
}
/// Reads a whole text file of at most [`MAX_CALIBRATION_FILE_BYTES`].
///
/// # Errors
/// [`IoError::Os`] when it cannot be read, [`IoError::TooLarge`] when it is bigger than the
/// limit, [`IoError::Format`] when it is not UTF-8.
pub fn read_calibration_text(path: &Path, format: &'static str) -> Result<String, IoError> {
    let meta = std::fs::metadata(path).map_err(|e| IoError::os("read", path, e))?;
    if meta.len() > MAX_CALIBRATION_FILE_BYTES {
        return Err(IoError::TooLarge {
            format,
            what: "bytes",
            claimed: meta.len(),
            limit: format!("a calibration file is at most {MAX_CALIBRATION_FILE_BYTES} bytes"),
            path: path.to_path_buf(),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        IoError::format(
            format,
            path,
            Some(format!("byte {}", e.utf8_error().valid_up_to())),
            "not UTF-8 text",
        )
    })
}
/// Reads and parses a FileStorage file (YAML or XML).
///
/// # Errors
/// As [`read_calibration_text`] and [`parse_opencv_storage`].
pub fn read_opencv_storage(path: &Path) -> Result<FsMap, IoError> {
    let text = read_calibration_text(path, OPENCV_YAML)?;
    parse_opencv_storage(&text, path)
}
/// Whether `bytes` look like an OpenCV FileStorage file: a `%YAML:1.0` (or `%YAML 1.0`) first
/// line, an `<opencv_storage>` XML root, or an `!!opencv-matrix` node near the start. Cheap: looks
/// at the first 4 kB only.
#[must_use]
pub fn looks_like_opencv_storage(bytes: &[u8]) -> bool {
    let head = bytes.get(..bytes.len().min(4096)).unwrap_or(bytes);
    let head = String::from_utf8_lossy(head);
    let start = head.trim_start_matches('\u{feff}').trim_start();
    start.starts_with("%YAML:1.")
        || start.starts_with("%YAML 1.0")
        || (start.starts_with("<?xml") && head.contains("<opencv_storage>"))
        || start.starts_with("<opencv_storage>")
        || head.contains("!!opencv-matrix")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniffer_recognises_headers() {
        assert!(looks_like_opencv_storage(b"%YAML:1.0\n---\nM1: 1\n"));
        assert!(looks_like_opencv_storage(
            b"<?xml version=\"1.0\"?>\n<opencv_storage>\n</opencv_storage>\n"
        ));
        assert!(!looks_like_opencv_storage(
            b"image_width: 640\ncamera_matrix:\n  rows: 3\n"
        ));
        assert!(!looks_like_opencv_storage(
            b"{\"schema\": \"lidarstereo/rig/v1\"}"
        ));
    }
}
