"""Geometric check of `lidarstereo synth field` output: rectify the rendered pair with the rig's
own rectification block, run OpenCV's StereoSGBM, and compare with truth/NNNNNN/disparity.pfm.

Rerun: pip install opencv-python-headless==4.10.0.84 numpy
       lidarstereo synth field --out /tmp/synth --captures 1 --no-noise
       python3 bench/peers/synth_sgbm_check.py /tmp/synth 000000
Prints the median |SGBM - truth| and the fraction of pixels within 1 px, on pixels where both
are valid (SGBM's own invalid pixels and the sky are left out).
"""
import json
import sys

import cv2
import numpy as np


def main(root, cap):
    rig = json.load(open(f"{root}/rig.json"))
    cams, rect = rig["cameras"], rig["rectification"]
    size = (rect["width"], rect["height"])

    def k_d(c):
        k = np.array([[c["fx_px"], 0, c["cx_px"]], [0, c["fy_px"], c["cy_px"]], [0, 0, 1]], float)
        return k, np.array(c["distortion"], float)

    maps = []
    for side, r, p in (("left", "R1", "P1"), ("right", "R2", "P2")):
        k, d = k_d(cams[side])
        maps.append(cv2.initUndistortRectifyMap(k, d, np.array(rect[r]), np.array(rect[p]), size, cv2.CV_32FC1))
    left = cv2.imread(f"{root}/captures/{cap}/left.png", cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(f"{root}/captures/{cap}/right.png", cv2.IMREAD_GRAYSCALE)
    lr = cv2.remap(left, *maps[0], cv2.INTER_LINEAR)
    rr = cv2.remap(right, *maps[1], cv2.INTER_LINEAR)
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=192, blockSize=5, P1=8 * 25, P2=32 * 25,
                                 uniquenessRatio=10, mode=cv2.STEREO_SGBM_MODE_HH)
    d = sgbm.compute(lr, rr).astype(np.float32) / 16.0
    truth = cv2.imread(f"{root}/truth/{cap}/disparity_noc.pfm", cv2.IMREAD_UNCHANGED)
    ok = (d > 0) & np.isfinite(truth)
    err = np.abs(d[ok] - truth[ok])
    print(f"pixels compared {ok.sum()} of {ok.size}; median |SGBM - truth| {np.median(err):.3f} px; "
          f"within 1 px {np.mean(err < 1):.3f}; within 3 px {np.mean(err < 3):.3f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
