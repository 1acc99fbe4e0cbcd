#!/usr/bin/env python3
"""Speed of lidarstereo's SOR and local Otsu against Open3D and scikit-image, same inputs, same
outputs checked, in one run.

Rerun (from the repository root):
    pip install open3d==0.20.0 scikit-image==0.26.0 numpy pillow
    python3 bench/peers/tspfa_speed.py [--points 1000000] [--k 50] [--threads 2]
    python3 bench/peers/tspfa_speed.py --cloud CLOUD.pcd   # a given scan instead, e.g. a
        # `synth field` capture's cloud.pcd (Livox-like rosette: the harder case for us)

The Python peers are installed with pip if missing. lidarstereo runs as
`cargo run --release --example tspfa_speed` with RAYON_NUM_THREADS=--threads; Open3D is limited
to the same thread count through OMP/TBB environment variables where it honours them. Times
are the best of 3 (SOR) or 5 (Otsu) runs, excluding file reading.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time


def need(mod, pkg):
    try:
        __import__(mod)
    except ImportError:
        subprocess.check_call([sys.executable, "-m", "pip", "install", pkg])


need("numpy", "numpy")
need("open3d", "open3d==0.20.0")
need("skimage", "scikit-image==0.26.0")
need("PIL", "pillow")

import numpy as np  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--points", type=int, default=1_000_000)
ap.add_argument("--cloud", help="time SOR on this PCD instead of the generated cloud "
                "(no-return (0, 0, 0) and non-finite points are dropped for Open3D, as lidarstereo does)")
ap.add_argument("--k", type=int, default=50)
ap.add_argument("--std-mul", type=float, default=0.5)
ap.add_argument("--radius", type=int, default=15)
ap.add_argument("--threads", type=int, default=2)
args = ap.parse_args()
for var in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "TBB_NUM_THREADS"):
    os.environ[var] = str(args.threads)

import open3d as o3d  # noqa: E402
from PIL import Image  # noqa: E402
from skimage.filters import rank  # noqa: E402
from skimage.morphology import disk  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[2]
tmp = pathlib.Path(tempfile.mkdtemp())
rng = np.random.default_rng(1)
n = args.points
r = np.abs(rng.normal(0, 1.5, n))
t = rng.uniform(0, 2 * np.pi, n)
xyz = np.stack([5 + rng.normal(0, 0.05, n), r * np.cos(t), r * np.sin(t)], axis=1).astype(np.float32)
xyz[: n // 100] = rng.uniform(-5, 15, (n // 100, 3))
cloud = tmp / "cloud.pcd"
header = (f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
          f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n")
cloud.write_bytes(header.encode() + xyz.astype("<f4").tobytes())
if args.cloud:
    cloud = pathlib.Path(args.cloud).resolve()
    xyz = np.asarray(o3d.io.read_point_cloud(str(cloud)).points)
    xyz = xyz[np.isfinite(xyz).all(axis=1) & (np.abs(xyz).sum(axis=1) > 0)].astype(np.float32)
    n = len(xyz)
y, x = np.mgrid[0:720, 0:1280]
img = np.where(y + 40 * np.sin(x / 90.0) < 300, 205, 70) + 25 * np.sin(x / 7.0) * np.cos(y / 11.0)
img = (img + rng.normal(0, 10, img.shape)).clip(0, 255).astype(np.uint8)
image = tmp / "left.png"
Image.fromarray(img).save(image)

cmd = ["cargo", "run", "--quiet", "--release", "--example", "tspfa_speed", "--",
       str(cloud), str(args.k), str(args.std_mul), str(image), str(args.radius)]
ours = json.loads(subprocess.check_output(cmd, cwd=root))

pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
best = float("inf")
for _ in range(3):
    t0 = time.perf_counter()
    _, idx = pcd.remove_statistical_outlier(nb_neighbors=args.k, std_ratio=args.std_mul)
    best = min(best, time.perf_counter() - t0)
o3d_s, o3d_kept = best, len(idx)

best = float("inf")
for _ in range(3):
    t0 = time.perf_counter()
    th = rank.otsu(img, disk(args.radius))
    best = min(best, time.perf_counter() - t0)
sk_s, sk_sum = best, int(th.astype(np.uint64).sum())

print(f"SOR k={args.k} on {n} points: lidarstereo {ours['sor_s']:.3f} s ({ours['threads']} threads), "
      f"Open3D {o3d_s:.3f} s -> {o3d_s / ours['sor_s']:.2f}x; kept {ours['sor_kept']} vs {o3d_kept}"
      f" ({'identical count' if ours['sor_kept'] == o3d_kept else 'DIFFERENT'})")
print(f"local Otsu r={args.radius} on 1280x720: lidarstereo {ours['otsu_s'] * 1e3:.1f} ms, "
      f"scikit-image {sk_s * 1e3:.1f} ms -> {sk_s / ours['otsu_s']:.1f}x; threshold sums "
      f"{'equal' if ours['otsu_sum'] == sk_sum else 'DIFFERENT'}")
