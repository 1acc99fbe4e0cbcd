//! What PCD and PLY readers share: scalar types, which file fields fill which cloud array, and
//! how values are printed in ascii files.

use crate::cloud::PointCloud;

/// A numeric type a point field can be stored as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// i8
    I8,
    /// u8
    U8,
    /// i16
    I16,
    /// u16
    U16,
    /// i32
    I32,
    /// u32
    U32,
    /// i64
    I64,
    /// u64
    U64,
    /// f32
    F32,
    /// f64
    F64,
}

impl Scalar {
    /// Bytes per value.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }

    /// Whether it is a floating-point type.
    pub fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }

    /// The value stored in `b` (at least [`Scalar::size`] bytes; missing bytes read as 0).
    pub fn decode(self, b: &[u8], little_endian: bool) -> f64 {
        fn arr<const N: usize>(b: &[u8], le: bool) -> [u8; N] {
            let mut a = [0_u8; N];
            for (d, s) in a.iter_mut().zip(b) {
                *d = *s;
            }
            if !le {
                a.reverse();
            }
            a
        }
        let le = little_endian;
        match self {
            Self::I8 => f64::from(i8::from_le_bytes(arr(b, le))),
            Self::U8 => f64::from(u8::from_le_bytes(arr(b, le))),
            Self::I16 => f64::from(i16::from_le_bytes(arr(b, le))),
            Self::U16 => f64::from(u16::from_le_bytes(arr(b, le))),
            Self::I32 => f64::from(i32::from_le_bytes(arr(b, le))),
            Self::U32 => f64::from(u32::from_le_bytes(arr(b, le))),
            Self::I64 => i64::from_le_bytes(arr(b, le)) as f64,
            Self::U64 => u64::from_le_bytes(arr(b, le)) as f64,
            Self::F32 => f64::from(f32::from_le_bytes(arr(b, le))),
            Self::F64 => f64::from_le_bytes(arr(b, le)),
        }
    }

    /// The value stored in `b` as `f32`, bit-exact for `F32`.
    pub fn decode_f32(self, b: &[u8], little_endian: bool) -> f32 {
        if self == Self::F32 {
            let mut a = [0_u8; 4];
            for (d, s) in a.iter_mut().zip(b) {
                *d = *s;
            }
            if little_endian {
                f32::from_le_bytes(a)
            } else {
                f32::from_be_bytes(a)
            }
        } else {
            self.decode(b, little_endian) as f32
        }
    }

    /// Parses an ascii token as this type's value (`F32` directly as `f32`, so that it is
    /// correctly rounded); `None` when it is not a number.
    pub fn parse(self, token: &str) -> Option<f64> {
        match self {
            Self::F32 => token.parse::<f32>().ok().map(f64::from),
            Self::F64 => token.parse::<f64>().ok(),
            // Integers: accept what C's strtol/strtod accept for integral values.
            _ => token
                .parse::<i64>()
                .ok()
                .map(|v| v as f64)
                .or_else(|| token.parse::<f64>().ok().filter(|v| v.is_finite())),
        }
    }

    /// Parses an ascii coordinate: its `f32` (correctly rounded) and, for a float type, the
    /// token's own value as a double, as Open3D reads ascii coordinates whatever their declared
    /// size ("0.1" is then 0.1, not the `f32` nearest to it).
    pub fn parse_coordinate(self, token: &str) -> Option<(f32, f64)> {
        let v32 = self.parse_f32(token)?;
        let v64 = if self.is_float() {
            Self::F64.parse(token)?
        } else {
            self.parse(token)?
        };
        Some((v32, v64))
    }

    /// Parses an ascii token as `f32`, correctly rounded.
    pub fn parse_f32(self, token: &str) -> Option<f32> {
        match self {
            Self::F32 => token.parse::<f32>().ok(),
            _ => self.parse(token).map(|v| v as f32),
        }
    }
}

