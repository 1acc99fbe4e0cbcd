//! Tests of the OpenCV FileStorage and ROS camera_info readers and writers against files written
//! by `cv2.FileStorage` 4.10 and in ROS `camera_calibration`'s format
//! (`bench/peers/opencv_storage_check.py fixtures` made them).

use std::path::{Path, PathBuf};

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3};
use proptest::prelude::*;

use crate::camera::{Distortion, ModelKind, Rig, q_from_projections};
use crate::io::*;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn text(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

const MM: OpenCvReadOptions = OpenCvReadOptions {
    length_unit: LengthUnit::Millimetres,
    image_size_px: None,
};

// The calibration the fixtures hold (bench/peers/opencv_storage_check.py).
fn m1() -> Matrix3<f64> {
    Matrix3::new(
        1059.2173, 0.0, 968.3315, 0.0, 1058.9642, 541.7208, 0.0, 0.0, 1.0,
    )
}
const D1: [f64; 5] = [-0.0431228, 0.0127512, 0.000213, -0.000341, -0.0062117];
const T_MM: [f64; 3] = [-119.934, 0.142, -0.387];

fn stereo_rig() -> Rig {
    read_opencv_rig(&fixture("opencv/stereo_full_mm.yml"), &MM).unwrap()
}

fn fixture_matrix<const R: usize, const C: usize>(
    name: &str,
    key: &str,
) -> nalgebra::SMatrix<f64, R, C> {
    let map = read_opencv_storage(&fixture(name)).unwrap();
    let m = map.get(key).unwrap().as_matrix().unwrap();
    assert_eq!((m.rows, m.cols), (R, C));
    nalgebra::SMatrix::<f64, R, C>::from_row_slice(&m.data)
}

fn assert_rigs_close(a: &Rig, b: &Rig, tol: f64) {
    for (ca, cb) in [(Some(a.left), Some(b.left)), (a.right, b.right)] {
        let (Some(ca), Some(cb)) = (ca, cb) else {
            assert_eq!(ca.is_some(), cb.is_some());
            continue;
        };
        assert_eq!(
            (ca.width, ca.height, ca.kind()),
            (cb.width, cb.height, cb.kind())
        );
        assert_relative_eq!(ca.k_matrix(), cb.k_matrix(), max_relative = tol);
        for (x, y) in ca
            .distortion
            .coefficients()
            .iter()
            .zip(cb.distortion.coefficients())
        {
            assert_relative_eq!(*x, y, epsilon = tol, max_relative = tol);
        }
    }
    match (&a.right_from_left, &b.right_from_left) {
        (Some(x), Some(y)) => {
            assert_relative_eq!(
                *x.rotation().matrix(),
                *y.rotation().matrix(),
                epsilon = tol
            );
            assert_relative_eq!(x.translation_m(), y.translation_m(), epsilon = tol);
        }
        (x, y) => assert_eq!(x.is_some(), y.is_some()),
    }
    match (&a.rectification, &b.rectification) {
        (Some(x), Some(y)) => {
            assert_eq!((x.width, x.height, x.alpha), (y.width, y.height, y.alpha));
            assert_relative_eq!(x.r1, y.r1, epsilon = tol);
            assert_relative_eq!(x.r2, y.r2, epsilon = tol);
            assert_relative_eq!(x.p1, y.p1, epsilon = tol, max_relative = tol);
            assert_relative_eq!(x.p2, y.p2, epsilon = tol, max_relative = tol);
            assert_relative_eq!(x.q, y.q, epsilon = tol, max_relative = tol);
        }
        (x, y) => assert_eq!(x.is_some(), y.is_some()),
    }
}

#[test]
fn stereo_file_in_mm_gives_the_calibration_in_metres() {
    let rig = stereo_rig();
    assert_eq!((rig.left.width, rig.left.height), (1920, 1080));
    assert_eq!(rig.left.k_matrix(), m1());
    assert_eq!(rig.left.distortion.coefficients(), D1.to_vec());
    assert_eq!(rig.left.kind(), ModelKind::BrownConrady);
    let t = rig.right_from_left.unwrap();
    assert_relative_eq!(
        t.translation_m(),
        Vector3::from(T_MM) * 1e-3,
        max_relative = 1e-15
    );
    let r_file: Matrix3<f64> = fixture_matrix("opencv/stereo_full_mm.yml", "R");
    assert_relative_eq!(*t.rotation().matrix(), r_file, epsilon = 1e-14);
    // P2's last column and Q's last row are converted with T.
    let rect = rig.rectification.unwrap();
    let p2_file: Matrix3x4<f64> = fixture_matrix("opencv/stereo_full_mm.yml", "P2");
    assert_relative_eq!(
        rect.p2[(0, 3)],
        p2_file[(0, 3)] * 1e-3,
        max_relative = 1e-15
    );
    assert_relative_eq!(rect.baseline_m(), 0.119_934, max_relative = 1e-2);
    let q_file: Matrix4<f64> = fixture_matrix("opencv/stereo_full_mm.yml", "Q");
    assert_relative_eq!(rect.q[(3, 2)], q_file[(3, 2)] * 1e3, max_relative = 1e-15);
    // Our Q from P1/P2 is OpenCV's (stereoRectify wrote the file's Q).
    let q = q_from_projections(&rect.p1, &rect.p2).unwrap();
    assert_relative_eq!(q, rect.q, epsilon = 1e-12, max_relative = 1e-12);
}

#[test]
fn q_matches_opencv_for_vertical_and_offset_rigs() {
    // cv2.stereoRectify outputs printed with 6 decimals (a vertical rig, CALIB_ZERO_DISPARITY).
    let p1 = Matrix3x4::new(
        680.681245, 0.0, 633.94767, 0.0, 0.0, 680.681245, 367.531147, 0.0, 0.0, 0.0, 1.0, 0.0,
    );
    let mut p2 = p1;
    p2[(1, 3)] = -81.710106;
    let q = q_from_projections(&p1, &p2).unwrap();
    assert_relative_eq!(q[(3, 2)], 8.330441, max_relative = 1e-6);
    assert_relative_eq!(q[(0, 3)], -633.94767);
    assert_relative_eq!(q[(1, 3)], -367.531147);
    assert_relative_eq!(q[(2, 3)], 680.681245);
    assert_eq!(q[(3, 3)], 0.0);
    // Horizontal without CALIB_ZERO_DISPARITY: principal points differ.
    let p1 = Matrix3x4::new(
        673.475327, 0.0, 677.515915, 0.0, 0.0, 673.475327, 355.436584, 0.0, 0.0, 0.0, 1.0, 0.0,
    );
    let mut p2 = p1;
    p2[(0, 2)] = 642.841309;
    p2[(0, 3)] = -80.831069;
    let q = q_from_projections(&p1, &p2).unwrap();
    assert_relative_eq!(q[(3, 2)], 8.331887, max_relative = 1e-6);
    assert_relative_eq!(q[(3, 3)], -288.9049, max_relative = 1e-6);
    assert!(q_from_projections(&p1, &p1).is_none());
}

#[test]
fn metres_refuses_a_millimetre_baseline() {
    let e = read_opencv_rig(
        &fixture("opencv/stereo_full_mm.yml"),
        &OpenCvReadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("key T") && e.contains("millimetres") && e.contains("stereo_full_mm.yml"),
        "{e}"
    );
}

#[test]
fn xml_gives_the_same_rig_as_yaml() {
    let xml = read_opencv_rig(&fixture("opencv/stereo_full_mm.xml"), &MM).unwrap();
    assert_eq!(xml, stereo_rig());
}

#[test]
fn stereo_calib_sample_pair_needs_the_image_size() {
    let intr = fixture("opencv/stereo_calib_intrinsics.yml");
    let extr = fixture("opencv/stereo_calib_extrinsics.yml");
    let e = read_opencv_rig_split(&intr, &extr, &MM)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("image_width") && e.contains("stereo_calib_intrinsics.yml"),
        "{e}"
    );
    let with_size = OpenCvReadOptions {
        image_size_px: Some((1920, 1080)),
        ..MM
    };
    let rig = read_opencv_rig_split(&intr, &extr, &with_size).unwrap();
    assert_eq!(rig, stereo_rig());
    // One file alone lacks keys, named with the file.
    let e = read_opencv_rig(&intr, &with_size).unwrap_err().to_string();
    assert!(
        e.contains("`T`") && e.contains("stereo_calib_intrinsics.yml"),
        "{e}"
    );
}

