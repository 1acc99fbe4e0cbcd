//! mrcal `.cameramodel` files: a Python dict literal with `lensmodel`, `intrinsics`
//! (`fx fy cx cy` then the model's coefficients), `extrinsics` (`rt_cam_ref`: Rodrigues vector,
//! then translation) and `imagersize`. Only the OpenCV-family models and the pinhole are read
//! (`LENSMODEL_PINHOLE`, `LENSMODEL_OPENCV4/5/8`: the same coefficient order as OpenCV's).
//! Other keys (`optimization_inputs`, `valid_intrinsics_region`, …) are parsed and ignored.

use std::path::Path;

use nalgebra::Vector3;

use crate::camera::{CameraModel, Distortion, ModelKind, Rig, RigQuality};
use crate::geom::{Left, Right, Transform, World};
use crate::io::IoError;

const FORMAT: &str = "mrcal cameramodel";
/// Nesting deeper than this is refused (no recursion blow-up on hostile input).
const MAX_DEPTH: usize = 32;

/// A Python literal value, as far as `.cameramodel` files use them.
#[derive(Debug)]
enum Value {
    Str(String),
    Num(f64),
    List(Vec<Value>),
    Dict(Vec<(String, Value)>),
    /// `True`, `None`, bytes, calls such as `array(...)`: kept only to be skipped.
    Other,
}

struct Parser<'a> {
    s: &'a [u8],
    pos: usize,
}

impl Parser<'_> {
    fn err(&self, what: &str) -> (usize, String) {
        (self.pos, what.to_owned())
    }

    /// Skips whitespace and `#` comments.
    fn skip(&mut self) {
        while let Some(&c) = self.s.get(self.pos) {
            if c == b'#' {
                while self.s.get(self.pos).is_some_and(|&c| c != b'\n') {
                    self.pos += 1;
                }
            } else if c.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip();
        self.s.get(self.pos).copied()
    }

    fn string(&mut self) -> Result<String, (usize, String)> {
        let quote = self
            .s
            .get(self.pos)
            .copied()
            .ok_or_else(|| self.err("end of file"))?;
        let start = self.pos + 1;
        let mut i = start;
        loop {
            match self.s.get(i) {
                None => return Err((start, "unterminated string".into())),
                Some(b'\\') => i += 2,
                Some(&c) if c == quote => break,
                Some(_) => i += 1,
            }
        }
        self.pos = i + 1;
        Ok(String::from_utf8_lossy(self.s.get(start..i).unwrap_or_default()).into_owned())
    }

    /// `open … close` of comma-separated items, each parsed by `item`.
    fn seq<T>(
        &mut self,
        close: u8,
        depth: usize,
        mut item: impl FnMut(&mut Self, usize) -> Result<T, (usize, String)>,
    ) -> Result<Vec<T>, (usize, String)> {
        self.pos += 1;
        let mut out = Vec::new();
        loop {
            match self.peek() {
                Some(c) if c == close => {
                    self.pos += 1;
                    return Ok(out);
                }
                None => return Err(self.err("unterminated bracket")),
                _ => {}
            }
            out.push(item(self, depth + 1)?);
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(c) if c == close => {}
                _ => return Err(self.err("expected `,` or a closing bracket")),
            }
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, (usize, String)> {
        if depth > MAX_DEPTH {
            return Err(self.err("nested too deeply"));
        }
        match self.peek() {
            None => Err(self.err("end of file where a value was expected")),
            Some(b'\'' | b'"') => self.string().map(Value::Str),
            Some(b'[') => self.seq(b']', depth, Self::value).map(Value::List),
            Some(b'(') => self.seq(b')', depth, Self::value).map(Value::List),
            Some(b'{') => self
                .seq(b'}', depth, |p, d| {
                    let key = match p.value(d)? {
                        Value::Str(k) => k,
                        _ => return Err(p.err("a dict key that is not a string")),
                    };
                    if p.peek() != Some(b':') {
                        return Err(p.err("expected `:`"));
                    }
                    p.pos += 1;
                    Ok((key, p.value(d)?))
                })
                .map(Value::Dict),
            Some(c) if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' => {
                let start = self.pos;
                while self
                    .s
                    .get(self.pos)
                    .is_some_and(|c| c.is_ascii_alphanumeric() || b"+-._".contains(c))
                {
                    self.pos += 1;
                }
                let text = String::from_utf8_lossy(self.s.get(start..self.pos).unwrap_or_default())
                    .replace('_', "");
                text.parse::<f64>()
                    .map(Value::Num)
                    .map_err(|_| (start, format!("bad number `{text}`")))
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                while self
                    .s
                    .get(self.pos)
                    .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_' || *c == b'.')
                {
                    self.pos += 1;
                }
                match self.s.get(self.pos) {
                    // b'…' bytes (optimization_inputs).
                    Some(b'\'' | b'"') => self.string().map(|_| Value::Other),
                    // array([...], dtype=float) and the like.
                    Some(b'(') => self
                        .seq(b')', depth, |p, d| {
                            let v = p.value(d)?;
                            if p.peek() == Some(b'=') {
                                p.pos += 1;
                                p.value(d)?;
                            }
                            Ok(v)
                        })
                        .map(|_| Value::Other),
                    _ => Ok(Value::Other),
                }
            }
            Some(c) => Err(self.err(&format!("unexpected character `{}`", char::from(c)))),
        }
    }
}