/// Which cloud array a field fills (the discriminant indexes per-role tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// x coordinate.
    X = 0,
    /// y coordinate.
    Y,
    /// z coordinate.
    Z,
    /// Intensity or reflectivity.
    Intensity,
    /// Per-point time.
    Time,
    /// Ring (laser line).
    Ring,
}

/// Field names per role, most preferred first. Matching ignores ASCII case, so that
/// CloudCompare's `scalar_Intensity` is found.
const NAMES: [(Role, &[&str]); 6] = [
    (Role::X, &["x"]),
    (Role::Y, &["y"]),
    (Role::Z, &["z"]),
    (
        Role::Intensity,
        &[
            "intensity",
            "reflectivity",
            "reflectance",
            "scalar_intensity",
            "scalar_reflectivity",
        ],
    ),
    (Role::Time, &["time", "t", "offset_time", "timestamp"]),
    (Role::Ring, &["ring", "line"]),
];

/// For each role, the index of the field that fills it: the field whose name comes first in
/// the role's preference list, the first such field when a name repeats. Fields with a count
/// other than 1 fill no role.
pub fn assign_roles<'a>(
    fields: impl Iterator<Item = (&'a str, usize)> + Clone,
) -> [(Role, Option<usize>); 6] {
    NAMES.map(|(role, names)| {
        let found = names.iter().find_map(|want| {
            fields
                .clone()
                .position(|(name, count)| count == 1 && name.eq_ignore_ascii_case(want))
        });
        (role, found)
    })
}

/// How a time field's values become seconds (see [`PointCloud`]'s docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Stored in seconds.
    Seconds,
    /// Stored in nanoseconds.
    Nanoseconds,
}

impl TimeUnit {
    /// The unit's name as shown in file descriptions.
    pub fn name(self) -> &'static str {
        match self {
            Self::Seconds => "s",
            Self::Nanoseconds => "ns",
        }
    }
}

/// Turns the raw values of time field `name` of type `kind` into seconds in place, returning the
/// unit they were in.
pub fn time_to_seconds(name: &str, kind: Scalar, raw: &mut [f64]) -> TimeUnit {
    let ns = if kind.is_float() {
        name.eq_ignore_ascii_case("timestamp")
            && raw.iter().any(|v| v.is_finite() && v.abs() > 1e14)
    } else {
        true
    };
    if ns {
        for v in raw.iter_mut() {
            *v *= 1e-9;
        }
        TimeUnit::Nanoseconds
    } else {
        TimeUnit::Seconds
    }
}

/// A ring value as `u16`; `None` when it is not an integer in 0..=65535.
pub fn ring_value(v: f64) -> Option<u16> {
    (v.fract() == 0.0 && (0.0..=65535.0).contains(&v)).then_some(v as u16)
}

/// Appends `v` as an ascii token that parses back to the same `f32` (NaN as `nan`, as PCL
/// writes it; very small or large magnitudes in exponent form).
pub fn push_f32(out: &mut String, v: f32) {
    use std::fmt::Write;
    let a = v.abs();
    let _ = if v.is_nan() {
        write!(out, "nan")
    } else if v != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a) {
        write!(out, "{v:e}")
    } else {
        write!(out, "{v}")
    };
}

/// Appends `v` as an ascii token that parses back to the same `f64`.
pub fn push_f64(out: &mut String, v: f64) {
    use std::fmt::Write;
    let a = v.abs();
    let _ = if v.is_nan() {
        write!(out, "nan")
    } else if v != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a) {
        write!(out, "{v:e}")
    } else {
        write!(out, "{v}")
    };
}

/// The optional arrays a writer stores, in the order writers store them: intensity, ring, time.
pub struct WrittenFields<'a> {
    /// Double-precision positions, written instead of the `f32` ones when the cloud has them.
    pub xyz_f64: Option<&'a [[f64; 3]]>,
    /// Intensity values, if the cloud has them.
    pub intensity: Option<&'a [f32]>,
    /// Ring values.
    pub ring: Option<&'a [u16]>,
    /// Time in seconds.
    pub time_s: Option<&'a [f64]>,
}

