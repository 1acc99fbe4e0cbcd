#!/usr/bin/env python3
"""The trainers' own dataset loaders over a fresh `lidarstereo dataset build`: split counts,
disparity values and valid masks asserted against our files (README "Training on it").

Rerun (from the repository root, after `cargo build --release`):
    python3 bench/peers/trainer_loaders.py                       # synth field captures
    python3 bench/peers/trainer_loaders.py --captures data-samples/orchard --copies 10
    python3 bench/peers/trainer_loaders.py --stand-in            # no checkouts, no torch

It fetches nothing. It builds, with our binary, into a temporary folder:
  - `ds-lists`  : the default layout (one training/ + train.txt val.txt test.txt), the truth;
  - `ds`        : --split-layout folders;
  - `ds-crop`   : --split-layout folders --crop 1242x375 (KITTI 2015's size, under GwcNet's
                  1248x384 pad, over PSMNet's 1232x368 eval crop).
Then, for each trainer whose repository is checked out in bench/peers/trainers/ (override with
--trainers DIR), it runs the trainer's loader unchanged and checks what it yields:
  - trainers/RAFT-Stereo        core/stereo_datasets.py KITTI(root=ds/train), (root=ds/val)
  - trainers/IGEV/IGEV-Stereo   core/stereo_datasets.py StereoDataset(sparse=True,
                                readDispKITTI) filled from ds/train (its KITTI ignores root)
  - trainers/PSMNet             dataloader/KITTIloader2015.dataloader("ds/train/training/") +
                                KITTILoader.myImageFloder, eval mode on ds-crop
  - trainers/GwcNet             datasets/kitti_dataset.KITTIDataset("ds", "ds/train.txt"),
                                eval mode on ds-crop (pads to 1248x384)
  - trainers/Lac-GwcNet         dataloader/KITTIloader.kt_loader + myDataset (its own loader,
                                PSMNet-style), eval mode on ds-crop
The real loaders need numpy, torch + torchvision (CPU is enough), Pillow, opencv-python and
scikit-image (RAFT-Stereo's augmentor imports it) in the
running interpreter; this script installs nothing.

--stand-in (no checkout, standard library only): this machine had neither the trainers' code
nor numpy/torch when the script was written, so the stand-in is written from RAFT-Stereo's
public KITTI loader as we know it (glob root/training/image_2/*_10.png, image_3, disp_occ_0;
readDispKITTI: d = png / 256, valid = d > 0) with a small PNG decoder; it checks the same
counts, values and masks. The Rust test suite does not depend on this script.
"""
import argparse
import glob
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SPLITS = ("train", "val", "test")


def run(cmd):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True)


# --- our files, read with the standard library (the truth) -------------------------------

