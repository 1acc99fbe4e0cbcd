//! ROS messages without ROS: message definitions parsed from the text recordings carry, a
//! generic decoder for ROS 2 CDR and ROS 1 serialisation, and conversions of the sensor
//! messages the toolkit uses into its own types.

mod camera_info_msg;
mod decode;
mod image_msg;
mod livox_custom;
mod msg_def;
mod pointcloud2;
mod sensor;
mod value;

pub use camera_info_msg::{CameraInfoMsg, camera_info_from_msg};
pub use decode::{WireFormat, decode_message, dialect_of, wire_format_of};
pub use image_msg::{compressed_image_from_msg, image_from_msg};
pub use livox_custom::{LivoxScan, livox_custom_from_msg};
pub use msg_def::{
    Arity, Dialect, FieldDef, FieldType, MsgSchema, MsgType, Primitive, normalise_type_name,
    parse_msg_definition,
};
pub use pointcloud2::pointcloud2_from_msg;
pub use sensor::{SensorKind, SensorMsg, TopicDecoder};
pub use value::{MsgHeader, Stamp, Value};

/// A message definition or message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MsgError {
    /// The definition text is not valid.
    #[error("message definition line {line}: {reason}")]
    Definition {
        /// 1-based line in the definition text.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The message bytes do not fit the definition.
    #[error("{}at byte {offset}: {reason}", if field.is_empty() { String::new() } else { format!("field {field} ") })]
    Decode {
        /// Byte offset in the message data.
        offset: usize,
        /// The field path (`fields[3].name`); empty at the top level.
        field: String,
        /// What is wrong, with the numbers involved.
        reason: String,
    },
    /// The message decoded but is not a valid message of its type (a PointCloud2 whose
    /// `row_step` is shorter than its points).
    #[error("{0}")]
    Invalid(String),
}

impl MsgError {
    fn definition(line: usize, reason: impl Into<String>) -> Self {
        Self::Definition {
            line,
            reason: reason.into(),
        }
    }

    /// The same error inside field `name`.
    fn in_field(self, name: &str) -> Self {
        match self {
            Self::Decode {
                offset,
                field,
                reason,
            } => {
                let field = if field.is_empty() {
                    name.to_string()
                } else if field.starts_with('[') {
                    format!("{name}{field}")
                } else {
                    format!("{name}.{field}")
                };
                Self::Decode {
                    offset,
                    field,
                    reason,
                }
            }
            other => other,
        }
    }
}

impl From<String> for MsgError {
    fn from(reason: String) -> Self {
        Self::Invalid(reason)
    }
}
