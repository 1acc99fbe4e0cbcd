//! The JSON Schemas of every file and JSON report the tool writes, generated from the Rust types.
//! `schemas/` in the repository holds them; a test fails when they differ from the generated ones
//! (regenerate with `UPDATE_SCHEMAS=1 cargo test --release schemas`).

use schemars::{JsonSchema, Schema, SchemaGenerator};

use super::calib_compare::CalibCompareReport;
use super::calib_detect::DetectReport;
use super::calib_stereo::CalibStereoReport;
use super::cloud_filter::CloudFilterReport;
use super::detect_fruit::DetectFruitReport;
use super::eval_detect::EvalDetectReport;
use super::eval_locate::EvalLocateReport;
use super::eval_stereo::EvalStereoReport;
use super::inspect::{InspectCloud, InspectDisparity, InspectImage, InspectRig};
use super::inspect_lvx::InspectLvx;
use super::inspect_recording::InspectRecording;
use super::locate::LocateReport;
use super::mask_sky::MaskSkyReport;
use super::project_disparity::ProjectDisparityReport;
use super::run::RunReport;
use super::stereo_match::StereoMatchReport;
use lidarstereo::calib::BoardSpec;
use lidarstereo::calib::ExtrinsicQuality;
use lidarstereo::capture::ExtractReport;
use lidarstereo::dataset::Manifest;
use lidarstereo::io::RigFile;
use lidarstereo::synth::calib_scene::BoardPoseFile;
use lidarstereo::synth::writer::SynthCaptureMeta;

fn schema_of<T: JsonSchema>(id: &str) -> Schema {
    let mut s = SchemaGenerator::default().into_root_schema_for::<T>();
    s.insert("$id".to_owned(), serde_json::Value::String(id.to_owned()));
    s
}

/// Every schema: file name in `schemas/` and the schema.
#[must_use]
pub fn all() -> Vec<(&'static str, Schema)> {
    vec![
        ("rig.v1.json", schema_of::<RigFile>("lidarstereo/rig/v1")),
        (
            "board.v1.json",
            schema_of::<BoardSpec>("lidarstereo/board/v1"),
        ),
        (
            "calib-lidar-quality.v1.json",
            schema_of::<ExtrinsicQuality>("lidarstereo/calib-lidar-quality/v1"),
        ),
        (
            "inspect-rig.v1.json",
            schema_of::<InspectRig>("lidarstereo/inspect-rig/v1"),
        ),
        (
            "inspect-cloud.v1.json",
            schema_of::<InspectCloud>("lidarstereo/inspect-cloud/v1"),
        ),
        (
            "inspect-image.v1.json",
            schema_of::<InspectImage>("lidarstereo/inspect-image/v1"),
        ),
        (
            "calib-detect.v1.json",
            schema_of::<DetectReport>("lidarstereo/calib-detect/v1"),
        ),
        (
            "inspect-disparity.v1.json",
            schema_of::<InspectDisparity>("lidarstereo/inspect-disparity/v1"),
        ),
        (
            "inspect-recording.v1.json",
            schema_of::<InspectRecording>("lidarstereo/inspect-recording/v1"),
        ),
        (
            "board-pose.v1.json",
            schema_of::<BoardPoseFile>("lidarstereo/board-pose/v1"),
        ),
        (
            "eval-stereo.v1.json",
            schema_of::<EvalStereoReport>("lidarstereo/eval-stereo/v1"),
        ),
        (
            "eval-detect.v1.json",
            schema_of::<EvalDetectReport>("lidarstereo/eval-detect/v1"),
        ),
        (
            "eval-locate.v1.json",
            schema_of::<EvalLocateReport>("lidarstereo/eval-locate/v1"),
        ),
        (
            "cloud-filter.v1.json",
            schema_of::<CloudFilterReport>("lidarstereo/cloud-filter/v1"),
        ),
        (
            "calib-stereo.v1.json",
            schema_of::<CalibStereoReport>("lidarstereo/calib-stereo/v1"),
        ),
        (
            "calib-compare.v1.json",
            schema_of::<CalibCompareReport>("lidarstereo/calib-compare/v1"),
        ),
        (
            "detect-fruit.v1.json",
            schema_of::<DetectFruitReport>("lidarstereo/detect-fruit/v1"),
        ),
        (
            "mask-sky.v1.json",
            schema_of::<MaskSkyReport>("lidarstereo/mask-sky/v1"),
        ),
        (
            "project-disparity.v1.json",
            schema_of::<ProjectDisparityReport>("lidarstereo/project-disparity/v1"),
        ),
        (
            "stereo-match.v1.json",
            schema_of::<StereoMatchReport>("lidarstereo/stereo-match/v1"),
        ),
        (
            "dataset.v1.json",
            schema_of::<Manifest>("lidarstereo/dataset/v1"),
        ),
        (
            "inspect-lvx.v1.json",
            schema_of::<InspectLvx>("lidarstereo/inspect-lvx/v1"),
        ),
        (
            "capture.v1.json",
            schema_of::<SynthCaptureMeta>("lidarstereo/capture/v1"),
        ),
        (
            "capture-extract.v1.json",
            schema_of::<ExtractReport>("lidarstereo/capture-extract/v1"),
        ),
        (
            "capture-extraction.v1.json",
            schema_of::<lidarstereo::capture::ExtractionMarker>(
                lidarstereo::capture::EXTRACTION_MARKER_SCHEMA,
            ),
        ),
        (
            "locate.v1.json",
            schema_of::<LocateReport>("lidarstereo/locate/v1"),
        ),
        ("run.v1.json", schema_of::<RunReport>("lidarstereo/run/v1")),
    ]
}

/// The schema as committed: pretty JSON with a trailing newline.
#[must_use]
pub fn to_text(schema: &Schema) -> String {
    let mut s = serde_json::to_string_pretty(schema).unwrap_or_default();
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn committed_schemas_match_the_types() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas");
        let update = std::env::var_os("UPDATE_SCHEMAS").is_some();
        let mut stale = Vec::new();
        for (name, schema) in all() {
            let path = dir.join(name);
            let text = to_text(&schema);
            if update {
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(&path, &text).unwrap();
            } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
                stale.push(name);
            }
        }
        assert!(
            stale.is_empty(),
            "schemas differ from the types: {stale:?}; rerun with UPDATE_SCHEMAS=1"
        );
        let committed: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            committed.len(),
            all().len(),
            "schemas/ holds files no type generates"
        );
    }
}
