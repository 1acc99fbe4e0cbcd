//! The stereo pair brought into the rectified frame the disparity lives in (OpenCV's
//! `initUndistortRectifyMap` + `remap` with bilinear interpolation).

use super::ProjectError;
use crate::camera::{MapPair, Rectification, Rig, Side, rectification_maps};
use crate::image::{AnyImage, ImageBuf, RemapPixel, remap_bilinear};

/// Rectification maps of both cameras, or none when the rig's images are already rectified.
#[derive(Clone, Debug)]
pub struct PairRectifier {
    maps: Option<[MapPair; 2]>,
    width: u32,
    height: u32,
    raw_size: [(u32, u32); 2],
}

impl PairRectifier {
    /// Builds the maps of `rig` for `rect`.
    ///
    /// # Errors
    /// [`ProjectError::BadRig`] without a right camera or when the maps cannot be built.
    pub fn new(rig: &Rig, rect: &Rectification) -> Result<Self, ProjectError> {
        let right = rig.right.as_ref().ok_or_else(|| ProjectError::BadRig {
            reason: "it has no right camera".into(),
        })?;
        let maps = if rig.images_rectified {
            None
        } else {
            Some(
                rectification_maps(&rig.left, right, rect).map_err(|e| ProjectError::BadRig {
                    reason: format!("building the rectification maps: {e}"),
                })?,
            )
        };
        Ok(Self {
            maps,
            width: rect.width,
            height: rect.height,
            raw_size: [
                (rig.left.width, rig.left.height),
                (right.width, right.height),
            ],
        })
    }

    /// The size a raw image of `side` must have, pixels.
    #[must_use]
    pub fn raw_size(&self, side: Side) -> (u32, u32) {
        match side {
            Side::Left => self.raw_size[0],
            Side::Right => self.raw_size[1],
        }
    }

    /// The image of `side` in the rectified frame.
    ///
    /// # Errors
    /// [`ProjectError::SizeMismatch`] when the image's size is not the camera's (or, for
    /// rectified rigs, the rectified size).
    pub fn rectify(&self, image: &AnyImage, side: Side) -> Result<AnyImage, ProjectError> {
        let expected = match self.maps {
            Some(_) => self.raw_size(side),
            None => (self.width, self.height),
        };
        if (image.width(), image.height()) != expected {
            return Err(ProjectError::SizeMismatch {
                what: match side {
                    Side::Left => "the left image",
                    Side::Right => "the right image",
                },
                got_width: image.width(),
                got_height: image.height(),
                width: expected.0,
                height: expected.1,
            });
        }
        let Some(maps) = &self.maps else {
            return Ok(image.clone());
        };
        let (mx, my) = match side {
            Side::Left => &maps[0],
            Side::Right => &maps[1],
        };
        fn remap<P: RemapPixel>(
            src: &ImageBuf<P>,
            mx: &ImageBuf<f32>,
            my: &ImageBuf<f32>,
        ) -> Result<ImageBuf<P>, ProjectError> {
            remap_bilinear(src, mx, my).map_err(|e| ProjectError::BadConfig {
                reason: e.to_string(),
            })
        }
        match image {
            AnyImage::Gray8(g) => Ok(AnyImage::Gray8(remap(g, mx, my)?)),
            AnyImage::Rgb8(c) => Ok(AnyImage::Rgb8(remap(c, mx, my)?)),
            AnyImage::Gray16(g) => Ok(AnyImage::Gray16(remap(g, mx, my)?)),
            AnyImage::Rgb16(c) => Ok(AnyImage::Rgb16(remap(c, mx, my)?)),
        }
    }

    /// Both images of a pair in the rectified frame, remapped in parallel.
    ///
    /// # Errors
    /// As [`Self::rectify`], the left image's error first.
    pub fn rectify_pair(
        &self,
        left: &AnyImage,
        right: &AnyImage,
    ) -> Result<(AnyImage, AnyImage), ProjectError> {
        let (l, r) = rayon::join(
            || self.rectify(left, Side::Left),
            || self.rectify(right, Side::Right),
        );
        Ok((l?, r?))
    }
}