def png_read(path):
    """(width, height, channels, bit depth, rows of samples) of a non-interlaced PNG."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, ihdr = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
    w, h, depth, color, _, _, interlace = ihdr
    assert interlace == 0, path
    ch = {0: 1, 2: 3, 4: 2, 6: 4}[color]
    bpp = max(1, ch * depth // 8)
    stride = w * ch * depth // 8
    raw = zlib.decompress(idat)
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    if depth == 16:
        rows = [struct.unpack(">%dH" % (len(r) // 2), r) for r in rows]
    else:
        rows = [tuple(r) for r in rows]
    return w, h, ch, depth, rows


def disp_truth(path):
    """Our KITTI disparity: rows of d (px) and of validity, as every KITTI loader reads it."""
    w, h, ch, depth, rows = png_read(path)
    assert (ch, depth) == (1, 16), f"{path}: {ch} channels, {depth} bits"
    return w, h, [[v / 256.0 for v in r] for r in rows], [[v > 0 for v in r] for r in rows]


def split_frames(ds):
    """Frame names per split from the list files (paths relative to ds)."""
    out = {}
    for s in SPLITS:
        lines = (ds / f"{s}.txt").read_text().split("\n")
        out[s] = [Path(l.split()[0]).name for l in lines if l.strip()]
    return out


def sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


# --- builds --------------------------------------------------------------------------------

def make_builds(args, work):
    exe = Path(args.bin)
    if args.captures:
        src = Path(args.captures)
        rig = Path(args.rig) if args.rig else src / "rig.json"
        caps_in = src / "captures" if (src / "captures").is_dir() else src
        caps = work / "captures"
        names = sorted(p.name for p in caps_in.iterdir() if p.is_dir())
        for k in range(max(args.copies, len(names))):
            shutil.copytree(caps_in / names[k % len(names)], caps / f"cap{k:03}")
    else:
        field = work / "field"
        if not (args.reuse and (field / "rig.json").is_file()):
            run([exe, "synth", "field", "--out", field, "--captures", args.synth_captures,
                 "--width-px", "1280", "--height-px", "720", "--window-s", "0.5"])
        rig, caps = field / "rig.json", field
    common = ["dataset", "build", "--rig", rig, "--captures", caps, "--quiet"]
    builds = {
        "lists": (work / "ds-lists", []),
        "folders": (work / "ds", ["--split-layout", "folders"]),
        "crop": (work / "ds-crop", ["--split-layout", "folders", "--crop", args.crop]),
    }
    for out, extra in builds.values():
        if args.reuse and (out / "manifest.json").is_file():
            print(f"  reusing {out}")
            continue
        run([exe, *common, "--out", out, *extra])
    return {k: v[0] for k, v in builds.items()}


def check_our_folders(ds, lists):
    """Each split root holds exactly its list's frames, bytes identical to the default build."""
    m = json.loads((ds / "manifest.json").read_text())
    frames = split_frames(lists)
    for s in SPLITS:
        for sub in ("image_2", "image_3", "disp_occ_0", "disp_noc_0"):
            got = sorted(Path(p).name for p in glob.glob(str(ds / s / "training" / sub / "*_10.png")))
            assert got == sorted(frames[s]), (s, sub, got, frames[s])
            for n in got:
                assert sha(ds / s / "training" / sub / n) == sha(lists / "training" / sub / n), n
        assert m["split"][s] == len(frames[s]), (s, m["split"])
    print(f"  folders: split {[len(frames[s]) for s in SPLITS]} train/val/test, bytes identical")
    return frames


def check_crop(crop, lists, frames):
    """The crop build's disparity equals the default build's at the recorded window."""
    cam = json.loads((crop / "manifest.json").read_text())["settings"]["output_camera"]
    x0, y0, cw, ch = cam["crop_px"]
    for s in SPLITS:
        for n in frames[s]:
            w, h, disp, valid = disp_truth(crop / s / "training" / "disp_occ_0" / n)
            assert (w, h) == (cw, ch), (n, w, h)
            compare(f"crop {n}", disp, valid, lists / "training" / "disp_occ_0" / n, y0, x0)
    print(f"  crop: {cw}x{ch} at +{x0}+{y0}, values equal to the default build's, fx {cam['fx_px']:.3f}"
          f" cx {cam['cx_px']:.3f} cy {cam['cy_px']:.3f}")


# --- the loaders -----------------------------------------------------------------------------

def compare(name, disp, valid, truth_path, top=0, left=0):
    """`disp`, `valid`: the loader's arrays (nested lists or numpy); truth cropped at top/left."""
    w, h, d, v = disp_truth(truth_path)
    bad = 0
    rows = len(disp)
    cols = len(disp[0])
    for y in range(rows):
        for x in range(cols):
            tv = v[y + top][x + left]
            if bool(valid[y][x]) != tv or (tv and abs(float(disp[y][x]) - d[y + top][x + left]) > 1e-6):
                bad += 1
    assert bad == 0, f"{name}: {bad} pixels differ from {truth_path}"


def stand_in(ds, lists, frames):
    """RAFT-Stereo's KITTI glob and readDispKITTI, standard library only."""
    for s in ("train", "val"):
        root = ds / s
        image1 = sorted(glob.glob(os.path.join(root, "training", "image_2/*_10.png")))
        image2 = sorted(glob.glob(os.path.join(root, "training", "image_3/*_10.png")))
        disps = sorted(glob.glob(os.path.join(root, "training", "disp_occ_0/*_10.png")))
        assert len(image1) == len(image2) == len(disps) == len(frames[s]), (s, len(image1))
        for d in disps:
            w, h, disp, valid = disp_truth(d)
            compare(f"stand-in {s}", disp, valid, lists / "training" / "disp_occ_0" / Path(d).name)
        print(f"  stand-in RAFT KITTI(root={root.name}): {len(disps)} samples, values and masks equal")


