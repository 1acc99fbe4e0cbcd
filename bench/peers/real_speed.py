#!/usr/bin/env python3
"""Speed on real public data: SOR on KITTI Velodyne HDL-64 scans against Open3D, `mask sky`
(local Otsu r=15) on KITTI street photos against scikit-image, in one run, outputs checked.

The inputs come from public repositories, read from local clones (nothing large is committed;
everything derived lands in bench/peers/data/, which git ignores):

| name | repository @ commit : path | what |
|---|---|---|
| kitti_full_000001 | open-mmlab/mmdetection3d @ 7dccab9d8 : demo/kitti/000001.bin | full 360° scan, 120 268 points |
| kitti_demo_000008 | open-mmlab/mmdetection3d @ fe25f7a51 : demo/data/kitti/000008.bin | camera-FOV crop, 17 238 points |
| kitti_test_000000 | cajuntai/SFA3D-by-Maudzung @ 530a147 : testing/velodyne/000000.bin | 360°, range-cropped, 62 262 points |
| kitti_test_000004 | cajuntai/SFA3D-by-Maudzung @ 530a147 : testing/velodyne/000004.bin | 360°, range-cropped, 65 301 points |
| street_000000 ... | Kazuki-Hara/kitti @ 4bf765a : image2/00000{0,1,2}.png | KITTI image_2 colour photos, 1242×375 and 1224×370 |
| street_stack | photo 000000 over 000001, cropped to 1224×720 | a 720-row real photo |
| orchard_cherry | ai-agriculture-circuits-and-systems/CherryBBCH72 @ b57d541 : data/images/IMGP8599_*.jpg | cherry canopy against the sky, 1280×720, rebuilt by orchard_real_reference.py (CC BY 4.0) |

KITTI is CC BY-NC-SA 3.0 (Geiger et al., CVPR 2012); the repositories carry its sample frames.

Rerun (from the repository root, with the three repositories cloned anywhere):
    pip install open3d==0.20.0 scikit-image==0.26.0 numpy pillow
    python3 bench/peers/real_speed.py --mmdet3d DIR/.git --sfa3d DIR/.git --kitti-images DIR/.git \
        [--threads 2] [--bin target/release/lidarstereo]

Our figures are the whole command (`cloud filter`, `mask sky`: process start, reading, writing)
and the in-process call (`examples/tspfa_speed`); the peers' are in-process, excluding reading.
All times are the best of `--repeats` rounds (3 by default); each round runs ours and the peer's
call in turn, so that a slow minute on a shared machine slows both alike. The "round median" is
the median over the rounds of the peer's time over our whole command's in the same round.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ap = argparse.ArgumentParser()
ap.add_argument("--mmdet3d", required=True, help="git dir of open-mmlab/mmdetection3d")
ap.add_argument("--sfa3d", required=True, help="git dir of cajuntai/SFA3D-by-Maudzung")
ap.add_argument("--kitti-images", required=True, help="git dir of Kazuki-Hara/kitti")
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--bin", default="target/release/lidarstereo")
ap.add_argument("--example", default="target/release/examples/tspfa_speed")
ap.add_argument("--std-mul", type=float, default=2.0)
ap.add_argument("--repeats", type=int, default=3,
                help="best of this many runs, ours and the peers' alike (more are steadier on a "
                     "shared machine)")
ap.add_argument("--skip-sor", action="store_true")
ap.add_argument("--skip-otsu", action="store_true")
ap.add_argument("--orchard", default="bench/peers/data/orchard_cherry_1280x720.png",
                help="gray orchard photo written by orchard_real_reference.py (skipped if absent)")
args = ap.parse_args()
for var in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "TBB_NUM_THREADS"):
    os.environ[var] = str(args.threads)

import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402
from PIL import Image  # noqa: E402
from skimage.filters import rank  # noqa: E402
from skimage.morphology import disk  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[2]
data = root / "bench/peers/data"
data.mkdir(parents=True, exist_ok=True)
tmp = pathlib.Path(tempfile.mkdtemp())

CLOUDS = [
    ("kitti_full_000001", args.mmdet3d, "7dccab9d804179a7f8186d01195413c6f26c2099", "demo/kitti/000001.bin"),
    ("kitti_demo_000008", args.mmdet3d, "fe25f7a51", "demo/data/kitti/000008.bin"),
    ("kitti_test_000000", args.sfa3d, "530a147", "testing/velodyne/000000.bin"),
    ("kitti_test_000004", args.sfa3d, "530a147", "testing/velodyne/000004.bin"),
]
IMAGES = [(f"street_00000{i}", args.kitti_images, "4bf765a", f"image2/00000{i}.png") for i in range(3)]


def show(git_dir, commit, path):
    return subprocess.check_output(["git", "--git-dir", git_dir, "show", f"{commit}:{path}"])


def pcd_of_bin(raw, out):
    xyz = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)[:, :3].copy()
    n = len(xyz)
    header = (f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\n"
              f"HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n")
    out.write_bytes(header.encode() + xyz.astype("<f4").tobytes())
    return xyz


def gray(rgb):
    # Both sides threshold this same 8-bit gray file.
    a = np.asarray(rgb.convert("RGB"), dtype=np.uint32)
    return ((a[..., 0] * 299 + a[..., 1] * 587 + a[..., 2] * 114 + 500) // 1000).astype(np.uint8)


def best(n, *fs):
    """Each of `fs` called once per round for `n` rounds, in turn (ours, then the peer's, then
    again), so that a slow minute on a shared machine slows both sides alike instead of one
    block of runs. Returns each call's best time, each call's values over the rounds, and the
    median over the rounds of the last call's time over the first's (the spread)."""
    times, values = [[] for _ in fs], [[] for _ in fs]
    for _ in range(n):
        for t, v, f in zip(times, values, fs):
            t0 = time.perf_counter()
            v.append(f())
            t.append(time.perf_counter() - t0)
    ratios = sorted(p / o for o, p in zip(times[0], times[-1]))
    return [min(t) for t in times], values, ratios[len(ratios) // 2]


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, cwd=root)


images = []
photos = {}
for name, git_dir, commit, path in IMAGES:
    p = data / f"{name}.png"
    photos[name] = Image.open(__import__("io").BytesIO(show(git_dir, commit, path)))
    g = gray(photos[name])
    Image.fromarray(g).save(p)
    images.append((name, p, g))
a, b = gray(photos["street_000000"]), gray(photos["street_000001"])
w = min(a.shape[1], b.shape[1])
stack = np.vstack([a[:, :w], b[:, :w]])[:720].copy()
p = data / "street_stack.png"
Image.fromarray(stack).save(p)
images.append(("street_stack", p, stack))
if (root / args.orchard).exists():
    images.append(("orchard_cherry", root / args.orchard, np.array(Image.open(root / args.orchard))))

print(f"load before the run: {os.getloadavg()[0]:.2f} (1-min average), {os.cpu_count()} cores,"
      f" {args.threads} threads")
rows = []
if not args.skip_sor:
    for name, git_dir, commit, path in CLOUDS:
        pcd = data / f"{name}.pcd"
        xyz = pcd_of_bin(show(git_dir, commit, path), pcd)
        xyz = xyz[np.isfinite(xyz).all(axis=1) & (np.abs(xyz).sum(axis=1) > 0)]
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
        for k in (2, 20, 50):
            cmd = [args.bin, "cloud", "filter", "--in", str(pcd), "--out", str(tmp / "o.pcd"),
                   "--method", "sor", "--semantics", "open3d", "--k", str(k),
                   "--std-mul", str(args.std_mul), "-j", str(args.threads), "--force"]
            # The in-process figure is the best of the example's own best-of-3 in each round.
            example = [args.example, str(pcd), str(k), str(args.std_mul), str(images[0][1]), "15"]
            env = {**os.environ, "SOR_REPEATS": "3", "OTSU_REPEATS": "0"}
            (whole, _, o3d_s), (_, rounds, peer), median = best(
                args.repeats, lambda: run(cmd),
                lambda: json.loads(subprocess.run(example, check=True, capture_output=True,
                                                  cwd=root, env=env).stdout),
                lambda: cloud.remove_statistical_outlier(nb_neighbors=k, std_ratio=args.std_mul))
            ours = {"sor_s": min(r["sor_s"] for r in rounds), "sor_kept": rounds[-1]["sor_kept"]}
            idx = peer[-1][1]
            same = "same" if ours["sor_kept"] == len(idx) else "DIFFERENT"
            print(f"SOR k={k:2} {name} ({len(xyz)} pts): command {whole:.3f} s, in-process "
                  f"{ours['sor_s']:.3f} s, Open3D {o3d_s:.3f} s -> {o3d_s / whole:.2f}x / "
                  f"{o3d_s / ours['sor_s']:.2f}x (round median {median:.2f}x); "
                  f"kept {ours['sor_kept']} vs {len(idx)} ({same})")
if not args.skip_otsu:
    for name, p, g in images:
        out = tmp / "sky.png"
        cmd = [args.bin, "mask", "sky", "--image", str(p), "--out", str(out), "-j", str(args.threads),
               "--force"]
        t_out = tmp / "t.png"
        (whole, whole_t, sk_s), (_, _, sk), median = best(
            args.repeats, lambda: run(cmd), lambda: run(cmd + ["--thresholds-out", str(t_out)]),
            lambda: rank.otsu(g, disk(15)))
        th = sk[-1]
        ours_t = np.asarray(Image.open(t_out))
        same = "identical" if np.array_equal(ours_t, th) else "DIFFERENT"
        print(f"mask sky {name} {g.shape[1]}x{g.shape[0]}: command {whole * 1e3:.0f} ms "
              f"({whole_t * 1e3:.0f} ms with --thresholds-out), scikit-image rank.otsu "
              f"{sk_s * 1e3:.0f} ms -> {sk_s / whole:.1f}x ({sk_s / whole_t:.1f}x; round median "
              f"{median:.1f}x); thresholds {same}")
print(f"load after the run: {os.getloadavg()[0]:.2f}")
