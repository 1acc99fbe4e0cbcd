"""Draws docs/orchard-000000.png: the rectified left image beside its LiDAR disparity (dilated
3x3 so the sparse points show), from a `dataset build` output.

    pip install opencv-python-headless==4.10.0.84 numpy
    python3 docs/make_figure.py /tmp/orchard-kitti docs/orchard-000000.png
"""
import sys

import cv2
import numpy as np

root, out = sys.argv[1], sys.argv[2]
left = cv2.imread(f"{root}/training/image_2/000000_10.png", cv2.IMREAD_COLOR)
disp16 = cv2.imread(f"{root}/training/disp_occ_0/000000_10.png", cv2.IMREAD_UNCHANGED)
disp = disp16.astype(np.float32) / 256.0
valid = disp16 > 0
lo, hi = np.percentile(disp[valid], [1, 99])
norm = np.clip((disp - lo) / max(hi - lo, 1e-6) * 255, 0, 255).astype(np.uint8)
colour = cv2.applyColorMap(norm, cv2.COLORMAP_TURBO)
colour[~valid] = 0
kernel = np.ones((3, 3), np.uint8)
grown = cv2.dilate(valid.astype(np.uint8), kernel) > 0
colour = cv2.dilate(colour, kernel)
colour[~grown] = (40, 40, 40)
pair = np.hstack([left, colour])
h, w = pair.shape[:2]
small = cv2.resize(pair, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
cv2.imwrite(out, small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
