//! Boxes, ground truth and detections, and the IoU definitions of the reference tools.

use crate::eval::EvalError;

/// An axis-aligned box in pixels, COCO convention: top-left corner `(x, y)`, size `w × h`.
///
/// The far corner is `(x + w, y + h)`, with no `+1`. A Pascal VOC box `xmin..xmax` (inclusive
/// integer pixels) is held as `x = xmin`, `w = xmax − xmin`; the VOC evaluator adds VOC's `+1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxXywh {
    /// Left edge, px.
    pub x: f64,
    /// Top edge, px.
    pub y: f64,
    /// Width, px.
    pub w: f64,
    /// Height, px.
    pub h: f64,
}

impl BoxXywh {
    /// A box from its top-left corner and size.
    #[must_use]
    pub fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { x, y, w, h }
    }

    /// `w · h`, px².
    #[must_use]
    pub fn area(&self) -> f64 {
        self.w * self.h
    }

    fn check(&self, what: &'static str, index: usize) -> Result<(), EvalError> {
        let v = [self.x, self.y, self.w, self.h];
        if v.iter().any(|c| !c.is_finite()) || self.w < 0.0 || self.h < 0.0 {
            return Err(EvalError::BadValue {
                what,
                index,
                reason: format!("box [{}, {}, {}, {}]", self.x, self.y, self.w, self.h),
            });
        }
        Ok(())
    }
}

/// A ground-truth box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GtBox {
    /// Image index, `0..num_images`.
    pub image: usize,
    /// Class index, `0..num_classes`.
    pub class: usize,
    /// The box.
    pub bbox: BoxXywh,
    /// The COCO `area` field (the mask area in official COCO); `None` uses `w · h`.
    pub area: Option<f64>,
    /// COCO `iscrowd`: a region of many objects; matches are ignored (COCO), difficult (VOC).
    pub iscrowd: bool,
    /// VOC `difficult`: neither a hit nor a miss (VOC); dropped (Ultralytics, as its VOC
    /// converter does); not used by COCO, whose `ignore` is `iscrowd` only.
    pub difficult: bool,
}

/// A detection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetBox {
    /// Image index, `0..num_images`.
    pub image: usize,
    /// Class index, `0..num_classes`.
    pub class: usize,
    /// The box.
    pub bbox: BoxXywh,
    /// Confidence; higher is more confident.
    pub score: f64,
}

/// Ground truth and detections over a set of images, with the class count.
///
/// Images with no boxes at all still count (COCO evaluates every image of the GT file).
/// Order matters only for ties: boxes keep their input order within an image, and images are
/// taken in index order, as pycocotools does with sorted image ids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectionSet {
    /// Number of images.
    pub num_images: usize,
    /// Number of classes (COCO's category list: classes without GT still exist, as `None`).
    pub num_classes: usize,
    /// Ground-truth boxes.
    pub gt: Vec<GtBox>,
    /// Detections.
    pub dets: Vec<DetBox>,
}

impl DetectionSet {
    /// Checks that every box is finite with non-negative size, every score finite, and every
    /// image and class index in range.
    ///
    /// # Errors
    /// [`EvalError::BadValue`] or [`EvalError::OutOfRange`] naming the first offending box.
    pub fn validate(&self) -> Result<(), EvalError> {
        let range = |what, index, field, value, count| {
            if value < count {
                Ok(())
            } else {
                Err(EvalError::OutOfRange {
                    what,
                    index,
                    field,
                    value,
                    count,
                })
            }
        };
        for (i, g) in self.gt.iter().enumerate() {
            let what = "ground-truth box";
            g.bbox.check(what, i)?;
            range(what, i, "image", g.image, self.num_images)?;
            range(what, i, "class", g.class, self.num_classes)?;
            if let Some(a) = g.area
                && !a.is_finite()
            {
                return Err(EvalError::BadValue {
                    what,
                    index: i,
                    reason: format!("area {a}"),
                });
            }
        }
        for (i, d) in self.dets.iter().enumerate() {
            let what = "detection";
            d.bbox.check(what, i)?;
            range(what, i, "image", d.image, self.num_images)?;
            range(what, i, "class", d.class, self.num_classes)?;
            if !d.score.is_finite() {
                return Err(EvalError::BadValue {
                    what,
                    index: i,
                    reason: format!("score {}", d.score),
                });
            }
        }
        Ok(())
    }

    /// Indices of GT boxes and of detections per `(image, class)`, in input order.
    pub(crate) fn group(&self) -> Grouped {
        let cells = self.num_images * self.num_classes;
        let mut gt = vec![Vec::new(); cells];
        let mut dets = vec![Vec::new(); cells];
        for (i, g) in self.gt.iter().enumerate() {
            if let Some(cell) = gt.get_mut(g.image * self.num_classes + g.class) {
                cell.push(i);
            }
        }
        for (i, d) in self.dets.iter().enumerate() {
            if let Some(cell) = dets.get_mut(d.image * self.num_classes + d.class) {
                cell.push(i);
            }
        }
        Grouped {
            num_classes: self.num_classes,
            gt,
            dets,
        }
    }
}

/// Box indices grouped by `(image, class)`.
pub(crate) struct Grouped {
    num_classes: usize,
    gt: Vec<Vec<usize>>,
    dets: Vec<Vec<usize>>,
}

impl Grouped {
    /// GT indices of one image and class.
    pub(crate) fn gt(&self, image: usize, class: usize) -> &[usize] {
        self.gt
            .get(image * self.num_classes + class)
            .map_or(&[], Vec::as_slice)
    }

