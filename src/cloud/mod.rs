//! Point clouds: the struct-of-arrays cloud type shared by the readers, filters and projection.

mod filter_statistical;
mod filter_tspfa;
mod knn;
mod partition;
mod point_cloud;
mod valid_points;

pub use filter_statistical::{
    SorError, SorOutcome, SorParams, SorPass, SorReport, SorSemantics, statistical_outlier_removal,
    statistical_outlier_removal_cloud,
};
pub use filter_tspfa::{
    PartReport, TspfaConfig, TspfaError, TspfaOutcome, TspfaReport, tspfa_filter,
};
pub use knn::KnnError;
pub use partition::{Axis, Partition, PartitionMode, PartitionParams, partition};
pub use point_cloud::{CloudError, PointCloud};
pub use valid_points::{NoReturns, ValidPoints, valid_points, valid_points_with};
