#!/usr/bin/env python3
"""Reference kept-index sets for Statistical Outlier Removal: Open3D's and PCL's rules.

Rerun (from the repository root):
    pip install open3d==0.20.0 numpy scipy
    python3 bench/peers/open3d_sor_reference.py

Writes tests/data/tspfa/random_outliers.pcd (a seeded cloud with outliers, no-returns and NaNs),
tests/data/tspfa/no_returns.pcd (a scan with many (0,0,0) no-returns, as Livox writes them) and
tests/data/tspfa/sor_reference.json. For every cloud and setting it records the valid
points' indices (into the file's points) that are *not* kept by
  - Open3D 0.20's `PointCloud.remove_statistical_outlier(nb_neighbors=k, std_ratio=a)`, and
  - a line-by-line transcription of PCL's `StatisticalOutlierRemoval::applyFilter`
    (filters/impl/statistical_outlier_removal.hpp, after PR #5980: float squared distances,
    double sum of sqrt, float mean distance, sample std, keep d <= mean + a*std).
    python-pcl is not installable for this Python, hence the transcription.
Both get only the valid points (no (0,0,0) no-returns, no NaN/inf), as lidarstereo drops those
first ("no_returns": "drop"), and again the finite points with the no-returns among them
("no_returns": "keep", lidarstereo's `--no-returns keep`: Open3D and PCL filter them as points,
which moves the statistics); indices are mapped back to the file. The Rust test tests/sor_reference.rs compares
lidarstereo's kept sets with these, exactly.
"""
import json
import pathlib
import struct

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

root = pathlib.Path(__file__).resolve().parents[2]
out_dir = root / "tests" / "data" / "tspfa"
out_dir.mkdir(parents=True, exist_ok=True)


def write_binary_pcd(path, xyz):
    xyz = np.ascontiguousarray(xyz, dtype="<f4")
    n = xyz.shape[0]
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n"
        f"TYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        "DATA binary\n"
    )
    path.write_bytes(header.encode() + xyz.tobytes())


def seeded_cloud():
    rng = np.random.default_rng(20240601)
    # A rosette-like disc: dense core, sparse rim, a few far outliers, tails behind edges.
    n = 6000
    r = np.abs(rng.normal(0, 0.6, n))
    t = rng.uniform(0, 2 * np.pi, n)
    xyz = np.stack([4.0 + rng.normal(0, 0.02, n), r * np.cos(t), r * np.sin(t)], axis=1)
    out = rng.uniform([-2, -3, -3], [10, 3, 3], (120, 3))
    tail = np.stack([np.linspace(4.1, 6.0, 80), np.full(80, 0.5), np.full(80, 0.2)], axis=1)
    pts = np.concatenate([xyz, out, tail]).astype(np.float32)
    pts = pts[rng.permutation(len(pts))]
    pts[17] = 0.0
    pts[1234] = 0.0
    pts[99, 1] = np.nan
    pts[2000, 2] = np.inf
    dup = pts[500].copy()
    pts[501] = dup
    pts[502] = dup
    return pts


def no_return_scan():
    rng = np.random.default_rng(20261220)
    # A sparse scan with a no-return wherever the beam missed: 400 of 4400 points at the origin,
    # interleaved with the returns as a driver writes them, and one NaN.
    n = 4000
    r = np.abs(rng.normal(0, 1.0, n))
    t = rng.uniform(0, 2 * np.pi, n)
    xyz = np.stack([6.0 + rng.normal(0, 0.05, n), r * np.cos(t), r * np.sin(t)], axis=1)
    out = rng.uniform([1, -4, -4], [15, 4, 4], (60, 3))
    pts = np.concatenate([xyz, out]).astype(np.float32)
    pts = pts[rng.permutation(len(pts))]
    miss = np.sort(rng.choice(len(pts) + 400, 400, replace=False))
    full = np.zeros((len(pts) + 400, 3), np.float32)
    hit = np.ones(len(full), bool)
    hit[miss] = False
    full[hit] = pts
    full[7, 0] = np.nan
    return full


def read_xyz(path):
    pcd = o3d.t.io.read_point_cloud(str(path), remove_nan_points=False, remove_infinite_points=False)
    return pcd.point.positions.numpy().astype(np.float32)


def valid_indices(xyz, no_returns):
    finite = np.isfinite(xyz).all(axis=1)
    zero = (xyz == 0).all(axis=1) & (no_returns == "drop")
    return np.nonzero(finite & ~zero)[0]


def open3d_keep(xyz, k, a):
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
    _, idx = pcd.remove_statistical_outlier(nb_neighbors=k, std_ratio=a)
    return np.asarray(idx, dtype=np.int64)


def pcl_keep(xyz, k, a):
    n = len(xyz)
    ks = min(k + 1, n)
    _, nn = cKDTree(xyz.astype(np.float64)).query(xyz.astype(np.float64), k=ks)
    nn = nn.reshape(n, ks)
    diff = xyz[nn] - xyz[:, None, :]  # float32, as FLANN on float points
    s = (diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1]) + diff[..., 2] * diff[..., 2]
    s = np.sort(s, axis=1)
    dist_sum = np.zeros(n)
    for j in range(1, ks):  # k = 0 is the query point; sequential double sum of sqrt
        dist_sum = dist_sum + np.sqrt(s[:, j].astype(np.float64))
    d = (dist_sum / (ks - 1)).astype(np.float32)
    total, sq = 0.0, 0.0
    for v in d:  # sequential, as the C++ loop
        total += float(v)
        sq += float(np.float32(v * v))
    mean = total / n
    std = np.sqrt((sq - total * total / n) / (n - 1))
    thr = mean + a * std
    return np.nonzero(~(d.astype(np.float64) > thr))[0]


rand_path = out_dir / "random_outliers.pcd"
write_binary_pcd(rand_path, seeded_cloud())
scan_path = out_dir / "no_returns.pcd"
write_binary_pcd(scan_path, no_return_scan())
clouds = {
    "tests/data/pcl/car6.pcd": root / "tests" / "data" / "pcl" / "car6.pcd",
    "tests/data/tspfa/random_outliers.pcd": rand_path,
    "tests/data/tspfa/no_returns.pcd": scan_path,
}
settings = [(6, 0.5), (20, 1.0), (50, 0.5), (8, 2.0)]
cases = []
for name, path in clouds.items():
    xyz = read_xyz(path)
    policies = ["drop"] + (["keep"] if (xyz == 0).all(axis=1).any() else [])
    for no_returns in policies:
        valid = valid_indices(xyz, no_returns)
        sub = xyz[valid]
        for k, a in settings:
            for semantics, fn in (("open3d", open3d_keep), ("pcl", pcl_keep)):
                kept = valid[fn(sub, k, a)]
                cases.append({
                    "cloud": name, "semantics": semantics, "k": k, "std_mul": a,
                    "no_returns": no_returns,
                    "points": int(len(xyz)), "valid": int(len(valid)),
                    "kept_count": int(len(kept)),
                    "removed": [int(i) for i in np.setdiff1d(valid, kept)],
                })
doc = {"generator": f"open3d {o3d.__version__}, numpy {np.__version__} via bench/peers/open3d_sor_reference.py",
       "cases": cases}
(out_dir / "sor_reference.json").write_text(json.dumps(doc, separators=(",", ":")) + "\n")
for c in cases:
    print(c["cloud"], c["semantics"], c["no_returns"], c["k"], c["std_mul"], c["valid"],
          c["kept_count"])
