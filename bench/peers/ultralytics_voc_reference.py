#!/usr/bin/env python3
"""Reference box AP from transcriptions of Ultralytics' validator and py-faster-rcnn voc_eval.

Rerun (from the repository root):
    pip install numpy
    python3 bench/peers/ultralytics_voc_reference.py > tests/data/eval/ultralytics_voc_reference.json

Ultralytics (needs torch) is not installed here, so its functions are transcribed to numpy from
the published source, keeping its float32 arithmetic:
  - ultralytics/utils/metrics.py box_iou (xyxy, float32, +1e-7), ap_per_class, compute_ap
    (mrec=[0,r,1], mpre=[1,p,0], envelope, np.interp at linspace(0,1,101), np.trapezoid);
  - ultralytics/engine/validator.py BaseValidator.match_predictions (non-scipy branch);
  - iouv = torch.linspace(0.5, 0.95, 10): for 10 elements torch's CPU kernel takes its scalar
    path, which gives the float32 nearest to 0.5 + 0.05 i (checked by hand);
  - GT marked difficult is dropped, as Ultralytics' VOC converter drops it; each image's
    detections are in confidence order, as NMS returns them.
py-faster-rcnn lib/datasets/voc_eval.py voc_eval / voc_ap is transcribed as is (+1 pixel
convention, ovmax > 0.5, difficult ignored, 11-point and all-point AP); a box [x, y, w, h]
is VOC's xmin=x, ymin=y, xmax=x+w, ymax=y+h (integer corners here).
Both tools sort with numpy's default (unstable) argsort; the cases have no tied confidences
(asserted), so the order is unambiguous, and `kind='stable'` is used to say so.
The Rust test `tests/suite/eval_reference.rs` compares with lidarstereo::eval to 1e-9.
"""
import json
import sys

import numpy as np

F = np.float32


# ------------------------------------------------------------------ Ultralytics transcription
def box_iou(box1, box2, eps=1e-7):
    a1, a2 = box1[:, None, :2], box1[:, None, 2:]
    b1, b2 = box2[None, :, :2], box2[None, :, 2:]
    inter = (np.minimum(a2, b2) - np.maximum(a1, b1)).clip(0).prod(2)
    return inter / ((a2 - a1).prod(2) + (b2 - b1).prod(2) - inter + F(eps))


IOUV = np.array([F(0.5 + 0.05 * i) for i in range(10)], dtype=F)


def match_predictions(pred_classes, true_classes, iou):
    correct = np.zeros((pred_classes.shape[0], IOUV.shape[0])).astype(bool)
    correct_class = true_classes[:, None] == pred_classes
    iou = iou * correct_class
    for i, threshold in enumerate(IOUV.tolist()):
        matches = np.nonzero(iou >= threshold)
        matches = np.array(matches).T
        if matches.shape[0]:
            if matches.shape[0] > 1:
                matches = matches[iou[matches[:, 0], matches[:, 1]].argsort(kind="stable")[::-1]]
                matches = matches[np.unique(matches[:, 1], return_index=True)[1]]
                matches = matches[np.unique(matches[:, 0], return_index=True)[1]]
            correct[matches[:, 1].astype(int), i] = True
    return correct


def compute_ap(recall, precision):
    mrec = np.concatenate(([0.0], recall, [1.0]))
    mpre = np.concatenate(([1.0], precision, [0.0]))
    mpre = np.flip(np.maximum.accumulate(np.flip(mpre)))
    x = np.linspace(0, 1, 101)
    trapz = np.trapezoid if hasattr(np, "trapezoid") else np.trapz
    return trapz(np.interp(x, mrec, mpre), x)


def ap_per_class(tp, conf, pred_cls, target_cls, eps=1e-16):
    i = np.argsort(-conf, kind="stable")
    tp, conf, pred_cls = tp[i], conf[i], pred_cls[i]
    unique_classes, nt = np.unique(target_cls, return_counts=True)
    nc = unique_classes.shape[0]
    ap = np.zeros((nc, tp.shape[1]))
    for ci, c in enumerate(unique_classes):
        i = pred_cls == c
        n_l = nt[ci]
        n_p = i.sum()
        if n_p == 0 or n_l == 0:
            continue
        fpc = (1 - tp[i]).cumsum(0)
        tpc = tp[i].cumsum(0)
        recall = tpc / (n_l + eps)
        precision = tpc / (tpc + fpc)
        for j in range(tp.shape[1]):
            ap[ci, j] = compute_ap(recall[:, j], precision[:, j])
    return ap, unique_classes.astype(int)