def raft_like(name, dataset, lists, expect, sign):
    """`sign`: RAFT-Stereo stores the disparity as flow -d, IGEV as +d."""
    assert len(dataset) == expect, f"{name}: {len(dataset)} samples, expected {expect}"
    for i in range(len(dataset)):
        item = dataset[i]
        paths, flow, valid = item[0], item[-2], item[-1]
        disp = (sign * flow[0]).numpy()
        compare(name, disp, valid.numpy() > 0, lists / "training" / "disp_occ_0" / Path(paths[2]).name)
    print(f"  {name}: {len(dataset)} samples, values and masks equal")


def raft(repo, ds, lists, frames):
    sys.path.insert(0, str(repo))
    from core.stereo_datasets import KITTI  # noqa: E402
    for s in ("train", "val"):
        raft_like(f"RAFT-Stereo KITTI(root={s})", KITTI(None, root=str(ds / s)), lists, len(frames[s]), -1)
    sys.path.remove(str(repo))
    for m in [m for m in sys.modules if m == "core" or m.startswith("core.")]:
        del sys.modules[m]


def igev(repo, ds, lists, frames):
    sys.path.insert(0, str(repo))
    from core.stereo_datasets import StereoDataset  # noqa: E402
    from core.utils import frame_utils  # noqa: E402
    for s in ("train", "val"):
        d = StereoDataset(None, sparse=True, reader=frame_utils.readDispKITTI)
        d.image_list = [[l, l.replace("image_2", "image_3")]
                        for l in sorted(glob.glob(str(ds / s / "training/image_2/*_10.png")))]
        d.disparity_list = [l.replace("image_2", "disp_occ_0") for l, _ in d.image_list]
        raft_like(f"IGEV StereoDataset({s})", d, lists, len(frames[s]), 1)
    sys.path.remove(str(repo))
    for m in [m for m in sys.modules if m == "core" or m.startswith("core.")]:
        del sys.modules[m]


def psmnet(repo, ds, crop, lists, frames):
    sys.path[:0] = [str(repo), str(repo / "dataloader")]
    from dataloader import KITTIloader2015 as ls  # noqa: E402
    from dataloader import KITTILoader as DA  # noqa: E402
    l, r, d, lv, rv, dv = ls.dataloader(str(ds / "train" / "training") + "/")
    assert len(l + lv) == len(frames["train"]), len(l + lv)
    l, r, d, lv, rv, dv = ls.dataloader(str(crop / "val" / "training") + "/")
    loader = DA.myImageFloder(l + lv, r + rv, d + dv, False)
    for i in range(len(loader)):
        _, _, disp = loader[i]
        w, h, _, _ = disp_truth(crop / "val" / "training" / "disp_occ_0" / Path((d + dv)[i]).name)
        compare("PSMNet eval", disp, disp > 0,
                crop / "val" / "training" / "disp_occ_0" / Path((d + dv)[i]).name, h - 368, w - 1232)
    for q in (str(repo), str(repo / "dataloader")):
        sys.path.remove(q)
    for m in [m for m in sys.modules if m.split(".")[0] in ("dataloader", "preprocess", "KITTIloader2015", "KITTILoader")]:
        del sys.modules[m]
    print(f"  PSMNet: {len(frames['train'])} train, eval crop 1232x368 of {len(loader)} val frames equal")


