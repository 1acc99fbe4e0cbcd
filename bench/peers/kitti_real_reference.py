#!/usr/bin/env python3
"""Small real fixtures and their peer references: a KITTI Velodyne scan (Open3D SOR kept sets)
and a crop of a KITTI street photo (scikit-image local Otsu thresholds).

Rerun (from the repository root, with the two repositories cloned anywhere):
    pip install open3d==0.20.0 scikit-image==0.26.0 numpy pillow
    python3 bench/peers/kitti_real_reference.py --mmdet3d DIR/.git --kitti-images DIR/.git

Writes into tests/data/kitti_real/ (see SOURCE.md there):
  - scan_000008.pcd: open-mmlab/mmdetection3d @ fe25f7a51 : demo/data/kitti/000008.bin, x y z
    as binary f32 (the camera field of view of an HDL-64 scan, 17 238 points);
  - sor_reference.json: Open3D 0.20 `remove_statistical_outlier` removed indices per (k, std_ratio);
  - street.png: rows 150..342, columns 400..720 of Kazuki-Hara/kitti @ 4bf765a : image2/000000.png
    as 8-bit gray (PIL's "L"), and street_r<R>.png: `rank.otsu(street, disk(R))`, R = 3, 7, 15.
The Rust tests (tests/suite/real_references.rs) compare every kept index and threshold pixel.
"""
import argparse
import io
import json
import pathlib
import subprocess

import numpy as np
import open3d as o3d
from PIL import Image
from skimage.filters import rank
from skimage.morphology import disk

ap = argparse.ArgumentParser()
ap.add_argument("--mmdet3d", required=True)
ap.add_argument("--kitti-images", required=True)
args = ap.parse_args()
out = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "kitti_real"
out.mkdir(parents=True, exist_ok=True)


def show(git_dir, spec):
    return subprocess.check_output(["git", "--git-dir", git_dir, "show", spec])


raw = show(args.mmdet3d, "fe25f7a51:demo/data/kitti/000008.bin")
xyz = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)[:, :3].copy()
n = len(xyz)
header = (f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
          f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n")
(out / "scan_000008.pcd").write_bytes(header.encode() + xyz.astype("<f4").tobytes())
assert np.isfinite(xyz).all() and (np.abs(xyz).sum(axis=1) > 0).all()
cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
cases = []
for k, std in [(2, 2.0), (20, 2.0), (50, 2.0), (20, 0.5)]:
    _, kept = cloud.remove_statistical_outlier(nb_neighbors=k, std_ratio=std)
    removed = sorted(set(range(n)) - set(int(i) for i in kept))
    cases.append({"k": k, "std_mul": std, "points": n, "kept_count": len(kept), "removed": removed})
(out / "sor_reference.json").write_text(json.dumps(
    {"generator": f"open3d {o3d.__version__} via bench/peers/kitti_real_reference.py",
     "cloud": "tests/data/kitti_real/scan_000008.pcd", "cases": cases}) + "\n")

photo = Image.open(io.BytesIO(show(args.kitti_images, "4bf765a:image2/000000.png")))
street = np.asarray(photo.convert("L"))[150:342, 400:720].copy()
Image.fromarray(street).save(out / "street.png")
for r in (3, 7, 15):
    Image.fromarray(rank.otsu(street, disk(r))).save(out / f"street_r{r}.png")
print("wrote", sorted(p.name for p in out.iterdir()))