def ultralytics_eval(case):
    tps, confs, pcls, tcls = [], [], [], []
    for img in range(case["num_images"]):
        gts = [g for g in case["gt"] if g["image"] == img and not g["difficult"]]
        dets = [d for d in case["dets"] if d["image"] == img]
        dets.sort(key=lambda d: -F(d["score"]))  # NMS output order (stable)
        xyxy = lambda b: [b[0], b[1], b[0] + b[2], b[1] + b[3]]
        gbox = np.array([xyxy(g["bbox"]) for g in gts], dtype=F).reshape(-1, 4)
        dbox = np.array([xyxy(d["bbox"]) for d in dets], dtype=F).reshape(-1, 4)
        gc = np.array([g["class"] for g in gts])
        dc = np.array([d["class"] for d in dets])
        if len(dets) == 0:
            tcls.append(gc)
            continue
        if len(gts) == 0:
            tp = np.zeros((len(dets), 10), dtype=bool)
        else:
            tp = match_predictions(dc, gc, box_iou(gbox, dbox))
        tps.append(tp)
        confs.append(np.array([d["score"] for d in dets], dtype=F))
        pcls.append(dc)
        tcls.append(gc)
    tp = np.concatenate(tps) if tps else np.zeros((0, 10), dtype=bool)
    conf = np.concatenate(confs) if confs else np.zeros(0, dtype=F)
    pred_cls = np.concatenate(pcls) if pcls else np.zeros(0)
    target_cls = np.concatenate(tcls)
    ap, classes = ap_per_class(tp, conf, pred_cls, target_cls)
    per_class = [None] * case["num_classes"]
    for row, c in zip(ap, classes):
        per_class[int(c)] = [float(v) for v in row]
    return {
        "map50_95": float(ap.mean()) if len(ap) else 0.0,
        "map50": float(ap[:, 0].mean()) if len(ap) else 0.0,
        "map75": float(ap[:, 5].mean()) if len(ap) else 0.0,
        "per_class": per_class,
    }


# ------------------------------------------------------------------ voc_eval transcription
def voc_ap(rec, prec, use_07_metric=False):
    if use_07_metric:
        ap = 0.0
        for t in np.arange(0.0, 1.1, 0.1):
            if np.sum(rec >= t) == 0:
                p = 0
            else:
                p = np.max(prec[rec >= t])
            ap = ap + p / 11.0
    else:
        mrec = np.concatenate(([0.0], rec, [1.0]))
        mpre = np.concatenate(([0.0], prec, [0.0]))
        for i in range(mpre.size - 1, 0, -1):
            mpre[i - 1] = np.maximum(mpre[i - 1], mpre[i])
        i = np.where(mrec[1:] != mrec[:-1])[0]
        ap = np.sum((mrec[i + 1] - mrec[i]) * mpre[i + 1])
    return ap


def voc_eval(case, classname, ovthresh=0.5, use_07_metric=False):
    xyxy = lambda b: [b[0], b[1], b[0] + b[2], b[1] + b[3]]
    class_recs = {}
    npos = 0
    for img in range(case["num_images"]):
        R = [g for g in case["gt"] if g["image"] == img and g["class"] == classname]
        bbox = np.array([xyxy(g["bbox"]) for g in R]).reshape(-1, 4)
        difficult = np.array([g["difficult"] for g in R]).astype(bool)
        det = [False] * len(R)
        npos = npos + sum(~difficult)
        class_recs[img] = {"bbox": bbox, "difficult": difficult, "det": det}
    dets = [d for d in case["dets"] if d["class"] == classname]
    image_ids = [d["image"] for d in dets]
    confidence = np.array([d["score"] for d in dets])
    BB = np.array([xyxy(d["bbox"]) for d in dets]).reshape(-1, 4)
    sorted_ind = np.argsort(-confidence, kind="stable")
    BB = BB[sorted_ind, :]
    image_ids = [image_ids[x] for x in sorted_ind]
    nd = len(image_ids)
    tp = np.zeros(nd)
    fp = np.zeros(nd)
    for d in range(nd):
        R = class_recs[image_ids[d]]
        bb = BB[d, :].astype(float)
        ovmax = -np.inf
        BBGT = R["bbox"].astype(float)
        if BBGT.size > 0:
            ixmin = np.maximum(BBGT[:, 0], bb[0])
            iymin = np.maximum(BBGT[:, 1], bb[1])
            ixmax = np.minimum(BBGT[:, 2], bb[2])
            iymax = np.minimum(BBGT[:, 3], bb[3])
            iw = np.maximum(ixmax - ixmin + 1.0, 0.0)
            ih = np.maximum(iymax - iymin + 1.0, 0.0)
            inters = iw * ih
            uni = ((bb[2] - bb[0] + 1.0) * (bb[3] - bb[1] + 1.0)
                   + (BBGT[:, 2] - BBGT[:, 0] + 1.0) * (BBGT[:, 3] - BBGT[:, 1] + 1.0) - inters)
            overlaps = inters / uni
            ovmax = np.max(overlaps)
            jmax = np.argmax(overlaps)
        if ovmax > ovthresh:
            if not R["difficult"][jmax]:
                if not R["det"][jmax]:
                    tp[d] = 1.0
                    R["det"][jmax] = 1
                else:
                    fp[d] = 1.0
        else:
            fp[d] = 1.0
    fp = np.cumsum(fp)
    tp = np.cumsum(tp)
    rec = tp / float(npos)
    prec = tp / np.maximum(tp + fp, np.finfo(np.float64).eps)
    return float(voc_ap(rec, prec, use_07_metric))


