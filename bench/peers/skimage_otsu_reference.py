#!/usr/bin/env python3
"""Reference local Otsu thresholds and gray conversion from scikit-image.

Rerun (from the repository root):
    pip install scikit-image==0.26.0 numpy pillow
    python3 bench/peers/skimage_otsu_reference.py

Writes into tests/data/tspfa/:
  - otsu_<name>.png: small 8-bit gray inputs (seeded), and
    otsu_<name>_r<R>.png: `skimage.filters.rank.otsu(image, disk(R))` for R = 3, 7, 15;
  - gray_reference.json: the SHA-256 of `img_as_ubyte(rgb2gray(x))` over all 2^24 RGB colours
    (laid out as a 4096x4096 image, r major, then g, then b), and the colours where it differs
    from `rint(255 * ((r/255*0.2125 + g/255*0.7154) + b/255*0.0721))` computed elementwise
    (NumPy's matrix product in rgb2gray rounds the last bit differently on a few values).
The Rust tests (tests/suite/otsu_reference.rs) compare every threshold pixel and the gray table.
"""
import hashlib
import json
import pathlib

import numpy as np
from PIL import Image
from skimage.color import rgb2gray
from skimage.filters import rank
from skimage.morphology import disk
from skimage.util import img_as_ubyte

out = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "tspfa"
out.mkdir(parents=True, exist_ok=True)
rng = np.random.default_rng(7)


def images():
    y, x = np.mgrid[0:48, 0:64]
    sky = np.where(y + 5 * np.sin(x / 6.0) < 20, 200, 60) + rng.normal(0, 12, (48, 64))
    yield "sky", sky.clip(0, 255).astype(np.uint8)
    yield "noise", rng.integers(0, 256, (31, 45), dtype=np.uint8)
    steps = (x // 8 * 30 + y // 6 * 7) % 256
    yield "steps", steps[:40, :50].astype(np.uint8)
    yield "tiny", rng.integers(90, 94, (5, 7), dtype=np.uint8)


for name, img in images():
    Image.fromarray(img).save(out / f"otsu_{name}.png")
    for r in (3, 7, 15):
        t = rank.otsu(img, disk(r))
        Image.fromarray(t.astype(np.uint8)).save(out / f"otsu_{name}_r{r}.png")

g = np.arange(256, dtype=np.uint8)
G, B = np.meshgrid(g, g, indexing="ij")
c = np.array([0.2125, 0.7154, 0.0721])
h = hashlib.sha256()
exceptions = []
for r in range(256):
    rgb = np.stack([np.full_like(G, r), G, B], axis=-1)
    sk = img_as_ubyte(rgb2gray(rgb))
    f = rgb * (1.0 / 255)
    ours = np.clip(np.rint(((f[..., 0] * c[0] + f[..., 1] * c[1]) + f[..., 2] * c[2]) * 255), 0, 255).astype(np.uint8)
    for gi, bi in zip(*np.nonzero(sk != ours)):
        exceptions.append([r, int(gi), int(bi), int(sk[gi, bi])])
    h.update(sk.tobytes())
import skimage  # noqa: E402
doc = {"generator": f"scikit-image {skimage.__version__} via bench/peers/skimage_otsu_reference.py",
       "sha256_all_colours": h.hexdigest(), "exceptions_rgb_skimage": exceptions}
(out / "gray_reference.json").write_text(json.dumps(doc) + "\n")
print(len(exceptions), "colours differ")
