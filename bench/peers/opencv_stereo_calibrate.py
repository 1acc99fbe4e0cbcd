#!/usr/bin/env python3
"""OpenCV's stereoCalibrate on the same corners as lidarstereo's stereo calibration.

Setup: pip install opencv-python-headless==4.10.0.84 numpy
Rerun:  python3 bench/peers/opencv_stereo_calibrate.py   (from the repository root)

The corners come from `cargo run --release --example opencv_stereo_corners` (the views of the
calib_solve tests, tests/support/calib_views.rs):
20 board views (16x12 corners) seen by a ZED-like stereo pair with Brown-Conrady distortion,
exact projections plus N(0, 0.2^2) px noise, rounded to float32 (OpenCV's input type), and
lidarstereo's own result on them (outlier
rejection off, so both tools fit the same corners). OpenCV: calibrateCamera per camera, then
stereoCalibrate with CALIB_USE_INTRINSIC_GUESS (everything refined jointly, as lidarstereo does).
Prints both RMS values (OpenCV's definition: sqrt(sum |e|^2 / (2 N)), the RMS of the corner
residual norms over both cameras) and the parameters against the truth.
"""
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np


def main():
    out = os.path.join(tempfile.mkdtemp(), "corners.json")
    subprocess.run(
        ["cargo", "run", "--release", "--example", "opencv_stereo_corners", "--", out],
        check=True, stdout=subprocess.DEVNULL)
    d = json.load(open(out))
    size = tuple(d["image_size"])
    obj = np.array(d["object_points"], np.float32)
    left = [np.array(v, np.float32).reshape(-1, 1, 2) for v in d["left"]]
    right = [np.array(v, np.float32).reshape(-1, 1, 2) for v in d["right"]]
    objs = [obj] * len(left)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rms_l, k1, d1, _, _ = cv2.calibrateCamera(objs, left, size, None, None, criteria=crit)
    rms_r, k2, d2, _, _ = cv2.calibrateCamera(objs, right, size, None, None, criteria=crit)
    rms, k1, d1, k2, d2, r, t, _, _ = cv2.stereoCalibrate(
        objs, left, right, k1, d1, k2, d2, size,
        flags=cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
    ours = d["ours"]
    truth = d["truth"]

    def cam(k, dist):
        return {"fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
                "dist": [float(x) for x in dist.ravel()[:5]]}

    cv = {"left": cam(k1, d1), "right": cam(k2, d2)}
    print(f"views {len(left)}, corners per view {len(obj)}, noise {d['noise_px']} px")
    print(f"mono rms (OpenCV calibrateCamera): left {rms_l:.6f} right {rms_r:.6f}")
    print(f"stereo rms: lidarstereo {ours['rms_px']:.6f}  OpenCV {rms:.6f}  "
          f"(ours - OpenCV = {ours['rms_px'] - rms:+.2e} px)")
    worst = 0.0
    for side in ("left", "right"):
        for key in ("fx", "fy", "cx", "cy"):
            a, b, w = ours[side][key], cv[side][key], truth[side][key]
            worst = max(worst, abs(a - b) / abs(b))
            print(f"{side:5} {key}: truth {w:.4f}  ours {a:.4f} ({(a / w - 1) * 100:+.4f} %)  "
                  f"OpenCV {b:.4f} ({(b / w - 1) * 100:+.4f} %)")
    tb = np.linalg.norm(truth["extrinsic"]["T"])
    print(f"baseline: truth {tb:.6f}  ours {ours['baseline_m']:.6f} ± {ours['baseline_std_m']:.1e}"
          f"  OpenCV {np.linalg.norm(t):.6f} m")
    print(f"max relative difference of fx fy cx cy, ours vs OpenCV: {worst:.2e}")
    ok = ours["rms_px"] <= rms + 1e-9
    print("our RMS <= OpenCV's:", ok)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