impl<'a> WrittenFields<'a> {
    /// The optional arrays of `cloud`, with `f32` positions.
    pub fn of(cloud: &'a PointCloud) -> Self {
        Self {
            xyz_f64: None,
            intensity: cloud.intensity(),
            ring: cloud.ring(),
            time_s: cloud.time_s(),
        }
    }

    /// The optional arrays of `cloud`, with its double-precision positions if it keeps them.
    pub fn with_doubles(cloud: &'a PointCloud) -> Self {
        Self {
            xyz_f64: cloud.xyz_f64(),
            ..Self::of(cloud)
        }
    }

    /// Appends point `i` (at `p`) as one ascii line: `x y z [intensity] [ring] [time]`.
    pub fn push_ascii_line(&self, out: &mut String, p: &[f32; 3], i: usize) {
        let doubles = self.xyz_f64.and_then(|v| v.get(i));
        for k in 0..3 {
            if k > 0 {
                out.push(' ');
            }
            match doubles {
                Some(d) => push_f64(out, d[k]),
                None => push_f32(out, p[k]),
            }
        }
        if let Some(v) = self.intensity.and_then(|v| v.get(i)) {
            out.push(' ');
            push_f32(out, *v);
        }
        if let Some(v) = self.ring.and_then(|v| v.get(i)) {
            use std::fmt::Write;
            let _ = write!(out, " {v}");
        }
        if let Some(v) = self.time_s.and_then(|v| v.get(i)) {
            out.push(' ');
            push_f64(out, *v);
        }
        out.push('\n');
    }
}

/// A field's values in a binary buffer: value `i` starts at `base + i * stride`.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// The stored type.
    pub kind: Scalar,
    /// Offset of the first value.
    pub base: usize,
    /// Bytes from one value to the next.
    pub stride: usize,
    /// Byte order.
    pub little_endian: bool,
}

/// `n` values of `N` bytes each converted by `f`; values past the end of `data` (which callers
/// have ruled out) read as the default.
fn read_n<const N: usize, T: Default>(
    data: &[u8],
    c: Column,
    n: usize,
    f: impl Fn([u8; N]) -> T,
) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let s = c.base + i * c.stride;
        let v = data
            .get(s..s + N)
            .and_then(|b| <[u8; N]>::try_from(b).ok())
            .map(|mut b| {
                if !c.little_endian {
                    b.reverse();
                }
                f(b)
            })
            .unwrap_or_default();
        out.push(v);
    }
    out
}

impl Column {
    /// The `n` values as `f32` (bit-exact for `F32`).
    pub fn f32s(self, data: &[u8], n: usize) -> Vec<f32> {
        match self.kind {
            Scalar::F32 => read_n(data, self, n, f32::from_le_bytes),
            Scalar::U8 => read_n(data, self, n, |b: [u8; 1]| f32::from(b[0])),
            Scalar::U16 => read_n(data, self, n, |b| f32::from(u16::from_le_bytes(b))),
            _ => self.f64s(data, n).into_iter().map(|v| v as f32).collect(),
        }
    }

    /// The `n` values as `f64`.
    pub fn f64s(self, data: &[u8], n: usize) -> Vec<f64> {
        match self.kind {
            Scalar::I8 => read_n(data, self, n, |b| f64::from(i8::from_le_bytes(b))),
            Scalar::U8 => read_n(data, self, n, |b: [u8; 1]| f64::from(b[0])),
            Scalar::I16 => read_n(data, self, n, |b| f64::from(i16::from_le_bytes(b))),
            Scalar::U16 => read_n(data, self, n, |b| f64::from(u16::from_le_bytes(b))),
            Scalar::I32 => read_n(data, self, n, |b| f64::from(i32::from_le_bytes(b))),
            Scalar::U32 => read_n(data, self, n, |b| f64::from(u32::from_le_bytes(b))),
            Scalar::I64 => read_n(data, self, n, |b| i64::from_le_bytes(b) as f64),
            Scalar::U64 => read_n(data, self, n, |b| u64::from_le_bytes(b) as f64),
            Scalar::F32 => read_n(data, self, n, |b| f64::from(f32::from_le_bytes(b))),
            Scalar::F64 => read_n(data, self, n, f64::from_le_bytes),
        }
    }
}

