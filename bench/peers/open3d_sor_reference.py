#!/usr/bin/env python3
"""Reference kept-index sets for Statistical Outlier Removal: Open3D's and PCL's rules.

Rerun (from the repository root):
    pip install open3d==0.20.0 numpy scipy
    python3 bench/peers/open3d_sor_reference.py

Writes tests/data/tspfa/random_outliers.pcd (a seeded cloud with outliers, no-returns and NaNs),
tests/data/tspfa/no_returns.pcd (a scan with many (0,0,0) no-returns, as Livox writes them),
tests/data/tspfa/utm_doubles.ply (georeferenced doubles that f32 cannot hold, written by Open3D),
tests/data/tspfa/utm_ascii.pcd (the same as ascii decimals, which Open3D reads as doubles) and
tests/data/tspfa/sor_reference.json. For every cloud and setting it records the valid
points' indices (into the file's points) that are *not* kept by
  - Open3D 0.20's `PointCloud.remove_statistical_outlier(nb_neighbors=k, std_ratio=a)`, and
  - a line-by-line transcription of PCL's `StatisticalOutlierRemoval::applyFilter`
    (filters/impl/statistical_outlier_removal.hpp, after PR #5980: float squared distances,
    double sum of sqrt, float mean distance, sample std, keep d <= mean + a*std).
    python-pcl is not installable for this Python, hence the transcription.
Open3D gets the file's coordinates as its legacy reader gives them (doubles); the PCL
transcription gets them as floats (PCL's PointXYZ is float; PCL itself is not run here).
Both get only the valid points (no (0,0,0) no-returns, no NaN/inf), as lidarstereo drops those
first ("no_returns": "drop"), and again the finite points with the no-returns among them
("no_returns": "keep", lidarstereo's `--no-returns keep`: Open3D and PCL filter them as points,
which moves the statistics); indices are mapped back to the file. The Rust test tests/suite/sor_reference.rs compares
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


def utm_cloud():
    rng = np.random.default_rng(20261221)
    # A georeferenced scan: UTM-like coordinates stored as doubles (Open3D's PLY default), where
    # f32 rounding (about 8 mm at 4e5 m) moves points by a fair part of their spacing.
    n = 3000
    xyz = rng.normal(0, 1, (n, 3)) * np.array([1.0, 0.6, 0.2])
    xyz[: n // 50] = rng.uniform(-6, 6, (n // 50, 3))
    return xyz + np.array([412345.678, 5723456.789, 123.456])


def read_xyz(path):
    # The legacy reader, as a user of remove_statistical_outlier would read the file: doubles
    # from PLY doubles and from ascii decimals (strtod, whatever the declared size).
    pcd = o3d.io.read_point_cloud(str(path), remove_nan_points=False, remove_infinite_points=False)
    return np.asarray(pcd.points)


def valid_indices(xyz, no_returns):
    xyz = xyz.astype(np.float32)  # lidarstereo judges validity on the f32 positions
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
utm_path = out_dir / "utm_doubles.ply"
o3d.io.write_point_cloud(str(utm_path), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(utm_cloud())),
                         write_ascii=False)
utm_ascii_path = out_dir / "utm_ascii.pcd"
utm = utm_cloud()[:1500]
with open(utm_ascii_path, "w") as f:
    f.write("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            f"WIDTH {len(utm)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(utm)}\nDATA ascii\n")
    np.savetxt(f, utm, fmt="%.6f")  # more digits than F4 holds: Open3D reads the decimals' doubles
clouds = {
    "tests/data/pcl/car6.pcd": root / "tests" / "data" / "pcl" / "car6.pcd",
    "tests/data/tspfa/random_outliers.pcd": rand_path,
    "tests/data/tspfa/no_returns.pcd": scan_path,
    "tests/data/tspfa/utm_doubles.ply": utm_path,
    "tests/data/tspfa/utm_ascii.pcd": utm_ascii_path,
}
# PCL parses ascii into floats by correct rounding, which numpy's double-then-float cast is not
# always: Open3D's rules only there.
open3d_only = {"tests/data/tspfa/utm_ascii.pcd"}
settings = [(6, 0.5), (20, 1.0), (50, 0.5), (8, 2.0)]
cases = []
for name, path in clouds.items():
    xyz = read_xyz(path)
    policies = ["drop"] + (["keep"] if (xyz == 0).all(axis=1).any() else [])
    for no_returns in policies:
        valid = valid_indices(xyz, no_returns)
        # Open3D computes on the file's doubles, PCL reads them into floats.
        subs = {"open3d": xyz[valid].astype(np.float64), "pcl": xyz[valid].astype(np.float32)}
        for k, a in settings:
            for semantics, fn in (("open3d", open3d_keep), ("pcl", pcl_keep)):
                if semantics == "pcl" and name in open3d_only:
                    continue
                kept = valid[fn(subs[semantics], k, a)]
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
