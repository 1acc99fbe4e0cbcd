//! Descriptive statistics shared by the solvers, filters and evaluators: mean, standard
//! deviation, RMS, median, percentiles, MAD, 8-bit histograms and Otsu's threshold, and a
//! residual summary for reports.

mod histogram;
mod otsu;
mod percentile;
mod summary;

pub use histogram::histogram;
pub use otsu::{OtsuScan, count_f64, otsu_bin, otsu_scan};
pub use percentile::{mad, median, percentile};
pub use summary::{Summary, mean, rms, sample_std};
