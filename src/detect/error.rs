//! Errors of the fruit detector.

/// What can go wrong in `detect fruit`.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// The image is smaller than the detector can work on.
    #[error("the image is {width}x{height} px; the fruit detector needs at least {min}x{min} px")]
    TooSmall {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
        /// The smallest side accepted, px.
        min: u32,
    },
    /// A configuration value is out of its range.
    #[error("fruit detector setting `{field}` = {value} is out of range: {reason}")]
    BadConfig {
        /// The setting's name, as in the TOML file.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        reason: &'static str,
    },
    /// The image is gray; the detector needs colour.
    #[error(
        "the image is gray ({width}x{height} px); the fruit detector needs a colour (RGB) image"
    )]
    Gray {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
    },
}