/// `n` positions from three columns, in one pass without temporaries (the hot path of every
/// binary reader; `F32` coordinates are read bit-exactly).
fn xyz_column(data: &[u8], cols: [Column; 3], n: usize) -> Vec<[f32; 3]> {
    let one = |c: Column, i: usize| -> f32 {
        let s = c.base + i * c.stride;
        let b = data.get(s..).unwrap_or_default();
        c.kind.decode_f32(b, c.little_endian)
    };
    let mut out = Vec::with_capacity(n);
    if cols
        .iter()
        .all(|c| c.kind == Scalar::F32 && c.little_endian)
    {
        let f = |c: Column, i: usize| -> f32 {
            let s = c.base + i * c.stride;
            data.get(s..s + 4)
                .and_then(|b| <[u8; 4]>::try_from(b).ok())
                .map(f32::from_le_bytes)
                .unwrap_or_default()
        };
        let [x, y, z] = cols;
        for i in 0..n {
            out.push([f(x, i), f(y, i), f(z, i)]);
        }
    } else {
        let [x, y, z] = cols;
        for i in 0..n {
            out.push([one(x, i), one(y, i), one(z, i)]);
        }
    }
    out
}

/// The columns that fill a cloud's arrays, with the time field's name.
pub struct RoleColumns<'a> {
    /// x, y, z.
    pub xyz: [Column; 3],
    /// Intensity.
    pub intensity: Option<Column>,
    /// Time and the field's name.
    pub time: Option<(&'a str, Column)>,
    /// Ring.
    pub ring: Option<Column>,
}

/// Gathers `n` points from a binary buffer already checked to hold them.
pub fn gather_columns(data: &[u8], n: usize, c: &RoleColumns) -> Gathered {
    let xyz_f64 = c.xyz.iter().any(|col| col.kind == Scalar::F64).then(|| {
        let [x, y, z] = c.xyz.map(|col| col.f64s(data, n));
        x.into_iter()
            .zip(y)
            .zip(z)
            .map(|((x, y), z)| [x, y, z])
            .collect()
    });
    Gathered {
        xyz_m: xyz_column(data, c.xyz, n),
        xyz_f64,
        intensity: c.intensity.map(|col| col.f32s(data, n)),
        time_raw: c
            .time
            .map(|(name, col)| (name.to_string(), col.kind, col.f64s(data, n))),
        ring_raw: c.ring.map(|col| col.f64s(data, n)),
    }
}

/// The role arrays a reader has gathered, before time and ring are converted.
pub struct Gathered {
    /// Positions.
    pub xyz_m: Vec<[f32; 3]>,
    /// The positions as doubles, when a coordinate field stores doubles.
    pub xyz_f64: Option<Vec<[f64; 3]>>,
    /// Intensity, if a field filled it.
    pub intensity: Option<Vec<f32>>,
    /// Raw time values with the field's name and type.
    pub time_raw: Option<(String, Scalar, Vec<f64>)>,
    /// Raw ring values.
    pub ring_raw: Option<Vec<f64>>,
}

