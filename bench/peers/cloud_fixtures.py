#!/usr/bin/env python3
# Point cloud fixtures written independently of lidarstereo, and a check that peers read ours.
#
#   pip install numpy python-lzf==0.2.6 open3d-cpu==0.20.0   # open3d needs libusb-1.0-0 (apt)
#   python3 bench/peers/cloud_fixtures.py make    # rewrites tests/data/cloud/{pcl,o3d}_*
#   python3 bench/peers/cloud_fixtures.py check   # Open3D + liblzf read tests/data/cloud/ours_*
#
# `make` writes files the way PCL 1.14's pcd_io.cpp does (generateHeaderBinary's `_` padding
# fields, binary_compressed as u32 compressed size, u32 uncompressed size, then liblzf data of
# the non-padding fields stored field-major), the way common LiDAR drivers lay out their points,
# and with Open3D 0.20's own writers. Point i of every fixture has
#   x = 0.5 i - 1.25, y = 0.25 i + 2, z = -0.125 i, intensity = 10 i + 0.5,
#   ring = i % 4, time = i / 1024 s (t / offset_time: 1000 i ns),
# which tests/suite/cloud_formats.rs recomputes. `check` verifies that Open3D reads the files our
# writer produced (committed as ours_*) with the values our tests put in them, and that liblzf
# decompresses our binary_compressed payload.
import os
import struct
import sys

import lzf
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "tests", "data", "cloud")
N = 7


def x(i): return 0.5 * i - 1.25
def y(i): return 0.25 * i + 2.0
def z(i): return -0.125 * i
def inten(i): return 10.0 * i + 0.5
def ring(i): return i % 4
def time_s(i): return i / 1024.0
def time_ns(i): return 1000 * i


def pcd_header(fields, sizes, types, counts, width, height, data):
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            f"FIELDS {' '.join(fields)}\nSIZE {' '.join(map(str, sizes))}\n"
            f"TYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n"
            f"POINTS {width * height}\nDATA {data}\n").encode()


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)


def compressed_body(planes):
    raw = b"".join(planes)
    c = lzf.compress(raw, 2 * len(raw) + 64)
    return struct.pack("<II", len(c), len(raw)) + c


