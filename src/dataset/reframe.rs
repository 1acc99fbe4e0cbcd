//! Crop and resize of a frame's outputs (`--crop WxH[+X+Y]`, `--resize WxH`): the rectified
//! images and both disparity maps cut to the same window, then scaled to the same size, and
//! the camera the written files now have (the rectified K moved and scaled).
//!
//! Trainers with fixed input shapes (GwcNet's KITTI evaluation pads to 1248×384) need the
//! files at a size they accept; doing it here keeps the ground truth exact: a crop copies the
//! values, a resize samples the disparity at the nearest source pixel and scales it by the
//! width ratio, so every valid output value is one measured value (scaled) and an invalid pixel
//! is never blended into a valid one (sparse LiDAR ground truth would be smeared otherwise).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::image::{AnyImage, ImageBuf};
use crate::project::RectifiedGeometry;

/// The largest side a crop or resize may ask for, pixels: bounds the memory of one frame
/// (four times the width of today's largest stereo sensors).
pub const MAX_SIDE_PX: u32 = 16_384;

/// A size in pixels, `WxH`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrameSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl FromStr for FrameSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parsed = s.split_once(['x', 'X']).and_then(|(w, h)| {
            Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?))
        });
        match parsed {
            Some((width, height))
                if (1..=MAX_SIDE_PX).contains(&width) && (1..=MAX_SIDE_PX).contains(&height) =>
            {
                Ok(Self { width, height })
            }
            _ => Err(format!(
                "expected WIDTHxHEIGHT in pixels, each 1 to {MAX_SIDE_PX} (such as 1248x384), \
                 got \"{s}\""
            )),
        }
    }
}

impl fmt::Display for FrameSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// A crop window of the rectified images.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Crop {
    /// The window's size.
    pub size: FrameSize,
    /// Its top-left corner `[x, y]` in the rectified image, pixels; absent: centred (rounded
    /// down), since no part of the image is a better default than another.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_px: Option<[u32; 2]>,
}

impl FromStr for Crop {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "expected WIDTHxHEIGHT or WIDTHxHEIGHT+X+Y in pixels (such as 1248x384 or \
                 1248x384+16+336), each side 1 to {MAX_SIDE_PX}, got \"{s}\""
            )
        };
        let mut parts = s.split('+');
        let size = parts
            .next()
            .unwrap_or_default()
            .parse::<FrameSize>()
            .map_err(|_| bad())?;
        let rest: Vec<&str> = parts.collect();
        let offset_px = match rest.as_slice() {
            [] => None,
            [x, y] => Some([
                x.trim().parse::<u32>().map_err(|_| bad())?,
                y.trim().parse::<u32>().map_err(|_| bad())?,
            ]),
            _ => return Err(bad()),
        };
        Ok(Self { size, offset_px })
    }
}

impl fmt::Display for Crop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.offset_px {
            Some([x, y]) => write!(f, "{}+{x}+{y}", self.size),
            None => write!(f, "{}", self.size),
        }
    }
}

/// The camera of the written files after a crop or resize (recorded in the manifest): the
/// rectified K moved by the crop and scaled by the resize, pixel centres kept aligned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputCamera {
    /// The crop window in the rectified image `[x, y, width, height]`, pixels (the whole image
    /// when no crop was asked for).
    pub crop_px: [u32; 4],
    /// Size of the written images and disparity maps `[width, height]`, pixels.
    pub size_px: [u32; 2],
    /// Resize factors `[x, y]` (written size over crop size); disparity values are scaled by
    /// the x factor.
    pub scale: [f64; 2],
    /// Focal length of the written images, x, pixels.
    pub fx_px: f64,
    /// Focal length of the written images, y, pixels.
    pub fy_px: f64,
    /// Principal point of the written images, x, pixels.
    pub cx_px: f64,
    /// Principal point of the written images, y, pixels.
    pub cy_px: f64,
    /// `fx · B` of the written images: disparity = `fx_b_px_m / z`, pixel·metres.
    pub fx_b_px_m: f64,
}

/// A crop and resize resolved against the rectified size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Reframe {
    x0: u32,
    y0: u32,
    crop_w: u32,
    crop_h: u32,
    out_w: u32,
    out_h: u32,
}

