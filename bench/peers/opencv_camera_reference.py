#!/usr/bin/env python3
"""OpenCV reference values for the `camera` module (tests/suite/camera_opencv.rs reads them).

Rerun (from the repository root):

    pip install opencv-python-headless==4.10.0.84 numpy
    python3 bench/peers/opencv_camera_reference.py > tests/data/opencv_camera_reference.json

For five rigs (the paper's ZED 2i rig, a strongly distorted Brown-Conrady rig, the same with the
rational model, a vertical rig, a fisheye rig) it records, with cv2:
  * projections of a fixed set of 3D points (cv2.projectPoints / cv2.fisheye.projectPoints);
  * stereoRectify outputs (R1 R2 P1 P2 Q and the valid ROIs) for several alpha values and a new
    image size (cv2.fisheye.stereoRectify with balance / fov_scale for the fisheye rig);
  * initUndistortRectifyMap (CV_32FC1) sampled at a grid of pixels (never the whole map);
  * undistortPoints with OpenCV's default criteria, with R/P, and converged
    (undistortPointsIter with a tight criterion) for the pinhole models.
and a small cv2.remap(INTER_LINEAR, BORDER_CONSTANT) case on synthetic images.

Values are written with repr() of float64, so the JSON holds them exactly.
"""

import json
import sys

import cv2
import numpy as np

CMD = "python3 bench/peers/opencv_camera_reference.py > tests/data/opencv_camera_reference.json"


def nearest_rotation(m):
    u, _, vt = np.linalg.svd(np.asarray(m, dtype=np.float64))
    r = u @ vt
    if np.linalg.det(r) < 0:
        raise ValueError("reflection")
    return r


def rodrigues(rx, ry, rz):
    r, _ = cv2.Rodrigues(np.array([rx, ry, rz], dtype=np.float64))
    return r


def kmat(fx, fy, cx, cy):
    return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)


def mat(a):
    return [[float(v) for v in row] for row in np.asarray(a, dtype=np.float64).reshape(np.asarray(a).shape[0], -1)]


def vec(a):
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def rigs():
    out = []
    # (a) Paper 001's ZED 2i rig (calib/zed2i-mid70.json), zero distortion.
    r_printed = [[1, 0.000473, -0.003134], [-0.000487, 1, -0.004598], [0.003132, 0.004600, 1]]
    out.append(dict(
        name="paper_zed2i", model="brown-conrady", width=1280, height=720,
        left=dict(K=kmat(518.843, 614.084, 540.017, 359.271), D=[0.0] * 5),
        right=dict(K=kmat(518.767, 615.583, 541.496, 363.337), D=[0.0] * 5),
        R_printed=r_printed, R=nearest_rotation(r_printed),
        T=[-0.119671, 0.003842, 0.002025]))
    # (b) Strong Brown-Conrady distortion, a few degrees between the cameras, 0.12 m baseline.
    strong_l = [-0.35, 0.15, 1e-3, -5e-4, -0.03]
    strong_r = [-0.33, 0.13, -8e-4, 6e-4, -0.025]
    r_strong = rodrigues(0.02, -0.035, 0.015)
    out.append(dict(
        name="strong_brown_conrady", model="brown-conrady", width=1280, height=720,
        left=dict(K=kmat(905.0, 903.5, 641.2, 362.7), D=strong_l),
        right=dict(K=kmat(898.4, 899.9, 633.8, 355.1), D=strong_r),
        R=r_strong, T=[-0.12, 0.0021, -0.0013]))
    # (c) The same with the rational model (k4..k6).
    out.append(dict(
        name="strong_rational", model="rational", width=1280, height=720,
        left=dict(K=kmat(905.0, 903.5, 641.2, 362.7), D=strong_l + [0.04, -0.02, 0.006]),
        right=dict(K=kmat(898.4, 899.9, 633.8, 355.1), D=strong_r + [0.03, -0.015, 0.004]),
        R=r_strong, T=[-0.12, 0.0021, -0.0013]))
    # (d) A vertical rig (baseline along y) with strong distortion.
    out.append(dict(
        name="vertical_brown_conrady", model="brown-conrady", width=1280, height=720,
        left=dict(K=kmat(905.0, 903.5, 641.2, 362.7), D=strong_l),
        right=dict(K=kmat(898.4, 899.9, 633.8, 355.1), D=strong_r),
        R=rodrigues(-0.01, 0.02, 0.03), T=[0.004, -0.12, 0.0025]))
    # (e) Fisheye (Kannala-Brandt) rig.
    out.append(dict(
        name="fisheye", model="fisheye", width=1280, height=720,
        left=dict(K=kmat(420.5, 419.8, 642.3, 358.9), D=[0.045, -0.012, 0.0031, -0.0006]),
        right=dict(K=kmat(418.1, 418.6, 636.7, 362.4), D=[0.041, -0.010, 0.0024, -0.0004]),
        R=rodrigues(0.015, -0.03, 0.01), T=[-0.12, 0.0015, 0.0008]))
    return out