def make_pcl():
    # pcl::PointXYZI: x y z, 4 pad, intensity, 12 pad (32 bytes), padding bytes left dirty.
    rec = b"".join(struct.pack("<fff", x(i), y(i), z(i)) + b"\xab" * 4 +
                   struct.pack("<f", inten(i)) + b"\xcd" * 12 for i in range(N))
    write("pcl_xyzi_binary.pcd",
          pcd_header("x y z _ intensity _".split(), [4, 4, 4, 1, 4, 1], list("FFFUFU"),
                     [1, 1, 1, 4, 1, 12], N, 1, "binary") + rec)
    planes = [b"".join(struct.pack("<f", f(i)) for i in range(N)) for f in (x, y, z, inten)]
    write("pcl_xyzi_binary_compressed.pcd",
          pcd_header("x y z intensity".split(), [4] * 4, list("FFFF"), [1] * 4, N, 1,
                     "binary_compressed") + compressed_body(planes))
    # PCL's ascii writer: precision 8, values separated by spaces.
    lines = "".join(" ".join("%.8g" % f(i) for f in (x, y, z, inten)) + "\n" for i in range(N))
    write("pcl_xyzi_ascii.pcd",
          pcd_header("x y z intensity".split(), [4] * 4, list("FFFF"), [1] * 4, N, 1,
                     "ascii") + lines.encode())
    # velodyne_pointcloud::PointXYZIRT: x y z _4 intensity ring(u16) _2 time(f32) _4 -> 32 bytes.
    rec = b"".join(struct.pack("<fff", x(i), y(i), z(i)) + b"\0" * 4 +
                   struct.pack("<fH", inten(i), ring(i)) + b"\0" * 2 +
                   struct.pack("<f", time_s(i)) + b"\0" * 4 for i in range(N))
    write("pcl_velodyne_binary.pcd",
          pcd_header("x y z _ intensity ring _ time _".split(), [4, 4, 4, 1, 4, 2, 1, 4, 1],
                     list("FFFUFUUFU"), [1, 1, 1, 4, 1, 1, 2, 1, 4], N, 1, "binary") + rec)
    # ouster_ros legacy PointOS: x y z _4 intensity(f32) t(u32 ns) reflectivity(u16) ring(u8) _1
    # ambient(u16) _2 range(u32) _12 -> 48 bytes.
    rec = b"".join(struct.pack("<fff", x(i), y(i), z(i)) + b"\0" * 4 +
                   struct.pack("<fIHB", inten(i), time_ns(i), 7 * i, ring(i)) + b"\0" +
                   struct.pack("<H", 3) + b"\0" * 2 + struct.pack("<I", 1000 + i) + b"\0" * 12
                   for i in range(N))
    write("pcl_ouster_binary.pcd",
          pcd_header("x y z _ intensity t reflectivity ring _ ambient _ range _".split(),
                     [4, 4, 4, 1, 4, 4, 2, 1, 1, 2, 1, 4, 1], list("FFFUFUUUUUUUU"),
                     [1, 1, 1, 4, 1, 1, 1, 1, 1, 1, 2, 1, 12], N, 1, "binary") + rec)
    # livox_ros_driver2 PointXyzrtlt, packed: x y z intensity(f32) tag(u8) line(u8)
    # timestamp(f64, absolute ns).
    t0 = 1.7e18
    rec = b"".join(struct.pack("<ffffBBd", x(i), y(i), z(i), inten(i), 16, ring(i),
                               t0 + time_ns(i)) for i in range(N))
    write("livox_driver2_binary.pcd",
          pcd_header("x y z intensity tag line timestamp".split(), [4, 4, 4, 4, 1, 1, 8],
                     list("FFFFUUF"), [1] * 7, N, 1, "binary") + rec)
    # Livox offset_time (u32 ns), x y z as F8, reflectivity u8, in all three encodings, with an
    # rgb packed float and a COUNT 33 descriptor in between to be skipped.
    fields = "x y z rgb fpfh reflectivity offset_time".split()
    sizes, types, counts = [8, 8, 8, 4, 4, 1, 4], list("FFFFFUU"), [1, 1, 1, 1, 33, 1, 1]
    rgb = struct.unpack("<f", struct.pack("<I", 0xFF102030))[0]  # a NaN bit pattern

    def vals(i):
        return [x(i), y(i), z(i), rgb, [0.5 * k for k in range(33)], 10 * i, time_ns(i)]
    fmt = "<dddf33fBI"
    rec = b"".join(struct.pack(fmt, *(v for vv in vals(i) for v in
                                      (vv if isinstance(vv, list) else [vv]))) for i in range(N))
    write("livox_offset_time_binary.pcd", pcd_header(fields, sizes, types, counts, N, 1,
                                                     "binary") + rec)
    plane_fmt = ["<d", "<d", "<d", "<I", "<33f", "<B", "<I"]
    planes = []
    for k, pf in enumerate(plane_fmt):
        vs = []
        for i in range(N):
            v = vals(i)[k]
            if k == 3:
                v = 0xFF102030
            vs.append(struct.pack(pf, *(v if isinstance(v, list) else [v])))
        planes.append(b"".join(vs))
    write("livox_offset_time_binary_compressed.pcd",
          pcd_header(fields, sizes, types, counts, N, 1, "binary_compressed") +
          compressed_body(planes))
    lines = "".join(" ".join(["%.17g" % x(i), "%.17g" % y(i), "%.17g" % z(i), "4.2108e+06"] +
                             ["%g" % v for v in vals(i)[4]] + [str(10 * i), str(time_ns(i))]) +
                    "\n" for i in range(N))
    write("livox_offset_time_ascii.pcd",
          pcd_header(fields, sizes, types, counts, N, 1, "ascii") + lines.encode())
    # An organised 4 x 3 cloud with NaN points where there was no return (point i at index i).
    w, h = 4, 3
    rec = b""
    for i in range(w * h):
        if i % 5 == 3:
            rec += struct.pack("<fff", *([float("nan")] * 3))
        else:
            rec += struct.pack("<fff", x(i), y(i), z(i))
    write("pcl_organised_binary.pcd",
          pcd_header("x y z".split(), [4] * 3, list("FFF"), [1] * 3, w, h, "binary") + rec)
    # PCD v0.5 style: COLUMNS, no SIZE/TYPE/COUNT/WIDTH/HEIGHT/VERSION (all float32).
    lines = "".join("%g %g %g\n" % (x(i), y(i), z(i)) for i in range(N))
    write("pcd_v05_columns_ascii.pcd",
          f"# .PCD v.5 - Point Cloud Data file format\nCOLUMNS x y z\nPOINTS {N}\nDATA ascii\n"
          .encode() + lines.encode())


