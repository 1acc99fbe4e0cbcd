//! ROS message definitions as recordings carry them: MCAP `ros2msg` / `ros1msg` schema records
//! and ROS 1 bag connection records. The text is the root type's `.msg` file followed by its
//! dependencies, each after a line of `=` and a `MSG: pkg/Type` line.
//!
//! Only the structure is kept (field names, types, array shapes): constants and default values
//! play no part in decoding.

use super::MsgError;

/// Which ROS generation wrote the definition (`byte` is signed in ROS 1, `time` and `duration`
/// are built in there).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dialect {
    /// ROS 1 (`ros1msg`).
    Ros1,
    /// ROS 2 (`ros2msg`).
    Ros2,
}

/// A built-in field type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// `bool`.
    Bool,
    /// `int8` (and ROS 1 `byte`).
    I8,
    /// `uint8`, `char` (and ROS 2 `byte`).
    U8,
    /// `int16`.
    I16,
    /// `uint16`.
    U16,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `int64`.
    I64,
    /// `uint64`.
    U64,
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// `string` (bounded or not).
    String,
    /// `wstring` (ROS 2; decoding it is refused).
    WString,
    /// ROS 1 `time`: `uint32 sec, uint32 nsec`.
    Time,
    /// ROS 1 `duration`: `int32 sec, int32 nsec`.
    Duration,
}

impl Primitive {
    /// Bytes on the wire for fixed-size types; strings count their length prefix only.
    #[must_use]
    pub fn size(self) -> usize {
        match self {
            Self::Bool | Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 | Self::String | Self::WString => 4,
            Self::I64 | Self::U64 | Self::F64 | Self::Time | Self::Duration => 8,
        }
    }

    fn parse(name: &str, dialect: Dialect) -> Option<Self> {
        Some(match name {
            "bool" => Self::Bool,
            "int8" => Self::I8,
            "uint8" | "char" => Self::U8,
            "byte" if dialect == Dialect::Ros1 => Self::I8,
            "byte" | "octet" => Self::U8,
            "int16" => Self::I16,
            "uint16" => Self::U16,
            "int32" => Self::I32,
            "uint32" => Self::U32,
            "int64" => Self::I64,
            "uint64" => Self::U64,
            "float32" => Self::F32,
            "float64" => Self::F64,
            "string" => Self::String,
            "wstring" => Self::WString,
            "time" if dialect == Dialect::Ros1 => Self::Time,
            "duration" if dialect == Dialect::Ros1 => Self::Duration,
            s if s.starts_with("string<=") => Self::String,
            s if s.starts_with("wstring<=") => Self::WString,
            _ => return None,
        })
    }
}

/// A field's element type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    /// A built-in type.
    Primitive(Primitive),
    /// Another message type: its index in [`MsgSchema::types`].
    Nested(usize),
}

/// A field's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arity {
    /// One value.
    Single,
    /// `T[N]`: exactly N values, no length on the wire.
    Fixed(usize),
    /// `T[]` or `T[<=N]`: a `uint32` count, then the values.
    Sequence,
}

/// One field of a message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDef {
    /// The field's name.
    pub name: String,
    /// Its element type.
    pub ty: FieldType,
    /// Its shape.
    pub arity: Arity,
}

/// One message type: `pkg/Type` and its fields in wire order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgType {
    /// Normalised name, `pkg/Type` (ROS 2's `/msg/` dropped).
    pub name: String,
    /// Fields in order.
    pub fields: Vec<FieldDef>,
}

/// A parsed definition: the root type first, then every type it uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgSchema {
    /// `types[0]` is the message's own type.
    pub types: Vec<MsgType>,
    /// Which ROS generation's rules were used.
    pub dialect: Dialect,
}

