#!/usr/bin/env python3
"""Reference box mAP from pycocotools COCOeval on seeded random detection sets.

Rerun (from the repository root):
    pip install pycocotools==2.0.11 numpy
    python3 bench/peers/pycocotools_reference.py > tests/data/eval/coco_reference.json

Each case holds several images and classes with crowd boxes, tiny/medium/large boxes (all COCO
area ranges), GT `area` fields that differ from w*h, tied scores, images without GT or without
detections, an image with more than 100 detections (the maxDets cap), and a class that has
detections but no GT (pycocotools' -1). The Rust test `tests/suite/eval_reference.rs` rebuilds each
set, runs `lidarstereo::eval::evaluate_coco`, and compares stats[0..12], the full recall array
and per-class AP (precision[:, :, k, area=all, maxDets=100], mean over entries > -1) to 1e-9.

Our image index i is COCO image id i+1, class k is category id k+1, and GT j is annotation id
j+1 (pycocotools treats id 0 as "unmatched"). GT with `area: null` gets area = w*h here.
"""
import contextlib
import importlib.metadata
import io
import json
import sys

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


def rbox(rng, kind, W=640, H=480):
    """A random box [x, y, w, h] of a size class, coordinates with 2 decimals."""
    lo, hi = {"tiny": (2, 30), "medium": (33, 95), "large": (97, 300)}[kind]
    w = float(round(rng.uniform(lo, hi), 2))
    h = float(round(rng.uniform(lo, hi), 2))
    x = float(round(rng.uniform(0, W - w), 2))
    y = float(round(rng.uniform(0, H - h), 2))
    return [x, y, w, h]


def jitter(rng, b, s):
    x, y, w, h = b
    dx, dy = rng.normal(0, s * w), rng.normal(0, s * h)
    sw, sh = np.exp(rng.normal(0, s)), np.exp(rng.normal(0, s))
    return [float(round(v, 2)) for v in (x + dx, y + dy, max(w * sw, 0.5), max(h * sh, 0.5))]


def make_case(seed, n_images, n_classes):
    rng = np.random.default_rng(seed)
    gt, dets = [], []
    kinds = ["tiny", "medium", "large"]
    for i in range(n_images):
        if i % 5 == 4:
            n_gt = 0  # an image without GT (detections still come)
        else:
            n_gt = int(rng.integers(1, 9))
        for _ in range(n_gt):
            k = int(rng.integers(0, n_classes - 1))  # last class never has GT
            b = rbox(rng, kinds[int(rng.integers(0, 3))])
            crowd = bool(rng.random() < 0.12)
            area = None if rng.random() < 0.7 else float(round(b[2] * b[3] * rng.uniform(0.5, 1.0), 2))
            gt.append({"image": i, "class": k, "bbox": b, "area": area, "iscrowd": crowd})
        if i % 7 == 3:
            continue  # an image without detections
        for g in [g for g in gt if g["image"] == i]:
            for _ in range(int(rng.integers(0, 3))):  # 0–2 detections per GT (duplicates)
                k = g["class"] if rng.random() < 0.9 else int(rng.integers(0, n_classes))
                dets.append({"image": i, "class": k, "bbox": jitter(rng, g["bbox"], 0.06),
                             "score": float(round(rng.random(), 2))})  # 2 decimals: ties
        for _ in range(int(rng.integers(0, 6))):  # false positives, some in the GT-less class
            dets.append({"image": i, "class": int(rng.integers(0, n_classes)),
                         "bbox": rbox(rng, kinds[int(rng.integers(0, 3))]),
                         "score": float(round(rng.random(), 2))})
    # One image with > 100 detections of class 0 (maxDets = 100 cap), many tied scores.
    i = 0
    for _ in range(130):
        dets.append({"image": i, "class": 0, "bbox": rbox(rng, "medium"),
                     "score": float(round(rng.random() * 0.5, 1))})
    return {"seed": seed, "num_images": n_images, "num_classes": n_classes, "gt": gt, "dets": dets}


def run_cocoeval(case):
    images = [{"id": i + 1, "width": 640, "height": 480} for i in range(case["num_images"])]
    cats = [{"id": k + 1, "name": f"c{k}"} for k in range(case["num_classes"])]
    anns = []
    for j, g in enumerate(case["gt"]):
        x, y, w, h = g["bbox"]
        anns.append({"id": j + 1, "image_id": g["image"] + 1, "category_id": g["class"] + 1,
                     "bbox": g["bbox"], "area": g["area"] if g["area"] is not None else w * h,
                     "iscrowd": int(g["iscrowd"])})
    res = [{"image_id": d["image"] + 1, "category_id": d["class"] + 1, "bbox": d["bbox"],
            "score": d["score"]} for d in case["dets"]]
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt = COCO()
        coco_gt.dataset = {"images": images, "categories": cats, "annotations": anns}
        coco_gt.createIndex()
        coco_dt = coco_gt.loadRes(res)
        ev = COCOeval(coco_gt, coco_dt, "bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    prec = ev.eval["precision"]  # [T, R, K, A, M]
    rec = ev.eval["recall"]  # [T, K, A, M]

    def mean_valid(a):
        a = a[a > -1]
        return None if a.size == 0 else float(np.mean(a))

    per_class = []
    for k in range(case["num_classes"]):
        per_class.append({
            "ap50_95": mean_valid(prec[:, :, k, 0, 2]),
            "ap50": mean_valid(prec[0, :, k, 0, 2]),
            "ap75": mean_valid(prec[5, :, k, 0, 2]),
            "ar100": mean_valid(rec[:, k, 0, 2]),
        })
    return {
        "stats": [float(s) for s in ev.stats],
        "per_class": per_class,
        "recall": [float(v) for v in rec.ravel()],
        "iou_thresholds": [float(v) for v in ev.params.iouThrs],
        "recall_points": [float(v) for v in ev.params.recThrs],
    }


def main():
    cases = []
    for seed, n_images, n_classes in [(1, 6, 3), (2, 10, 3), (3, 4, 2), (4, 12, 4), (5, 8, 3)]:
        case = make_case(seed, n_images, n_classes)
        case["expected"] = run_cocoeval(case)
        cases.append(case)
    out = {
        "generator": "bench/peers/pycocotools_reference.py",
        "command": "python3 bench/peers/pycocotools_reference.py > tests/data/eval/coco_reference.json",
        "pycocotools": importlib.metadata.version("pycocotools"),
        "numpy": np.__version__,
        "cases": cases,
    }
    json.dump(out, sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