/// Whether the text looks like a `.cameramodel`: a dict with `lensmodel` and `intrinsics` keys.
#[must_use]
pub fn looks_like_mrcal_cameramodel(text: &str) -> bool {
    let body = text
        .lines()
        .map(str::trim_start)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    body.is_some_and(|l| l.starts_with('{'))
        && ["lensmodel", "intrinsics"]
            .iter()
            .all(|k| text.contains(&format!("'{k}'")) || text.contains(&format!("\"{k}\"")))
}

/// One camera of a `.cameramodel`: the model and `rt_cam_ref` (Rodrigues, then metres).
#[derive(Clone, Debug, PartialEq)]
pub struct MrcalCamera {
    /// The camera (intrinsics, distortion, image size).
    pub camera: CameraModel,
    /// `rt_cam_ref`: rotation vector (rad) then translation (m) of the reference in the camera.
    pub rt_cam_ref: [f64; 6],
}

fn numbers(v: &Value) -> Option<Vec<f64>> {
    match v {
        Value::List(items) => items
            .iter()
            .map(|x| match x {
                Value::Num(n) => Some(*n),
                _ => None,
            })
            .collect(),
        _ => None,
    }
}

/// Parses a `.cameramodel`'s text.
///
/// # Errors
/// [`IoError::Format`] naming the byte or key at fault and `path`.
pub fn parse_mrcal_cameramodel(text: &str, path: &Path) -> Result<MrcalCamera, IoError> {
    let bad = |location: String, reason: String| IoError::Format {
        format: FORMAT,
        location: Some(location),
        reason,
        path: path.to_path_buf(),
    };
    let mut p = Parser {
        s: text.as_bytes(),
        pos: 0,
    };
    let Value::Dict(entries) = p.value(0).map_err(|(at, r)| bad(format!("byte {at}"), r))? else {
        return Err(bad("byte 0".into(), "the file is not a dict".into()));
    };
    if p.peek().is_some() {
        return Err(bad(format!("byte {}", p.pos), "text after the dict".into()));
    }
    let get = |k: &str| entries.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let key_err = |k: &str, r: String| bad(format!("key {k}"), r);
    let lensmodel = match get("lensmodel") {
        Some(Value::Str(s)) => s.as_str(),
        _ => return Err(key_err("lensmodel", "missing or not a string".into())),
    };
    let (kind, count) = match lensmodel {
        "LENSMODEL_PINHOLE" => (ModelKind::BrownConrady, 0),
        "LENSMODEL_OPENCV4" => (ModelKind::BrownConrady, 4),
        "LENSMODEL_OPENCV5" => (ModelKind::BrownConrady, 5),
        "LENSMODEL_OPENCV8" => (ModelKind::Rational, 8),
        other => {
            return Err(key_err(
                "lensmodel",
                format!(
                    "`{other}` is not supported (LENSMODEL_PINHOLE, LENSMODEL_OPENCV4, LENSMODEL_OPENCV5, LENSMODEL_OPENCV8)"
                ),
            ));
        }
    };
    let intrinsics = get("intrinsics")
        .and_then(numbers)
        .ok_or_else(|| key_err("intrinsics", "missing or not a list of numbers".into()))?;
    if intrinsics.len() != 4 + count {
        return Err(key_err(
            "intrinsics",
            format!("{} values, {lensmodel} has {}", intrinsics.len(), 4 + count),
        ));
    }
    let (fx, fy, cx, cy) = match intrinsics.get(..4) {
        Some(&[fx, fy, cx, cy]) => (fx, fy, cx, cy),
        _ => return Err(key_err("intrinsics", "fewer than 4 values".into())),
    };
    if !(fx.is_finite()
        && fy.is_finite()
        && fx > 0.0
        && fy > 0.0
        && cx.is_finite()
        && cy.is_finite())
    {
        return Err(key_err(
            "intrinsics",
            format!("fx {fx}, fy {fy}, cx {cx}, cy {cy}: focal lengths must be positive"),
        ));
    }
    let coefficients = intrinsics.get(4..).unwrap_or_default();
    let distortion = if count == 0 {
        Distortion::NONE
    } else {
        Distortion::from_coefficients(kind, coefficients).ok_or_else(|| {
            key_err(
                "intrinsics",
                format!("distortion coefficients {coefficients:?} are not finite"),
            )
        })?
    };
    let size = get("imagersize")
        .and_then(numbers)
        .ok_or_else(|| key_err("imagersize", "missing or not a list of numbers".into()))?;
    let dim = |v: f64| (v.fract() == 0.0 && v >= 1.0 && v <= f64::from(u32::MAX)).then_some(v);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (width, height) = match size.as_slice() {
        &[w, h] if dim(w).is_some() && dim(h).is_some() => (w as u32, h as u32),
        _ => {
            return Err(key_err(
                "imagersize",
                format!("{size:?} is not two positive integers"),
            ));
        }
    };
    let rt_cam_ref = match get("extrinsics") {
        None => [0.0; 6],
        Some(v) => match numbers(v).as_deref() {
            Some(&[a, b, c, d, e, f]) if [a, b, c, d, e, f].iter().all(|x| x.is_finite()) => {
                [a, b, c, d, e, f]
            }
            _ => {
                return Err(key_err(
                    "extrinsics",
                    "not 6 finite numbers (rt_cam_ref)".into(),
                ));
            }
        },
    };
    Ok(MrcalCamera {
        camera: CameraModel {
            width,
            height,
            fx_px: fx,
            fy_px: fy,
            cx_px: cx,
            cy_px: cy,
            distortion,
        },
        rt_cam_ref,
    })
}