/// `pkg/msg/Type` → `pkg/Type`.
#[must_use]
pub fn normalise_type_name(name: &str) -> String {
    let name = name.trim();
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

/// A field as written, before type names are resolved.
struct RawField {
    type_name: String,
    arity: Arity,
    name: String,
    line: usize,
}

/// A section of the text: a type's name and its fields.
struct RawType {
    name: String,
    fields: Vec<RawField>,
}

/// Types every ROS 2 message may use without the schema spelling them out.
const ROS2_BUILTINS: [(&str, &str); 2] = [
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
];

/// Parses a definition whose root type is `root_name` (`sensor_msgs/msg/PointCloud2`).
///
/// # Errors
/// [`MsgError::Definition`] naming the line when a line is not a field, a constant or a
/// separator, when a type is used but not defined, or when the text is an IDL (`ros2idl`).
pub fn parse_msg_definition(
    root_name: &str,
    text: &str,
    dialect: Dialect,
) -> Result<MsgSchema, MsgError> {
    let mut raw = vec![RawType {
        name: normalise_type_name(root_name),
        fields: Vec::new(),
    }];
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let t = line.trim();
        if t.starts_with("==") && t.chars().all(|c| c == '=') {
            continue;
        }
        if let Some(name) = t.strip_prefix("MSG:") {
            raw.push(RawType {
                name: normalise_type_name(name),
                fields: Vec::new(),
            });
            continue;
        }
        if t.starts_with("IDL:") {
            return Err(MsgError::definition(
                line_no,
                "IDL definitions (ros2idl) are not supported; record with ros2msg schemas",
            ));
        }
        if let (Some(f), Some(last)) = (parse_line(t, line_no)?, raw.last_mut()) {
            last.fields.push(f);
        }
    }
    if dialect == Dialect::Ros2 {
        for (name, body) in ROS2_BUILTINS {
            if !raw.iter().any(|r| r.name == name) {
                let fields = body
                    .lines()
                    .filter_map(|l| parse_line(l, 0).ok().flatten())
                    .collect();
                raw.push(RawType {
                    name: name.to_string(),
                    fields,
                });
            }
        }
    }
    resolve(&raw, dialect)
}

/// One line: a field, or `None` for blanks, comments and constants.
fn parse_line(line: &str, line_no: usize) -> Result<Option<RawField>, MsgError> {
    let code = line.split('#').next().unwrap_or_default().trim();
    if code.is_empty() {
        return Ok(None);
    }
    let (type_tok, rest) = code
        .split_once(char::is_whitespace)
        .ok_or_else(|| MsgError::definition(line_no, format!("`{code}` has no field name")))?;
    let rest = rest.trim_start();
    let name_end = rest
        .find(|c: char| c.is_whitespace() || c == '=')
        .unwrap_or(rest.len());
    let (name, after) = rest.split_at(name_end);
    if after.trim_start().starts_with('=') {
        return Ok(None); // a constant
    }
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(MsgError::definition(
            line_no,
            format!("`{name}` is not a field name"),
        ));
    }
    let (type_name, arity) = match type_tok.split_once('[') {
        None => (type_tok, Arity::Single),
        Some((base, dims)) => {
            let dims = dims.strip_suffix(']').ok_or_else(|| {
                MsgError::definition(line_no, format!("unclosed array in `{type_tok}`"))
            })?;
            let arity = if dims.is_empty() || dims.starts_with("<=") {
                Arity::Sequence
            } else {
                Arity::Fixed(dims.parse().map_err(|_| {
                    MsgError::definition(line_no, format!("bad array length in `{type_tok}`"))
                })?)
            };
            (base, arity)
        }
    };
    Ok(Some(RawField {
        type_name: type_name.to_string(),
        arity,
        name: name.to_string(),
        line: line_no,
    }))
}

