//! Walks a parsed message definition over serialised bytes: CDR as ROS 2 writes it (XCDR1, the
//! 4-byte encapsulation header, then little- or big-endian values aligned to their size relative
//! to the end of that header, at most 8), or ROS 1's serialisation (little-endian, packed, no
//! alignment, `uint32` lengths).
//!
//! Every count read from the data is checked against the bytes that remain before anything is
//! allocated, so a corrupt length gives an error, not an allocation.

use super::MsgError;
use super::msg_def::{Arity, Dialect, FieldType, MsgSchema, Primitive};
use super::value::Value;

/// How the message bytes are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireFormat {
    /// ROS 2 CDR with its encapsulation header (MCAP `message_encoding = cdr`).
    Cdr,
    /// ROS 1 serialisation (MCAP `ros1`, ROS 1 bags).
    Ros1,
}

/// Nesting deeper than this is taken as a cyclic definition.
const MAX_DEPTH: usize = 64;

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    /// Where alignment is counted from (after the CDR encapsulation header).
    origin: usize,
    little_endian: bool,
    align: bool,
}

impl<'a> Reader<'a> {
    fn fail(&self, reason: impl Into<String>) -> MsgError {
        MsgError::Decode {
            offset: self.pos,
            field: String::new(),
            reason: reason.into(),
        }
    }

    fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn align_to(&mut self, n: usize) {
        if self.align && n > 1 {
            let rel = self.pos - self.origin;
            self.pos += (n - rel % n) % n;
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], MsgError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = self.data.get(self.pos..end).unwrap_or_default();
                self.pos = end;
                Ok(s)
            }
            None => Err(self.fail(format!(
                "needs {n} bytes but the message has {} left",
                self.remaining()
            ))),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], MsgError> {
        self.align_to(N);
        let b = self.take(N)?;
        let mut a = [0_u8; N];
        a.copy_from_slice(b);
        if !self.little_endian {
            a.reverse();
        }
        Ok(a)
    }

    fn u32(&mut self) -> Result<u32, MsgError> {
        self.array::<4>().map(u32::from_le_bytes)
    }

    /// A count of elements at least `min_size` bytes each, checked against what remains.
    fn count(&mut self, min_size: usize) -> Result<usize, MsgError> {
        let n = self.u32()? as usize;
        self.check_count(n, min_size)?;
        Ok(n)
    }

    fn check_count(&self, n: usize, min_size: usize) -> Result<(), MsgError> {
        if n.saturating_mul(min_size.max(1)) > self.remaining() {
            return Err(self.fail(format!(
                "claims {n} elements of at least {} bytes but the message has {} bytes left",
                min_size.max(1),
                self.remaining()
            )));
        }
        Ok(())
    }

    fn string(&mut self, cdr: bool) -> Result<String, MsgError> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        // CDR counts the terminating NUL; ROS 1 does not write one.
        let b = if cdr {
            b.strip_suffix(&[0]).unwrap_or(b)
        } else {
            b
        };
        Ok(String::from_utf8_lossy(b).into_owned())
    }
}

/// The smallest number of bytes an element of `ty` occupies (0 for an empty message).
fn min_size(schema: &MsgSchema, ty: FieldType, depth: usize) -> usize {
    match ty {
        FieldType::Primitive(p) => p.size(),
        FieldType::Nested(i) if depth < MAX_DEPTH => schema.types.get(i).map_or(0, |t| {
            t.fields
                .iter()
                .map(|f| match f.arity {
                    Arity::Single => min_size(schema, f.ty, depth + 1),
                    Arity::Fixed(n) => n.saturating_mul(min_size(schema, f.ty, depth + 1)),
                    Arity::Sequence => 4,
                })
                .fold(0_usize, usize::saturating_add)
        }),
        FieldType::Nested(_) => 0,
    }
}

/// Decodes `data` as a message of `schema`'s root type.
///
/// # Errors
/// [`MsgError::Decode`] with the byte offset and the field path when the data is shorter than the
/// definition needs, a count exceeds the bytes present, the CDR representation is not plain
/// CDR, or a `wstring` is met.
pub fn decode_message<'a>(
    schema: &'a MsgSchema,
    data: &'a [u8],
    wire: WireFormat,
) -> Result<Value<'a>, MsgError> {
    let mut r = Reader {
        data,
        pos: 0,
        origin: 0,
        little_endian: true,
        align: false,
    };
    if wire == WireFormat::Cdr {
        let head = r.take(4)?;
        r.little_endian = match head.get(..2) {
            Some([0, 1]) => true,
            Some([0, 0]) => false,
            _ => {
                r.pos = 0;
                return Err(r.fail(format!(
                    "CDR representation {:02x?} is not plain CDR (00 00 or 00 01)",
                    head.get(..2).unwrap_or_default()
                )));
            }
        };
        r.origin = 4;
        r.align = true;
    }
    let v = decode_type(schema, 0, &mut r, 0)?;
    Ok(v)
}

