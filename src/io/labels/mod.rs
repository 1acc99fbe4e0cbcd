//! Label files: YOLO txt, Pascal VOC XML, COCO JSON, and the fruit positions CSV.

pub(super) mod coco;
pub(super) mod fruit_csv;
pub(super) mod voc;
pub(super) mod yolo;