def gwcnet(repo, ds, crop, lists, frames):
    sys.path.insert(0, str(repo))
    import numpy as np  # noqa: E402
    if not hasattr(np.lib, "pad"):
        # GwcNet was written for numpy 1.x, whose np.lib.pad numpy 2 removed: the same function.
        print("  GwcNet: numpy >= 2 has no np.lib.pad; glue np.lib.pad = np.pad (or pin numpy < 2)")
        np.lib.pad = np.pad
    from datasets.kitti_dataset import KITTIDataset  # noqa: E402
    train = KITTIDataset(str(ds) + "/", str(ds / "train.txt"), True)
    assert len(train) == len(frames["train"]), len(train)
    sample = train[0]
    assert sample["disparity"].shape == (256, 512), sample["disparity"].shape
    val = KITTIDataset(str(crop) + "/", str(crop / "val.txt"), False)
    for i in range(len(val)):
        s = val[i]
        disp = s["disparity"][s["top_pad"]:, :s["disparity"].shape[1] - s["right_pad"]]
        compare("GwcNet eval", disp, disp > 0, crop / val.disp_filenames[i])
    print(f"  GwcNet: {len(train)} train (512x256 crops), {len(val)} val padded to 1248x384, equal")


def lacgwcnet(repo, ds, crop, lists, frames):
    """LaC-GwcNet (paper 001's network) has its own PSMNet-style loader, not GwcNet's."""
    sys.path.insert(0, str(repo))
    from dataloader import KITTIloader as kt  # noqa: E402
    l, r, d, lv, rv, dv = kt.kt_loader(str(ds / "train" / "training"))
    assert len(l + lv) == len(frames["train"]), len(l + lv)
    train = kt.myDataset(l + lv, r + rv, d + dv, training=True)
    _, _, disp = train[0]
    assert disp.shape == (256, 512), disp.shape
    l, r, d, lv, rv, dv = kt.kt_loader(str(crop / "val" / "training"))
    val = kt.myDataset(l + lv, r + rv, d + dv, training=False)
    for i in range(len(val)):
        _, _, disp = val[i]
        truth = crop / "val" / "training" / "disp_occ_0" / Path((d + dv)[i]).name
        w, h, _, _ = disp_truth(truth)
        compare("LaC-GwcNet eval", disp, disp > 0, truth, h - 368, w - 1232)
    sys.path.remove(str(repo))
    for m in [m for m in sys.modules if m == "dataloader" or m.startswith("dataloader.")]:
        del sys.modules[m]
    print(f"  LaC-GwcNet: {len(frames['train'])} train (512x256 crops), eval crop 1232x368 of "
          f"{len(val)} val frames equal")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=ROOT / "target" / "release" / "lidarstereo")
    ap.add_argument("--captures", help="a captures folder (or data-samples/orchard) instead of synth")
    ap.add_argument("--rig", help="its rig (default: CAPTURES/rig.json)")
    ap.add_argument("--copies", type=int, default=10, help="captures made by copying (orchard has 1)")
    ap.add_argument("--synth-captures", default="10")
    ap.add_argument("--crop", default="1242x375")
    ap.add_argument("--trainers", default=HERE / "trainers")
    ap.add_argument("--stand-in", action="store_true", help="standard-library RAFT KITTI stand-in only")
    ap.add_argument("--keep", help="build into this folder and keep it")
    ap.add_argument("--reuse", action="store_true", help="with --keep: reuse builds already there")
    args = ap.parse_args()
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="trainer-loaders-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        b = make_builds(args, work)
        frames = check_our_folders(b["folders"], b["lists"])
        check_crop(b["crop"], b["lists"], frames)
        assert frames["val"], "no val frames: give more captures"
        stand_in(b["folders"], b["lists"], frames)
        if args.stand_in:
            return
        t = Path(args.trainers)
        for name, fn, extra in [
            ("RAFT-Stereo", raft, ()),
            ("IGEV/IGEV-Stereo", igev, ()),
            ("PSMNet", psmnet, (b["crop"],)),
            ("GwcNet", gwcnet, (b["crop"],)),
            ("Lac-GwcNet", lacgwcnet, (b["crop"],)),
        ]:
            if not (t / name).is_dir():
                print(f"  {name}: not checked out in {t}, skipped")
                continue
            if fn in (psmnet, gwcnet, lacgwcnet):
                fn(t / name, b["folders"], *extra, b["lists"], frames)
            else:
                fn(t / name, b["folders"], b["lists"], frames)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
