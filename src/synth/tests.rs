//! Checks of the generator against its own truth: rendered pixels, depth, disparity, labels
//! and LiDAR points agree with the scene they came from.

use std::path::Path;

use nalgebra::{Point2, Point3, Vector3};

use super::calib_scene::{CalibOptions, board_pose, calib_scene, room_from_left};
use super::field::{FieldOptions, render_field_capture, render_pair};
use super::orchard::build_orchard;
use super::rig_size::rig_for_render;
use super::scene_config::{Effects, SceneConfig};
use super::truth::render_disparity;
use super::writer::{prepare_out_dir, write_field_capture, write_rig_file};
use crate::camera::Rig;
use crate::io::{self, Provenance};

fn rig(w: u32, h: u32) -> Rig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/zed2i-mid70.json");
    rig_for_render(&io::read_rig(&path).unwrap(), Some((w, h))).unwrap()
}

fn small_options(effects: Effects) -> FieldOptions {
    let mut o = FieldOptions {
        seed: 11,
        scene: SceneConfig {
            half_extent_m: 2.5,
            ..SceneConfig::default()
        },
        effects,
        ..FieldOptions::default()
    };
    o.lidar.window_s = 0.3;
    o
}

const OFF: Effects = Effects {
    noise: false,
    tailing: false,
    wind: false,
};

#[test]
fn disparity_is_fx_b_over_z_of_the_rectified_rig() {
    // A wall 2.5 m ahead of the left camera: the rectified ray of each pixel meets it at a z
    // known in closed form.
    let rig = rig(320, 180);
    let rect = rig.rectification.unwrap();
    let board = io::read_board(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/boards/checker-8x5-80mm.json"),
    )
    .unwrap();
    let room_from_left = room_from_left();
    let scene = calib_scene(
        &board,
        &nalgebra::IsometryMatrix3::translation(50.0, 0.0, 0.0),
        1,
    )
    .unwrap();
    let right_centre = rig
        .right_from_left
        .unwrap()
        .inverse()
        .transform_point(&Point3::origin());
    let disp = render_disparity(&scene, &rect, &room_from_left, &right_centre);
    // The wall's face is the plane y = 6.0 of the room; in the left frame z_left = 6.0 (the
    // camera looks along +y), in the rectified frame n·p = 6 with n = R1·(0, 0, 1).
    let n = rect.r1 * Vector3::z();
    let (fx, fy, cx, cy) = (
        rect.p1[(0, 0)],
        rect.p1[(1, 1)],
        rect.p1[(0, 2)],
        rect.p1[(1, 2)],
    );
    let fb = fx * rect.baseline_m();
    let mut checked = 0;
    let mut worst = 0.0f64;
    for y in 0..rect.height {
        for x in 0..rect.width {
            let ray = Vector3::new((f64::from(x) - cx) / fx, (f64::from(y) - cy) / fy, 1.0);
            let z = 6.0 / n.dot(&ray);
            let d = f64::from(disp.disparity_px.get(x, y).unwrap());
            // The floor is in view at the bottom: compare where the wall is the surface.
            let p_room = room_from_left * Point3::from(rect.r1.transpose() * (ray * z));
            if p_room.z < 0.01 {
                continue;
            }
            worst = worst.max((d - fb / z).abs());
            checked += 1;
            // The rectified right camera sees the point on the same row, d pixels left.
            let pr = rect.p2 * (ray * z).push(1.0);
            assert!((pr[1] / pr[2] - f64::from(y)).abs() < 1e-6);
            assert!((f64::from(x) - pr[0] / pr[2] - fb / z).abs() < 1e-6);
        }
    }
    assert!(checked > 10_000, "{checked}");
    assert!(worst < 1e-4, "worst |d − fx·B/z| = {worst} px");
}

