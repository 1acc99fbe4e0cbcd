//! Descriptive statistics shared by the solvers, filters and evaluators: mean, standard
//! deviation, RMS, median, percentiles, MAD, and a residual summary for reports.

mod otsu;
mod percentile;
mod summary;

pub use otsu::{OtsuScan, otsu_bin, otsu_scan};
pub use percentile::{mad, median, percentile};
pub use summary::{Summary, mean, rms, sample_std};
