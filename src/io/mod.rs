//! The only module that reads or writes bytes: images, disparity maps, point clouds and
//! calibration files.
//!
//! Readers check every size a header claims against the bytes actually present before they
//! allocate, and every error names the file and what is wrong with it. Writers write to a
//! temporary name beside the target and rename it into place, so no partial file is left behind.

mod atomic;
pub mod board_file;
pub mod calib_file;
mod error;
pub mod provenance;
pub mod rig_file;

pub use atomic::write_atomic;
pub use board_file::read_board;
pub use calib_file::{CalibFormat, read_calibration, write_calibration};
pub use error::IoError;
pub use provenance::Provenance;
pub use rig_file::{read_rig, write_rig};