# ------------------------------------------------------------------ cases
def make_case(seed, n_images, n_classes):
    rng = np.random.default_rng(seed)
    gt, dets = [], []
    for i in range(n_images):
        n_gt = 0 if i % 4 == 3 else int(rng.integers(1, 7))
        for _ in range(n_gt):
            w, h = int(rng.integers(8, 120)), int(rng.integers(8, 120))
            x, y = int(rng.integers(0, 640 - w)), int(rng.integers(0, 480 - h))
            gt.append({"image": i, "class": int(rng.integers(0, n_classes - 1)),
                       "bbox": [x, y, w, h], "area": None, "iscrowd": False,
                       "difficult": bool(rng.random() < 0.15)})
        if i % 5 == 2:
            continue
        for g in [g for g in gt if g["image"] == i]:
            for _ in range(int(rng.integers(0, 3))):
                x, y, w, h = g["bbox"]
                s = 0.08
                nb = [int(round(x + rng.normal(0, s * w))), int(round(y + rng.normal(0, s * h))),
                      max(1, int(round(w * np.exp(rng.normal(0, s))))),
                      max(1, int(round(h * np.exp(rng.normal(0, s)))))]
                k = g["class"] if rng.random() < 0.9 else int(rng.integers(0, n_classes))
                dets.append({"image": i, "class": k, "bbox": nb})
        for _ in range(int(rng.integers(0, 4))):
            w, h = int(rng.integers(8, 120)), int(rng.integers(8, 120))
            dets.append({"image": i, "class": int(rng.integers(0, n_classes)),
                         "bbox": [int(rng.integers(0, 640 - w)), int(rng.integers(0, 480 - h)), w, h]})
    # Unique float32-representable confidences: no ties anywhere.
    scores = rng.permutation(len(dets)) + 1
    for d, s in zip(dets, scores):
        d["score"] = float(F(s / (len(dets) + 1)))
    assert len({F(d["score"]) for d in dets}) == len(dets)
    return {"seed": seed, "num_images": n_images, "num_classes": n_classes, "gt": gt, "dets": dets}


def main():
    cases = []
    for seed, n_images, n_classes in [(11, 8, 3), (12, 12, 3), (13, 6, 2), (14, 16, 4)]:
        case = make_case(seed, n_images, n_classes)
        voc = {}
        for name, use07 in [("voc07", True), ("voc", False)]:
            per = []
            for k in range(n_classes):
                npos = sum(1 for g in case["gt"] if g["class"] == k and not g["difficult"])
                per.append(voc_eval(case, k, 0.5, use07) if npos > 0 else None)
            vals = [v for v in per if v is not None]
            voc[name] = {"per_class": per, "map": float(np.mean(vals)) if vals else None}
        case["expected"] = {"ultralytics": ultralytics_eval(case), **voc}
        cases.append(case)
    out = {
        "generator": "bench/peers/ultralytics_voc_reference.py (numpy transcription of "
                     "Ultralytics metrics.py/validator.py and py-faster-rcnn voc_eval.py)",
        "command": "python3 bench/peers/ultralytics_voc_reference.py > "
                   "tests/data/eval/ultralytics_voc_reference.json",
        "numpy": np.__version__,
        "cases": cases,
    }
    json.dump(out, sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
