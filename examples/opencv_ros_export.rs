//! Reads an OpenCV stereo calibration (translations in millimetres) and writes it back with our
//! writers, for `bench/peers/opencv_storage_check.py check` to read with cv2:
//! `OUT/rig_opencv.yml` (OpenCV FileStorage YAML, metres), `OUT/left.yaml` and `OUT/right.yaml`
//! (ROS camera_info).
//!
//! Usage: `cargo run --release --example opencv_ros_export -- IN.yml OUT_DIR`

use std::path::PathBuf;

use lidarstereo::camera::Side;
use lidarstereo::io::{
    LengthUnit, OpenCvReadOptions, read_opencv_rig, write_opencv_rig, write_ros_camera_info,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, out] = args.as_slice() else {
        anyhow::bail!("usage: opencv_ros_export IN.yml OUT_DIR");
    };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out)?;
    let options = OpenCvReadOptions {
        length_unit: LengthUnit::Millimetres,
        image_size_px: None,
    };
    let rig = read_opencv_rig(input.as_ref(), &options)?;
    write_opencv_rig(&out.join("rig_opencv.yml"), &rig)?;
    write_ros_camera_info(&out.join("left.yaml"), &rig, Side::Left)?;
    write_ros_camera_info(&out.join("right.yaml"), &rig, Side::Right)?;
    Ok(())
}
