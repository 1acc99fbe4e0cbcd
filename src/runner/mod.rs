//! The full localisation loop over captures, composed from the library: rectify, a disparity
//! (built-in matcher, an external command, or a folder of predictions), boxes (built-in
//! detector, an external command, or a folder of labels), locate, and with truth, the three
//! evaluations. Outputs are built in a staging folder beside the target and renamed into place
//! at the end ([`create_staging`], [`publish_staging`]).

mod capture_step;
mod crops;
mod error;
mod external_command;
mod fruit_records;
mod run_loop;
mod sources;
mod staging;
mod truth_eval;

pub use capture_step::{CaptureOutput, RunContext, StepTimes, process_capture};
pub use crops::crop_png;
pub use error::RunError;
pub use external_command::{fill_template, run_command};
pub use fruit_records::{
    FruitRecord, LocateRecords, SkippedRecord, UnlocatedRecord, fruit_records, fruit_rows,
    locate_boxes_from_yolo,
};
pub use run_loop::{RunOutcome, RunPlan, run_captures};
pub use sources::{DetectorSource, StereoSource};
pub use staging::{create_staging, discard_staging, publish_staging};
pub use truth_eval::{CaptureTruth, RunEvaluation, evaluate_run, read_truth, truth_dir};
