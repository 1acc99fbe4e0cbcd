//! Detection mAP, each metric as its reference tool computes it: pycocotools `COCOeval`,
//! Ultralytics `ap_per_class`, py-faster-rcnn `voc_eval`; the box types and IoU rules they share.

mod boxes;
mod coco;
mod ultralytics;
mod voc;

pub use boxes::{BoxXywh, DetBox, DetectionSet, GtBox};
pub use coco::{CocoClassAp, CocoResult, coco_iou_thresholds, coco_recall_points, evaluate_coco};
pub use ultralytics::{UltralyticsResult, evaluate_ultralytics};
pub use voc::{VocMetric, VocResult, evaluate_voc};
