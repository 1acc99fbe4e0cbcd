//! Point cloud formats: files written by PCL conventions, driver layouts and Open3D read to the
//! values they hold; our files are byte-stable and round-trip bit-exactly; bad input is an
//! error naming the file, never a panic or a header-sized allocation.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::{Path, PathBuf};

use lidarstereo::cloud::PointCloud;
use lidarstereo::io::{
    CloudFormat, IoError, PcdEncoding, PlyEncoding, decode_kitti_bin, decode_pcd, decode_ply,
    encode_kitti_bin, encode_pcd, encode_ply, read_cloud,
};
use proptest::prelude::*;

const N: usize = 7;

// The values bench/peers/cloud_fixtures.py puts in point i.
fn x(i: usize) -> f64 {
    0.5 * i as f64 - 1.25
}
fn y(i: usize) -> f64 {
    0.25 * i as f64 + 2.0
}
fn z(i: usize) -> f64 {
    -0.125 * i as f64
}
fn inten(i: usize) -> f64 {
    10.0 * i as f64 + 0.5
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/cloud")
        .join(name)
}

fn assert_xyz(c: &PointCloud, name: &str) {
    assert_eq!(c.len(), N, "{name}");
    for (i, p) in c.xyz_m().iter().enumerate() {
        assert_eq!(
            *p,
            [x(i) as f32, y(i) as f32, z(i) as f32],
            "{name} point {i}"
        );
    }
}

#[test]
fn pcl_pointxyzi_in_all_three_encodings() {
    for (name, enc) in [
        ("pcl_xyzi_binary.pcd", "binary"),
        ("pcl_xyzi_binary_compressed.pcd", "binary_compressed"),
        ("pcl_xyzi_ascii.pcd", "ascii"),
        ("o3d_binary.pcd", "binary"),
        ("o3d_binary_compressed.pcd", "binary_compressed"),
        ("o3d_ascii.pcd", "ascii"),
    ] {
        let (c, info) = read_cloud(&fixture(name)).unwrap();
        assert_xyz(&c, name);
        let want: Vec<f32> = (0..N).map(|i| inten(i) as f32).collect();
        assert_eq!(c.intensity(), Some(&want[..]), "{name}");
        assert_eq!(info.format, CloudFormat::Pcd);
        assert_eq!(info.encoding, enc);
        assert_eq!(
            info.fields,
            ["x", "y", "z", "intensity"],
            "{name}: `_` padding not listed"
        );
        assert_eq!((info.width, info.height, info.points), (N as u32, 1, N));
        assert_eq!(info.version.as_deref(), Some("0.7"));
        assert_eq!(info.intensity_field.as_deref(), Some("intensity"));
        let vp = info.viewpoint.unwrap();
        assert_eq!(
            (vp.translation_m, vp.rotation_wxyz),
            ([0.0; 3], [1.0, 0.0, 0.0, 0.0])
        );
    }
}

