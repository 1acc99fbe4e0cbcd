#!/usr/bin/env python3
"""Reference statistics of the PCL sample clouds in tests/data/pcl/, read by Open3D.

Rerun (from the repository root):
    pip install open3d==0.20.0 numpy
    python3 bench/peers/pcl_fixture_reference.py > tests/data/pcl/expected.json

The Rust test `tests/suite/pcl_fixtures.rs` reads the same files with lidarstereo's PCD reader and
compares point counts, finite counts, bounds and coordinate sums (float64 sums of the float32
values) with these numbers.
"""
import json
import pathlib
import sys

import numpy as np
import open3d as o3d

root = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "pcl"
out = {"generator": f"open3d {o3d.__version__} via bench/peers/pcl_fixture_reference.py", "files": {}}
for path in sorted(root.glob("*.pcd")):
    # remove_nan_points=False keeps every record so counts match the file's POINTS.
    pcd = o3d.t.io.read_point_cloud(str(path), remove_nan_points=False, remove_infinite_points=False)
    xyz = pcd.point.positions.numpy().astype(np.float32).astype(np.float64)
    finite = np.isfinite(xyz).all(axis=1)
    entry = {
        "points": int(xyz.shape[0]),
        "finite_points": int(finite.sum()),
        "sum_xyz": [float(v) for v in xyz[finite].sum(axis=0)],
        "min_xyz": [float(v) for v in xyz[finite].min(axis=0)],
        "max_xyz": [float(v) for v in xyz[finite].max(axis=0)],
    }
    if "intensity" in pcd.point:
        inten = pcd.point.intensity.numpy().astype(np.float64).ravel()
        entry["sum_intensity"] = float(inten[np.isfinite(inten)].sum())
    out["files"][path.name] = entry
json.dump(out, sys.stdout, indent=2, sort_keys=True)
sys.stdout.write("\n")
