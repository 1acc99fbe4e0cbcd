#!/usr/bin/env python3
"""`lidarstereo stereo match` against OpenCV's StereoSGBM on the same pairs, in the same run.

Rerun (from the repository root, after `cargo build --release`):
    python3 bench/peers/sgbm_middlebury.py                 # Middlebury pairs (fetched once)
    python3 bench/peers/sgbm_middlebury.py --synth 2       # `synth field` 1280x720 pairs too
    python3 bench/peers/sgbm_middlebury.py --only-synth 2  # offline: synth pairs only
    python3 bench/peers/sgbm_middlebury.py --only-synth 1 --synth-dir data-samples/orchard
    python3 bench/peers/sgbm_middlebury.py --no-2014 --montage docs/stereo_match_cones.png
    python3 bench/peers/sgbm_middlebury.py --no-2014 --ours-only --config my.toml  # tuning

Run by a Python that has OpenCV and numpy it uses them; otherwise it installs
opencv-python-headless 4.10.0.84 and numpy into bench/peers/.venv (gitignored) and re-runs
itself there. Cones and Teddy are read from bench/peers/data/mb2003/ when present
(bench/peers/FETCH_MIDDLEBURY.md: a public copy of the same files). Middlebury data (D. Scharstein, R. Szeliski et al., vision.middlebury.edu;
free for research use with citation) is fetched into bench/peers/data/ (gitignored):
  - 2003 Cones and Teddy, quarter size (450x375, GT disp2.png = 4 * d, 0 unknown), 64 disparities;
  - 2014 / MiddEval3 training Adirondack and Motorcycle, quarter size (GT disp0GT.pfm, inf unknown),
    ndisp from calib.txt.
The synth pairs are rendered by our binary (`synth field`), rectified here with OpenCV from the
rig's own rectification block, and scored against truth/NNNNNN/disparity.pfm.

Both matchers see the same rectified 8-bit gray pair. OpenCV: StereoSGBM mode SGBM (also
SGBM_3WAY and HH4), blockSize 5, P1 200, P2 800, disp12MaxDiff 1, uniquenessRatio 10,
speckleWindowSize 100, speckleRange 2, timed in-process (cv2.setNumThreads(2)); ours: the whole
`lidarstereo stereo match` command (read, match, write), timed as a subprocess. Best of --repeat.
Scores on every pixel with GT: bad-1/2/4 with missing pixels counted as bad, EPE over the
predicted ones, density.
"""
import argparse
import io
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
VENV = HERE / ".venv"
DATA = HERE / "data"
BIN = ROOT / "target" / "release" / "lidarstereo"
if os.environ.get("CARGO_TARGET_DIR"):
    BIN = Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "lidarstereo"

MB2003 = "https://vision.middlebury.edu/stereo/data/scenes2003/newdata/{scene}/{scene}-png-2.zip"
MB2014_DATA = "https://vision.middlebury.edu/stereo/submit3/zip/MiddEval3-data-Q.zip"
MB2014_GT = "https://vision.middlebury.edu/stereo/submit3/zip/MiddEval3-GT0-Q.zip"


def ensure_venv():
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    try:  # an interpreter that already has OpenCV and numpy (e.g. a venv of your own)
        import cv2  # noqa: F401
        import numpy  # noqa: F401
        return
    except ImportError:
        pass
    py = VENV / "bin" / "python"
    if not py.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(VENV)])
        subprocess.check_call([str(py), "-m", "pip", "install", "--quiet",
                               "opencv-python-headless==4.10.0.84", "numpy"])
    os.execv(str(py), [str(py), __file__, *sys.argv[1:]])


def fetch(url, dest):
    if dest.exists():
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    with urllib.request.urlopen(url, timeout=60) as r:
        dest.write_bytes(r.read())
    return dest