#[test]
fn calibration_sample_file_gives_a_left_only_rig() {
    let rig = read_opencv_rig(
        &fixture("opencv/mono_calibration.yml"),
        &OpenCvReadOptions::default(),
    )
    .unwrap();
    assert!(rig.right.is_none() && rig.right_from_left.is_none() && rig.rectification.is_none());
    assert_eq!(rig.left.k_matrix(), m1());
    assert_eq!(rig.left.distortion.coefficients(), D1.to_vec());
    // The rest of the file (strings, comments, float and 2-channel matrices) parsed too.
    let map = read_opencv_storage(&fixture("opencv/mono_calibration.yml")).unwrap();
    let pts = map.get("image_points").unwrap().as_matrix().unwrap();
    assert_eq!(
        (pts.rows, pts.cols, pts.channels, pts.depth),
        (3, 4, 2, 'f')
    );
    assert_eq!(pts.data[0], f64::from(622.179_2_f32));
    let time = map.get("calibration_time").unwrap().as_scalar().unwrap();
    assert_eq!(time.text, "Tue 14 May 2024 10:21:07 CEST");
}

#[test]
fn fisheye_and_rational_models_are_recognised() {
    let fish = read_opencv_rig(
        &fixture("opencv/mono_fisheye.yml"),
        &OpenCvReadOptions::default(),
    )
    .unwrap();
    assert_eq!(
        fish.left.distortion,
        Distortion::Fisheye {
            k: [0.0123, -0.0045, 0.00071, -0.00012]
        }
    );
    let yaml = opencv_yaml_from_rig(&fish);
    assert!(yaml.contains("\ndistortion_model: fisheye\n"), "{yaml}");
    let back = rig_from_opencv_storage(
        &[(
            &parse_opencv_storage(&yaml, Path::new("x.yml")).unwrap(),
            Path::new("x.yml"),
        )],
        &OpenCvReadOptions::default(),
    )
    .unwrap();
    assert_eq!(back, fish);
    let rational = read_opencv_rig(
        &fixture("opencv/mono_rational.yml"),
        &OpenCvReadOptions::default(),
    )
    .unwrap();
    assert_eq!(
        rational.left.distortion,
        Distortion::Rational {
            k_num: [0.21, -0.043, 0.0011],
            k_den: [0.55, -0.061, 0.0042],
            p: [0.0002, -0.0003],
        }
    );
}