#[test]
fn velodyne_ouster_and_livox_time_and_ring() {
    // Velodyne: time f32 seconds, ring u16, padding between fields.
    let (c, info) = read_cloud(&fixture("pcl_velodyne_binary.pcd")).unwrap();
    assert_xyz(&c, "velodyne");
    let t = c.time_s().unwrap();
    for (i, &ti) in t.iter().enumerate() {
        assert_eq!(ti, i as f64 / 1024.0);
    }
    assert_eq!(c.ring().unwrap(), &[0, 1, 2, 3, 0, 1, 2]);
    assert_eq!(
        (
            info.time_field.as_deref(),
            info.time_unit,
            info.ring_field.as_deref()
        ),
        (Some("time"), Some("s"), Some("ring"))
    );
    assert_eq!(info.fields, ["x", "y", "z", "intensity", "ring", "time"]);

    // Ouster: t u32 ns, ring u8, intensity preferred over reflectivity.
    let (c, info) = read_cloud(&fixture("pcl_ouster_binary.pcd")).unwrap();
    assert_xyz(&c, "ouster");
    for (i, &ti) in c.time_s().unwrap().iter().enumerate() {
        assert!((ti - 1e-6 * i as f64).abs() < 1e-18, "{ti}");
    }
    assert_eq!(c.ring().unwrap(), &[0, 1, 2, 3, 0, 1, 2]);
    assert_eq!(c.intensity().unwrap()[3], 30.5);
    assert_eq!(
        (info.time_field.as_deref(), info.time_unit),
        (Some("t"), Some("ns"))
    );

    // livox_ros_driver2: timestamp f64 absolute ns, line as ring.
    let (c, info) = read_cloud(&fixture("livox_driver2_binary.pcd")).unwrap();
    assert_xyz(&c, "livox2");
    let t = c.time_s().unwrap();
    assert!((t[0] - 1.7e9).abs() < 1e-6, "{}", t[0]);
    assert!((t[6] - t[0] - 6e-6).abs() < 1e-6);
    assert_eq!(
        (info.time_field.as_deref(), info.time_unit),
        (Some("timestamp"), Some("ns"))
    );
    assert_eq!(info.ring_field.as_deref(), Some("line"));
    assert_eq!(c.ring().unwrap()[5], 1);
}

#[test]
fn livox_offset_time_with_f8_xyz_rgb_and_count_33_in_three_encodings() {
    for (name, enc) in [
        ("livox_offset_time_binary.pcd", "binary"),
        (
            "livox_offset_time_binary_compressed.pcd",
            "binary_compressed",
        ),
        ("livox_offset_time_ascii.pcd", "ascii"),
    ] {
        let (c, info) = read_cloud(&fixture(name)).unwrap();
        assert_eq!(info.encoding, enc);
        assert_xyz(&c, name);
        let want: Vec<f32> = (0..N).map(|i| 10.0 * i as f32).collect();
        assert_eq!(c.intensity(), Some(&want[..]), "{name}: reflectivity u8");
        for (i, &ti) in c.time_s().unwrap().iter().enumerate() {
            assert!((ti - 1e-6 * i as f64).abs() < 1e-18, "{name} {ti}");
        }
        assert_eq!(
            info.fields,
            ["x", "y", "z", "rgb", "fpfh", "reflectivity", "offset_time"]
        );
        assert_eq!(info.time_unit, Some("ns"));
    }
}