    /// Detection indices of one image and class.
    pub(crate) fn dets(&self, image: usize, class: usize) -> &[usize] {
        self.dets
            .get(image * self.num_classes + class)
            .map_or(&[], Vec::as_slice)
    }
}

/// IoU as pycocotools' `maskApi.c` `bbIou`: no `+1`; against a crowd GT the union is the
/// detection's own area.
#[must_use]
pub fn iou_coco(det: &BoxXywh, gt: &BoxXywh, gt_is_crowd: bool) -> f64 {
    let w = (det.w + det.x).min(gt.w + gt.x) - det.x.max(gt.x);
    if w <= 0.0 {
        return 0.0;
    }
    let h = (det.h + det.y).min(gt.h + gt.y) - det.y.max(gt.y);
    if h <= 0.0 {
        return 0.0;
    }
    let inter = w * h;
    let da = det.w * det.h;
    let union = if gt_is_crowd {
        da
    } else {
        da + gt.w * gt.h - inter
    };
    inter / union
}

/// IoU as py-faster-rcnn `voc_eval`: inclusive pixel corners, `+1` on every extent.
#[must_use]
pub fn iou_voc(det: &BoxXywh, gt: &BoxXywh) -> f64 {
    let (dx2, dy2) = (det.x + det.w, det.y + det.h);
    let (gx2, gy2) = (gt.x + gt.w, gt.y + gt.h);
    let iw = (gx2.min(dx2) - gt.x.max(det.x) + 1.0).max(0.0);
    let ih = (gy2.min(dy2) - gt.y.max(det.y) + 1.0).max(0.0);
    let inter = iw * ih;
    let union =
        (dx2 - det.x + 1.0) * (dy2 - det.y + 1.0) + (gx2 - gt.x + 1.0) * (gy2 - gt.y + 1.0) - inter;
    inter / union
}

/// IoU as Ultralytics `box_iou`: `xyxy` in `f32`, `inter / (a1 + a2 − inter + 1e-7)`.
#[must_use]
pub fn iou_ultralytics(a: &BoxXywh, b: &BoxXywh) -> f32 {
    let xyxy = |r: &BoxXywh| {
        [
            r.x as f32,
            r.y as f32,
            (r.x + r.w) as f32,
            (r.y + r.h) as f32,
        ]
    };
    let (p, q) = (xyxy(a), xyxy(b));
    let iw = (p[2].min(q[2]) - p[0].max(q[0])).max(0.0);
    let ih = (p[3].min(q[3]) - p[1].max(q[1])).max(0.0);
    let inter = iw * ih;
    let area_p = (p[2] - p[0]) * (p[3] - p[1]);
    let area_q = (q[2] - q[0]) * (q[3] - q[1]);
    inter / (area_p + area_q - inter + 1e-7)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coco_iou_by_hand() {
        // 10×10 boxes overlapping in a 5×10 strip: 50 / (100 + 100 − 50) = 1/3.
        let a = BoxXywh::new(0.0, 0.0, 10.0, 10.0);
        let b = BoxXywh::new(5.0, 0.0, 10.0, 10.0);
        assert!((iou_coco(&a, &b, false) - 1.0 / 3.0).abs() < 1e-15);
        // Crowd: union is the detection's area: 50 / 100.
        assert!((iou_coco(&a, &b, true) - 0.5).abs() < 1e-15);
        // Touching boxes do not overlap.
        let c = BoxXywh::new(10.0, 0.0, 5.0, 5.0);
        assert_eq!(iou_coco(&a, &c, false), 0.0);
    }

    #[test]
    fn voc_iou_by_hand() {
        // VOC boxes 0..9 and 5..14 (inclusive): each 10 px wide, overlap 5 px → same 1/3.
        let a = BoxXywh::new(0.0, 0.0, 9.0, 9.0);
        let b = BoxXywh::new(5.0, 0.0, 9.0, 9.0);
        assert!((iou_voc(&a, &b) - 1.0 / 3.0).abs() < 1e-15);
        // Sharing one pixel column (x = 9) counts as 1 px of overlap under +1.
        let c = BoxXywh::new(9.0, 0.0, 9.0, 9.0);
        assert!((iou_voc(&a, &c) - 10.0 / 190.0).abs() < 1e-15);
    }

    #[test]
    fn ultralytics_iou_by_hand() {
        let a = BoxXywh::new(0.0, 0.0, 10.0, 10.0);
        let b = BoxXywh::new(5.0, 0.0, 10.0, 10.0);
        assert!((iou_ultralytics(&a, &b) - 1.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn validate_rejects_bad_boxes() {
        let mut s = DetectionSet {
            num_images: 1,
            num_classes: 1,
            gt: vec![],
            dets: vec![DetBox {
                image: 0,
                class: 0,
                bbox: BoxXywh::new(0.0, 0.0, -1.0, 1.0),
                score: 0.5,
            }],
        };
        assert!(matches!(s.validate(), Err(EvalError::BadValue { .. })));
        s.dets[0].bbox.w = 1.0;
        s.dets[0].class = 1;
        assert!(matches!(s.validate(), Err(EvalError::OutOfRange { .. })));
        s.dets[0].class = 0;
        s.dets[0].score = f64::NAN;
        assert!(s.validate().is_err());
        s.dets[0].score = 0.1;
        assert!(s.validate().is_ok());
    }
}
