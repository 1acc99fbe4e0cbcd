#!/usr/bin/env python3
"""Reference stereo figures: KITTI devkit rules and Middlebury evaldisp, transcribed to Python.

Rerun (from the repository root):
    pip install numpy
    python3 bench/peers/stereo_reference.py > tests/data/eval/stereo_reference.json

Neither tool can run here (the KITTI devkit needs png++ and the KITTI server layout; evaldisp
needs the Middlebury imageLib), so this script is a line-by-line transcription of the functions
that compute the numbers, keeping their float32 arithmetic:
  - KITTI stereo devkit `io_disp.h` DisparityImage::interpolateBackground() and
    `evaluate_scene_flow.cpp` disparityErrorsOutlier(): d_err = fabs(gt-est) > ABS_THRESH(3.0)
    && fabs(gt-est)/fabs(gt) > REL_THRESH(0.05), the float promoted to double for the
    comparison as C does; invalid is -1 (d >= 0 is valid); counts pooled over images.
  - Middlebury MiddEval3 `evaluate/evaldisp.cpp` evaldisp(): GT INF skipped, prediction INF =
    invalid, scale 1/2/4, clip to [0, scale*maxdisp], optional round, mask==255, err > badthresh,
    serr accumulated in float, avgErr = serr / (n - invalid), percentages float.
Our in-memory convention writes invalid as NaN (null in this JSON); it is mapped to the tools'
own invalid value (-1 / INF) before transcribed code runs.

The lidarstereo-specific figures (EPE, bad-t, the GT cap `gt < max_disp`, masks, per-image
means as GwcNet) are computed with numpy from the same float32 errors and float64 sums.
The Rust test `tests/suite/eval_reference.rs` compares everything to 1e-9 (counts exactly).
"""
import json
import sys

import numpy as np

F = np.float32


# ---------------------------------------------------------------- KITTI devkit transcription
def kitti_interpolate_background(D):
    """io_disp.h interpolateBackground on a float32 array (H, W) with -1 = invalid."""
    D = D.copy()
    H, W = D.shape
    valid = lambda u, v: D[v, u] >= 0
    for v in range(H):
        count = 0
        for u in range(W):
            if valid(u, v):
                if count >= 1:
                    u1, u2 = u - count, u - 1
                    if u1 > 0 and u2 < W - 1:
                        d_ipol = min(D[v, u1 - 1], D[v, u2 + 1])
                        for uc in range(u1, u2 + 1):
                            D[v, uc] = d_ipol
                count = 0
            else:
                count += 1
        for u in range(W):
            if valid(u, v):
                for u2 in range(u):
                    D[v, u2] = D[v, u]
                break
        for u in range(W - 1, -1, -1):
            if valid(u, v):
                for u2 in range(u + 1, W):
                    D[v, u2] = D[v, u]
                break
    for u in range(W):
        for v in range(H):
            if valid(u, v):
                for v2 in range(v):
                    D[v2, u] = D[v, u]
                break
        for v in range(H - 1, -1, -1):
            if valid(u, v):
                for v2 in range(v + 1, H):
                    D[v2, u] = D[v, u]
                break
    return D


def kitti_disparity_errors(D_gt, D_orig, D_ipol):
    """disparityErrorsOutlier (the 'all' counters; no obj_map): errors, pixels, result-only."""
    H, W = D_gt.shape
    n_err = n_pix = n_err_r = n_pix_r = 0
    for u in range(W):
        for v in range(H):
            if D_gt[v, u] >= 0:
                d_gt, d_est = D_gt[v, u], D_ipol[v, u]
                e = F(abs(F(d_gt - d_est)))
                d_err = float(e) > 3.0 and float(F(e / F(abs(d_gt)))) > 0.05
                n_err += d_err
                n_pix += 1
                if D_orig[v, u] >= 0:
                    n_err_r += d_err
                    n_pix_r += 1
    return n_err, n_pix, n_err_r, n_pix_r