#[test]
fn doubles_f32_cannot_hold_are_kept_and_written_back_unchanged_to_ply() {
    // Open3D writes PLY coordinates as doubles; these are UTM-like (4e5 m), f32 rounds them
    // by millimetres (bench/peers/open3d_sor_reference.py).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tspfa/utm_doubles.ply");
    let (c, _) = read_cloud(&path).unwrap();
    let d = c.xyz_f64().expect("doubles kept").to_vec();
    assert_eq!(d.len(), 3000);
    assert!(
        d.iter()
            .zip(c.xyz_m())
            .all(|(p, q)| p.map(|v| v as f32) == *q)
    );
    assert!(d.iter().any(|p| f64::from(p[0] as f32) != p[0]));
    let bits =
        |v: &[[f64; 3]]| -> Vec<[u64; 3]> { v.iter().map(|p| p.map(f64::to_bits)).collect() };
    // PCD keeps F4 coordinates (Open3D 0.20 reads F8 ones as zeros): the f32 positions (in
    // ascii, their shortest decimals, which read back as those decimals' doubles).
    for enc in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        let back = decode("p.pcd", &encode_pcd(&c, enc).unwrap()).unwrap();
        assert_eq!(back.xyz_m(), c.xyz_m(), "{enc:?}");
        assert_eq!(
            back.xyz_f64().is_none(),
            enc != PcdEncoding::Ascii,
            "{enc:?}"
        );
    }
    for (name, bytes) in [
        ("a.ply", encode_ply(&c, PlyEncoding::Ascii)),
        ("b.ply", encode_ply(&c, PlyEncoding::BinaryLittleEndian)),
        ("c.ply", encode_ply(&c, PlyEncoding::BinaryBigEndian)),
    ] {
        let back = decode(name, &bytes).unwrap();
        assert_eq!(back.xyz_m(), c.xyz_m(), "{name}");
        assert_eq!(bits(back.xyz_f64().expect(name)), bits(&d), "{name}");
    }
    // KITTI .bin is f32 by definition; a selection keeps the doubles of the points it keeps.
    let kitti = decode("k.bin", &encode_kitti_bin(&c)).unwrap();
    assert!(kitti.xyz_f64().is_none());
    let keep: Vec<bool> = (0..c.len()).map(|i| i % 3 == 0).collect();
    let some = c.select(&keep).unwrap();
    assert_eq!(
        bits(some.xyz_f64().unwrap()),
        bits(&d.iter().step_by(3).copied().collect::<Vec<_>>())
    );
    // Ascii decimals with more digits than an f32 holds are doubles too (Open3D reads them so).
    let ascii = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n\
                 HEIGHT 1\nPOINTS 2\nDATA ascii\n4123.525085535 0.1 -2.5\n1 2 3\n";
    let a = decode("a.pcd", ascii.as_bytes()).unwrap();
    assert_eq!(a.xyz_f64().unwrap()[0], [4123.525085535, 0.1, -2.5]);
    assert_eq!(a.xyz_m()[0], [4123.525_f32, 0.1, -2.5]);
    let short = ascii.replace("4123.525085535 0.1", "4 0.5");
    assert!(
        decode("s.pcd", short.as_bytes())
            .unwrap()
            .xyz_f64()
            .is_none()
    );
    // Doubles that are exactly f32 (the Livox fixture's F8 x y z) are not kept twice.
    let (livox, _) = read_cloud(&fixture("livox_offset_time_binary.pcd")).unwrap();
    assert!(livox.xyz_f64().is_none());
}

#[test]
fn organised_cloud_keeps_shape_and_nan_points() {
    let (c, info) = read_cloud(&fixture("pcl_organised_binary.pcd")).unwrap();
    assert_eq!((c.width(), c.height(), c.len()), (4, 3, 12));
    assert_eq!((info.width, info.height), (4, 3));
    assert!(c.is_organised());
    let nan = c.xyz_m().iter().filter(|p| p[0].is_nan()).count();
    assert_eq!(nan, 2, "NaN points are kept");
    assert_eq!(c.xyz_m()[11], [x(11) as f32, y(11) as f32, z(11) as f32]);
    // Bounds over finite points only: points 0..=11 except 3 and 8.
    let (lo, hi) = c.bounds_m().unwrap();
    assert_eq!(lo, [x(0) as f32, y(0) as f32, z(11) as f32]);
    assert_eq!(hi, [x(11) as f32, y(11) as f32, z(0) as f32]);
}

#[test]
fn pcd_v05_columns_header() {
    let (c, info) = read_cloud(&fixture("pcd_v05_columns_ascii.pcd")).unwrap();
    assert_xyz(&c, "v0.5");
    assert_eq!(info.version, None);
    assert!(c.intensity().is_none() && c.time_s().is_none() && c.ring().is_none());
}

#[test]
fn ply_fixtures_in_three_encodings() {
    let (c, info) = read_cloud(&fixture("ply_ascii_faces.ply")).unwrap();
    assert_xyz(&c, "ply ascii");
    assert_eq!(info.encoding, "ascii");
    let want: Vec<f32> = (0..N).map(|i| 10.0 * i as f32).collect();
    assert_eq!(c.intensity(), Some(&want[..]), "uchar intensity");
    assert_eq!(
        info.fields,
        ["x", "y", "z", "intensity", "red", "green", "blue"]
    );

    let (c, info) = read_cloud(&fixture("ply_binary_le_camera.ply")).unwrap();
    assert_xyz(&c, "ply le");
    assert_eq!(info.intensity_field.as_deref(), Some("scalar_Intensity"));
    assert_eq!(c.intensity().unwrap()[6], 60.5);
    assert_eq!(c.ring().unwrap(), &[0, 1, 2, 3, 0, 1, 2]);
    assert_eq!(c.time_s().unwrap()[5], 5.0 / 1024.0);
    assert_eq!(info.encoding, "binary_little_endian");

    for name in ["ply_binary_be.ply", "o3d_ascii.ply", "o3d_binary.ply"] {
        let (c, _) = read_cloud(&fixture(name)).unwrap();
        assert_xyz(&c, name);
        let want: Vec<f32> = (0..N).map(|i| inten(i) as f32).collect();
        assert_eq!(c.intensity(), Some(&want[..]), "{name}");
    }
}

