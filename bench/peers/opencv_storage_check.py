#!/usr/bin/env python3
"""OpenCV FileStorage and ROS camera_info peers for src/io/opencv_*.rs and src/io/ros_*.rs.

Setup: pip install opencv-python-headless==4.10.0.84 numpy

  python3 bench/peers/opencv_storage_check.py fixtures
      Regenerates tests/data/opencv/* with cv2.FileStorage and tests/data/ros/* in the byte format
      of ROS camera_calibration's ost.yaml (image_pipeline calibrator.py `yaml()`), from one
      realistic stereo calibration (cv2.stereoRectify gives R1 R2 P1 P2 Q).
  python3 bench/peers/opencv_storage_check.py check
      Runs `cargo run --release --example opencv_ros_export` (our readers and writers), reads the
      files it wrote with cv2.FileStorage (and PyYAML-free plain parsing for ROS), prints the
      largest difference against the calibration above, and compares our YAML byte for byte
      with what cv2.FileStorage writes for the same keys.
"""
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OCV = os.path.join(ROOT, "tests", "data", "opencv")
ROS = os.path.join(ROOT, "tests", "data", "ros")

# A ZED-2i-like 1920x1080 stereo rig; T in millimetres, as stereoCalibrate returns it when the
# board's square size is given in mm.
SIZE = (1920, 1080)
M1 = np.array([[1059.2173, 0.0, 968.3315], [0.0, 1058.9642, 541.7208], [0.0, 0.0, 1.0]])
M2 = np.array([[1061.0427, 0.0, 955.1804], [0.0, 1060.5519, 538.2946], [0.0, 0.0, 1.0]])
D1 = np.array([[-0.0431228, 0.0127512, 0.000213, -0.000341, -0.0062117]])
D2 = np.array([[-0.0418812, 0.0119634, -0.000127, 0.000219, -0.0058346]])
R = cv2.Rodrigues(np.array([0.0021, -0.0043, 0.0007]))[0]
T_MM = np.array([[-119.934], [0.142], [-0.387]])


def rectify():
    return cv2.stereoRectify(M1, D1, M2, D2, SIZE, R, T_MM, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)


def write_fs(path, items, comment=None):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    for k, v in items:
        if k == "#":
            fs.writeComment(v)
        else:
            fs.write(k, v)
    fs.release()


def ros_yaml(name, d, k, r, p, size, model):
    # Byte format of image_pipeline camera_calibration calibrator.py `yaml()` (ost.yaml).
    def format_mat(x, precision):
        return "[%s]" % (
            np.array2string(x, precision=precision, suppress_small=True, separator=", ")
            .replace("[", "").replace("]", "").replace("\n", "\n        "))
    return "\n".join([
        "image_width: %d" % size[0], "image_height: %d" % size[1], "camera_name: " + name,
        "camera_matrix:", "  rows: 3", "  cols: 3", "  data: " + format_mat(k, 5),
        "distortion_model: " + model, "distortion_coefficients:", "  rows: 1",
        "  cols: %d" % d.size, "  data: [%s]" % ", ".join("%8f" % x for x in d.flat),
        "rectification_matrix:", "  rows: 3", "  cols: 3", "  data: " + format_mat(r, 8),
        "projection_matrix:", "  rows: 3", "  cols: 4", "  data: " + format_mat(p, 5), ""])


