//! The only module that reads or writes bytes: images, disparity maps, point clouds and
//! calibration files.
//!
//! Readers check every size a header claims against the bytes actually present before they
//! allocate, and every error names the file and what is wrong with it. Writers write to a
//! temporary name beside the target and rename it into place, so no partial file is left behind.

mod atomic;
mod error;

pub use atomic::write_atomic;
pub use error::IoError;
