//! Livox Viewer recordings: `.lvx` v1.1 (Livox Viewer 1, what the Mid-70 records) and `.lvx2`
//! (Livox Viewer 2), streamed one frame at a time.
//!
//! Layout (little-endian, packed; livox_ros_driver `lvx_file.h`, livox_ros_driver2
//! `lvx_file.h`): a 24-byte public header (`livox_tech` signature, version, magic
//! 0xAC0EA767), a 5-byte private header (`u32` frame duration ms, `u8` device count), the
//! device info blocks (59 bytes in v1.1, 63 in LVX2), then frames: a 24-byte header
//! (`u64 current_offset, next_offset, frame_index`) and packages up to `next_offset`. A v1.1
//! package is a 19-byte header and the points of its data type; an LVX2 package is a 27-byte
//! header that states its data length.
//!
//! Every length is checked against the bytes present before anything is allocated. Device
//! extrinsics are reported, not applied: points stay in each LiDAR's own frame.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use crate::io::IoError;
use crate::io::recording::lvx_packets::{
    LvxPoints, V1_IMU_TYPE, decode_v1_points, decode_v2_points, point_interval_ns, timestamp_ns,
    v1_layout, v2_point_bytes,
};
use crate::io::recording::messages::{ReadOptions, SkipReport};

/// The format name in errors.
pub const FORMAT: &str = "LVX";

/// The 16-byte signature that opens every LVX file (`livox_tech`, NUL-padded).
pub const SIGNATURE: &[u8; 16] = b"livox_tech\0\0\0\0\0\0";

/// The magic number after the version.
pub const MAGIC: u32 = 0xAC0E_A767;

/// The largest frame accepted, bytes (a Mid-70 frame of 50 ms is about 70 kB).
pub const MAX_FRAME_BYTES: u64 = 1 << 30;

const PUBLIC_HEADER_BYTES: u64 = 24;
const PRIVATE_HEADER_BYTES: u64 = 5;
const FRAME_HEADER_BYTES: u64 = 24;
const V1_DEVICE_BYTES: usize = 59;
const V2_DEVICE_BYTES: usize = 63;
const V1_PACKAGE_HEADER_BYTES: usize = 19;
const V2_PACKAGE_HEADER_BYTES: usize = 27;

/// Whether `bytes` start with the LVX signature.
#[must_use]
pub fn looks_like_lvx(bytes: &[u8]) -> bool {
    // Only the name is checked, not its NUL padding.
    bytes.starts_with(&SIGNATURE[..b"livox_tech".len()])
}

/// Which LVX format a file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LvxVersion {
    /// LVX v1.1 (Livox Viewer 1, SDK 1 devices: Mid-40, Mid-70, Horizon, Avia, Tele-15).
    V1,
    /// LVX2 (Livox Viewer 2, SDK 2 devices: Mid-360, HAP).
    V2,
}

impl LvxVersion {
    /// `lvx` or `lvx2`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::V1 => "lvx",
            Self::V2 => "lvx2",
        }
    }
}

/// One device info block.
#[derive(Debug, Clone, PartialEq)]
pub struct LvxDevice {
    /// Device index (v1.1) or lidar id (LVX2): what packages refer to.
    pub id: u32,
    /// The LiDAR's broadcast code (v1.1) or serial number (LVX2), NULs trimmed.
    pub lidar_code: String,
    /// The hub's broadcast code or serial number, NULs trimmed.
    pub hub_code: String,
    /// Livox device type (Mid-70 = 6, Mid-360 = 9).
    pub device_type: u8,
    /// LVX2's lidar type byte; `None` in v1.1.
    pub lidar_type: Option<u8>,
    /// Whether the viewer had extrinsics enabled for this device.
    pub extrinsic_enabled: bool,
    /// Extrinsic roll, pitch, yaw, degrees.
    pub rpy_deg: [f32; 3],
    /// Extrinsic translation, metres.
    pub xyz_m: [f32; 3],
}

