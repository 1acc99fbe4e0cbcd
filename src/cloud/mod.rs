//! Point clouds: the struct-of-arrays cloud type shared by the readers, filters and projection.

mod point_cloud;

pub use point_cloud::{CloudError, PointCloud};
