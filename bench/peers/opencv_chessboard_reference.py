#!/usr/bin/env python3
"""OpenCV's checkerboard corners, the reference for lidarstereo's detector.

Setup:  pip install opencv-python-headless==4.10.0.84 numpy

1. Real images (writes tests/data/opencv_chessboard/opencv_corners.json):
       python3 bench/peers/opencv_chessboard_reference.py real
   Per image: cv2.findChessboardCorners (flags ADAPTIVE_THRESH | NORMALIZE_IMAGE, OpenCV's
   defaults) refined by cv2.cornerSubPix (winSize 11x11, zeroZone -1,-1, criteria 30 iterations
   or eps 0.001), and cv2.findChessboardCornersSB (flags NORMALIZE_IMAGE | EXHAUSTIVE |
   ACCURACY). Corners are in OpenCV's order, pixel centres at integers.

2. Synthetic renders with truth (side by side with ours):
       cargo run --release --example chessboard_renders -- target/chessboard-synth
       python3 bench/peers/opencv_chessboard_reference.py synth target/chessboard-synth
   Reads truth.json written by that example (truth and our corners per PNG), runs OpenCV on each
   PNG and prints the RMS distance to truth of ours, of findChessboardCorners + cornerSubPix
   and of findChessboardCornersSB (matched to truth by nearest corner, so order does not
   matter).
"""

import json
import os
import sys

import cv2
import numpy as np

PATTERN = (9, 6)
CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
HERE = os.path.dirname(os.path.abspath(__file__))
REAL_DIR = os.path.join(HERE, "..", "..", "tests", "data", "opencv_chessboard")


def opencv_corners(gray, pattern):
    """(classic + cornerSubPix, SB) corners as lists of [x, y], or None where not found."""
    found, corners = cv2.findChessboardCorners(
        gray, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH + cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    subpix = None
    if found:
        corners = cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), CRITERIA)
        subpix = np.round(corners.reshape(-1, 2).astype(float), 4).tolist()
    found_sb, corners_sb = cv2.findChessboardCornersSB(
        gray,
        pattern,
        flags=cv2.CALIB_CB_NORMALIZE_IMAGE + cv2.CALIB_CB_EXHAUSTIVE + cv2.CALIB_CB_ACCURACY,
    )
    sb = np.round(corners_sb.reshape(-1, 2).astype(float), 4).tolist() if found_sb else None
    return subpix, sb


def real():
    names = sorted(
        f for f in os.listdir(REAL_DIR) if f.endswith(".jpg") and f[:4] in ("left", "righ")
    )
    images = {}
    for name in names:
        gray = cv2.imread(os.path.join(REAL_DIR, name), cv2.IMREAD_GRAYSCALE)
        subpix, sb = opencv_corners(gray, PATTERN)
        images[name] = {"subpix": subpix, "sb": sb}
        print(name, "found" if subpix else "NOT found", "SB found" if sb else "SB NOT found")
    out = {
        "cv2_version": cv2.__version__,
        "command": "python3 bench/peers/opencv_chessboard_reference.py real",
        "pattern": list(PATTERN),
        "subpix": "findChessboardCorners(ADAPTIVE_THRESH|NORMALIZE_IMAGE) + "
        "cornerSubPix(winSize 11x11, zeroZone -1,-1, 30 iterations / eps 0.001)",
        "sb": "findChessboardCornersSB(NORMALIZE_IMAGE|EXHAUSTIVE|ACCURACY)",
        "images": images,
    }
    with open(os.path.join(REAL_DIR, "opencv_corners.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


def rms_to_truth(found, truth):
    """RMS distance of each truth corner to its nearest found corner."""
    f = np.asarray(found)
    t = np.asarray(truth)
    d = np.linalg.norm(t[:, None, :] - f[None, :, :], axis=2).min(axis=1)
    return float(np.sqrt(np.mean(d * d)))


def synth(directory):
    with open(os.path.join(directory, "truth.json")) as f:
        meta = json.load(f)
    pattern = (meta["cols"], meta["rows"])
    print(f"cv2 {cv2.__version__}; RMS to truth, px")
    print(f"{'image':<12} {'ours':>8} {'subpix':>8} {'SB':>8}")
    sums = {"ours": [], "subpix": [], "sb": []}
    for name, entry in sorted(meta["images"].items()):
        gray = cv2.imread(os.path.join(directory, name), cv2.IMREAD_GRAYSCALE)
        subpix, sb = opencv_corners(gray, pattern)
        row = {"ours": rms_to_truth(entry["ours"], entry["truth"])}
        row["subpix"] = rms_to_truth(subpix, entry["truth"]) if subpix else float("nan")
        row["sb"] = rms_to_truth(sb, entry["truth"]) if sb else float("nan")
        for k, v in row.items():
            sums[k].append(v)
        print(f"{name:<12} {row['ours']:8.4f} {row['subpix']:8.4f} {row['sb']:8.4f}")
    for group in ("sharp", "blur", "tilt"):
        sel = [i for i, n in enumerate(sorted(meta["images"])) if n.startswith(group)]
        agg = {
            k: float(np.sqrt(np.nanmean(np.square([v[i] for i in sel])))) for k, v in sums.items()
        }
        print(f"{group + ' (all)':<12} {agg['ours']:8.4f} {agg['subpix']:8.4f} {agg['sb']:8.4f}")


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "real":
        real()
    elif len(sys.argv) >= 3 and sys.argv[1] == "synth":
        synth(sys.argv[2])
    else:
        print(__doc__)
        sys.exit(2)
