//! Byte-exact builders of ROS messages (CDR and ROS 1) and their definitions, shared by the
//! recording tests.

#![allow(dead_code)]

/// Serialises values as ROS 2 CDR (little-endian, aligned after the 4-byte header) or ROS 1
/// (packed).
pub struct Ser {
    pub buf: Vec<u8>,
    cdr: bool,
    big: bool,
}

impl Ser {
    pub fn cdr() -> Self {
        Self {
            buf: vec![0, 1, 0, 0],
            cdr: true,
            big: false,
        }
    }
    pub fn cdr_be() -> Self {
        Self {
            buf: vec![0, 0, 0, 0],
            cdr: true,
            big: true,
        }
    }
    pub fn ros1() -> Self {
        Self {
            buf: Vec::new(),
            cdr: false,
            big: false,
        }
    }
    fn align(&mut self, n: usize) {
        if self.cdr {
            while !(self.buf.len() - 4).is_multiple_of(n) {
                self.buf.push(0);
            }
        }
    }
    fn put<const N: usize>(&mut self, mut b: [u8; N]) -> &mut Self {
        self.align(N);
        if self.big {
            b.reverse();
        }
        self.buf.extend(b);
        self
    }
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.put(v.to_le_bytes())
    }
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.put(v.to_le_bytes())
    }
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.put(v.to_le_bytes())
    }
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.put(v.to_le_bytes())
    }
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.put(v.to_le_bytes())
    }
    pub fn string(&mut self, s: &str) -> &mut Self {
        if self.cdr {
            self.u32(s.len() as u32 + 1);
            self.buf.extend(s.as_bytes());
            self.buf.push(0);
        } else {
            self.u32(s.len() as u32);
            self.buf.extend(s.as_bytes());
        }
        self
    }
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.buf.extend(b);
        self
    }
    /// std_msgs/Header: ROS 2 (stamp, frame_id) or ROS 1 (seq, stamp, frame_id).
    pub fn header(&mut self, sec: u32, nanosec: u32, frame: &str) -> &mut Self {
        if !self.cdr {
            self.u32(0);
            self.u32(sec).u32(nanosec);
        } else {
            self.i32(sec as i32).u32(nanosec);
        }
        self.string(frame)
    }
}

pub const SEP: &str =
    "================================================================================";

pub fn header_def(ros1: bool) -> String {
    if ros1 {
        format!("{SEP}\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n")
    } else {
        format!(
            "{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
             {SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        )
    }
}

pub fn pointcloud2_def(ros1: bool) -> String {
    format!(
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n\
         bool    is_bigendian # comment\nuint32  point_step\nuint32  row_step\nuint8[] data\n\
         bool is_dense\n{}{SEP}\nMSG: sensor_msgs/PointField\nuint8 INT8    = 1\n\
         uint8 FLOAT32 = 7\nstring name\nuint32 offset\nuint8  datatype\nuint32 count\n",
        header_def(ros1)
    )
}

pub fn image_def(ros1: bool) -> String {
    format!(
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
         uint8 is_bigendian\nuint32 step\nuint8[] data\n{}",
        header_def(ros1)
    )
}

pub fn compressed_image_def(ros1: bool) -> String {
    format!(
        "std_msgs/Header header\nstring format\nuint8[] data\n{}",
        header_def(ros1)
    )
}

pub fn camera_info_def(ros1: bool) -> String {
    let (d, k, r, p) = if ros1 {
        ("D", "K", "R", "P")
    } else {
        ("d", "k", "r", "p")
    };
    format!(
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n\
         float64[] {d}\nfloat64[9] {k}\nfloat64[9] {r}\nfloat64[12] {p}\nuint32 binning_x\n\
         uint32 binning_y\nRegionOfInterest roi\n{}{SEP}\nMSG: sensor_msgs/RegionOfInterest\n\
         uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
        header_def(ros1)
    )
}

pub fn livox_def(ros1: bool) -> String {
    let pkg = if ros1 {
        "livox_ros_driver"
    } else {
        "livox_ros_driver2"
    };
    format!(
        "std_msgs/Header header\nuint64 timebase\nuint32 point_num\nuint8 lidar_id\n\
         uint8[3] rsvd\nCustomPoint[] points\n{}{SEP}\nMSG: {pkg}/CustomPoint\n\
         uint32 offset_time\nfloat32 x\nfloat32 y\nfloat32 z\nuint8 reflectivity\nuint8 tag\n\
         uint8 line\n",
        header_def(ros1)
    )
}

/// A PointCloud2 field: name, offset, datatype, count.
pub type PField = (&'static str, u32, u8, u32);

/// PointCloud2 bytes for the given layout; `data` already packed with row padding.
#[allow(clippy::too_many_arguments)]
pub fn pointcloud2(
    s: &mut Ser,
    stamp: (u32, u32),
    height: u32,
    width: u32,
    fields: &[PField],
    big: bool,
    point_step: u32,
    row_step: u32,
    data: &[u8],
) -> Vec<u8> {
    s.header(stamp.0, stamp.1, "lidar");
    s.u32(height).u32(width).u32(fields.len() as u32);
    for (name, off, dt, count) in fields {
        s.string(name).u32(*off).u8(*dt).u32(*count);
    }
    s.u8(u8::from(big))
        .u32(point_step)
        .u32(row_step)
        .bytes(data)
        .u8(1);
    s.buf.clone()
}

pub fn image(
    s: &mut Ser,
    stamp: (u32, u32),
    width: u32,
    height: u32,
    encoding: &str,
    step: u32,
    data: &[u8],
) -> Vec<u8> {
    s.header(stamp.0, stamp.1, "left");
    s.u32(height)
        .u32(width)
        .string(encoding)
        .u8(0)
        .u32(step)
        .bytes(data);
    s.buf.clone()
}

pub fn compressed_image(s: &mut Ser, stamp: (u32, u32), format: &str, data: &[u8]) -> Vec<u8> {
    s.header(stamp.0, stamp.1, "left");
    s.string(format).bytes(data);
    s.buf.clone()
}

pub fn camera_info(
    s: &mut Ser,
    stamp: (u32, u32),
    k: [f64; 9],
    d: &[f64],
    p: [f64; 12],
) -> Vec<u8> {
    s.header(stamp.0, stamp.1, "left");
    s.u32(720).u32(1280).string("plumb_bob").u32(d.len() as u32);
    for v in d {
        s.f64(*v);
    }
    for v in k {
        s.f64(v);
    }
    for v in [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] {
        s.f64(v);
    }
    for v in p {
        s.f64(v);
    }
    s.u32(0).u32(0).u32(0).u32(0).u32(0).u32(0).u8(0);
    s.buf.clone()
}

/// A CustomMsg: points are (offset_time, x, y, z, reflectivity, tag, line).
pub fn livox(
    s: &mut Ser,
    stamp: (u32, u32),
    timebase: u64,
    points: &[(u32, f32, f32, f32, u8, u8, u8)],
) -> Vec<u8> {
    s.header(stamp.0, stamp.1, "livox_frame");
    s.u64(timebase).u32(points.len() as u32).u8(0);
    s.u8(0).u8(0).u8(0);
    s.u32(points.len() as u32);
    for &(t, x, y, z, r, g, l) in points {
        s.u32(t).f32(x).f32(y).f32(z).u8(r).u8(g).u8(l);
    }
    s.buf.clone()
}
