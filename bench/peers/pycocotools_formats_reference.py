#!/usr/bin/env python3
"""Reference box mAP from pycocotools on detection sets that every label format can carry.

Rerun (from the repository root):
    pip install pycocotools==2.0.11 numpy
    python3 bench/peers/pycocotools_formats_reference.py > tests/data/eval/coco_formats_reference.json

Unlike pycocotools_reference.py, these cases hold only what YOLO txt, LabelImg VOC XML and COCO
JSON can all express: integer pixel boxes inside a 640x480 image, no crowd boxes, no `area`
field (so area = w*h), scores with 2 decimals (ties). They keep the awkward parts: images
without GT, images without detections, one image with 130 detections (the maxDets = 100 cap),
and a class with detections but no GT. `tests/suite/eval_cli.rs` writes each case as YOLO, VOC and
COCO files, runs `lidarstereo eval detect --json` on every combination, and compares mAP50-95,
mAP50, mAP75 and per-class AP with the numbers here to 1e-9.

YOLO stores normalised coordinates, which do not give back the integer box bit for bit; no
detection here has an IoU within 1e-6 of a COCO threshold with any GT box, so the rounding cannot
change a match. Image i is COCO id i+1 and file `img_{i:03d}`; class k is category id k+1, named
`c{k}`.
"""
import contextlib
import importlib.metadata
import io
import json
import sys

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

W, H = 640, 480
THRESHOLDS = np.linspace(0.5, 0.95, 10)


def rbox(rng, kind):
    lo, hi = {"tiny": (3, 30), "medium": (33, 95), "large": (97, 300)}[kind]
    w = int(rng.integers(lo, hi))
    h = int(rng.integers(lo, hi))
    return [int(rng.integers(0, W - w)), int(rng.integers(0, H - h)), w, h]


def iou(a, b):
    iw = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    ih = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def near_threshold(box, gts):
    return any(abs(iou(box, g) - t) < 1e-6 for g in gts for t in THRESHOLDS)


def clip(b):
    x, y, w, h = b
    x = min(max(int(round(x)), 0), W - 2)
    y = min(max(int(round(y)), 0), H - 2)
    w = min(max(int(round(w)), 1), W - x)
    h = min(max(int(round(h)), 1), H - y)
    return [x, y, w, h]


def jitter(rng, b, s):
    x, y, w, h = b
    return clip([x + rng.normal(0, s * w), y + rng.normal(0, s * h),
                 w * np.exp(rng.normal(0, s)), h * np.exp(rng.normal(0, s))])


def make_case(seed, n_images, n_classes):
    rng = np.random.default_rng(seed)
    gt, dets = [], []
    kinds = ["tiny", "medium", "large"]

    def add_det(i, k, make):
        boxes = [g["bbox"] for g in gt if g["image"] == i]
        b = make()
        while near_threshold(b, boxes):
            b = make()
        dets.append({"image": i, "class": k, "bbox": b, "score": float(round(rng.random(), 2))})

    for i in range(n_images):
        n_gt = 0 if i % 5 == 4 else int(rng.integers(1, 9))
        for _ in range(n_gt):
            k = int(rng.integers(0, n_classes - 1))  # last class never has GT
            gt.append({"image": i, "class": k, "bbox": rbox(rng, kinds[int(rng.integers(0, 3))])})
        if i % 7 == 3:
            continue
        for g in [g for g in gt if g["image"] == i]:
            for _ in range(int(rng.integers(0, 3))):
                k = g["class"] if rng.random() < 0.9 else int(rng.integers(0, n_classes))
                add_det(i, k, lambda: jitter(rng, g["bbox"], 0.06))
        for _ in range(int(rng.integers(0, 6))):
            add_det(i, int(rng.integers(0, n_classes)), lambda: rbox(rng, kinds[int(rng.integers(0, 3))]))
    for _ in range(130):
        boxes = [g["bbox"] for g in gt if g["image"] == 0]
        b = rbox(rng, "medium")
        while near_threshold(b, boxes):
            b = rbox(rng, "medium")
        dets.append({"image": 0, "class": 0, "bbox": b, "score": float(round(rng.random() * 0.5, 1))})
    return {"seed": seed, "num_images": n_images, "num_classes": n_classes, "width": W, "height": H,
            "gt": gt, "dets": dets}


def run_cocoeval(case):
    images = [{"id": i + 1, "file_name": f"img_{i:03d}.png", "width": W, "height": H}
              for i in range(case["num_images"])]
    cats = [{"id": k + 1, "name": f"c{k}"} for k in range(case["num_classes"])]
    anns = [{"id": j + 1, "image_id": g["image"] + 1, "category_id": g["class"] + 1, "bbox": g["bbox"],
             "area": g["bbox"][2] * g["bbox"][3], "iscrowd": 0} for j, g in enumerate(case["gt"])]
    res = [{"image_id": d["image"] + 1, "category_id": d["class"] + 1, "bbox": d["bbox"], "score": d["score"]}
           for d in case["dets"]]
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt = COCO()
        coco_gt.dataset = {"images": images, "categories": cats, "annotations": anns}
        coco_gt.createIndex()
        ev = COCOeval(coco_gt, coco_gt.loadRes(res), "bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    prec = ev.eval["precision"]

    def mean_valid(a):
        a = a[a > -1]
        return None if a.size == 0 else float(np.mean(a))

    per_class = [{"ap50_95": mean_valid(prec[:, :, k, 0, 2]), "ap50": mean_valid(prec[0, :, k, 0, 2])}
                 for k in range(case["num_classes"])]
    return {"map50_95": float(ev.stats[0]), "map50": float(ev.stats[1]), "map75": float(ev.stats[2]),
            "per_class": per_class}


def main():
    cases = []
    for seed, n_images, n_classes in [(11, 8, 3), (12, 10, 2)]:
        case = make_case(seed, n_images, n_classes)
        case["expected"] = run_cocoeval(case)
        cases.append(case)
    out = {
        "generator": "bench/peers/pycocotools_formats_reference.py",
        "command": "python3 bench/peers/pycocotools_formats_reference.py > tests/data/eval/coco_formats_reference.json",
        "pycocotools": importlib.metadata.version("pycocotools"),
        "numpy": np.__version__,
        "cases": cases,
    }
    json.dump(out, sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
