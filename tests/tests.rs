//! The integration tests, as one binary: each former `tests/*.rs` file is a module of `suite`
//! (tests/suite/), the helpers they share live in `support` (tests/support/). One binary links
//! the release library once instead of once per file. Timings live in benches/, never here.

mod support;

mod suite {
    mod calib_cli;
    mod calib_lidar;
    mod calib_lidar_cli;
    mod calib_lidar_sessions;
    mod calib_report;
    mod calib_solve;
    mod camera_opencv;
    mod capture_extract;
    mod chessboard_detect;
    mod cli;
    mod cli_tspfa;
    mod cloud_formats;
    mod dataset_accuracy;
    mod dataset_cli;
    mod dataset_photometric;
    mod dataset_split_layout;
    mod detect_fruit;
    mod eval_cli;
    mod eval_reference;
    mod extract_windows;
    mod golden_outputs;
    mod layering;
    mod locate;
    mod lvx_read;
    mod mcap_ingest;
    mod mrcal_compare;
    mod otsu_reference;
    mod parser_fuzz;
    mod pcl_fixtures;
    mod png_compression;
    mod project_cli;
    mod real_references;
    mod reliability;
    mod rosbag_ingest;
    mod run_loop;
    mod sor_reference;
    mod stereo_match;
    mod stereo_middlebury;
    mod synth_cli;
    mod synth_detect;
    mod synth_fisheye_cli;
    mod synth_session;
    mod threads;
}