/// The cloud every `ours_*` fixture holds.
fn formula_cloud() -> PointCloud {
    PointCloud::from_xyz(
        (0..N)
            .map(|i| [x(i) as f32, y(i) as f32, z(i) as f32])
            .collect(),
    )
    .unwrap()
    .with_intensity((0..N).map(|i| inten(i) as f32).collect())
    .unwrap()
}

fn ours() -> Vec<(&'static str, Vec<u8>)> {
    let c = formula_cloud();
    vec![
        (
            "ours_ascii.pcd",
            encode_pcd(&c, PcdEncoding::Ascii).unwrap(),
        ),
        (
            "ours_binary.pcd",
            encode_pcd(&c, PcdEncoding::Binary).unwrap(),
        ),
        (
            "ours_binary_compressed.pcd",
            encode_pcd(&c, PcdEncoding::BinaryCompressed).unwrap(),
        ),
        ("ours_ascii.ply", encode_ply(&c, PlyEncoding::Ascii)),
        (
            "ours_binary_le.ply",
            encode_ply(&c, PlyEncoding::BinaryLittleEndian),
        ),
        (
            "ours_binary_be.ply",
            encode_ply(&c, PlyEncoding::BinaryBigEndian),
        ),
        ("ours_kitti.bin", encode_kitti_bin(&c)),
    ]
}

/// Our writers' bytes are those committed, which `cloud_fixtures.py check` showed Open3D and
/// liblzf read (regenerate with LIDARSTEREO_BLESS=1 and rerun the check after a change).
#[test]
fn our_files_are_byte_stable() {
    for (name, bytes) in ours() {
        let path = fixture(name);
        if std::env::var_os("LIDARSTEREO_BLESS").is_some() {
            std::fs::write(&path, &bytes).unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "{name} changed");
    }
    // Our binary PCD bytes equal Open3D 0.20's for the same cloud.
    // (Open3D's binary_compressed differs: its liblzf uses another hash table size, so the
    // same bytes compress differently; both read back the same, see pcl_pointxyzi_in_all_three_encodings.)
    let c = formula_cloud();
    assert_eq!(
        encode_pcd(&c, PcdEncoding::Binary).unwrap(),
        std::fs::read(fixture("o3d_binary.pcd")).unwrap()
    );
}

// ---- round trips -------------------------------------------------------------------------

fn same_f32(a: f32, b: f32, exact: bool) -> bool {
    a.to_bits() == b.to_bits() || (!exact && a.is_nan() && b.is_nan())
}

fn same_f64(a: f64, b: f64, exact: bool) -> bool {
    a.to_bits() == b.to_bits() || (!exact && a.is_nan() && b.is_nan())
}

/// Equal arrays: bit-exact when `exact`, else NaN payload and sign ignored (ascii files).
fn same_cloud(a: &PointCloud, b: &PointCloud, exact: bool) -> bool {
    a.len() == b.len()
        && a.xyz_m()
            .iter()
            .zip(b.xyz_m())
            .all(|(p, q)| (0..3).all(|k| same_f32(p[k], q[k], exact)))
        && match (a.intensity(), b.intensity()) {
            (Some(u), Some(v)) => u.iter().zip(v).all(|(s, t)| same_f32(*s, *t, exact)),
            (None, None) => true,
            _ => false,
        }
        && match (a.time_s(), b.time_s()) {
            (Some(u), Some(v)) => u.iter().zip(v).all(|(s, t)| same_f64(*s, *t, exact)),
            (None, None) => true,
            _ => false,
        }
        && a.ring() == b.ring()
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        (-100.0_f32..100.0),
        Just(0.0),
        Just(f32::NAN),
    ]
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![any::<u64>().prop_map(f64::from_bits), (0.0_f64..0.2)]
}

