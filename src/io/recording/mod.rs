//! Recordings: MCAP files, ROS 1 bags and Livox LVX files, read as streams, and the ROS
//! messages they carry.

pub(super) mod lvx;
pub(super) mod lvx_packets;
pub(super) mod mcap_read;
pub(super) mod messages;
pub mod ros;
pub(super) mod rosbag_read;