/// The cloud of `g` shaped `width × height`, with time in seconds, and the time unit found.
///
/// # Errors
/// A reason when a ring value is not an integer in 0..=65535 or the arrays disagree.
pub fn assemble(
    g: Gathered,
    width: u32,
    height: u32,
) -> Result<(PointCloud, Option<TimeUnit>), String> {
    let ring = match g.ring_raw {
        Some(raw) => Some(
            raw.iter()
                .enumerate()
                .map(|(i, &v)| {
                    ring_value(v).ok_or_else(|| {
                        format!("point {i} has ring {v}, not an integer in 0..=65535")
                    })
                })
                .collect::<Result<Vec<u16>, String>>()?,
        ),
        None => None,
    };
    let (time_s, unit) = match g.time_raw {
        Some((name, kind, mut raw)) => {
            let unit = time_to_seconds(&name, kind, &mut raw);
            (Some(raw), Some(unit))
        }
        None => (None, None),
    };
    let mut cloud = PointCloud::try_new(g.xyz_m, g.intensity, time_s, ring, width, height)
        .map_err(|e| e.to_string())?;
    if let Some(xyz) = g.xyz_f64 {
        cloud = cloud.with_xyz_f64(xyz).map_err(|e| e.to_string())?;
    }
    Ok((cloud, unit))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_follow_preference_and_case() {
        let f = [
            ("X", 1),
            ("y", 1),
            ("z", 1),
            ("rgb", 1),
            ("reflectivity", 1),
            ("scalar_Intensity", 1),
            ("normal", 3),
            ("timestamp", 1),
            ("t", 1),
            ("line", 1),
        ];
        let r = assign_roles(f.iter().map(|(n, c)| (*n, *c as usize)));
        let idx: Vec<Option<usize>> = r.iter().map(|(_, i)| *i).collect();
        assert_eq!(
            idx,
            vec![Some(0), Some(1), Some(2), Some(4), Some(8), Some(9)]
        );
        let none = assign_roles([("x", 3_usize)].iter().copied());
        assert_eq!(none[0].1, None);
    }

    #[test]
    fn time_units_follow_type_and_magnitude() {
        let mut v = vec![1_000_000.0, 2_500_000.0];
        assert_eq!(
            time_to_seconds("t", Scalar::U32, &mut v),
            TimeUnit::Nanoseconds
        );
        assert_eq!(v, vec![1e-3, 2.5e-3]);
        let mut v = vec![0.05_f64];
        assert_eq!(
            time_to_seconds("time", Scalar::F32, &mut v),
            TimeUnit::Seconds
        );
        assert_eq!(v, vec![0.05]);
        let mut v = vec![1.7e9];
        assert_eq!(
            time_to_seconds("timestamp", Scalar::F64, &mut v),
            TimeUnit::Seconds
        );
        let mut v = vec![1.7e18];
        assert_eq!(
            time_to_seconds("timestamp", Scalar::F64, &mut v),
            TimeUnit::Nanoseconds
        );
        assert!((v[0] - 1.7e9).abs() < 1e-3);
    }

    #[test]
    fn ascii_tokens_round_trip() {
        for v in [
            0.0_f32,
            -0.0,
            1.0,
            0.1,
            -3.25,
            1e-7,
            f32::MIN_POSITIVE,
            1e-45,
            f32::MAX,
            -f32::MAX,
            123456.79,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            let mut s = String::new();
            push_f32(&mut s, v);
            let back = Scalar::F32.parse_f32(&s).unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} -> {s}");
        }
        let mut s = String::new();
        push_f32(&mut s, f32::NAN);
        assert_eq!(s, "nan");
        for v in [0.0_f64, 1.0 / 3.0, 1e-300, 1.7e18, f64::MAX, 5e-324] {
            let mut s = String::new();
            push_f64(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
        assert_eq!(Scalar::U8.parse("200"), Some(200.0));
        assert_eq!(Scalar::I16.parse("-7"), Some(-7.0));
        assert_eq!(Scalar::U8.parse("x"), None);
        assert_eq!(ring_value(3.0), Some(3));
        assert_eq!(ring_value(3.5), None);
        assert_eq!(ring_value(-1.0), None);
    }

    #[test]
    fn decodes_both_endians() {
        assert_eq!(Scalar::U16.decode(&[1, 2], true), 513.0);
        assert_eq!(Scalar::U16.decode(&[1, 2], false), 258.0);
        assert_eq!(Scalar::I8.decode(&[0xff], true), -1.0);
        let b = 1.5_f32.to_be_bytes();
        assert_eq!(Scalar::F32.decode_f32(&b, false), 1.5);
        let b = (-2.25_f64).to_le_bytes();
        assert_eq!(Scalar::F64.decode(&b, true), -2.25);
    }
}