def middlebury_pairs(cv2, np, skip_2014=False):
    """(name, left gray, right gray, gt float32 with nan unknown, ndisp)."""
    pairs = []
    for scene in ("cones", "teddy"):
        local = DATA / "mb2003" / scene
        if (local / "disp2.png").exists():
            # A copy placed by hand (bench/peers/data/FETCH.md says from where).
            rd = lambda n, flag, local=local: cv2.imread(str(local / n), flag)
        else:
            try:
                z = zipfile.ZipFile(fetch(MB2003.format(scene=scene), DATA / f"{scene}-png-2.zip"))
            except Exception as e:  # noqa: BLE001 - report and go on offline
                print(f"# {scene}: cannot fetch ({e}); skipped", file=sys.stderr)
                continue
            names = {Path(n).name: n for n in z.namelist()}
            rd = lambda n, flag, z=z, names=names: cv2.imdecode(
                np.frombuffer(z.read(names[n]), np.uint8), flag)
        left, right = rd("im2.png", cv2.IMREAD_GRAYSCALE), rd("im6.png", cv2.IMREAD_GRAYSCALE)
        gt = rd("disp2.png", cv2.IMREAD_GRAYSCALE).astype(np.float32) / 4.0
        gt[gt == 0] = np.nan
        pairs.append((f"2003 {scene} Q", left, right, gt, 64))
    if skip_2014:
        return pairs
    try:
        zd = zipfile.ZipFile(fetch(MB2014_DATA, DATA / "MiddEval3-data-Q.zip"))
        zg = zipfile.ZipFile(fetch(MB2014_GT, DATA / "MiddEval3-GT0-Q.zip"))
    except Exception as e:  # noqa: BLE001
        print(f"# MiddEval3: cannot fetch ({e}); skipped", file=sys.stderr)
        return pairs
    for scene in ("Adirondack", "Motorcycle"):
        base = f"MiddEval3/trainingQ/{scene}/"
        rd = lambda z, n: cv2.imdecode(np.frombuffer(z.read(base + n), np.uint8), cv2.IMREAD_GRAYSCALE)
        calib = zd.read(base + "calib.txt").decode()
        ndisp = int(next(l for l in calib.splitlines() if l.startswith("ndisp")).split("=")[1])
        with tempfile.NamedTemporaryFile(suffix=".pfm") as f:
            f.write(zg.read(base + "disp0GT.pfm"))
            f.flush()
            gt = cv2.imread(f.name, cv2.IMREAD_UNCHANGED).astype(np.float32)
        gt[~np.isfinite(gt)] = np.nan
        pairs.append((f"2014 {scene} Q", rd(zd, "im0.png"), rd(zd, "im1.png"), gt, ndisp))
    return pairs


def synth_pairs(cv2, np, n, work, out=None):
    out = Path(out) if out else work / "synth"
    if not (out / "rig.json").exists():
        subprocess.check_call([str(BIN), "synth", "field", "--out", str(out), "--captures", str(n),
                               "--seed", "1", "--quiet"], stdout=subprocess.DEVNULL)
    rig = json.load(open(out / "rig.json"))
    cams, rect = rig["cameras"], rig["rectification"]
    size = (rect["width"], rect["height"])
    maps = []
    for side, r, p in (("left", "R1", "P1"), ("right", "R2", "P2")):
        c = cams[side]
        k = np.array([[c["fx_px"], 0, c["cx_px"]], [0, c["fy_px"], c["cy_px"]], [0, 0, 1]], float)
        maps.append(cv2.initUndistortRectifyMap(k, np.array(c["distortion"], float),
                                                np.array(rect[r]), np.array(rect[p]), size,
                                                cv2.CV_32FC1))
    pairs = []
    for cap in sorted(p.name for p in (out / "captures").iterdir())[:n]:
        l = cv2.imread(str(out / "captures" / cap / "left.png"), cv2.IMREAD_GRAYSCALE)
        r = cv2.imread(str(out / "captures" / cap / "right.png"), cv2.IMREAD_GRAYSCALE)
        l, r = cv2.remap(l, *maps[0], cv2.INTER_LINEAR), cv2.remap(r, *maps[1], cv2.INTER_LINEAR)
        gt = cv2.imread(str(out / "truth" / cap / "disparity.pfm"), cv2.IMREAD_UNCHANGED)
        gt = gt.astype(np.float32)
        gt[~np.isfinite(gt)] = np.nan
        for nd in (128, 256):
            pairs.append((f"synth {cap} {size[0]}x{size[1]} d{nd}", l, r, gt, nd))
    return pairs


def scores(np, pred, gt):
    ok = np.isfinite(gt)
    have = ok & np.isfinite(pred)
    err = np.abs(pred[have] - gt[have])
    n = ok.sum()
    row = {"epe": float(err.mean()) if err.size else float("nan"), "density": have.sum() / n}
    for t in (1, 2, 4):
        row[f"bad{t}"] = ((err > t).sum() + (n - have.sum())) / n
    return row


def run_opencv(cv2, np, mode, left, right, ndisp, repeat):
    nd16 = (ndisp + 15) // 16 * 16
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=nd16, blockSize=5, P1=200, P2=800,
                                 disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                                 speckleRange=2, mode=mode)
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        d = sgbm.compute(left, right)
        best = min(best, time.perf_counter() - t)
    d = d.astype(np.float32) / 16.0
    d[d < 0] = np.nan
    return d, best