prop_compose! {
    fn any_cloud()(w in 0_u32..6, h in 1_u32..4)(
        xyz in proptest::collection::vec([any_f32(), any_f32(), any_f32()], (w * h) as usize),
        intensity in proptest::option::of(proptest::collection::vec(any_f32(), (w * h) as usize)),
        time in proptest::option::of(proptest::collection::vec(any_f64(), (w * h) as usize)),
        ring in proptest::option::of(proptest::collection::vec(any::<u16>(), (w * h) as usize)),
        w in Just(w), h in Just(h),
    ) -> PointCloud {
        PointCloud::try_new(xyz, intensity, time, ring, w, h).unwrap()
    }
}

proptest! {
    #[test]
    fn pcd_round_trips(c in any_cloud()) {
        for enc in [PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed] {
            let bytes = encode_pcd(&c, enc).unwrap();
            let (back, info) = decode_pcd(&bytes, Path::new("r.pcd")).unwrap();
            prop_assert!(same_cloud(&c, &back, enc != PcdEncoding::Ascii), "{:?}", enc);
            prop_assert_eq!((back.width(), back.height()), (c.width(), c.height()));
            prop_assert_eq!(info.encoding, enc.name());
            // Writing what was read gives the same bytes (deterministic, nothing lost).
            prop_assert_eq!(encode_pcd(&back, enc).unwrap(), bytes);
        }
    }

    #[test]
    fn ply_round_trips(c in any_cloud()) {
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian] {
            let bytes = encode_ply(&c, enc);
            let (back, info) = decode_ply(&bytes, Path::new("r.ply")).unwrap();
            prop_assert!(same_cloud(&c, &back, enc != PlyEncoding::Ascii), "{:?}", enc);
            prop_assert_eq!((back.width() as usize, back.height()), (c.len(), 1));
            prop_assert_eq!(info.encoding, enc.name());
            // Ascii decimals are read as doubles (Open3D's reading), so coordinates that are
            // not exact f32s come back typed double, with the same text.
            let mut want = bytes.clone();
            if enc == PlyEncoding::Ascii && back.xyz_f64().is_some() {
                let text = String::from_utf8(want).unwrap();
                want = text.replacen("property float x\nproperty float y\nproperty float z\n",
                    "property double x\nproperty double y\nproperty double z\n", 1).into_bytes();
            }
            prop_assert_eq!(encode_ply(&back, enc), want);
        }
    }

    #[test]
    fn kitti_round_trips(c in any_cloud()) {
        let bytes = encode_kitti_bin(&c);
        let (back, _) = decode_kitti_bin(&bytes, Path::new("r.bin")).unwrap();
        prop_assert!(back.xyz_m().iter().zip(c.xyz_m()).all(|(p, q)| (0..3).all(|k| p[k].to_bits() == q[k].to_bits())));
        prop_assert_eq!(back.len(), c.len());
    }
}

// ---- bad input ---------------------------------------------------------------------------