def fixtures():
    R1, R2, P1, P2, Q, _, _ = rectify()
    os.makedirs(OCV, exist_ok=True)
    os.makedirs(ROS, exist_ok=True)
    # OpenCV samples/cpp/stereo_calib.cpp writes exactly these two files (no image size).
    write_fs(os.path.join(OCV, "stereo_calib_intrinsics.yml"),
             [("M1", M1), ("D1", D1), ("M2", M2), ("D2", D2)])
    write_fs(os.path.join(OCV, "stereo_calib_extrinsics.yml"),
             [("R", R), ("T", T_MM), ("R1", R1), ("R2", R2), ("P1", P1), ("P2", P2), ("Q", Q)])
    full = [("image_width", SIZE[0]), ("image_height", SIZE[1]), ("M1", M1), ("D1", D1),
            ("M2", M2), ("D2", D2), ("R", R), ("T", T_MM), ("R1", R1), ("R2", R2),
            ("P1", P1), ("P2", P2), ("Q", Q)]
    write_fs(os.path.join(OCV, "stereo_full_mm.yml"), full)
    write_fs(os.path.join(OCV, "stereo_full_mm.xml"), full)
    # samples/cpp/tutorial_code/calib3d/camera_calibration writes a single camera like this.
    rng = np.random.default_rng(7)
    write_fs(os.path.join(OCV, "mono_calibration.yml"), [
        ("calibration_time", "Tue 14 May 2024 10:21:07 CEST"), ("nr_of_frames", 3),
        ("image_width", SIZE[0]), ("image_height", SIZE[1]), ("board_width", 9),
        ("board_height", 6), ("square_size", 25.0), ("marker_size", 15.0),
        ("#", "flags: +fix_principal_point +zero_tangent_dist"), ("flags", 12),
        ("fisheye_model", 0), ("camera_matrix", M1), ("distortion_coefficients", D1.T),
        ("avg_reprojection_error", 0.2143), ("per_view_reprojection_errors",
                                             np.array([[0.21], [0.19], [0.23]], np.float32)),
        ("#", "a set of 6-tuples (rotation vector + translation vector) for each view"),
        ("extrinsic_parameters", rng.normal(size=(3, 6))),
        ("image_points", rng.uniform(0, 1000, size=(3, 4, 2)).astype(np.float32)),
    ])
    write_fs(os.path.join(OCV, "mono_fisheye.yml"), [
        ("image_width", 1280), ("image_height", 800), ("fisheye_model", 1),
        ("camera_matrix", np.array([[420.5, 0.0, 641.2], [0.0, 420.1, 399.8], [0.0, 0.0, 1.0]])),
        ("distortion_coefficients", np.array([[0.0123], [-0.0045], [0.00071], [-0.00012]])),
    ])
    write_fs(os.path.join(OCV, "mono_rational.yml"), [
        ("image_width", SIZE[0]), ("image_height", SIZE[1]), ("camera_matrix", M1),
        ("distortion_coefficients",
         np.array([[0.21, -0.043, 0.0002, -0.0003, 0.0011, 0.55, -0.061, 0.0042]])),
    ])
    # Reference for the writer's byte format: every kind of value our writer emits.
    write_fs(os.path.join(OCV, "writer_reference.yml"), [
        ("image_width", 1920), ("negative", -5), ("name", "left camera"),
        ("needs_quotes", "2d"), ("time", "Mon Jan  1 10:00:00 2024"), ("empty", ""),
        ("distortion_model", "fisheye"), ("real", 0.1), ("whole_real", 3.0),
        ("M1", M1), ("T", T_MM), ("Q", Q),
        ("long", np.arange(30, dtype=np.float64).reshape(3, 10) * 1.1 - 7.0),
        ("special", np.array([[np.nan, np.inf, -np.inf, -0.0, 1e20, 2147483648.0,
                               -2147483648.0, 5e-324, 1e-300, 123456789012.0]])),
    ])
    # ROS camera_calibration (stereo) output: left.yaml / right.yaml as in ost.yaml. ROS
    # calibrates with the square size in metres, so P2's last column is in metres.
    P2 = P2.copy()
    P2[:, 3] /= 1000.0
    with open(os.path.join(ROS, "left.yaml"), "w") as f:
        f.write(ros_yaml("narrow_stereo/left", D1, M1, R1, P1, SIZE, "plumb_bob"))
    with open(os.path.join(ROS, "right.yaml"), "w") as f:
        f.write(ros_yaml("narrow_stereo/right", D2, M2, R2, P2, SIZE, "plumb_bob"))
    # Old camera_calibration_parsers (ROS 1, before yaml-cpp) wrote camera_info with cvWrite.
    write_fs(os.path.join(ROS, "legacy_opencv_format.yml"), [
        ("save_time", "Thu Jan  9 14:02:11 2014\n"), ("image_width", SIZE[0]),
        ("image_height", SIZE[1]), ("camera_name", "camera"), ("camera_matrix", M1),
        ("distortion_coefficients", D1), ("rectification_matrix", np.eye(3)),
        ("projection_matrix", np.hstack([M1, np.zeros((3, 1))])),
    ])
    print("fixtures written under", OCV, "and", ROS)


def read_fs(path):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise SystemExit("cv2 cannot open " + path)
    return fs