# ---------------------------------------------------------------- Middlebury transcription
def evaldisp(disp, gtdisp, mask, badthresh, maxdisp, rounddisp):
    """evaldisp.cpp evaldisp(); disp/gtdisp float32 with INF = unknown; mask uint8 or None."""
    height, width = gtdisp.shape
    height2, width2 = disp.shape
    scale = width // width2
    assert scale in (1, 2, 4) and scale * width2 == width and scale * height2 == height
    n = bad = invalid = 0
    serr = F(0)
    badthresh = F(badthresh)
    for y in range(height):
        for x in range(width):
            gt = gtdisp[y, x]
            if gt == np.inf:
                continue
            d = F(F(scale) * disp[y // scale, x // scale])
            valid = d != np.inf
            if valid:
                maxd = F(scale * maxdisp)
                d = maxd if maxd < d else d
                d = F(0) if F(0) > d else d
            if valid and rounddisp:
                d = F(np.sign(d) * np.floor(abs(d) + F(0.5)))  # C round(): half away from 0
            err = F(abs(F(d - gt)))
            if mask is not None and mask[y, x] != 255:
                continue
            n += 1
            if valid:
                serr = F(serr + err)
                if err > badthresh:
                    bad += 1
            else:
                invalid += 1
    return {
        "n": n, "bad": bad, "invalid": invalid, "serr": float(serr),
        "bad_pct": float(F(100.0 * bad / n)), "invalid_pct": float(F(100.0 * invalid / n)),
        "total_bad_pct": float(F(100.0 * (bad + invalid) / n)),
        "avg_err": float(F(serr / F(n - invalid))),
        "mask_pct": 100.0 * n / (width * height),
    }


# ---------------------------------------------------------------- our figures (numpy)
def counts(pred, gt, mask, max_disp, thresholds, kitti_fill):
    """lidarstereo's per-frame counts: NaN = invalid in both maps."""
    gv = np.isfinite(gt) & (gt > 0)
    if max_disp is not None:
        gv &= gt.astype(np.float64) < max_disp
    if mask is not None:
        gv &= mask
    if kitti_fill:
        orig = np.where(np.isnan(pred), F(-1), pred)
        present = orig >= 0
        est = kitti_interpolate_background(orig)
        scored = gv
    else:
        present = np.isfinite(pred)
        est = pred
        scored = gv & present
    e = np.abs(gt[scored] - est[scored]).astype(F)  # float32 errors
    e64 = e.astype(np.float64)
    ratio = (e / np.abs(gt[scored])).astype(F).astype(np.float64)
    return {
        "gt_valid_px": int(gv.sum()),
        "predicted_px": int((gv & present).sum()),
        "scored_px": int(scored.sum()),
        "abs_err_sum_px": float(np.sum(e64)),
        "sq_err_sum_px2": float(np.sum(e64 * e64)),
        "bad_px": [int((e64 > t).sum()) for t in thresholds],
        "d1_px": int(((e64 > 3.0) & (ratio > 0.05)).sum()),
    }


def summaries(frames):
    def s(c):
        n = c["scored_px"]
        r = lambda x: None if n == 0 else x / n
        return {
            "epe_px": r(c["abs_err_sum_px"]),
            "rmse_px": None if n == 0 else float(np.sqrt(c["sq_err_sum_px2"] / n)),
            "bad": [r(b) for b in c["bad_px"]],
            "d1": r(c["d1_px"]),
            "density": None if c["gt_valid_px"] == 0 else c["predicted_px"] / c["gt_valid_px"],
        }
    tot = {k: sum(c[k] for c in frames) for k in
           ("gt_valid_px", "predicted_px", "scored_px", "abs_err_sum_px", "sq_err_sum_px2", "d1_px")}
    tot["bad_px"] = [sum(c["bad_px"][i] for c in frames) for i in range(len(frames[0]["bad_px"]))]
    per = [s(c) for c in frames]

    def mean(key, i=None):
        vals = [p[key] if i is None else p[key][i] for p in per]
        vals = [v for v in vals if v is not None]
        return None if not vals else float(np.mean(vals))
    per_image = {k: mean(k) for k in ("epe_px", "rmse_px", "d1", "density")}
    per_image["bad"] = [mean("bad", i) for i in range(len(tot["bad_px"]))]
    return {"pooled": s(tot), "per_image": per_image}


def js(a):
    """float32 map → nested lists, NaN/inf → null."""
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in a]


def make_frame(rng, W, H, quantised):
    gt = rng.uniform(0.5, 250.0, size=(H, W)).astype(F)
    if quantised:  # KITTI-like 1/256 px steps: errors land exactly on thresholds
        gt = (np.round(gt * 256) / 256).astype(F)
    gt[rng.random((H, W)) < 0.35] = np.nan
    noise = rng.choice([0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 20.0], size=(H, W))
    noise = noise * rng.choice([-1.0, 1.0], size=(H, W))
    if not quantised:
        noise = noise + rng.normal(0, 0.3, size=(H, W))
    base = np.where(np.isfinite(gt), gt, rng.uniform(1, 200, size=(H, W)).astype(F))
    pred = (base + noise).astype(F)
    if quantised:
        pred = (np.round(pred * 256) / 256).astype(F)
    pred[rng.random((H, W)) < 0.2] = np.nan  # holes
    pred[:, :2][rng.random((H, 2)) < 0.5] = np.nan  # leading runs
    pred[:, -3:][rng.random((H, 3)) < 0.5] = np.nan  # trailing runs
    pred[int(rng.integers(1, H - 1)), :] = np.nan  # an empty interior row: the devkit leaves -1
    pred[0, :] = np.nan  # an empty top row: filled from below
    pred[rng.random((H, W)) < 0.02] = F(-1.5)  # negative: the devkit's "invalid"
    mask = rng.random((H, W)) < 0.8
    return pred, gt, mask


def main():
    rng = np.random.default_rng(2024)
    W, H = 32, 20
    frames = [make_frame(rng, W, H, quantised=(i % 2 == 0)) for i in range(4)]
    thresholds = [0.5, 1.0, 2.0, 3.0, 4.0]
    configs = [
        {"name": "kitti_devkit", "max_disp_px": None, "kitti_fill": True, "use_mask": False},
        {"name": "kitti_result_only", "max_disp_px": None, "kitti_fill": False, "use_mask": False},
        {"name": "trainer_cap_mask", "max_disp_px": 192.0, "kitti_fill": False, "use_mask": True},
        {"name": "fill_cap_mask", "max_disp_px": 192.0, "kitti_fill": True, "use_mask": True},
    ]
    out_configs = []
    for cfg in configs:
        per_frame = [counts(p, g, m if cfg["use_mask"] else None, cfg["max_disp_px"], thresholds,
                            cfg["kitti_fill"]) for p, g, m in frames]
        out_configs.append({**cfg, "thresholds_px": thresholds, "per_frame": per_frame,
                            "summary": summaries(per_frame)})

    # The devkit's own D1-all, D1-all(result), density, pooled over the frames.
    dk = [0, 0, 0, 0]
    filled = []
    for p, g, _ in frames:
        orig = np.where(np.isnan(p), F(-1), p)
        gtk = np.where(np.isnan(g), F(-1), g)
        ipol = kitti_interpolate_background(orig)
        filled.append(js(np.where(ipol < 0, np.nan, ipol)))  # unfilled → NaN
        for i, v in enumerate(kitti_disparity_errors(gtk, orig, ipol)):
            dk[i] += v
    devkit = {"d1_all": dk[0] / dk[1], "d1_all_result": dk[2] / dk[3], "density": dk[3] / dk[1],
              "num_errors_all": dk[0], "num_pixels_all": dk[1],
              "num_errors_all_result": dk[2], "num_pixels_all_result": dk[3]}

    # Middlebury evaldisp: same frames with INF for unknown; plus a half-resolution prediction.
    midd = []
    for i, (p, g, m) in enumerate(frames):
        pi = np.where(np.isnan(p), F(np.inf), p)
        gi = np.where(np.isnan(g), F(np.inf), g)
        m8 = np.where(m, 255, 128).astype(np.uint8)
        for badthresh, maxdisp, rounddisp, use_mask in [(2.0, 99999, 0, False), (1.0, 100, 1, True),
                                                          (0.5, 192, 0, True)]:
            midd.append({"frame": i, "scale": 1, "badthresh": badthresh, "maxdisp": maxdisp,
                         "rounddisp": bool(rounddisp), "use_mask": use_mask,
                         "result": evaldisp(pi, gi, m8 if use_mask else None, badthresh, maxdisp,
                                            rounddisp)})
    half = np.where(np.isnan(frames[0][0][::2, ::2] / 2), F(np.inf), (frames[0][0][::2, ::2] / 2).astype(F))
    gi = np.where(np.isnan(frames[0][1]), F(np.inf), frames[0][1])
    midd_half = {"pred_half": js(np.where(np.isinf(half), np.nan, half)), "badthresh": 2.0,
                 "maxdisp": 99999, "rounddisp": False,
                 "result": evaldisp(half, gi, None, 2.0, 99999, 0)}

    out = {
        "generator": "bench/peers/stereo_reference.py (transcription of the KITTI devkit and "
                     "Middlebury evaldisp, float32 arithmetic kept)",
        "command": "python3 bench/peers/stereo_reference.py > tests/data/eval/stereo_reference.json",
        "numpy": np.__version__,
        "width": W, "height": H,
        "frames": [{"pred": js(p), "gt": js(g), "mask": m.astype(int).tolist()} for p, g, m in frames],
        "configs": out_configs,
        "devkit": devkit,
        "devkit_filled": filled,
        "middlebury": midd,
        "middlebury_half": midd_half,
    }
    json.dump(out, sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
