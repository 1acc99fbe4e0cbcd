//! A decoded message: a tree of values that borrows names from its definition and byte arrays
//! from the message data, with accessors that say which field is missing or mistyped.

/// A decoded field value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value<'a> {
    /// `bool`.
    Bool(bool),
    /// Any signed integer type.
    Int(i64),
    /// Any unsigned integer type.
    UInt(u64),
    /// `float32`.
    F32(f32),
    /// `float64`.
    F64(f64),
    /// `string` (invalid UTF-8 replaced).
    Str(String),
    /// `uint8[]`, `int8[]`, `byte[]`, `char[]` (fixed or not), borrowed from the message.
    Bytes(&'a [u8]),
    /// Any other array.
    Array(Vec<Value<'a>>),
    /// A nested message: fields in definition order.
    Struct(Vec<(&'a str, Value<'a>)>),
}

/// A header stamp: seconds and nanoseconds as the message holds them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: i64,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Stamp {
    /// Nanoseconds since the clock's epoch.
    #[must_use]
    pub fn ns(self) -> i64 {
        self.sec
            .saturating_mul(1_000_000_000)
            .saturating_add(i64::from(self.nanosec))
    }
}

/// A `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MsgHeader {
    /// The stamp.
    pub stamp: Stamp,
    /// The frame.
    pub frame_id: String,
}

impl<'a> Value<'a> {
    /// What kind of value this is, for messages.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Int(_) => "signed integer",
            Self::UInt(_) => "unsigned integer",
            Self::F32(_) => "float32",
            Self::F64(_) => "float64",
            Self::Str(_) => "string",
            Self::Bytes(_) => "byte array",
            Self::Array(_) => "array",
            Self::Struct(_) => "message",
        }
    }

    /// The field `name` of a message value.
    ///
    /// # Errors
    /// A reason naming the field when it is missing or this is not a message.
    pub fn field(&self, name: &str) -> Result<&Value<'a>, String> {
        match self {
            Self::Struct(fields) => fields
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| v)
                .ok_or_else(|| format!("the message has no field `{name}`")),
            other => Err(format!(
                "field `{name}` asked of a {}, not a message",
                other.kind()
            )),
        }
    }

    /// The first of `names` that the message has.
    ///
    /// # Errors
    /// A reason listing the names when none is present.
    pub fn field_any(&self, names: &[&str]) -> Result<&Value<'a>, String> {
        names
            .iter()
            .find_map(|n| self.field(n).ok())
            .ok_or_else(|| format!("the message has none of the fields {names:?}"))
    }

    /// An integer field as `u64`.
    ///
    /// # Errors
    /// When the field is missing, negative or not an integer.
    pub fn u64_of(&self, name: &str) -> Result<u64, String> {
        match self.field(name)? {
            Self::UInt(v) => Ok(*v),
            Self::Int(v) => u64::try_from(*v).map_err(|_| format!("`{name}` is negative: {v}")),
            Self::Bool(b) => Ok(u64::from(*b)),
            other => Err(format!("`{name}` is a {}, not an integer", other.kind())),
        }
    }

    /// An integer field as `u32`.
    ///
    /// # Errors
    /// When the field is missing, out of range or not an integer.
    pub fn u32_of(&self, name: &str) -> Result<u32, String> {
        let v = self.u64_of(name)?;
        u32::try_from(v).map_err(|_| format!("`{name}` = {v} exceeds u32"))
    }

    /// A boolean (or integer) field as `bool`.
    ///
    /// # Errors
    /// When the field is missing or not a bool or integer.
    pub fn bool_of(&self, name: &str) -> Result<bool, String> {
        Ok(self.u64_of(name)? != 0)
    }

    /// A string field.
    ///
    /// # Errors
    /// When the field is missing or not a string.
    pub fn str_of(&self, name: &str) -> Result<&str, String> {
        match self.field(name)? {
            Self::Str(s) => Ok(s),
            other => Err(format!("`{name}` is a {}, not a string", other.kind())),
        }
    }

    /// A byte-array field.
    ///
    /// # Errors
    /// When the field is missing or not a byte array.
    pub fn bytes_of(&self, name: &str) -> Result<&'a [u8], String> {
        match self.field(name)? {
            Self::Bytes(b) => Ok(b),
            Self::Array(a) if a.is_empty() => Ok(&[]),
            other => Err(format!("`{name}` is a {}, not a byte array", other.kind())),
        }
    }

    /// An array field's elements.
    ///
    /// # Errors
    /// When the field is missing or not an array.
    pub fn array_of(&self, name: &str) -> Result<&[Value<'a>], String> {
        match self.field(name)? {
            Self::Array(a) => Ok(a),
            Self::Bytes([]) => Ok(&[]),
            other => Err(format!("`{name}` is a {}, not an array", other.kind())),
        }
    }

    /// This value as `f64` (any number).
    ///
    /// # Errors
    /// When it is not a number.
    pub fn as_f64(&self) -> Result<f64, String> {
        match self {
            Self::F64(v) => Ok(*v),
            Self::F32(v) => Ok(f64::from(*v)),
            Self::Int(v) => Ok(*v as f64),
            Self::UInt(v) => Ok(*v as f64),
            other => Err(format!("a {} is not a number", other.kind())),
        }
    }

    /// A numeric array field as `f64`s.
    ///
    /// # Errors
    /// When the field is missing or holds something other than numbers.
    pub fn f64s_of(&self, name: &str) -> Result<Vec<f64>, String> {
        match self.field(name)? {
            Self::Bytes(b) => Ok(b.iter().map(|&v| f64::from(v)).collect()),
            Self::Array(a) => a
                .iter()
                .map(|v| v.as_f64().map_err(|e| format!("`{name}`: {e}")))
                .collect(),
            other => Err(format!("`{name}` is a {}, not an array", other.kind())),
        }
    }

    /// A `builtin_interfaces/Time` (`sec`, `nanosec`) or ROS 1 `time` (`sec`, `nsec`) value.
    ///
    /// # Errors
    /// When the fields are missing or out of range.
    pub fn as_stamp(&self) -> Result<Stamp, String> {
        let sec = match self.field("sec")? {
            Self::Int(v) => *v,
            Self::UInt(v) => i64::try_from(*v).map_err(|_| format!("sec {v} out of range"))?,
            other => return Err(format!("`sec` is a {}", other.kind())),
        };
        let ns = match self.field_any(&["nanosec", "nsec"])? {
            Self::UInt(v) => *v,
            Self::Int(v) => u64::try_from(*v).map_err(|_| format!("nanosec {v} is negative"))?,
            other => return Err(format!("`nanosec` is a {}", other.kind())),
        };
        let nanosec = u32::try_from(ns).map_err(|_| format!("nanosec {ns} out of range"))?;
        Ok(Stamp { sec, nanosec })
    }

    /// The message's `header` field (`std_msgs/Header`).
    ///
    /// # Errors
    /// When the header is missing or malformed.
    pub fn header(&self) -> Result<MsgHeader, String> {
        let h = self.field("header")?;
        Ok(MsgHeader {
            stamp: h.field("stamp")?.as_stamp()?,
            frame_id: h.str_of("frame_id")?.to_string(),
        })
    }
}