def object_points(fisheye):
    pts = []
    if fisheye:
        # Directions up to ~80 degrees off axis, at three ranges.
        for theta_deg in [0.0, 5.0, 20.0, 40.0, 60.0, 75.0, 80.0]:
            for phi_deg in [0.0, 37.0, 110.0, 200.0, 290.0]:
                for rng in [0.7, 3.0, 25.0]:
                    t, p = np.radians(theta_deg), np.radians(phi_deg)
                    pts.append([rng * np.sin(t) * np.cos(p), rng * np.sin(t) * np.sin(p), rng * np.cos(t)])
    else:
        for x in np.linspace(-0.6, 0.6, 7):
            for y in np.linspace(-0.35, 0.35, 5):
                for z in [0.8, 3.0, 20.0]:
                    pts.append([x * z, y * z, z])
    return np.array(pts, dtype=np.float64)


def pixel_grid(w, h, nx, ny):
    xs = np.linspace(0, w - 1, nx)
    ys = np.linspace(0, h - 1, ny)
    return np.array([[x, y] for y in ys for x in xs], dtype=np.float64)


def roi(r):
    return [int(v) for v in r]


def sample_map(mx, my, pix):
    out = []
    for x, y in pix:
        xi, yi = int(x), int(y)
        out.append([xi, yi, float(mx[yi, xi]), float(my[yi, xi])])
    return out


def pinhole_rig(rig):
    w, h = rig["width"], rig["height"]
    K1, K2 = rig["left"]["K"], rig["right"]["K"]
    D1, D2 = np.array(rig["left"]["D"]), np.array(rig["right"]["D"])
    R, T = np.asarray(rig["R"]), np.array(rig["T"], dtype=np.float64).reshape(3, 1)
    res = {}
    pts = object_points(False)
    res["points_cam"] = mat(pts)
    for side, K, D in [("left", K1, D1), ("right", K2, D2)]:
        uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
        res[f"project_{side}"] = mat(uv.reshape(-1, 2))
    cases = []
    for alpha, new_size in [(0.0, None), (1.0, None), (-1.0, None), (0.5, None), (0.0, (960, 540)),
                            (1.0, (1600, 900)), (-1.0, (640, 480))]:
        R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
            K1, D1, K2, D2, (w, h), R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=alpha,
            newImageSize=new_size if new_size else (0, 0))
        size = new_size if new_size else (w, h)
        case = dict(alpha=alpha, new_size=list(new_size) if new_size else None,
                    R1=mat(R1), R2=mat(R2), P1=mat(P1), P2=mat(P2), Q=mat(Q),
                    roi1=roi(roi1), roi2=roi(roi2))
        if alpha in (0.0, 1.0) and new_size in (None, (960, 540)):
            pix = pixel_grid(size[0], size[1], 13, 8)
            for side, K, D, Rr, P in [("left", K1, D1, R1, P1), ("right", K2, D2, R2, P2)]:
                mx, my = cv2.initUndistortRectifyMap(K, D, Rr, P, size, cv2.CV_32FC1)
                case[f"map_{side}"] = sample_map(mx, my, pix)
        cases.append(case)
    res["stereo_rectify"] = cases
    # undistortPoints: OpenCV's default (5 fixed-point iterations), with R1/P1, and converged.
    pix = pixel_grid(w, h, 13, 8)
    res["undistort_pixels"] = mat(pix)
    R1, R2, P1, P2 = [np.asarray(v) for v in (cases[0]["R1"], cases[0]["R2"], cases[0]["P1"], cases[0]["P2"])]
    for side, K, D, Rr, P in [("left", K1, D1, R1, P1), ("right", K2, D2, R2, P2)]:
        src = pix.reshape(-1, 1, 2)
        res[f"undistort_default_{side}"] = mat(cv2.undistortPoints(src, K, D).reshape(-1, 2))
        res[f"undistort_rp_{side}"] = mat(cv2.undistortPoints(src, K, D, R=Rr, P=P).reshape(-1, 2))
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-13)
        conv = cv2.undistortPointsIter(src, K, D, None, None, crit).reshape(-1, 2)
        res[f"undistort_converged_{side}"] = mat(conv)
    return res