/// The headers and device list of an LVX file.
#[derive(Debug, Clone, PartialEq)]
pub struct LvxHeader {
    /// v1.1 or LVX2.
    pub version: LvxVersion,
    /// The four version bytes as stored.
    pub version_bytes: [u8; 4],
    /// Frame duration, ms.
    pub frame_duration_ms: u32,
    /// The devices.
    pub devices: Vec<LvxDevice>,
}

/// One frame's points and counts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LvxFrame {
    /// The frame index the file gives.
    pub index: u64,
    /// Where the frame starts in the file, bytes.
    pub file_offset: u64,
    /// Point packages read.
    pub packages: u64,
    /// IMU packages (skipped: they carry no points).
    pub imu_packages: u64,
    /// LVX2 packages of a data type this reader does not know (skipped by their length).
    pub unknown_packages: u64,
    /// The points.
    pub points: LvxPoints,
}

fn text(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(b.get(..end).unwrap_or_default()).into_owned()
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    let mut a = [0_u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        a.copy_from_slice(s);
    }
    f32::from_le_bytes(a)
}

fn device_of(b: &[u8], version: LvxVersion) -> LvxDevice {
    let code = |at: usize| text(b.get(at..at + 16).unwrap_or_default());
    let byte = |at: usize| b.get(at).copied().unwrap_or(0);
    let (id, lidar_type, device_type, ext, floats) = match version {
        LvxVersion::V1 => (u32::from(byte(32)), None, byte(33), byte(34), 35),
        LvxVersion::V2 => {
            let mut id = [0_u8; 4];
            if let Some(s) = b.get(32..36) {
                id.copy_from_slice(s);
            }
            (
                u32::from_le_bytes(id),
                Some(byte(36)),
                byte(37),
                byte(38),
                39,
            )
        }
    };
    let f = |k: usize| f32_at(b, floats + 4 * k);
    LvxDevice {
        id,
        lidar_code: code(0),
        hub_code: code(16),
        device_type,
        lidar_type,
        extrinsic_enabled: ext != 0,
        rpy_deg: [f(0), f(1), f(2)],
        xyz_m: [f(3), f(4), f(5)],
    }
}

/// Opens an LVX file and reads its headers; frames come from the iterator.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be opened; [`IoError::Format`] naming the byte offset
/// when the headers are not those of LVX v1.1 or LVX2 or are cut short.
pub fn read_lvx(path: &Path, options: ReadOptions) -> Result<LvxReader<BufReader<File>>, IoError> {
    let file = File::open(path).map_err(|e| IoError::os("open", path, e))?;
    let len = file
        .metadata()
        .map_err(|e| IoError::os("read", path, e))?
        .len();
    LvxReader::new(BufReader::with_capacity(1 << 20, file), len, path, options)
}

/// The frames of an LVX file, streamed: memory holds one frame.
pub struct LvxReader<R: Read> {
    input: R,
    len: u64,
    offset: u64,
    path: PathBuf,
    header: LvxHeader,
    options: ReadOptions,
    done: bool,
    /// What was skipped under [`ReadOptions::skip_bad`].
    pub report: SkipReport,
}

impl<R: Read> LvxReader<R> {
    /// Reads the headers from `input`, which holds `len` bytes; `path` names it in errors.
    ///
    /// # Errors
    /// As [`read_lvx`].
    pub fn new(input: R, len: u64, path: &Path, options: ReadOptions) -> Result<Self, IoError> {
        let mut r = Self {
            input,
            len,
            offset: 0,
            path: path.to_path_buf(),
            header: LvxHeader {
                version: LvxVersion::V1,
                version_bytes: [0; 4],
                frame_duration_ms: 0,
                devices: Vec::new(),
            },
            options,
            done: false,
            report: SkipReport::default(),
        };
        r.header = r.read_header()?;
        Ok(r)
    }

    /// The headers and devices.
    #[must_use]
    pub fn header(&self) -> &LvxHeader {
        &self.header
    }

    /// Bytes read so far.
    #[must_use]
    pub fn bytes_read(&self) -> u64 {
        self.offset
    }

