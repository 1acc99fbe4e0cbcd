//! One decoder per topic: its parsed definition and wire format, and the conversion of its
//! messages into the toolkit's types, chosen by the message type's name.

use std::path::Path;

use super::MsgError;
use super::camera_info_msg::{CameraInfoMsg, camera_info_from_msg};
use super::decode::{WireFormat, decode_message, dialect_of, wire_format_of};
use super::image_msg::{compressed_image_from_msg, image_from_msg};
use super::livox_custom::{LivoxScan, livox_custom_from_msg};
use super::msg_def::{MsgSchema, normalise_type_name, parse_msg_definition};
use super::pointcloud2::pointcloud2_from_msg;
use super::value::{MsgHeader, Value};
use crate::cloud::PointCloud;
use crate::image::AnyImage;

/// The sensor message kinds the toolkit converts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    /// `sensor_msgs/PointCloud2`.
    PointCloud2,
    /// `sensor_msgs/Image`.
    Image,
    /// `sensor_msgs/CompressedImage`.
    CompressedImage,
    /// `sensor_msgs/CameraInfo`.
    CameraInfo,
    /// A Livox driver's `CustomMsg`.
    LivoxCustom,
}

impl SensorKind {
    /// The kind a message type name (`sensor_msgs/msg/Image`, `sensor_msgs/Image`) names.
    #[must_use]
    pub fn of_type(type_name: &str) -> Option<Self> {
        let t = normalise_type_name(type_name);
        Some(match t.as_str() {
            "sensor_msgs/PointCloud2" => Self::PointCloud2,
            "sensor_msgs/Image" => Self::Image,
            "sensor_msgs/CompressedImage" => Self::CompressedImage,
            "sensor_msgs/CameraInfo" => Self::CameraInfo,
            "livox_ros_driver/CustomMsg"
            | "livox_ros_driver2/CustomMsg"
            | "livox_interfaces/CustomMsg" => Self::LivoxCustom,
            _ => return None,
        })
    }
}

/// A converted sensor message.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorMsg {
    /// A point cloud (PointCloud2).
    Cloud(MsgHeader, PointCloud),
    /// An image (Image or CompressedImage).
    Image(MsgHeader, AnyImage),
    /// Camera calibration.
    CameraInfo(Box<CameraInfoMsg>),
    /// A Livox CustomMsg scan.
    Livox(LivoxScan),
}

impl SensorMsg {
    /// The message header.
    #[must_use]
    pub fn header(&self) -> &MsgHeader {
        match self {
            Self::Cloud(h, _) | Self::Image(h, _) => h,
            Self::CameraInfo(c) => &c.header,
            Self::Livox(l) => &l.header,
        }
    }
}

/// Decodes the messages of one topic.
#[derive(Debug, Clone)]
pub struct TopicDecoder {
    schema: MsgSchema,
    wire: WireFormat,
    kind: Option<SensorKind>,
}

impl TopicDecoder {
    /// A decoder for messages of `type_name` whose definition `schema_text` is in
    /// `schema_encoding` (`ros2msg`, `ros1msg`) and whose bytes are `message_encoding`
    /// (`cdr`, `ros1`).
    ///
    /// # Errors
    /// [`MsgError::Invalid`] for an unknown encoding; [`MsgError::Definition`] for a bad text.
    pub fn new(
        type_name: &str,
        schema_encoding: &str,
        schema_text: &str,
        message_encoding: &str,
    ) -> Result<Self, MsgError> {
        let dialect = dialect_of(schema_encoding).ok_or_else(|| {
            MsgError::Invalid(format!(
                "schema encoding `{schema_encoding}` is not supported (ros2msg, ros1msg)"
            ))
        })?;
        let wire = wire_format_of(message_encoding).ok_or_else(|| {
            MsgError::Invalid(format!(
                "message encoding `{message_encoding}` is not supported (cdr, ros1)"
            ))
        })?;
        Ok(Self {
            schema: parse_msg_definition(type_name, schema_text, dialect)?,
            wire,
            kind: SensorKind::of_type(type_name),
        })
    }

    /// The sensor kind of this topic's type, if the toolkit converts it.
    #[must_use]
    pub fn kind(&self) -> Option<SensorKind> {
        self.kind
    }

    /// The parsed definition.
    #[must_use]
    pub fn schema(&self) -> &MsgSchema {
        &self.schema
    }

    /// Decodes one message into a value tree.
    ///
    /// # Errors
    /// [`MsgError::Decode`] when the bytes do not fit the definition.
    pub fn decode<'a>(&'a self, data: &'a [u8]) -> Result<Value<'a>, MsgError> {
        decode_message(&self.schema, data, self.wire)
    }

    /// Decodes and converts one message; `source` and `topic` go into camera_info records.
    ///
    /// # Errors
    /// [`MsgError::Invalid`] when the type is not one the toolkit converts, or as the
    /// conversion reports.
    pub fn decode_sensor(
        &self,
        data: &[u8],
        source: &Path,
        topic: &str,
    ) -> Result<SensorMsg, MsgError> {
        let Some(kind) = self.kind else {
            return Err(MsgError::Invalid(format!(
                "message type `{}` is not a sensor type the toolkit converts",
                self.schema.types.first().map_or("", |t| t.name.as_str())
            )));
        };
        let v = self.decode(data)?;
        Ok(match kind {
            SensorKind::PointCloud2 => {
                let (h, c) = pointcloud2_from_msg(&v)?;
                SensorMsg::Cloud(h, c)
            }
            SensorKind::Image => {
                let (h, i) = image_from_msg(&v)?;
                SensorMsg::Image(h, i)
            }
            SensorKind::CompressedImage => {
                let (h, i) = compressed_image_from_msg(&v)?;
                SensorMsg::Image(h, i)
            }
            SensorKind::CameraInfo => {
                SensorMsg::CameraInfo(Box::new(camera_info_from_msg(&v, source, topic)?))
            }
            SensorKind::LivoxCustom => SensorMsg::Livox(livox_custom_from_msg(&v)?),
        })
    }
}