/// Resolves type names to indices: full names, then names in the using type's package, then
/// ROS 1's bare `Header`, then any type with that short name.
fn resolve(raw: &[RawType], dialect: Dialect) -> Result<MsgSchema, MsgError> {
    let short = |n: &str| n.rsplit('/').next().unwrap_or(n).to_string();
    let find = |want: &str, user: &str| -> Option<usize> {
        let want = normalise_type_name(want);
        let pkg = user.split('/').next().unwrap_or_default();
        let candidates = [
            want.clone(),
            format!("{pkg}/{want}"),
            if want == "Header" {
                "std_msgs/Header".to_string()
            } else {
                String::new()
            },
        ];
        candidates
            .iter()
            .find_map(|c| raw.iter().position(|r| &r.name == c))
            .or_else(|| {
                (!want.contains('/'))
                    .then(|| raw.iter().position(|r| short(&r.name) == want))
                    .flatten()
            })
    };
    let mut types = Vec::with_capacity(raw.len());
    for r in raw {
        let mut fields = Vec::with_capacity(r.fields.len());
        for f in &r.fields {
            let ty = match Primitive::parse(&f.type_name, dialect) {
                Some(p) => FieldType::Primitive(p),
                None => FieldType::Nested(find(&f.type_name, &r.name).ok_or_else(|| {
                    MsgError::definition(
                        f.line,
                        format!(
                            "type `{}` of field `{}` is not defined in the schema",
                            f.type_name, f.name
                        ),
                    )
                })?),
            };
            fields.push(FieldDef {
                name: f.name.clone(),
                ty,
                arity: f.arity,
            });
        }
        types.push(MsgType {
            name: r.name.clone(),
            fields,
        });
    }
    Ok(MsgSchema { types, dialect })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEP: &str =
        "================================================================================";

    #[test]
    fn parses_ros2_pointcloud2_with_dependencies() {
        let text = format!(
            "# comment\nstd_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n\
             bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n\
             {SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
             {SEP}\nMSG: sensor_msgs/PointField\nuint8 INT8    = 1\nuint8 FLOAT32 = 7\n\
             string name\nuint32 offset\nuint8 datatype\nuint32 count\n"
        );
        let s = parse_msg_definition("sensor_msgs/msg/PointCloud2", &text, Dialect::Ros2).unwrap();
        assert_eq!(s.types[0].name, "sensor_msgs/PointCloud2");
        assert_eq!(s.types[0].fields.len(), 9);
        let fields = &s.types[0].fields[3];
        assert_eq!(fields.arity, Arity::Sequence);
        let FieldType::Nested(pf) = fields.ty else {
            panic!()
        };
        assert_eq!(s.types[pf].name, "sensor_msgs/PointField");
        assert_eq!(s.types[pf].fields.len(), 4, "constants are skipped");
        // builtin_interfaces/Time is supplied when the schema leaves it out.
        let FieldType::Nested(h) = s.types[0].fields[0].ty else {
            panic!()
        };
        let FieldType::Nested(t) = s.types[h].fields[0].ty else {
            panic!()
        };
        assert_eq!(s.types[t].fields[1].name, "nanosec");
    }

    #[test]
    fn parses_ros1_arrays_and_bare_header() {
        let text = format!(
            "Header header\nfloat64[9] K\nfloat64[] D\nstring<=8 s\nint32[<=3] b\nbyte c 5\n\
             {SEP}\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
        );
        let s = parse_msg_definition("sensor_msgs/CameraInfo", &text, Dialect::Ros1).unwrap();
        let f = &s.types[0].fields;
        assert_eq!(f[0].ty, FieldType::Nested(1));
        assert_eq!(f[1].arity, Arity::Fixed(9));
        assert_eq!(f[2].arity, Arity::Sequence);
        assert_eq!(f[3].ty, FieldType::Primitive(Primitive::String));
        assert_eq!(f[4].arity, Arity::Sequence);
        assert_eq!(f[5].ty, FieldType::Primitive(Primitive::I8));
        assert_eq!(
            s.types[1].fields[1].ty,
            FieldType::Primitive(Primitive::Time)
        );
    }

    #[test]
    fn undefined_types_and_bad_lines_name_the_line() {
        let e = parse_msg_definition("a/B", "int32 x\nFoo y\n", Dialect::Ros2).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        assert!(e.to_string().contains("Foo"), "{e}");
        let e = parse_msg_definition("a/B", "int32\n", Dialect::Ros2).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = parse_msg_definition("a/B", "IDL: a/B\nmodule a {};", Dialect::Ros2).unwrap_err();
        assert!(e.to_string().contains("IDL"), "{e}");
        let e = parse_msg_definition("a/B", "int32[x] v\n", Dialect::Ros2).unwrap_err();
        assert!(e.to_string().contains("array length"), "{e}");
    }
}