fn rig_from_text(yaml: &str) -> Result<Rig, IoError> {
    let p = Path::new("mem.yml");
    let map = parse_opencv_storage(yaml, p)?;
    rig_from_opencv_storage(&[(&map, p)], &OpenCvReadOptions::default())
}

fn mono_with_d(d: &str) -> String {
    format!(
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {}\n   dt: d\n   data: [ {d} ]\n",
        d.split(',').count()
    )
}

#[test]
fn distortion_length_picks_the_model() {
    let kind = |d: &str| rig_from_text(&mono_with_d(d)).map(|r| r.left.kind());
    assert_eq!(kind("0.1, 0.01, 0., 0.").unwrap(), ModelKind::BrownConrady);
    assert_eq!(
        kind("0.1, 0.01, 0., 0., 0.001").unwrap(),
        ModelKind::BrownConrady
    );
    assert_eq!(
        kind("0.1, 0.01, 0., 0., 0.001, 0.2, 0., 0.").unwrap(),
        ModelKind::Rational
    );
    assert_eq!(
        kind("0.1, 0.01, 0., 0., 0.001, 0.2, 0., 0., 0., 0., 0., 0., 0., 0.").unwrap(),
        ModelKind::Rational
    );
    let e = kind("0.1, 0.01, 0., 0., 0.001, 0.2, 0., 0., 0., 0., 0., 0., 0.003, 0.").unwrap_err();
    assert!(e.to_string().contains("tilt") && e.to_string().contains("distortion_coefficients"));
    assert!(
        kind("0.1, 0.01, 0.")
            .unwrap_err()
            .to_string()
            .contains("3 distortion coefficients")
    );
}