/// A rig from one `.cameramodel` (left only) or two (left, right: `right_from_left` from their
/// `rt_cam_ref`s, `right_from_ref · ref_from_left`; mrcal's reference frame typed `World`).
#[must_use]
pub fn rig_from_mrcal(left: &MrcalCamera, right: Option<&MrcalCamera>) -> Rig {
    let pose = |rt: &[f64; 6]| {
        Transform::<Left, World>::from_rodrigues(
            Vector3::new(rt[0], rt[1], rt[2]),
            Vector3::new(rt[3], rt[4], rt[5]),
        )
    };
    Rig {
        left: left.camera,
        right: right.map(|r| r.camera),
        right_from_left: right.map(|r| {
            let right_from_ref: Transform<Right, World> = pose(&r.rt_cam_ref).cast_frames();
            right_from_ref * pose(&left.rt_cam_ref).inverse()
        }),
        left_from_lidar: None,
        images_rectified: false,
        rectification: None,
        quality: RigQuality::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Written by hand in mrcal's layout (comments, trailing commas, a bytes blob, numpy array).
    pub(crate) const MODEL: &str = "# generated by mrcal-calibrate-cameras\n\
{\n    'lensmodel':  'LENSMODEL_OPENCV8',\n\
    # intrinsics are fx,fy,cx,cy,distortion-specific params\n\
    'intrinsics': [ 1761.181055, 1761.250444, 1965.706996, 1087.518797, 0.0215, -0.0133, 1.2e-4, -3e-5, 0.0011, 0.37, 0.0046, 0.0019,],\n\
    'valid_intrinsics_region': array([[0, 0], [3999, 0], [3999, 2199]], dtype=float),\n\
    'extrinsics': [ 0.01, -0.02, 0.003, -0.25, 0.001, 0.002 ],\n\
    'imagersize': [ 4000, 2200 ],\n    'icam_intrinsics': 0,\n    'optimization_inputs': b'\\x80\\x04}',\n}\n";

    #[test]
    fn reads_the_opencv8_model_and_its_extrinsics() {
        assert!(looks_like_mrcal_cameramodel(MODEL));
        let m = parse_mrcal_cameramodel(MODEL, Path::new("a.cameramodel")).unwrap();
        let c = &m.camera;
        assert_eq!((c.width, c.height), (4000, 2200));
        assert_eq!(
            [c.fx_px, c.fy_px, c.cx_px, c.cy_px],
            [1761.181055, 1761.250444, 1965.706996, 1087.518797]
        );
        assert_eq!(c.kind(), ModelKind::Rational);
        // mrcal's OPENCV8 order is OpenCV's: k1 k2 p1 p2 k3 k4 k5 k6.
        assert_eq!(
            c.distortion.coefficients(),
            vec![0.0215, -0.0133, 1.2e-4, -3e-5, 0.0011, 0.37, 0.0046, 0.0019]
        );
        assert_eq!(m.rt_cam_ref, [0.01, -0.02, 0.003, -0.25, 0.001, 0.002]);
        // Two cameras: right_from_left = right_from_ref · left_from_ref⁻¹; with the left at
        // the reference it is the right's rt_cam_ref.
        let mut left = m.clone();
        left.rt_cam_ref = [0.0; 6];
        let rig = rig_from_mrcal(&left, Some(&m));
        let t = rig.right_from_left.unwrap().translation_m();
        assert!((t - Vector3::new(-0.25, 0.001, 0.002)).norm() < 1e-12);
    }

    #[test]
    fn pinhole_and_opencv4_and_bad_models() {
        let p = Path::new("p.cameramodel");
        let pin = "{'lensmodel': \"LENSMODEL_PINHOLE\", 'intrinsics': [500, 501, 320, 240], 'imagersize': [640, 480]}";
        let m = parse_mrcal_cameramodel(pin, p).unwrap();
        assert!(m.camera.distortion.is_zero());
        let four = pin
            .replace("PINHOLE", "OPENCV4")
            .replace("240]", "240, 0.1, -0.2, 0.001, 0.002]");
        let m = parse_mrcal_cameramodel(&four, p).unwrap();
        assert_eq!(
            m.camera.distortion.coefficients(),
            vec![0.1, -0.2, 0.001, 0.002, 0.0]
        );
        for (text, key) in [
            (pin.replace("PINHOLE", "SPLINED_STEREOGRAPHIC"), "lensmodel"),
            (pin.replace("320, 240", "320"), "intrinsics"),
            (pin.replace("[640, 480]", "[640.5, 480]"), "imagersize"),
            (pin.replace("500, 501", "-500, 501"), "intrinsics"),
        ] {
            let e = parse_mrcal_cameramodel(&text, p).unwrap_err().to_string();
            assert!(e.contains(&format!("key {key}")), "{e}");
        }
    }

    #[test]
    fn every_truncation_is_an_error_and_deep_nesting_is_refused() {
        // Every cut before the closing brace (the text after it is only a newline).
        for n in 0..MODEL.rfind('}').unwrap() {
            if let Some(t) = MODEL.get(..n) {
                assert!(parse_mrcal_cameramodel(t, Path::new("t")).is_err(), "{n}");
            }
        }
        let deep = format!("{{'x': {}{}}}", "[".repeat(10_000), "]".repeat(10_000));
        assert!(parse_mrcal_cameramodel(&deep, Path::new("d")).is_err());
    }

    proptest! {
        #[test]
        fn corrupted_bytes_never_panic(at in 0..MODEL.len(), byte in any::<u8>()) {
            let mut b = MODEL.as_bytes().to_vec();
            if let Some(x) = b.get_mut(at) {
                *x = byte;
            }
            let _ = parse_mrcal_cameramodel(&String::from_utf8_lossy(&b), Path::new("c"));
        }
    }
}