    /// The file's size, bytes.
    #[must_use]
    pub fn file_len(&self) -> u64 {
        self.len
    }

    fn bad(&self, at: u64, reason: impl Into<String>) -> IoError {
        IoError::format(FORMAT, &self.path, Some(format!("byte {at}")), reason)
    }

    /// Reads `n` bytes, `n` checked against what the file holds first.
    fn take(&mut self, n: u64, what: &str) -> Result<Vec<u8>, IoError> {
        let left = self.len.saturating_sub(self.offset);
        if n > left {
            return Err(self.bad(
                self.offset,
                format!("{what} needs {n} bytes, the file has {left} left"),
            ));
        }
        let mut v = vec![0_u8; usize::try_from(n).unwrap_or(usize::MAX)];
        self.input
            .read_exact(&mut v)
            .map_err(|e| self.bad(self.offset, format!("{what} cut short: {e}")))?;
        self.offset += n;
        Ok(v)
    }

    fn read_header(&mut self) -> Result<LvxHeader, IoError> {
        let public = self.take(PUBLIC_HEADER_BYTES, "public header")?;
        if !looks_like_lvx(&public) {
            return Err(self.bad(0, "does not start with the `livox_tech` signature"));
        }
        let mut version_bytes = [0_u8; 4];
        version_bytes.copy_from_slice(public.get(16..20).unwrap_or(&[0; 4]));
        let mut m = [0_u8; 4];
        m.copy_from_slice(public.get(20..24).unwrap_or(&[0; 4]));
        let magic = u32::from_le_bytes(m);
        if magic != MAGIC {
            return Err(self.bad(20, format!("magic is {magic:#010x}, not {MAGIC:#010x}")));
        }
        let version = match version_bytes {
            [1, 1, ..] => LvxVersion::V1,
            [2, ..] => LvxVersion::V2,
            v => {
                return Err(self.bad(
                    16,
                    format!(
                        "version {}.{}.{}.{} is not read (LVX 1.1 and LVX2 are)",
                        v[0], v[1], v[2], v[3]
                    ),
                ));
            }
        };
        let private = self.take(PRIVATE_HEADER_BYTES, "private header")?;
        let mut d = [0_u8; 4];
        d.copy_from_slice(private.get(..4).unwrap_or(&[0; 4]));
        let count = usize::from(private.get(4).copied().unwrap_or(0));
        let block = match version {
            LvxVersion::V1 => V1_DEVICE_BYTES,
            LvxVersion::V2 => V2_DEVICE_BYTES,
        };
        let blocks = self.take((count * block) as u64, "device info blocks")?;
        let devices = blocks
            .chunks_exact(block)
            .map(|b| device_of(b, version))
            .collect();
        Ok(LvxHeader {
            version,
            version_bytes,
            frame_duration_ms: u32::from_le_bytes(d),
            devices,
        })
    }

    fn interval_ns(&self, device: u32) -> u64 {
        let ty = self
            .header
            .devices
            .iter()
            .find(|d| d.id == device)
            .map_or(6, |d| d.device_type);
        point_interval_ns(ty)
    }

