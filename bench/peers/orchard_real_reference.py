#!/usr/bin/env python3
"""A real orchard photo (cherry canopy against the sky) for `mask sky`, and crops of it with their
scikit-image local Otsu thresholds.

The photo is rebuilt from the public CherryBBCH72 dataset (CC BY 4.0), which ships each camera
photo as 640×640 crops laid out on a 512-pixel grid: crops 6, 7 / 11, 12 / 18, 19 of IMGP8599
are rows 0–1 of three adjacent grid columns (their overlaps agree to within JPEG noise), so they
tile back into a 1664×1152 piece of the photo, of which a 1280×720 window is kept.

Rerun (from the repository root, with the repository cloned anywhere):
    pip install scikit-image==0.26.0 numpy pillow
    python3 bench/peers/orchard_real_reference.py --cherry DIR/.git

Writes
  - bench/peers/data/orchard_cherry_1280x720.png (git-ignored; timed by real_speed.py), 8-bit
    gray with the same integer luma as real_speed.py's street photos;
  - tests/data/orchard_real/: canopy.png and wires.png, two gray crops of that window, and
    <crop>_r<R>.png = `rank.otsu(crop, disk(R))` for R = 7, 15 (see SOURCE.md there).
The Rust tests (tests/suite/real_references.rs) compare every threshold pixel.
"""
import argparse
import io
import pathlib
import subprocess

import numpy as np
from PIL import Image
from skimage.filters import rank
from skimage.morphology import disk

COMMIT = "b57d54179dcf51daff38619b745bb199e505b4fb"
# Grid column → crops of rows 0 and 1, each 512 px right of the previous column.
COLUMNS = [(6, 7), (11, 12), (18, 19)]
# The 1280×720 window of the rebuilt piece (rows, columns), and the fixture crops inside it.
WINDOW = (slice(300, 1020), slice(192, 1472))
CROPS = {"canopy": (slice(200, 392), slice(380, 700)), "wires": (slice(0, 192), slice(0, 320))}

ap = argparse.ArgumentParser()
ap.add_argument("--cherry", required=True, help="git dir of ai-agriculture-circuits-and-systems/CherryBBCH72")
args = ap.parse_args()
root = pathlib.Path(__file__).resolve().parents[2]


def crop(i):
    raw = subprocess.check_output(["git", "--git-dir", args.cherry, "show",
                                   f"{COMMIT}:data/images/IMGP8599_{i}.jpg"])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"))


def gray(rgb):
    a = rgb.astype(np.uint32)
    return ((a[..., 0] * 299 + a[..., 1] * 587 + a[..., 2] * 114 + 500) // 1000).astype(np.uint8)


piece = np.zeros((1152, 1664, 3), np.uint8)
for c, rows in enumerate(COLUMNS):
    for r, i in enumerate(rows):
        piece[r * 512:r * 512 + 640, c * 512:c * 512 + 640] = crop(i)
photo = gray(piece[WINDOW]).copy()
assert photo.shape == (720, 1280)
data = root / "bench/peers/data"
data.mkdir(parents=True, exist_ok=True)
Image.fromarray(photo).save(data / "orchard_cherry_1280x720.png")

out = root / "tests/data/orchard_real"
out.mkdir(parents=True, exist_ok=True)
for name, (ys, xs) in CROPS.items():
    img = photo[ys, xs].copy()
    Image.fromarray(img).save(out / f"{name}.png", optimize=True)
    for r in (7, 15):
        Image.fromarray(rank.otsu(img, disk(r))).save(out / f"{name}_r{r}.png", optimize=True)
print("wrote", data / "orchard_cherry_1280x720.png", "and", sorted(p.name for p in out.iterdir()))