def fisheye_rig(rig):
    w, h = rig["width"], rig["height"]
    K1, K2 = rig["left"]["K"], rig["right"]["K"]
    D1, D2 = np.array(rig["left"]["D"]).reshape(4, 1), np.array(rig["right"]["D"]).reshape(4, 1)
    R, T = np.asarray(rig["R"]), np.array(rig["T"], dtype=np.float64).reshape(3, 1)
    res = {}
    pts = object_points(True)
    res["points_cam"] = mat(pts)
    for side, K, D in [("left", K1, D1), ("right", K2, D2)]:
        uv, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
        res[f"project_{side}"] = mat(uv.reshape(-1, 2))
    cases = []
    for balance, fov_scale, new_size in [(0.0, 1.0, None), (1.0, 1.0, None), (0.5, 1.2, None),
                                         (0.0, 1.0, (960, 540))]:
        R1, R2, P1, P2, Q = cv2.fisheye.stereoRectify(
            K1, D1, K2, D2, (w, h), R, T, flags=cv2.CALIB_ZERO_DISPARITY,
            newImageSize=new_size if new_size else (0, 0), balance=balance, fov_scale=fov_scale)
        size = new_size if new_size else (w, h)
        case = dict(balance=balance, fov_scale=fov_scale, new_size=list(new_size) if new_size else None,
                    R1=mat(R1), R2=mat(R2), P1=mat(P1), P2=mat(P2), Q=mat(Q))
        if fov_scale == 1.0:
            pix = pixel_grid(size[0], size[1], 13, 8)
            for side, K, D, Rr, P in [("left", K1, D1, R1, P1), ("right", K2, D2, R2, P2)]:
                mx, my = cv2.fisheye.initUndistortRectifyMap(K, D, Rr, P, size, cv2.CV_32FC1)
                case[f"map_{side}"] = sample_map(mx, my, pix)
        cases.append(case)
    res["stereo_rectify"] = cases
    pix = pixel_grid(w, h, 13, 8)
    res["undistort_pixels"] = mat(pix)
    R1, R2, P1, P2 = [np.asarray(v) for v in (cases[0]["R1"], cases[0]["R2"], cases[0]["P1"], cases[0]["P2"])]
    for side, K, D, Rr, P in [("left", K1, D1, R1, P1), ("right", K2, D2, R2, P2)]:
        src = pix.reshape(-1, 1, 2)
        res[f"undistort_default_{side}"] = mat(cv2.fisheye.undistortPoints(src, K, D).reshape(-1, 2))
        res[f"undistort_rp_{side}"] = mat(cv2.fisheye.undistortPoints(src, K, D, R=Rr, P=P).reshape(-1, 2))
    return res


def remap_case():
    """cv2.remap on small synthetic images; the maps are stored so both sides use the same f32s."""
    sw, sh = 23, 17
    ys, xs = np.mgrid[0:sh, 0:sw]
    gray = ((xs * 37 + ys * 91 + (xs * ys) % 29) % 256).astype(np.uint8)
    rgb = np.stack([gray, ((xs * 53 + ys * 17) % 256).astype(np.uint8),
                    ((255 - xs * 11 + ys * 7) % 256).astype(np.uint8)], axis=-1)
    flt = (gray.astype(np.float32) / np.float32(7.0)).astype(np.float32)
    dw, dh = 31, 21
    rng = np.random.default_rng(20240601)
    mx = rng.uniform(-2.5, sw + 1.5, size=(dh, dw)).astype(np.float32)
    my = rng.uniform(-2.5, sh + 1.5, size=(dh, dw)).astype(np.float32)
    # A few exact half-steps of 1/32 px to exercise the rounding of map coordinates.
    mx[0, :8] = np.float32(3.0) + np.arange(8, dtype=np.float32) / np.float32(64.0)
    my[0, :8] = np.float32(4.0) + np.arange(8, dtype=np.float32) / np.float32(64.0)
    out = dict(src_width=sw, src_height=sh, dst_width=dw, dst_height=dh,
               gray_formula="(x*37 + y*91 + (x*y) % 29) % 256",
               rgb_formula=["gray", "(x*53 + y*17) % 256", "(255 - x*11 + y*7) mod 256"],
               float_formula="gray as f32 / 7.0 (f32)",
               map_x=[float(v) for v in mx.ravel()], map_y=[float(v) for v in my.ravel()])
    out["gray"] = [int(v) for v in cv2.remap(gray, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).ravel()]
    out["rgb"] = [int(v) for v in cv2.remap(rgb, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).ravel()]
    out["float"] = [float(v) for v in cv2.remap(flt, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).ravel()]
    return out


def dumps(v, depth=0):
    """JSON with objects expanded to depth 3 and every array on one line."""
    if isinstance(v, dict) and depth < 3:
        pad = " " * (depth + 1)
        items = [f"{pad}{json.dumps(k)}: {dumps(x, depth + 1)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
    if isinstance(v, list) and depth < 2 and v and isinstance(v[0], dict):
        pad = " " * (depth + 1)
        return "[\n" + ",\n".join(pad + dumps(x, depth + 1) for x in v) + "\n" + " " * depth + "]"
    return json.dumps(v, separators=(",", ":"))


def main():
    doc = dict(schema="lidarstereo/opencv-camera-reference/v1", cv2_version=cv2.__version__,
               numpy_version=np.__version__, command=CMD, rigs=[])
    for rig in rigs():
        entry = dict(name=rig["name"], model=rig["model"], width=rig["width"], height=rig["height"],
                     left=dict(K=mat(rig["left"]["K"]), D=vec(rig["left"]["D"])),
                     right=dict(K=mat(rig["right"]["K"]), D=vec(rig["right"]["D"])),
                     R=mat(rig["R"]), T=vec(rig["T"]))
        if "R_printed" in rig:
            entry["R_printed"] = mat(rig["R_printed"])
        entry.update(fisheye_rig(rig) if rig["model"] == "fisheye" else pinhole_rig(rig))
        doc["rigs"].append(entry)
    doc["remap"] = remap_case()
    # One rig quantity per line keeps diffs readable without bloating the file.
    sys.stdout.write(dumps(doc))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