/// Small files of every format and encoding, each with all optional fields.
fn small_files() -> Vec<(&'static str, Vec<u8>, bool)> {
    let c = formula_cloud()
        .with_ring(vec![0, 1, 2, 3, 4, 5, 6])
        .unwrap()
        .with_time_s((0..N).map(|i| i as f64 * 1e-3).collect())
        .unwrap();
    let mut v: Vec<(&'static str, Vec<u8>, bool)> = vec![
        ("a.pcd", encode_pcd(&c, PcdEncoding::Ascii).unwrap(), false),
        ("b.pcd", encode_pcd(&c, PcdEncoding::Binary).unwrap(), true),
        (
            "c.pcd",
            encode_pcd(&c, PcdEncoding::BinaryCompressed).unwrap(),
            true,
        ),
        ("a.ply", encode_ply(&c, PlyEncoding::Ascii), false),
        (
            "b.ply",
            encode_ply(&c, PlyEncoding::BinaryLittleEndian),
            true,
        ),
        ("c.ply", encode_ply(&c, PlyEncoding::BinaryBigEndian), true),
    ];
    for name in [
        "pcl_xyzi_binary.pcd",
        "livox_offset_time_binary_compressed.pcd",
        "ply_binary_le_camera.ply",
    ] {
        v.push(("fixture.pcd", std::fs::read(fixture(name)).unwrap(), true));
        if name.ends_with(".ply") {
            v.last_mut().unwrap().0 = "fixture.ply";
        }
    }
    v
}

fn decode(name: &str, bytes: &[u8]) -> Result<PointCloud, IoError> {
    let p = Path::new(name);
    match CloudFormat::from_path(p).unwrap() {
        CloudFormat::Pcd => decode_pcd(bytes, p),
        CloudFormat::Ply => decode_ply(bytes, p),
        CloudFormat::KittiBin => decode_kitti_bin(bytes, p),
    }
    .map(|(c, _)| c)
}