impl Reframe {
    /// The reframe of a `width × height` rectified image, `None` when neither a crop nor a
    /// resize is asked for (the files are then written exactly as without these settings).
    ///
    /// # Errors
    /// A sentence naming the crop and the image when the window does not fit in it.
    pub(crate) fn new(
        width: u32,
        height: u32,
        crop: Option<Crop>,
        resize: Option<FrameSize>,
    ) -> Result<Option<Self>, String> {
        if crop.is_none() && resize.is_none() {
            return Ok(None);
        }
        let (crop_w, crop_h, x0, y0) = match crop {
            None => (width, height, 0, 0),
            Some(c) => {
                let (w, h) = (c.size.width, c.size.height);
                if w > width || h > height {
                    return Err(format!(
                        "crop {c} is larger than the rectified image, {width}x{height}"
                    ));
                }
                let [x0, y0] = c.offset_px.unwrap_or([(width - w) / 2, (height - h) / 2]);
                if u64::from(x0) + u64::from(w) > u64::from(width)
                    || u64::from(y0) + u64::from(h) > u64::from(height)
                {
                    return Err(format!(
                        "crop {c} reaches outside the rectified image, {width}x{height} (its \
                         window ends at x {}, y {})",
                        u64::from(x0) + u64::from(w),
                        u64::from(y0) + u64::from(h)
                    ));
                }
                (w, h, x0, y0)
            }
        };
        let (out_w, out_h) = resize.map_or((crop_w, crop_h), |s| (s.width, s.height));
        Ok(Some(Self {
            x0,
            y0,
            crop_w,
            crop_h,
            out_w,
            out_h,
        }))
    }

    /// Written size over crop size, x and y.
    fn scale(&self) -> [f64; 2] {
        [
            f64::from(self.out_w) / f64::from(self.crop_w),
            f64::from(self.out_h) / f64::from(self.crop_h),
        ]
    }

    fn resized(&self) -> bool {
        (self.out_w, self.out_h) != (self.crop_w, self.crop_h)
    }

    /// Size of the written files.
    pub(crate) fn size(&self) -> (u32, u32) {
        (self.out_w, self.out_h)
    }

    /// The camera of the written files, from the rectified one. A written pixel centre `u'`
    /// sits at `(u' + 0.5) / s − 0.5 + x0` of the rectified image, hence `cx' = (cx − x0 +
    /// 0.5)·s − 0.5`.
    pub(crate) fn camera(&self, g: &RectifiedGeometry) -> OutputCamera {
        let [sx, sy] = self.scale();
        OutputCamera {
            crop_px: [self.x0, self.y0, self.crop_w, self.crop_h],
            size_px: [self.out_w, self.out_h],
            scale: [sx, sy],
            fx_px: g.fx_px * sx,
            fy_px: g.fy_px * sy,
            cx_px: (g.cx_px - f64::from(self.x0) + 0.5) * sx - 0.5,
            cy_px: (g.cy_px - f64::from(self.y0) + 0.5) * sy - 0.5,
            fx_b_px_m: g.fx_b_px_m * sx,
        }
    }

    fn crop<T: Copy + Default>(&self, b: &ImageBuf<T>) -> ImageBuf<T> {
        ImageBuf::from_fn(self.crop_w, self.crop_h, |x, y| {
            b.get(x + self.x0, y + self.y0).unwrap_or_default()
        })
    }

    /// The source index of written index `i` along an axis of `n` written and `m` source
    /// pixels: the pixel whose centre is nearest the written centre.
    fn nearest(i: u32, n: u32, m: u32) -> u32 {
        let src = (2 * u64::from(i) + 1) * u64::from(m) / (2 * u64::from(n));
        u32::try_from(src)
            .unwrap_or(u32::MAX)
            .min(m.saturating_sub(1))
    }

    /// A disparity map (non-finite: invalid) cropped, then resized by nearest-pixel sampling
    /// with its values scaled by the width ratio: invalid pixels stay invalid and no value is
    /// blended with a neighbour.
    pub(crate) fn disparity(&self, d: &ImageBuf<f32>) -> ImageBuf<f32> {
        let cropped = self.crop(d);
        if !self.resized() {
            return cropped;
        }
        let [sx, _] = self.scale();
        ImageBuf::from_fn(self.out_w, self.out_h, |x, y| {
            let sx_i = Self::nearest(x, self.out_w, self.crop_w);
            let sy_i = Self::nearest(y, self.out_h, self.crop_h);
            let v = cropped.get(sx_i, sy_i).unwrap_or(f32::NAN);
            // f64 so that the product is the correctly rounded scaled value.
            #[allow(clippy::cast_possible_truncation)]
            let scaled = (f64::from(v) * sx) as f32;
            scaled
        })
    }