def make_ply():
    # ascii, CRLF lines, comments, obj_info, uchar intensity, colours, and faces and edges.
    head = ["ply", "format ascii 1.0", "comment made by cloud_fixtures.py", "obj_info scanner 1",
            f"element vertex {N}", "property float x", "property float y", "property float z",
            "property uchar intensity", "property uchar red", "property uchar green",
            "property uchar blue", "element face 2", "property list uchar int vertex_indices",
            "element edge 1", "property int vertex1", "property int vertex2", "end_header"]
    body = [f"{x(i):g} {y(i):g} {z(i):g} {10 * i} 1 2 3" for i in range(N)]
    body += ["3 0 1 2", "4 3 4 5 6", "0 1"]
    write("ply_ascii_faces.ply", ("\r\n".join(head + body) + "\r\n").encode())
    # binary little endian: a `camera` element before the vertices, double coordinates,
    # CloudCompare's scalar_Intensity, a list property inside the vertex element, faces after.
    head = ["ply", "format binary_little_endian 1.0", "comment CloudCompare style",
            "element camera 1", "property float view_px", "property float view_py",
            f"element vertex {N}", "property double x", "property double y",
            "property double z", "property list uchar float extra", "property float scalar_Intensity",
            "property ushort ring", "property double time", "element face 1",
            "property list uchar uint vertex_indices", "end_header"]
    data = struct.pack("<ff", 1.0, 2.0)
    for i in range(N):
        data += struct.pack("<ddd", x(i), y(i), z(i)) + struct.pack("<B", i % 3)
        data += struct.pack(f"<{i % 3}f", *([9.5] * (i % 3)))
        data += struct.pack("<fHd", inten(i), ring(i), time_s(i))
    data += struct.pack("<B3I", 3, 0, 1, 2)
    write("ply_binary_le_camera.ply", ("\n".join(head) + "\n").encode() + data)
    # binary big endian, float x y z intensity.
    head = ["ply", "format binary_big_endian 1.0", f"element vertex {N}", "property float x",
            "property float y", "property float z", "property float intensity", "end_header"]
    data = b"".join(struct.pack(">ffff", x(i), y(i), z(i), inten(i)) for i in range(N))
    write("ply_binary_be.ply", ("\n".join(head) + "\n").encode() + data)


def make_open3d():
    import open3d as o3d
    i = np.arange(N)
    xyz = np.stack([x(i), y(i), z(i)], 1).astype(np.float32)
    pcd = o3d.t.geometry.PointCloud(o3d.core.Tensor(xyz))
    pcd.point["intensity"] = o3d.core.Tensor(inten(i).astype(np.float32).reshape(-1, 1))
    p = lambda name: os.path.join(OUT, name)
    o3d.t.io.write_point_cloud(p("o3d_ascii.pcd"), pcd, write_ascii=True)
    o3d.t.io.write_point_cloud(p("o3d_binary.pcd"), pcd)
    o3d.t.io.write_point_cloud(p("o3d_binary_compressed.pcd"), pcd, compressed=True)
    o3d.t.io.write_point_cloud(p("o3d_ascii.ply"), pcd, write_ascii=True)
    o3d.t.io.write_point_cloud(p("o3d_binary.ply"), pcd)


def check():
    """Open3D reads the files our writer produced (tests/suite/cloud_formats.rs writes the same)."""
    import open3d as o3d
    i = np.arange(N)
    want_xyz = np.stack([x(i), y(i), z(i)], 1).astype(np.float32)
    want_int = inten(i).astype(np.float32)
    names = sorted(f for f in os.listdir(OUT) if f.startswith("ours_"))
    assert names, "no ours_* fixtures"
    for name in names:
        path = os.path.join(OUT, name)
        if name.endswith(".bin"):
            a = np.fromfile(path, np.float32).reshape(-1, 4)
            got_xyz, got_int = a[:, :3], a[:, 3]
        else:
            pc = o3d.t.io.read_point_cloud(path)
            got_xyz = pc.point["positions"].numpy()
            got_int = pc.point["intensity"].numpy().reshape(-1)
        assert np.array_equal(got_xyz, want_xyz), (name, got_xyz)
        assert np.array_equal(got_int, want_int), (name, got_int)
        print(f"ok  {name}: Open3D {o3d.__version__} reads {len(got_xyz)} points bit-exact")
        raw = open(path, "rb").read()
        if b"DATA binary_compressed\n" in raw:
            body = raw[raw.index(b"DATA binary_compressed\n") + 23:]
            c, u = struct.unpack("<II", body[:8])
            plain = lzf.decompress(body[8:8 + c], u)
            assert plain[:4 * N] == want_xyz[:, 0].tobytes(), name
            print(f"ok  {name}: liblzf decompresses our {c}-byte payload to {u} bytes")


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    if sys.argv[1:] == ["make"]:
        make_pcl()
        make_ply()
        make_open3d()
    elif sys.argv[1:] == ["check"]:
        check()
    else:
        sys.exit(__doc__ or "usage: cloud_fixtures.py make|check")