fn decode_type<'a>(
    schema: &'a MsgSchema,
    index: usize,
    r: &mut Reader<'a>,
    depth: usize,
) -> Result<Value<'a>, MsgError> {
    if depth > MAX_DEPTH {
        return Err(r.fail("message types nest more than 64 deep (a cyclic definition?)"));
    }
    let Some(ty) = schema.types.get(index) else {
        return Err(r.fail(format!("no message type {index}")));
    };
    let mut out = Vec::with_capacity(ty.fields.len());
    for f in &ty.fields {
        let v = decode_field(schema, f.ty, f.arity, r, depth).map_err(|e| e.in_field(&f.name))?;
        out.push((f.name.as_str(), v));
    }
    Ok(Value::Struct(out))
}

fn decode_field<'a>(
    schema: &'a MsgSchema,
    ty: FieldType,
    arity: Arity,
    r: &mut Reader<'a>,
    depth: usize,
) -> Result<Value<'a>, MsgError> {
    let n = match arity {
        Arity::Single => return decode_one(schema, ty, r, depth),
        Arity::Fixed(n) => {
            r.check_count(n, min_size(schema, ty, depth))?;
            n
        }
        Arity::Sequence => r.count(min_size(schema, ty, depth))?,
    };
    if let FieldType::Primitive(Primitive::U8 | Primitive::I8) = ty {
        return r.take(n).map(Value::Bytes);
    }
    let mut items = Vec::with_capacity(n);
    for i in 0..n {
        items.push(decode_one(schema, ty, r, depth).map_err(|e| e.in_field(&format!("[{i}]")))?);
    }
    Ok(Value::Array(items))
}

fn decode_one<'a>(
    schema: &'a MsgSchema,
    ty: FieldType,
    r: &mut Reader<'a>,
    depth: usize,
) -> Result<Value<'a>, MsgError> {
    let p = match ty {
        FieldType::Nested(i) => return decode_type(schema, i, r, depth + 1),
        FieldType::Primitive(p) => p,
    };
    Ok(match p {
        Primitive::Bool => Value::Bool(r.array::<1>()?[0] != 0),
        Primitive::I8 => Value::Int(i64::from(i8::from_le_bytes(r.array()?))),
        Primitive::U8 => Value::UInt(u64::from(r.array::<1>()?[0])),
        Primitive::I16 => Value::Int(i64::from(i16::from_le_bytes(r.array()?))),
        Primitive::U16 => Value::UInt(u64::from(u16::from_le_bytes(r.array()?))),
        Primitive::I32 => Value::Int(i64::from(i32::from_le_bytes(r.array()?))),
        Primitive::U32 => Value::UInt(u64::from(r.u32()?)),
        Primitive::I64 => Value::Int(i64::from_le_bytes(r.array()?)),
        Primitive::U64 => Value::UInt(u64::from_le_bytes(r.array()?)),
        Primitive::F32 => Value::F32(f32::from_le_bytes(r.array()?)),
        Primitive::F64 => Value::F64(f64::from_le_bytes(r.array()?)),
        Primitive::String => Value::Str(r.string(r.align)?),
        Primitive::WString => return Err(r.fail("wstring fields are not supported")),
        Primitive::Time | Primitive::Duration => {
            let sec = r.array::<4>()?;
            let nsec = r.array::<4>()?;
            let (sec, nsec) = if p == Primitive::Time {
                (
                    Value::UInt(u64::from(u32::from_le_bytes(sec))),
                    Value::UInt(u64::from(u32::from_le_bytes(nsec))),
                )
            } else {
                (
                    Value::Int(i64::from(i32::from_le_bytes(sec))),
                    Value::Int(i64::from(i32::from_le_bytes(nsec))),
                )
            };
            Value::Struct(vec![("sec", sec), ("nsec", nsec)])
        }
    })
}

/// The wire format a recording's message encoding names: `cdr` or `ros1`.
#[must_use]
pub fn wire_format_of(message_encoding: &str) -> Option<WireFormat> {
    match message_encoding {
        "cdr" => Some(WireFormat::Cdr),
        "ros1" => Some(WireFormat::Ros1),
        _ => None,
    }
}