#[test]
fn truncation_at_every_byte_never_panics() {
    for (name, bytes, binary) in small_files() {
        assert!(decode(name, &bytes).is_ok(), "{name} whole");
        for cut in 0..bytes.len() {
            let r = decode(name, &bytes[..cut]);
            // A binary file cut anywhere is an error naming it; an ascii one may lose digits of
            // its last value and still parse.
            if binary {
                let e = r
                    .err()
                    .unwrap_or_else(|| panic!("{name} cut at {cut} parsed"));
                assert!(e.to_string().contains(name), "{e}");
            }
        }
    }
    let bin = encode_kitti_bin(&formula_cloud());
    for cut in 0..bin.len() {
        assert_eq!(decode("k.bin", &bin[..cut]).is_ok(), cut % 16 == 0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn random_corruption_never_panics(
        which in 0_usize..9,
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
    ) {
        let files = small_files();
        let (name, mut bytes, _) = files[which % files.len()].clone();
        for (at, b) in edits {
            let k = at % bytes.len();
            bytes[k] = b;
        }
        let _ = decode(name, &bytes);
    }
}

#[test]
fn absurd_and_disagreeing_sizes_are_refused_before_allocating() {
    let hdr = |fields: &str, w: &str, h: &str, pts: &str, data: &str| {
        format!(
            "VERSION 0.7\nFIELDS {fields}\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {w}\n\
             HEIGHT {h}\nPOINTS {pts}\nDATA {data}\n"
        )
        .into_bytes()
    };
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (
            hdr("x y z", "1000000", "1000000", "1000000000000", "binary"),
            "claims 1000000000000 points",
        ),
        (
            hdr("x y z", "1000000", "1000000", "1000000000000", "ascii"),
            "claims 1000000000000 points",
        ),
        (
            hdr(
                "x y z",
                "4000000000",
                "1",
                "4000000000",
                "binary_compressed",
            ),
            "too short",
        ),
        (
            hdr("x y z", "2", "2", "3", "binary"),
            "disagrees with POINTS 3",
        ),
        (
            [hdr("x y z", "2", "1", "2", "binary"), vec![0; 23]].concat(),
            "only 23 bytes",
        ),
        (
            [
                hdr("x y z", "3", "1", "3", "ascii"),
                b"1 2 3\n4 5 6\n        \n".to_vec(),
            ]
            .concat(),
            "only 2 of 3",
        ),
        (
            [
                hdr("x y z", "2", "1", "2", "ascii"),
                b"1 2 3\n4 5    \n".to_vec(),
            ]
            .concat(),
            "2 values, expected 3",
        ),
        (
            [hdr("x y z", "1", "1", "1", "ascii"), b"1 2 q\n".to_vec()].concat(),
            "z \"q\" is not a number",
        ),
        (
            [hdr("a b c", "1", "1", "1", "binary"), vec![0; 12]].concat(),
            "no field x",
        ),
        (
            b"\x89PNG\r\n\x1a\n".to_vec(),
            "wrong magic or not a PCD file",
        ),
    ];
    for (bytes, want) in cases {
        let e = decode_pcd(&bytes, Path::new("bad.pcd"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(want) && e.contains("bad.pcd"),
            "want {want:?}: {e}"
        );
    }
    // binary_compressed whose size header claims more than the file or LZF can hold.
    let mut b = hdr("x y z", "1000", "1", "1000", "binary_compressed");
    b.extend_from_slice(&100_u32.to_le_bytes());
    b.extend_from_slice(&12000_u32.to_le_bytes());
    b.extend_from_slice(&[0; 10]);
    let e = decode_pcd(&b, Path::new("bad.pcd"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("claims 100 compressed bytes"), "{e}");
    let mut b = hdr("x y z", "1000", "1", "1000", "binary_compressed");
    b.extend_from_slice(&10_u32.to_le_bytes());
    b.extend_from_slice(&12000_u32.to_le_bytes());
    b.extend_from_slice(&[0; 10]);
    let e = decode_pcd(&b, Path::new("bad.pcd"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expand to at most 880"), "{e}");
    let mut b = hdr("x y z", "2", "1", "2", "binary_compressed");
    b.extend_from_slice(&3_u32.to_le_bytes());
    b.extend_from_slice(&25_u32.to_le_bytes());
    b.extend_from_slice(&[2, 0, 0, 0]);
    let e = decode_pcd(&b, Path::new("bad.pcd"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("uncompressed size 25 disagrees"), "{e}");

    let ply = |body: &str| {
        format!("ply\nformat binary_little_endian 1.0\n{body}end_header\n").into_bytes()
    };
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (
            ply("element vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\n"),
            "claims 1000000000000 elements",
        ),
        (
            [ply("element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"), vec![0; 20]].concat(),
            "claims 2 elements",
        ),
        (
            [ply("element vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int v\n"), vec![0; 12], vec![200]].concat(),
            "element face record 0",
        ),
        (ply("element vertex 1\nproperty int x\nproperty float y\nproperty float z\n"), "must be float or double"),
        (ply("element point 1\nproperty float x\n"), "no vertex element"),
        (b"PLY\nformat ascii 1.0\nend_header\n".to_vec(), "wrong magic"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(), "without end_header"),
        (b"ply\nformat zip 1.0\nend_header\n".to_vec(), "unknown format"),
        (
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5   \n".to_vec(),
            "element vertex record 1",
        ),
    ];
    for (bytes, want) in cases {
        let e = decode_ply(&bytes, Path::new("bad.ply"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(want) && e.contains("bad.ply"),
            "want {want:?}: {e}"
        );
    }
}

// ---- any field list ----------------------------------------------------------------------

/// A field of a generated PCD: name, TYPE letter, SIZE, COUNT.
type Field = (String, char, usize, usize);

fn any_extra_field() -> impl Strategy<Value = Field> {
    let names = prop_oneof![
        Just("_"),
        Just("rgb"),
        Just("normal_x"),
        Just("label"),
        Just("curvature")
    ];
    let kinds = prop_oneof![
        Just(('I', 1)),
        Just(('U', 1)),
        Just(('I', 2)),
        Just(('U', 2)),
        Just(('I', 4)),
        Just(('U', 4)),
        Just(('I', 8)),
        Just(('U', 8)),
        Just(('F', 4)),
        Just(('F', 8)),
    ];
    (names, kinds, 1_usize..5).prop_map(|(n, (t, s), c)| (n.to_string(), t, s, c))
}

/// LZF made of literal runs only: valid input for any LZF decompressor.
fn lzf_literals(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    for chunk in data.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}

proptest! {
    /// x y z (F4 or F8) and intensity (any type) among random extra fields, padding and
    /// multi-count fields, in every encoding, read back to the values written.
    #[test]
    fn any_field_list_reads_in_every_encoding(
        extras in proptest::collection::vec((0_usize..5, any_extra_field()), 0..6),
        f8 in any::<bool>(),
        ikind in prop_oneof![Just(('U', 1)), Just(('U', 2)), Just(('F', 4)), Just(('F', 8)), Just(('I', 4))],
        n in 0_usize..6,
    ) {
        let cs = if f8 { 8 } else { 4 };
        let mut fields: Vec<Field> = vec![
            ("x".into(), 'F', cs, 1),
            ("y".into(), 'F', cs, 1),
            ("z".into(), 'F', cs, 1),
            ("intensity".into(), ikind.0, ikind.1, 1),
        ];
        for (at, f) in extras {
            fields.insert(at.min(fields.len()), f);
        }
        // Point i, field value k of field f: role fields get their value, others a filler.
        let value = |name: &str, i: usize, k: usize| -> f64 {
            match name {
                "x" => x(i),
                "y" => y(i),
                "z" => z(i),
                "intensity" => (10 * i + 1) as f64,
                _ => (i + k) as f64,
            }
        };
        let bytes_of = |t: char, s: usize, v: f64| -> Vec<u8> {
            match (t, s) {
                ('F', 4) => (v as f32).to_le_bytes().to_vec(),
                ('F', 8) => v.to_le_bytes().to_vec(),
                ('I' | 'U', 1) => vec![v as u8],
                ('I' | 'U', 2) => (v as u16).to_le_bytes().to_vec(),
                ('I' | 'U', 4) => (v as u32).to_le_bytes().to_vec(),
                _ => (v as u64).to_le_bytes().to_vec(),
            }
        };
        let col = |f: &dyn Fn(&Field) -> String| fields.iter().map(f).collect::<Vec<_>>().join(" ");
        let header = |data: &str| format!(
            "# .PCD v0.7\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA {data}\n",
            col(&|f| f.0.clone()), col(&|f| f.2.to_string()), col(&|f| f.1.to_string()), col(&|f| f.3.to_string()),
        ).into_bytes();
        let mut binary = header("binary");
        let mut ascii = header("ascii");
        for i in 0..n {
            let mut tokens = Vec::new();
            for (name, t, s, c) in &fields {
                for k in 0..*c {
                    binary.extend(bytes_of(*t, *s, value(name, i, k)));
                    tokens.push(format!("{}", value(name, i, k)));
                }
            }
            ascii.extend(format!("{}\n", tokens.join(" ")).into_bytes());
        }
        // binary_compressed: the non-padding fields, field-major, as PCL lays them out.
        let mut planes = Vec::new();
        for (name, t, s, c) in fields.iter().filter(|f| f.0 != "_") {
            for i in 0..n {
                for k in 0..*c {
                    planes.extend(bytes_of(*t, *s, value(name, i, k)));
                }
            }
        }
        let mut compressed = header("binary_compressed");
        let lzf = lzf_literals(&planes);
        compressed.extend((lzf.len() as u32).to_le_bytes());
        compressed.extend((planes.len() as u32).to_le_bytes());
        compressed.extend(lzf);
        for (what, bytes) in [("binary", binary), ("ascii", ascii), ("binary_compressed", compressed)] {
            let (c, info) = decode_pcd(&bytes, Path::new("g.pcd"))
                .unwrap_or_else(|e| panic!("{what}: {e}\n{fields:?}"));
            prop_assert_eq!(c.len(), n);
            prop_assert_eq!(info.fields.len(), fields.iter().filter(|f| f.0 != "_").count());
            for i in 0..n {
                prop_assert_eq!(c.xyz_m()[i], [x(i) as f32, y(i) as f32, z(i) as f32], "{}", what);
                prop_assert_eq!(c.intensity().unwrap()[i], (10 * i + 1) as f32, "{}", what);
            }
        }
    }
}