def run_ours(cv2, np, left, right, ndisp, repeat, work, config=None):
    lp, rp, out = work / "l.png", work / "r.png", work / "d.pfm"
    cv2.imwrite(str(lp), left)
    cv2.imwrite(str(rp), right)
    cmd = [str(BIN), "stereo", "match", "--left", str(lp), "--right", str(rp), "--out", str(out),
           "--max-disp-px", str(min(ndisp, left.shape[1])), "--force", "--quiet"]
    if config:
        cmd += ["--config", str(config)]
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.check_call(cmd, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t)
    d = cv2.imread(str(out), cv2.IMREAD_UNCHANGED).astype(np.float32)
    d[~np.isfinite(d)] = np.nan
    return d, best


def montage(cv2, np, path, name, left, disps, ndisp):
    """One row: the left image, then each disparity map coloured on one scale (black: none)."""
    tiles = [cv2.cvtColor(left, cv2.COLOR_GRAY2BGR)]
    for d in disps:
        v = np.nan_to_num(np.clip(d / ndisp * 255.0, 0, 255), nan=0).astype(np.uint8)
        c = cv2.applyColorMap(v, cv2.COLORMAP_TURBO)
        c[~np.isfinite(d)] = 0
        tiles.append(c)
    row = np.hstack([np.pad(t, ((0, 0), (0, 4), (0, 0)), constant_values=255) for t in tiles])
    for i, label in enumerate(("left", "ours", "OpenCV SGBM", "ground truth")):
        x = i * (left.shape[1] + 4) + 6
        cv2.putText(row, label, (x, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
    cv2.imwrite(str(path), row, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"# montage of {name}: {path}", file=sys.stderr)


def main():
    ensure_venv()
    import cv2
    import numpy as np

    ap = argparse.ArgumentParser()
    ap.add_argument("--synth", type=int, default=0, help="also N synth field captures")
    ap.add_argument("--only-synth", type=int, default=0, help="only N synth field captures")
    ap.add_argument("--synth-dir", help="an existing synth field output (e.g. data-samples/orchard)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--config", help="our matcher's settings (TOML, `stereo match --config`)")
    ap.add_argument("--no-2014", action="store_true", help="skip the MiddEval3 pairs")
    ap.add_argument("--ours-only", action="store_true", help="only our matcher (for tuning)")
    ap.add_argument("--montage", help="write left | ours | SGBM | GT of the first pair (PNG)")
    a = ap.parse_args()
    cv2.setNumThreads(2)
    work = Path(tempfile.mkdtemp(prefix="sgbm-peer-"))
    pairs = [] if a.only_synth else middlebury_pairs(cv2, np, a.no_2014)
    n_synth = a.only_synth or a.synth
    if n_synth:
        pairs += synth_pairs(cv2, np, n_synth, work, a.synth_dir)
    modes = [("SGBM", cv2.STEREO_SGBM_MODE_SGBM), ("SGBM_3WAY", cv2.STEREO_SGBM_MODE_SGBM_3WAY),
             ("HH4", cv2.STEREO_SGBM_MODE_HH4)]
    rows = []
    print(f"{'pair':30} {'method':10} {'bad-1':>7} {'bad-2':>7} {'bad-4':>7} {'EPE':>6} "
          f"{'dens':>6} {'time s':>7}")
    for name, left, right, gt, ndisp in pairs:
        d, t = run_ours(cv2, np, left, right, ndisp, a.repeat, work, a.config)
        res = [("ours", scores(np, d, gt), t)]
        maps = {"ours": d}
        for mname, mode in [] if a.ours_only else modes:
            d, t = run_opencv(cv2, np, mode, left, right, ndisp, a.repeat)
            res.append((mname, scores(np, d, gt), t))
            maps[mname] = d
        if a.montage and "SGBM" in maps:
            montage(cv2, np, a.montage, name, left, [maps["ours"], maps["SGBM"], gt], ndisp)
            a.montage = None
        for mname, s, t in res:
            print(f"{name:30} {mname:10} {100*s['bad1']:7.2f} {100*s['bad2']:7.2f} "
                  f"{100*s['bad4']:7.2f} {s['epe']:6.2f} {100*s['density']:6.1f} {t:7.3f}")
            rows.append({"pair": name, "method": mname, "time_s": t, **s})
        if a.ours_only:
            continue
        ours, sgbm = res[0], res[1]
        print(f"{name:30} ratio      bad-2 ours/SGBM {ours[1]['bad2'] / sgbm[1]['bad2']:.2f}  "
              f"time ours/SGBM {ours[2] / sgbm[2]:.2f}")
    if a.json:
        print(json.dumps(rows, indent=1, default=float))


if __name__ == "__main__":
    main()