/// The definition dialect a schema encoding names: `ros2msg` or `ros1msg`.
#[must_use]
pub fn dialect_of(schema_encoding: &str) -> Option<Dialect> {
    match schema_encoding {
        "ros2msg" => Some(Dialect::Ros2),
        "ros1msg" => Some(Dialect::Ros1),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::super::msg_def::parse_msg_definition;
    use super::*;

    fn schema(text: &str, d: Dialect) -> MsgSchema {
        parse_msg_definition("t/T", text, d).unwrap()
    }

    #[test]
    fn cdr_aligns_relative_to_the_header() {
        // uint8 a; uint32 b; uint8 c; float64 d; string s; int16[] v
        let s = schema(
            "uint8 a\nuint32 b\nuint8 c\nfloat64 d\nstring s\nint16[] v\n",
            Dialect::Ros2,
        );
        let mut le = vec![0, 1, 0, 0, 7, 0, 0, 0];
        le.extend(0xdead_beef_u32.to_le_bytes());
        le.push(9);
        le.extend([0; 7]);
        le.extend(2.5_f64.to_le_bytes());
        le.extend(3_u32.to_le_bytes());
        le.extend(b"hi\0");
        le.push(0); // pad to 4
        le.extend(2_u32.to_le_bytes());
        le.extend((-3_i16).to_le_bytes());
        le.extend(4_i16.to_le_bytes());
        let v = decode_message(&s, &le, WireFormat::Cdr).unwrap();
        assert_eq!(v.u64_of("a").unwrap(), 7);
        assert_eq!(v.u64_of("b").unwrap(), 0xdead_beef);
        assert_eq!(v.u64_of("c").unwrap(), 9);
        assert_eq!(v.field("d").unwrap(), &Value::F64(2.5));
        assert_eq!(v.str_of("s").unwrap(), "hi");
        assert_eq!(
            v.field("v").unwrap(),
            &Value::Array(vec![Value::Int(-3), Value::Int(4)])
        );
        // Big-endian, same layout.
        let mut be = vec![0, 0, 0, 0, 7, 0, 0, 0];
        be.extend(0xdead_beef_u32.to_be_bytes());
        be.push(9);
        be.extend([0; 7]);
        be.extend(2.5_f64.to_be_bytes());
        be.extend(3_u32.to_be_bytes());
        be.extend(b"hi\0");
        be.push(0);
        be.extend(2_u32.to_be_bytes());
        be.extend((-3_i16).to_be_bytes());
        be.extend(4_i16.to_be_bytes());
        assert_eq!(decode_message(&s, &be, WireFormat::Cdr).unwrap(), v);
    }

    #[test]
    fn ros1_is_packed_with_time_builtin() {
        let s = schema(
            "uint8 a\nuint32 b\ntime t\nstring s\nuint8[] d\n",
            Dialect::Ros1,
        );
        let mut b = vec![7];
        b.extend(5_u32.to_le_bytes());
        b.extend(10_u32.to_le_bytes());
        b.extend(20_u32.to_le_bytes());
        b.extend(2_u32.to_le_bytes());
        b.extend(b"ok");
        b.extend(3_u32.to_le_bytes());
        b.extend([1, 2, 3]);
        let v = decode_message(&s, &b, WireFormat::Ros1).unwrap();
        assert_eq!(v.u64_of("b").unwrap(), 5);
        let st = v.field("t").unwrap().as_stamp().unwrap();
        assert_eq!(st.ns(), 10_000_000_020);
        assert_eq!(v.str_of("s").unwrap(), "ok");
        assert_eq!(v.bytes_of("d").unwrap(), &[1, 2, 3]);
    }

    #[test]
    fn short_data_and_huge_counts_are_errors_with_offsets() {
        let s = schema("uint32 a\nfloat64[] big\n", Dialect::Ros2);
        let mut b = vec![0, 1, 0, 0];
        b.extend(1_u32.to_le_bytes());
        b.extend(u32::MAX.to_le_bytes());
        let e = decode_message(&s, &b, WireFormat::Cdr).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("big") && msg.contains("byte 12"), "{msg}");
        let e = decode_message(&s, &b[..6], WireFormat::Cdr).unwrap_err();
        assert!(e.to_string().contains("field a"), "{e}");
        let e = decode_message(&s, &[0, 6, 0, 0], WireFormat::Cdr).unwrap_err();
        assert!(e.to_string().contains("not plain CDR"), "{e}");
    }
}