#[test]
fn missing_and_bad_keys_are_named_with_the_file() {
    let full = text("opencv/stereo_full_mm.yml");
    let without_d2 = full.replace("D2:", "X2:");
    let p = Path::new("calib/stereo.yml");
    let map = parse_opencv_storage(&without_d2, p).unwrap();
    let e = rig_from_opencv_storage(&[(&map, p)], &MM)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`D2`") && e.contains("calib/stereo.yml"), "{e}");
    let bad_r = full.replace(
        "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ ",
        "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 2.5, ",
    );
    let map = parse_opencv_storage(&bad_r, p);
    // One value too many: the size check names the key.
    let e = map.unwrap_err().to_string();
    assert!(e.contains("key R") && e.contains("holds 10"), "{e}");
    let skewed = mono_with_d("0., 0., 0., 0., 0.").replace("[ 500., 0., 320.", "[ 500., 3., 320.");
    assert!(
        rig_from_text(&skewed)
            .unwrap_err()
            .to_string()
            .contains("skew")
    );
}

#[test]
fn k1_k2_are_aliases_of_m1_m2() {
    let full = text("opencv/stereo_full_mm.yml")
        .replace("M1:", "K1:")
        .replace("M2:", "K2:");
    let p = Path::new("k.yml");
    let map = parse_opencv_storage(&full, p).unwrap();
    assert_eq!(
        rig_from_opencv_storage(&[(&map, p)], &MM).unwrap(),
        stereo_rig()
    );
}

#[test]
fn writer_reproduces_cv2_bytes() {
    // Every kind of value the writer emits, as cv2.FileStorage wrote it: re-emitting the parsed
    // document must give the same bytes.
    let want = text("opencv/writer_reference.yml");
    let doc = parse_opencv_storage(&want, Path::new("w.yml")).unwrap();
    assert_eq!(opencv_yaml_from_storage(&doc), want);
    // The same for the full stereo file (our rig keys, in our order).
    let want = text("opencv/stereo_full_mm.yml");
    let doc = parse_opencv_storage(&want, Path::new("s.yml")).unwrap();
    assert_eq!(opencv_yaml_from_storage(&doc), want);
}

#[test]
fn rig_round_trips_through_opencv_yaml() {
    let rig = stereo_rig();
    let yaml = opencv_yaml_from_rig(&rig);
    assert!(yaml.starts_with(
        "%YAML:1.0\n---\nimage_width: 1920\nimage_height: 1080\nM1: !!opencv-matrix\n"
    ));
    let back = rig_from_text(&yaml).unwrap();
    assert_rigs_close(&back, &rig, 1e-12);
    // Non-default rectification settings travel in our extra keys.
    let mut odd = rig.clone();
    if let Some(r) = odd.rectification.as_mut() {
        r.alpha = 0.5;
        r.width = 1280;
        r.height = 720;
    }
    let back = rig_from_text(&opencv_yaml_from_rig(&odd)).unwrap();
    assert_rigs_close(&back, &odd, 1e-12);
    // Left-only rigs use the single-camera keys.
    let mono = Rig {
        right: None,
        right_from_left: None,
        rectification: None,
        ..rig
    };
    let yaml = opencv_yaml_from_rig(&mono);
    assert!(yaml.contains("camera_matrix: !!opencv-matrix") && !yaml.contains("M1"));
    assert_eq!(rig_from_text(&yaml).unwrap(), mono);
}

#[test]
fn write_opencv_rig_writes_yaml_and_refuses_xml() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rig.yml");
    write_opencv_rig(&p, &stereo_rig()).unwrap();
    let back = read_opencv_rig(&p, &OpenCvReadOptions::default()).unwrap();
    assert_rigs_close(&back, &stereo_rig(), 1e-12);
    let e = write_opencv_rig(&dir.path().join("rig.xml"), &stereo_rig()).unwrap_err();
    assert!(e.to_string().contains("YAML"), "{e}");
}