    /// Reads the next frame header and body; `Ok(None)` at the end of the file.
    fn next_frame(&mut self) -> Result<Option<LvxFrame>, IoError> {
        let at = self.offset;
        if at >= self.len {
            return Ok(None);
        }
        let head = self.take(FRAME_HEADER_BYTES, "frame header")?;
        let word = |k: usize| {
            let mut a = [0_u8; 8];
            a.copy_from_slice(head.get(8 * k..8 * k + 8).unwrap_or(&[0; 8]));
            u64::from_le_bytes(a)
        };
        let (current, next, index) = (word(0), word(1), word(2));
        if current != at {
            return Err(self.bad(
                at,
                format!("frame header says it starts at byte {current}, it is at {at}"),
            ));
        }
        let Some(body_len) = next.checked_sub(at + FRAME_HEADER_BYTES) else {
            return Err(self.bad(
                at,
                format!("frame {index} ends at byte {next}, before its own header ends"),
            ));
        };
        if next > self.len {
            return Err(self.bad(
                at,
                format!(
                    "frame {index} ends at byte {next}, past the end of the file ({} bytes)",
                    self.len
                ),
            ));
        }
        if body_len > MAX_FRAME_BYTES {
            return Err(IoError::TooLarge {
                format: FORMAT,
                what: "bytes in one frame",
                claimed: body_len,
                limit: format!("the limit is {MAX_FRAME_BYTES}"),
                path: self.path.clone(),
            });
        }
        let body = self.take(body_len, &format!("frame {index}"))?;
        let mut frame = LvxFrame {
            index,
            file_offset: at,
            ..LvxFrame::default()
        };
        // Extended Cartesian (14 bytes a point) is what Mid-70s record; a guess, not a bound.
        frame.points.reserve(body.len() / 14);
        let body_at = at + FRAME_HEADER_BYTES;
        let result = match self.header.version {
            LvxVersion::V1 => self.v1_packages(&body, body_at, &mut frame),
            LvxVersion::V2 => self.v2_packages(&body, body_at, &mut frame),
        };
        match result {
            Ok(()) => Ok(Some(frame)),
            // The frame's end is known, so the next frame can still be read.
            Err(e) if self.options.skip_bad => {
                self.report
                    .skip(format!("frame {index}: {e} (its other packages dropped)"));
                Ok(Some(LvxFrame {
                    index,
                    file_offset: at,
                    ..LvxFrame::default()
                }))
            }
            Err(e) => Err(e),
        }
    }

    /// Splits a package's `n`-byte header from the rest of the frame.
    fn package_header<'b>(
        &self,
        rest: &'b [u8],
        n: usize,
        here: u64,
    ) -> Result<(&'b [u8], &'b [u8]), IoError> {
        rest.split_at_checked(n).ok_or_else(|| {
            self.bad(
                here,
                format!(
                    "package header cut short: {} bytes of {n} left in the frame",
                    rest.len()
                ),
            )
        })
    }

    fn v1_packages(&self, body: &[u8], body_at: u64, frame: &mut LvxFrame) -> Result<(), IoError> {
        let mut pos = 0_usize;
        while let Some(rest) = body.get(pos..).filter(|r| !r.is_empty()) {
            let here = body_at + pos as u64;
            let (h, data) = self.package_header(rest, V1_PACKAGE_HEADER_BYTES, here)?;
            let device = u32::from(h.first().copied().unwrap_or(0));
            let timestamp_type = h.get(9).copied().unwrap_or(0);
            let data_type = h.get(10).copied().unwrap_or(0);
            let Some(layout) = v1_layout(data_type) else {
                return Err(self.bad(here, format!("package data type {data_type} is unknown")));
            };
            let n = layout.record_bytes * layout.records;
            let Some(points) = data.get(..n) else {
                return Err(self.bad(
                    here,
                    format!(
                        "package of data type {data_type} needs {n} bytes of points, the \
                         frame has {} left",
                        data.len()
                    ),
                ));
            };
            let mut ts = [0_u8; 8];
            ts.copy_from_slice(h.get(11..19).unwrap_or(&[0; 8]));
            let t0 = timestamp_ns(timestamp_type, ts).ok_or_else(|| {
                self.bad(here, format!("package GPS timestamp {ts:?} is not a date"))
            })?;
            if data_type == V1_IMU_TYPE {
                frame.imu_packages += 1;
            } else {
                frame.packages += 1;
                let interval = self.interval_ns(device);
                decode_v1_points(layout, points, t0, interval, device, &mut frame.points);
            }
            pos += V1_PACKAGE_HEADER_BYTES + n;
        }
        Ok(())
    }

    fn v2_packages(&self, body: &[u8], body_at: u64, frame: &mut LvxFrame) -> Result<(), IoError> {
        let mut pos = 0_usize;
        while let Some(rest) = body.get(pos..).filter(|r| !r.is_empty()) {
            let here = body_at + pos as u64;
            let (h, data) = self.package_header(rest, V2_PACKAGE_HEADER_BYTES, here)?;
            let le4 = |at: usize| {
                let mut a = [0_u8; 4];
                a.copy_from_slice(h.get(at..at + 4).unwrap_or(&[0; 4]));
                u32::from_le_bytes(a)
            };
            let device = le4(1);
            let timestamp_type = h.get(6).copied().unwrap_or(0);
            let mut ts = [0_u8; 8];
            ts.copy_from_slice(h.get(7..15).unwrap_or(&[0; 8]));
            let data_type = h.get(17).copied().unwrap_or(0);
            let n = le4(18) as usize;
            let Some(points) = data.get(..n) else {
                return Err(self.bad(
                    here,
                    format!(
                        "package claims {n} bytes of points, the frame has {} left",
                        data.len()
                    ),
                ));
            };
            match v2_point_bytes(data_type) {
                Some(size) if n.is_multiple_of(size) => {
                    let t0 = timestamp_ns(timestamp_type, ts).ok_or_else(|| {
                        self.bad(here, format!("package GPS timestamp {ts:?} is not a date"))
                    })?;
                    frame.packages += 1;
                    let interval = self.interval_ns(device);
                    decode_v2_points(data_type, points, t0, interval, device, &mut frame.points);
                }
                Some(size) => {
                    return Err(self.bad(
                        here,
                        format!(
                            "package of data type {data_type} holds {n} bytes, not a multiple \
                             of its {size}-byte points"
                        ),
                    ));
                }
                None => frame.unknown_packages += 1,
            }
            pos += V2_PACKAGE_HEADER_BYTES + n;
        }
        Ok(())
    }
}