def read_ros(path):
    # camera_info files are plain YAML; read the data lists without PyYAML.
    import re
    text = open(path).read()
    out = {}
    for key in ["camera_matrix", "distortion_coefficients", "rectification_matrix",
                "projection_matrix"]:
        m = re.search(key + r":\s*\n\s*rows:\s*(\d+)\s*\n\s*cols:\s*(\d+)\s*\n\s*data:\s*\[([^\]]*)\]", text)
        rows, cols = int(m.group(1)), int(m.group(2))
        out[key] = np.array([float(x) for x in m.group(3).split(",")]).reshape(rows, cols)
    return out


def check():
    R1, R2, P1, P2, Q, _, _ = rectify()
    out = tempfile.mkdtemp(prefix="lidarstereo-opencv-")
    subprocess.run(["cargo", "run", "--release", "--quiet", "--example", "opencv_ros_export", "--",
                    os.path.join(OCV, "stereo_full_mm.yml"), out], cwd=ROOT, check=True)
    truth = {"M1": M1, "D1": D1, "M2": M2, "D2": D2, "R": R, "T": T_MM / 1000.0,
             "R1": R1, "R2": R2, "P1": P1, "P2": P2, "Q": Q}
    # Our P2 and Q are in metres: the file's mm scale the translation column and Q's last row.
    truth["P2"] = P2.copy()
    truth["P2"][:, 3] /= 1000.0
    truth["Q"] = Q.copy()
    truth["Q"][3, :] *= 1000.0
    ours = os.path.join(out, "rig_opencv.yml")
    fs = read_fs(ours)
    worst = 0.0
    for k, v in truth.items():
        m = fs.getNode(k).mat()
        rel = np.abs(m - v).max() / max(np.abs(v).max(), 1e-300)
        worst = max(worst, rel)
        print("%-3s max |ours - cv2| = %.3e (relative %.3e)" % (k, np.abs(m - v).max(), rel))
    print("image size read by cv2:", int(fs.getNode("image_width").real()),
          int(fs.getNode("image_height").real()))
    print("OpenCV YAML: worst relative difference %.3e" % worst)
    # Byte-for-byte: cv2 rewrites the keys it read from our file, in the same order.
    again = os.path.join(out, "cv2_rewrite.yml")
    fs2 = cv2.FileStorage(again, cv2.FILE_STORAGE_WRITE)
    root = fs.root()
    for k in root.keys():
        n = root.getNode(k)
        if n.isInt():
            fs2.write(k, int(n.real()))
        elif n.isReal():
            fs2.write(k, n.real())
        elif n.isString():
            fs2.write(k, n.string())
        else:
            fs2.write(k, n.mat())
    fs2.release()
    same = open(ours, "rb").read() == open(again, "rb").read()
    print("our YAML is byte-identical to cv2.FileStorage's for the same values:", same)
    # ROS pair written by us from the same rig.
    rworst = 0.0
    for side, (k, d, r, p) in {"left": (M1, D1, R1, truth["P1"]),
                               "right": (M2, D2, R2, truth["P2"])}.items():
        got = read_ros(os.path.join(out, "%s.yaml" % side))
        for key, v in [("camera_matrix", k), ("distortion_coefficients", d),
                       ("rectification_matrix", r), ("projection_matrix", p)]:
            rel = np.abs(got[key] - v).max() / np.abs(v).max()
            rworst = max(rworst, rel)
    print("ROS camera_info pair: worst relative difference %.3e" % rworst)
    try:  # ROS's Python tools load camera_info with PyYAML (YAML 1.1): numbers must stay floats.
        import yaml
        for side in ("left", "right"):
            doc = yaml.safe_load(open(os.path.join(out, "%s.yaml" % side)))
            floats = all(isinstance(x, float) for k in ["camera_matrix", "distortion_coefficients",
                                                         "rectification_matrix", "projection_matrix"]
                         for x in doc[k]["data"])
            print("PyYAML reads %s.yaml with every matrix value a float: %s" % (side, floats))
            if not floats:
                sys.exit(1)
    except ImportError:
        print("PyYAML not installed: skipped its check")
    if worst > 1e-12 or rworst > 1e-12 or not same:
        sys.exit(1)


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] not in ("fixtures", "check"):
        raise SystemExit(__doc__)
    fixtures() if sys.argv[1] == "fixtures" else check()