// ---- ROS camera_info ----

#[test]
fn ros_pair_rebuilds_the_stereo_calibration() {
    let rig = read_ros_rig_pair(&fixture("ros/left.yaml"), &fixture("ros/right.yaml")).unwrap();
    let truth = stereo_rig();
    // ost.yaml prints K and P with 5 decimals, D with 6, R with 8.
    assert_relative_eq!(
        rig.left.k_matrix(),
        truth.left.k_matrix(),
        max_relative = 1e-8
    );
    let rect = rig.rectification.unwrap();
    let want = truth.rectification.unwrap();
    assert_relative_eq!(rect.p2, want.p2, epsilon = 1e-5);
    assert_relative_eq!(rect.q, want.q, max_relative = 1e-6, epsilon = 1e-6);
    // right_from_left from R1, R2, P2 agrees with stereoCalibrate's R, T to the printed digits.
    let (got, truth_t) = (rig.right_from_left.unwrap(), truth.right_from_left.unwrap());
    assert_relative_eq!(
        *got.rotation().matrix(),
        *truth_t.rotation().matrix(),
        epsilon = 3e-8
    );
    assert_relative_eq!(got.translation_m(), truth_t.translation_m(), epsilon = 1e-6);
}

#[test]
fn rig_round_trips_through_a_ros_pair() {
    let rig = stereo_rig();
    let dir = tempfile::tempdir().unwrap();
    let (l, r) = (dir.path().join("left.yaml"), dir.path().join("right.yaml"));
    write_ros_camera_info(&l, &rig, crate::camera::Side::Left).unwrap();
    write_ros_camera_info(&r, &rig, crate::camera::Side::Right).unwrap();
    let back = read_ros_rig_pair(&l, &r).unwrap();
    assert_rigs_close(&back, &rig, 1e-12);
    let left = read_ros_camera_info(&l).unwrap();
    assert_eq!(left.distortion_model, "plumb_bob");
    assert_eq!(left.camera_name, "left");
}

#[test]
fn ros_single_file_gives_a_left_only_rig() {
    let info = read_ros_camera_info(&fixture("ros/left.yaml")).unwrap();
    assert_eq!(info.camera_name, "narrow_stereo/left");
    assert_relative_eq!(info.r[(0, 1)], -0.00188171);
    assert_relative_eq!(info.p[(0, 0)], 1056.17838);
    let rig = rig_from_ros_single(&info).unwrap();
    assert!(rig.right.is_none() && rig.rectification.is_none());
    assert_eq!(
        rig.left.distortion.coefficients(),
        vec![-0.043123, 0.012751, 0.000213, -0.000341, -0.006212]
    );
    // The legacy ROS 1 format (cvWrite, FileStorage YAML) reads the same way.
    let legacy = read_ros_camera_info(&fixture("ros/legacy_opencv_format.yml")).unwrap();
    assert_eq!(legacy.k, m1());
    assert_eq!(legacy.p, m1().insert_column(3, 0.0));
    // A left-only rig exports with R = I, P = [K | 0] and reads back equal.
    let text = camera_info_from_rig(&rig, crate::camera::Side::Left).unwrap();
    let again = parse_ros_camera_info(&text, Path::new("m.yaml")).unwrap();
    assert_eq!(rig_from_ros_single(&again).unwrap(), rig);
    assert_eq!(
        camera_info_from_rig(&rig, crate::camera::Side::Right),
        Err(RosExportError::NoRightCamera)
    );
}