#[test]
fn clean_cloud_lands_on_the_depth_map_and_labels_hold_their_fruit() {
    let rig = rig(320, 180);
    let opts = small_options(OFF);
    let orchard = build_orchard(&opts.scene, opts.seed, 1, false).unwrap();
    let cap = render_field_capture(&orchard, &rig, &opts, 0).unwrap();
    let left_from_lidar = rig.left_from_lidar.unwrap();
    let mut dz = Vec::new();
    for p in cap.cloud.xyz_m() {
        if *p == [0.0; 3] {
            continue;
        }
        let q = left_from_lidar.transform_point(&Point3::new(
            f64::from(p[0]),
            f64::from(p[1]),
            f64::from(p[2]),
        ));
        let Some(uv) = rig.left.project(&q) else {
            continue;
        };
        let (u, v) = (uv.x.round(), uv.y.round());
        if u < 0.0 || v < 0.0 || u >= 320.0 || v >= 180.0 {
            continue;
        }
        // Bilinear between the four pixel centres around (u, v) where they agree (one smooth
        // surface), else nearest.
        let depth = &cap.left_truth.depth_m;
        let (x0, y0) = (uv.x.floor().max(0.0) as u32, uv.y.floor().max(0.0) as u32);
        let (x1, y1) = ((x0 + 1).min(319), (y0 + 1).min(179));
        let quad = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
            .map(|(x, y)| f64::from(depth.get(x, y).unwrap()));
        let (fx, fy) = (uv.x - f64::from(x0), uv.y - f64::from(y0));
        let lo = quad.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = quad.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let z = if hi - lo < 0.01 {
            (quad[0] * (1.0 - fx) + quad[1] * fx) * (1.0 - fy)
                + (quad[2] * (1.0 - fx) + quad[3] * fx) * fy
        } else {
            f64::from(depth.get(u as u32, v as u32).unwrap())
        };
        if z.is_finite() {
            dz.push((z - q.z).abs());
        }
    }
    assert!(dz.len() > 5_000, "{} points on the image", dz.len());
    let median = crate::stats::median(&dz).unwrap();
    assert!(median < 1e-3, "median |Δz| = {median} m");

    // Labels: inside the image, containing the projected point; both classes present.
    let (w, h) = (320.0, 180.0);
    assert!(
        cap.labels
            .iter()
            .any(|l| l.class == super::labels::LabelClass::Kiwi)
    );
    assert!(
        cap.labels
            .iter()
            .any(|l| l.class == super::labels::LabelClass::Calyx)
    );
    for l in &cap.labels {
        let b = l.box_px;
        assert!(b[0] >= 0.0 && b[1] >= 0.0 && b[2] <= w && b[3] <= h && b[0] < b[2] && b[1] < b[3]);
        let (pu, pv) = (l.uv_px.x + 0.5, l.uv_px.y + 0.5);
        assert!(
            b[0] <= pu && pu <= b[2] && b[1] <= pv && pv <= b[3],
            "{l:?}"
        );
        assert!(l.visible_px <= l.silhouette_px);
        // The projected point of a fruit seen in the image, where visible, has its depth.
        let uv = rig.left.project(&l.point_left_m).unwrap();
        assert!((uv - l.uv_px).norm() < 1e-9);
    }
    // Sky is seen through the canopy, and the canopy covers much of the view.
    let sky = cap
        .left_truth
        .sky_mask
        .as_slice()
        .iter()
        .filter(|&&m| m == 255)
        .count();
    let frac = sky as f64 / (w * h);
    assert!((0.05..0.8).contains(&frac), "sky fraction {frac}");
}

