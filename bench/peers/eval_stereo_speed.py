#!/usr/bin/env python3
"""Speed of `lidarstereo eval stereo` on a KITTI-sized benchmark: 400 frames of 1280x720 KITTI
16-bit PNG pairs (prediction dense, GT sparse as LiDAR-projected GT is), target <= 10 s on
2 cores. Also checks that the JSON is byte-identical at 1 and 2 threads.

Rerun (from the repository root):
    pip install opencv-python-headless==4.10.0.84 numpy
    cargo build --release
    python3 bench/peers/eval_stereo_speed.py [path/to/lidarstereo] [--frames 400]

The frames are written to a temporary folder and removed afterwards. Predictions are a smooth
disparity field plus N(0, 0.5 px) noise, stored at 1/256 px, so they compress as poorly as real
network outputs; GT keeps the field on ~30 % of the pixels (0 elsewhere).
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np


def make_frames(root, n, w=1280, h=720):
    pred_dir, gt_dir = os.path.join(root, "pred"), os.path.join(root, "gt")
    os.makedirs(pred_dir)
    os.makedirs(gt_dir)
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    for i in range(n):
        base = 20 + 60 * yy / h + 8 * np.sin(xx / (40 + i % 7)) + 4 * np.cos(yy / 25)
        pred = base + rng.normal(0, 0.5, base.shape).astype(np.float32)
        gt = np.where(rng.random(base.shape) < 0.3, base, 0)
        name = f"{i:06d}_10.png"
        cv2.imwrite(os.path.join(pred_dir, name), np.clip(pred * 256, 1, 65535).astype(np.uint16))
        cv2.imwrite(os.path.join(gt_dir, name), np.clip(gt * 256, 0, 65535).astype(np.uint16))
    return pred_dir, gt_dir


def timed(cmd, threads):
    """(wall s, CPU s = user + sys, stdout). CPU time does not depend on other load."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, env=env, check=True, capture_output=True).stdout
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out


def main():
    ap = argparse.ArgumentParser()
    target = os.environ.get("CARGO_TARGET_DIR", "target")
    ap.add_argument("binary", nargs="?", default=os.path.join(target, "release", "lidarstereo"))
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as root:
        t = time.perf_counter()
        pred, gt = make_frames(root, args.frames)
        mb = sum(os.path.getsize(os.path.join(d, f)) for d in (pred, gt) for f in os.listdir(d)) / 1e6
        print(f"wrote {args.frames} pairs ({mb:.0f} MB) in {time.perf_counter() - t:.1f} s", file=sys.stderr)
        cmd = [args.binary, "eval", "stereo", "--pred", pred, "--gt", gt, "--json"]
        results = {}
        for threads in (2, 1):
            runs = [timed(cmd, threads) for _ in range(args.runs if threads == 2 else 1)]
            results[threads] = runs
            times = [r[0] for r in runs]
            cpu = [r[1] for r in runs]
            print(f"{threads} thread(s): wall median {statistics.median(times):.2f} s, best {min(times):.2f} s; "
                  f"CPU (user+sys) median {statistics.median(cpu):.2f} s over {len(times)} run(s)")
        print(f"load average now: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
              "(wall times on a shared machine are inflated by the load; CPU / 2 is the unloaded 2-core bound)")
        same = len({r[2] for rs in results.values() for r in rs}) == 1
        print(f"JSON identical at 1 and 2 threads: {same}")
        return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