#[test]
fn ros_export_needs_a_rectification_and_keeps_models() {
    let mut rig = stereo_rig();
    rig.rectification = None;
    assert_eq!(
        camera_info_from_rig(&rig, crate::camera::Side::Left),
        Err(RosExportError::NoRectification)
    );
    let mut fish = stereo_rig();
    fish.left.distortion = Distortion::Fisheye {
        k: [0.01, -0.002, 0.0003, -0.00004],
    };
    let text = camera_info_from_rig(&fish, crate::camera::Side::Left).unwrap();
    assert!(text.contains("distortion_model: equidistant\n"), "{text}");
    let info = parse_ros_camera_info(&text, Path::new("f.yaml")).unwrap();
    assert_eq!(
        rig_from_ros_single(&info).unwrap().left.distortion,
        fish.left.distortion
    );
    let bad = text.replace("equidistant", "kannala_brandt8");
    let info = parse_ros_camera_info(&bad, Path::new("f.yaml")).unwrap();
    let e = rig_from_ros_single(&info).unwrap_err().to_string();
    assert!(e.contains("kannala_brandt8") && e.contains("f.yaml"), "{e}");
}

#[test]
fn ros_numbers_read_back_exactly_and_are_yaml_floats() {
    for v in [
        0.0,
        1.0,
        -0.5,
        1e-5,
        1.5e-7,
        1e20,
        1_056.178_381_332_766,
        5e-324,
        -1e300,
    ] {
        let s = crate::io::calib::ros_camera_info::ros_number(v);
        assert!(s.contains('.'), "{s}");
        if let Some((_, exp)) = s.split_once('e') {
            assert!(exp.starts_with(['+', '-']), "{s}");
        }
        assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
    }
}

#[test]
fn sniffers_tell_the_formats_apart() {
    for f in [
        "opencv/stereo_full_mm.yml",
        "opencv/stereo_full_mm.xml",
        "opencv/mono_calibration.yml",
    ] {
        let b = std::fs::read(fixture(f)).unwrap();
        assert!(looks_like_opencv_storage(&b), "{f}");
        assert!(!looks_like_ros_camera_info(&b), "{f}");
    }
    let ros = std::fs::read(fixture("ros/left.yaml")).unwrap();
    assert!(looks_like_ros_camera_info(&ros) && !looks_like_opencv_storage(&ros));
    let legacy = std::fs::read(fixture("ros/legacy_opencv_format.yml")).unwrap();
    assert!(looks_like_ros_camera_info(&legacy) && looks_like_opencv_storage(&legacy));
}

// ---- bad input ----

/// Parse and convert; any result is fine, a panic is not.
fn exercise(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let p = Path::new("fuzz.yml");
    if let Ok(map) = parse_opencv_storage(&text, p) {
        let _ = rig_from_opencv_storage(&[(&map, p)], &MM);
        let _ = opencv_yaml_from_storage(&map);
    }
    if let Ok(info) = parse_ros_camera_info(&text, p) {
        let _ = rig_from_ros_single(&info);
        let _ = rig_from_ros_pair(&info, &info);
    }
}

#[test]
fn truncation_at_every_byte_never_panics() {
    for name in [
        "opencv/stereo_full_mm.yml",
        "opencv/stereo_full_mm.xml",
        "ros/left.yaml",
        "opencv/mono_calibration.yml",
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        for end in 0..bytes.len() {
            exercise(&bytes[..end]);
        }
        // Truncating a stereo file never yields a rig silently missing a required key.
        if name == "opencv/stereo_full_mm.yml" {
            let cut = &bytes[..bytes.len() / 2];
            assert!(
                parse_opencv_storage(&String::from_utf8_lossy(cut), Path::new("t"))
                    .and_then(|m| rig_from_opencv_storage(&[(&m, Path::new("t"))], &MM))
                    .is_err()
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_corruption_never_panics(
        which in 0usize..3,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..12),
    ) {
        let name = ["opencv/stereo_full_mm.yml", "opencv/stereo_full_mm.xml", "ros/left.yaml"][which];
        let mut bytes = std::fs::read(fixture(name)).unwrap();
        for (i, b) in edits {
            let at = i.index(bytes.len());
            bytes[at] = b;
        }
        exercise(&bytes);
    }

    #[test]
    fn structural_noise_never_panics(
        s in "[-\\[\\]{}:, #!\"'\n a-z0-9.]{0,200}",
    ) {
        exercise(format!("%YAML:1.0\n---\n{s}").as_bytes());
        exercise(format!("<opencv_storage>{s}</opencv_storage>").as_bytes());
        exercise(s.as_bytes());
    }
}