#[test]
fn range_noise_has_the_configured_sigma_and_effects_change_the_cloud() {
    let rig = rig(160, 90);
    let clean = small_options(OFF);
    let orchard = build_orchard(&clean.scene, clean.seed, 1, false).unwrap();
    let a = render_field_capture(&orchard, &rig, &clean, 0).unwrap();
    let noisy = small_options(Effects { noise: true, ..OFF });
    let b = render_field_capture(&orchard, &rig, &noisy, 0).unwrap();
    let norm = |p: &[f32; 3]| Vector3::new(p[0], p[1], p[2]).cast::<f64>().norm();
    let diffs: Vec<f64> = a
        .cloud
        .xyz_m()
        .iter()
        .zip(b.cloud.xyz_m())
        .filter(|(p, q)| **p != [0.0; 3] && **q != [0.0; 3])
        .map(|(p, q)| norm(q) - norm(p))
        .collect();
    let sd = crate::stats::sample_std(&diffs).unwrap();
    assert!((sd - 0.02).abs() < 0.001, "range noise σ = {sd}");
    // No-returns are (0, 0, 0) and the sky gives many of them from below the canopy.
    let zeros = a.cloud.xyz_m().iter().filter(|p| **p == [0.0; 3]).count();
    assert!(zeros > 100 && zeros < a.cloud.len());
    // Tailing puts points between surfaces: some ranges differ from the clean ones by > 5 cm.
    let tail = small_options(Effects {
        tailing: true,
        ..OFF
    });
    let c = render_field_capture(&orchard, &rig, &tail, 0).unwrap();
    let moved = a
        .cloud
        .xyz_m()
        .iter()
        .zip(c.cloud.xyz_m())
        .filter(|(p, q)| (norm(p) - norm(q)).abs() > 0.05)
        .count();
    assert!(moved > 50, "{moved} tailing points");
}

#[test]
fn same_seed_same_bytes_at_one_and_two_threads() {
    let rig = rig(160, 90);
    let opts = small_options(Effects::default());
    let run = |threads: usize, dir: &Path| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let orchard = build_orchard(&opts.scene, opts.seed, 1, true).unwrap();
                let cap = render_field_capture(&orchard, &rig, &opts, 0).unwrap();
                prepare_out_dir(dir, false).unwrap();
                let prov = Provenance::default();
                write_rig_file(dir, &rig, &prov).unwrap();
                write_field_capture(dir, &rig, &cap, &opts, &prov, &Default::default()).unwrap();
            });
    };
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run(1, &a);
    run(2, &b);
    let mut files = Vec::new();
    for sub in ["captures/000000", "truth/000000"] {
        for e in std::fs::read_dir(a.join(sub)).unwrap() {
            files.push(Path::new(sub).join(e.unwrap().file_name()));
        }
    }
    files.push("rig.json".into());
    assert_eq!(files.len(), 13, "{files:?}");
    for f in &files {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f:?}"
        );
    }
    // A non-empty output directory is refused without force.
    assert!(prepare_out_dir(&a, false).is_err());
    assert!(prepare_out_dir(&a, true).is_ok());
}

#[test]
fn rendered_checkerboard_matches_the_projected_corners() {
    let rig = rig(640, 360);
    let board = io::read_board(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/boards/checker-8x5-80mm.json"),
    )
    .unwrap();
    let mut opts = CalibOptions {
        effects: OFF,
        ..CalibOptions::default()
    };
    opts.render.blur_px = 0.0;
    let right_from_left = rig.right_from_left.unwrap();
    for k in 0..3 {
        let left_from_board = board_pose(&rig, &board, &opts, k).unwrap();
        let room_from_left = room_from_left();
        let scene = calib_scene(&board, &(room_from_left * left_from_board), 5).unwrap();
        let ((left, right), _) = render_pair(
            &scene,
            &rig,
            &room_from_left,
            &opts.render,
            &opts.effects,
            5,
            k,
        )
        .unwrap();
        for (cam, img, cam_from_board) in [
            (&rig.left, &left, left_from_board),
            (
                rig.right.as_ref().unwrap(),
                &right,
                right_from_left.isometry() * left_from_board,
            ),
        ] {
            let pattern = super::scene::CheckerPattern {
                board_from_scene: nalgebra::Isometry3::identity(),
                cols: board.cols,
                rows: board.rows,
                square_m: board.square_m as f32,
            };
            let s = board.square_m;
            let mut checked = 0;
            for c in board.corners_board_m() {
                // Quadrant samples 0.3 squares from the corner along both board axes: both
                // white ones must be brighter than both black ones (light is uneven).
                let (mut white_min, mut black_max) = (u32::MAX, 0u32);
                for (dx, dy) in [(-0.3, -0.3), (0.3, -0.3), (-0.3, 0.3), (0.3, 0.3)] {
                    let p = Point3::new(c.x + dx * s, c.y + dy * s, 0.0);
                    let uv: Point2<f64> = cam.project(&(cam_from_board * p)).unwrap();
                    let px = img.get(uv.x.round() as u32, uv.y.round() as u32).unwrap();
                    let grey = (u32::from(px[0]) + u32::from(px[1]) + u32::from(px[2])) / 3;
                    if pattern.is_black(p.x as f32, p.y as f32).unwrap() {
                        black_max = black_max.max(grey);
                    } else {
                        white_min = white_min.min(grey);
                    }
                }
                assert!(
                    white_min > black_max + 40,
                    "view {k}: corner {c:?}: white ≥ {white_min}, black ≤ {black_max}"
                );
                checked += 1;
            }
            assert_eq!(checked, board.corner_count());
        }
    }
}

