#!/usr/bin/env python3
"""Point cloud reading speed: lidarstereo vs Open3D on the same files, in the same run.

Rerun (from the repository root):
    pip install open3d==0.20.0 numpy
    cargo build --release
    python3 bench/peers/pcd_read_bench.py [--points 1000000] [--repeat 5]

Writes a seeded cloud of N points (x y z intensity, float32) as PCD binary, binary_compressed
and ascii with Open3D, then times `lidarstereo inspect FILE --json` (which reads and scans every
point) against `open3d.t.io.read_point_cloud` on each file, best of --repeat runs, and prints the
ratio. The lidarstereo time includes process start-up (a few ms), so the ratio is conservative.
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
import open3d as o3d

root = pathlib.Path(__file__).resolve().parents[2]
exe = root / "target" / "release" / "lidarstereo"


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if not exe.exists():
        sys.exit(f"build first: cargo build --release ({exe} is missing)")
    rng = np.random.default_rng(7)
    xyz = rng.uniform(-20, 20, size=(args.points, 3)).astype(np.float32)
    inten = rng.uniform(0, 255, size=(args.points, 1)).astype(np.float32)
    pcd = o3d.t.geometry.PointCloud()
    pcd.point.positions = o3d.core.Tensor(xyz)
    pcd.point.intensity = o3d.core.Tensor(inten)
    print(f"open3d {o3d.__version__}, {args.points} points, best of {args.repeat}")
    with tempfile.TemporaryDirectory() as d:
        for name, kw in [
            ("binary", dict(write_ascii=False, compressed=False)),
            ("binary_compressed", dict(write_ascii=False, compressed=True)),
            ("ascii", dict(write_ascii=True, compressed=False)),
        ]:
            path = str(pathlib.Path(d) / f"cloud_{name}.pcd")
            o3d.t.io.write_point_cloud(path, pcd, **kw)
            out = subprocess.run([str(exe), "inspect", path, "--json"], capture_output=True, check=True)
            assert json.loads(out.stdout)["points"] == args.points
            ours = best(lambda: subprocess.run([str(exe), "inspect", path, "--json"], capture_output=True, check=True), args.repeat)
            theirs = best(lambda: o3d.t.io.read_point_cloud(path), args.repeat)
            print(f"{name:<18} lidarstereo {ours * 1e3:8.1f} ms   open3d {theirs * 1e3:8.1f} ms   open3d/ours {theirs / ours:5.2f}x")


if __name__ == "__main__":
    main()