    /// An image cropped, then resized with a triangle (linear) filter whose support widens
    /// with the reduction, so a downscale averages instead of aliasing. `None` only when a
    /// buffer disagrees with its own size.
    pub(crate) fn image(&self, img: &AnyImage) -> Option<AnyImage> {
        let (w, h) = (self.out_w, self.out_h);
        let resize = self.resized();
        Some(match img {
            AnyImage::Gray8(b) => {
                let c = self.crop(b);
                AnyImage::Gray8(if resize { resize_gray(&c, w, h)? } else { c })
            }
            AnyImage::Gray16(b) => {
                let c = self.crop(b);
                AnyImage::Gray16(if resize { resize_gray(&c, w, h)? } else { c })
            }
            AnyImage::Rgb8(b) => {
                let c = self.crop(b);
                AnyImage::Rgb8(if resize { resize_rgb(&c, w, h)? } else { c })
            }
            AnyImage::Rgb16(b) => {
                let c = self.crop(b);
                AnyImage::Rgb16(if resize { resize_rgb(&c, w, h)? } else { c })
            }
        })
    }
}

fn resize_gray<T>(b: &ImageBuf<T>, w: u32, h: u32) -> Option<ImageBuf<T>>
where
    T: image::Primitive + 'static,
    image::Luma<T>: image::Pixel<Subpixel = T>,
{
    let src = image::ImageBuffer::<image::Luma<T>, Vec<T>>::from_raw(
        b.width(),
        b.height(),
        b.as_slice().to_vec(),
    )?;
    let out = image::imageops::resize(&src, w, h, image::imageops::FilterType::Triangle);
    ImageBuf::from_vec(w, h, out.into_raw())
}

fn resize_rgb<T>(b: &ImageBuf<[T; 3]>, w: u32, h: u32) -> Option<ImageBuf<[T; 3]>>
where
    T: image::Primitive + 'static,
    image::Rgb<T>: image::Pixel<Subpixel = T>,
{
    let flat: Vec<T> = b.as_slice().iter().flatten().copied().collect();
    let src = image::ImageBuffer::<image::Rgb<T>, Vec<T>>::from_raw(b.width(), b.height(), flat)?;
    let out = image::imageops::resize(&src, w, h, image::imageops::FilterType::Triangle);
    let px = out
        .into_raw()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    ImageBuf::from_vec(w, h, px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_crops_parse_and_refuse_zero_or_huge() {
        assert_eq!(
            "1248x384".parse::<FrameSize>(),
            Ok(FrameSize {
                width: 1248,
                height: 384
            })
        );
        assert!("0x384".parse::<FrameSize>().is_err());
        assert!("1248x".parse::<FrameSize>().is_err());
        assert!("99999x10".parse::<FrameSize>().is_err());
        let c: Crop = "64x32+3+4".parse().unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(c.offset_px, Some([3, 4]));
        assert_eq!(c.to_string(), "64x32+3+4");
        assert!("64x32+3".parse::<Crop>().is_err());
    }

    #[test]
    fn resize_scales_values_by_the_width_and_keeps_invalid_invalid() {
        let d = ImageBuf::from_fn(4, 2, |x, y| {
            if x == 1 {
                f32::NAN
            } else {
                (x + 10 * y) as f32
            }
        });
        let r = Reframe::new(
            4,
            2,
            None,
            Some(FrameSize {
                width: 8,
                height: 2,
            }),
        )
        .unwrap_or_default()
        .unwrap_or_else(|| unreachable!());
        let out = r.disparity(&d);
        // Written x 2 and 3 sample source x 1 (invalid); 4 and 5 sample x 2 = 2 px · 2.
        assert!(out.get(2, 0).is_some_and(f32::is_nan) && out.get(3, 0).is_some_and(f32::is_nan));
        assert_eq!(out.get(4, 0), Some(4.0));
        assert_eq!(out.get(7, 1), Some(26.0));
    }
}