impl<R: Read> Iterator for LvxReader<R> {
    type Item = Result<LvxFrame, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.next_frame() {
            Ok(Some(f)) => Some(Ok(f)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                if self.options.skip_bad {
                    self.report.stopped_by = Some(e.to_string());
                    None
                } else {
                    Some(Err(e))
                }
            }
        }
    }
}

/// What the frames of an LVX file hold: counts and the time span of the points.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct LvxCounts {
    /// Frames.
    pub frames: u64,
    /// Point packages.
    pub packages: u64,
    /// IMU packages (no points).
    pub imu_packages: u64,
    /// Packages of LVX2 data types this reader does not know (skipped).
    pub unknown_packages: u64,
    /// Points, no-returns (0, 0, 0) included.
    pub points: u64,
    /// No-return points.
    pub no_return_points: u64,
    /// Earliest point time, ns on the device clock.
    pub start_ns: Option<u64>,
    /// Latest point time, ns.
    pub end_ns: Option<u64>,
}

/// An LVX file's headers and what its frames hold.
#[derive(Debug, Clone, PartialEq)]
pub struct LvxSummary {
    /// The headers and devices.
    pub header: LvxHeader,
    /// The counts.
    pub counts: LvxCounts,
}

/// Reads an LVX file through and counts what it holds.
///
/// # Errors
/// As [`read_lvx`] and its frames.
pub fn lvx_summary(path: &Path) -> Result<LvxSummary, IoError> {
    let mut reader = read_lvx(path, ReadOptions::default())?;
    let mut s = LvxCounts::default();
    for frame in reader.by_ref() {
        let f = frame?;
        s.frames += 1;
        s.packages += f.packages;
        s.imu_packages += f.imu_packages;
        s.unknown_packages += f.unknown_packages;
        s.points += f.points.len() as u64;
        s.no_return_points += f.points.xyz_m.iter().filter(|p| **p == [0.0; 3]).count() as u64;
        if let (Some(lo), Some(hi)) = (f.points.time_ns.iter().min(), f.points.time_ns.iter().max())
        {
            s.start_ns = Some(s.start_ns.map_or(*lo, |v| v.min(*lo)));
            s.end_ns = Some(s.end_ns.map_or(*hi, |v| v.max(*hi)));
        }
    }
    Ok(LvxSummary {
        header: reader.header().clone(),
        counts: s,
    })
}
