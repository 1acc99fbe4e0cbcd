//! Flag value types shared by several subcommands.

use std::str::FromStr;

/// An image size given as `WIDTHxHEIGHT` in pixels (`1242x375`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl FromStr for ImageSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("expected WIDTHxHEIGHT, got \"{s}\""))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| n > 0 && n <= 1 << 16)
        };
        match (parse(w), parse(h)) {
            (Some(width), Some(height)) => Ok(Self { width, height }),
            _ => Err(format!(
                "expected WIDTHxHEIGHT with sides in 1..=65536, got \"{s}\""
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_sizes() {
        assert_eq!(
            "1242x375".parse::<ImageSize>(),
            Ok(ImageSize {
                width: 1242,
                height: 375
            })
        );
        assert!("1242".parse::<ImageSize>().is_err());
        assert!("0x5".parse::<ImageSize>().is_err());
        assert!("100000x5".parse::<ImageSize>().is_err());
    }
}