#[test]
fn quincunx_centre_rays_are_the_truth_rays() {
    // The left image's centre rays double as its truth: the shared truth must equal the truth
    // cast on its own, bit for bit, and grid sampling must not claim to have it.
    let rig = rig(160, 90);
    let opts = small_options(Effects::default());
    let orchard = build_orchard(&opts.scene, opts.seed, 1, true).unwrap();
    let pose = super::field::capture_pose(&opts.scene, opts.seed, 0);
    let ((_, _), shared) = render_pair(
        &orchard.scene,
        &rig,
        &pose,
        &opts.render,
        &opts.effects,
        opts.seed,
        0,
    )
    .unwrap();
    let shared = shared.unwrap();
    let alone = super::truth::render_left_truth(&orchard.scene, &rig.left, &pose);
    let bits = |i: &crate::image::ImageBuf<f32>| -> Vec<u32> {
        i.as_slice().iter().map(|v| v.to_bits()).collect()
    };
    assert_eq!(bits(&shared.depth_m), bits(&alone.depth_m));
    assert_eq!(shared.instance, alone.instance);
    assert_eq!(shared.sky_mask, alone.sky_mask);
    assert_eq!(shared.rays_cam, alone.rays_cam);
    assert!(shared.sky_mask.as_slice().contains(&255));
    assert!(shared.sky_mask.as_slice().contains(&0));
    let mut grid = opts.render.clone();
    grid.supersample = super::scene_config::Supersample::Grid(2);
    let (_, none) = render_pair(
        &orchard.scene,
        &rig,
        &pose,
        &grid,
        &opts.effects,
        opts.seed,
        0,
    )
    .unwrap();
    assert!(none.is_none());
    // Blur cannot be combined with shared corners.
    let mut blurred = opts.render.clone();
    blurred.blur_px = 0.5;
    assert!(render_pair(&orchard.scene, &rig, &pose, &blurred, &opts.effects, 1, 0).is_err());
}

#[test]
fn calibration_views_keep_squares_large_enough_to_detect() {
    // At 640×360 the default 1.5–3.5 m would give ~6 px squares at the far end; the range is
    // pulled in to fx·square/12 px.
    let rig = rig(640, 360);
    let board = io::read_board(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/boards/checker-8x5-80mm.json"),
    )
    .unwrap();
    let opts = CalibOptions::default();
    let range = super::calib_scene::board_distance_range_m(&rig, &board, &opts);
    let far = rig.left.fx_px * board.square_m / 12.0;
    assert!(
        (range[1] - far).abs() < 1e-12 && range[0] <= range[1],
        "{range:?}"
    );
    let corners = board.corners_board_m();
    for k in 0..12 {
        let left_from_board = board_pose(&rig, &board, &opts, k).unwrap();
        let uv: Vec<Point2<f64>> = corners
            .iter()
            .map(|p| rig.left.project(&(left_from_board * p)).unwrap())
            .collect();
        // Mean side along rows and columns (foreshortening by the tilt shortens one of them).
        let cols = board.cols as usize;
        let (mut sum, mut n) = (0.0, 0);
        for (i, p) in uv.iter().enumerate() {
            if i % cols + 1 < cols {
                sum += (uv[i + 1] - p).norm();
                n += 1;
            }
            if let Some(q) = uv.get(i + cols) {
                sum += (q - p).norm();
                n += 1;
            }
        }
        let mean = sum / f64::from(n);
        assert!(mean >= 10.0, "view {k}: mean square side {mean:.1} px");
    }
}
