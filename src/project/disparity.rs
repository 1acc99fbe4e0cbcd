//! The whole projection of one cloud: valid points → rectified left pixels → z-buffer →
//! occlusion test → surface averaging → disparity cap → right-view visibility.

use super::edge::drop_foreground_edges;
use super::occlusion::{corroborated, occlusion_test};
use super::smooth::{Verdict, averaged_disparity};
use super::visibility::right_visible;
use super::zbuffer::project_points;
use super::{ProjectError, ProjectionConfig, ProjectionReport, RectifiedGeometry};
use crate::cloud::valid_points;
use crate::image::ImageBuf;

/// Disparity maps of one cloud in the rectified left frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedDisparity {
    /// Disparity of every kept pixel, pixels (NaN: none) — KITTI's `disp_occ`.
    pub disparity_px: ImageBuf<f32>,
    /// The same where the pixel is visible in the right image — KITTI's `disp_noc`.
    pub disparity_noc_px: ImageBuf<f32>,
    /// What each stage did.
    pub report: ProjectionReport,
    /// Nearest depth of the points that landed on each pixel, metres (+∞: none): with
    /// `disparity_px` it tells the pixels the LiDAR hit but the filters dropped.
    pub nearest_z_m: ImageBuf<f32>,
}

/// Projects a LiDAR cloud (LiDAR frame, metres) into disparity maps of the rectified left
/// camera. Deterministic whatever the thread count.
///
/// # Errors
/// [`ProjectError::BadConfig`] for settings out of range.
pub fn project_disparity(
    xyz_m: &[[f32; 3]],
    geometry: &RectifiedGeometry,
    config: &ProjectionConfig,
) -> Result<ProjectedDisparity, ProjectError> {
    project_disparity_behind(xyz_m, None, geometry, config)
}

/// [`project_disparity`] of a filtered cloud whose occlusion test also counts the returns the
/// filter dropped: `all_returns_z_m` is the nearest depth per pixel of the whole cloud
/// ([`super::nearest_depth`]). A statistical outlier filter removes a wire's or a branch's
/// sparse returns; the LiDAR, offset from the camera, sees the background beside the thin
/// structure where the camera sees the structure, and without its returns nothing marks those
/// background points as hidden.
///
/// # Errors
/// [`ProjectError::BadConfig`] for settings out of range; [`ProjectError::SizeMismatch`] when
/// the depth map differs in size from the geometry.
pub fn project_disparity_behind(
    xyz_m: &[[f32; 3]],
    all_returns_z_m: Option<&ImageBuf<f32>>,
    geometry: &RectifiedGeometry,
    config: &ProjectionConfig,
) -> Result<ProjectedDisparity, ProjectError> {
    config.validate()?;
    if let Some(m) = all_returns_z_m
        && (m.width(), m.height()) != (geometry.width, geometry.height)
    {
        return Err(ProjectError::SizeMismatch {
            what: "the all-returns depth map",
            got_width: m.width(),
            got_height: m.height(),
            width: geometry.width,
            height: geometry.height,
        });
    }
    let valid = valid_points(xyz_m);
    let pp = project_points(xyz_m, &valid.indices, geometry, config);
    let dropped: Option<Vec<f32>> = all_returns_z_m.map(|all| {
        let (w, h) = (geometry.width as usize, geometry.height as usize);
        let r = config.smooth_radius_px.max(1) as usize;
        corroborated(all.as_slice(), w, h, r, config.occlusion_margin)
    });
    let occ = occlusion_test(&pp, dropped.as_deref(), config);
    let mut occluded_px = occ.occluded_px;
    let mut keep = occ.keep;
    let edge_radius_px = config.edge_radius_at(geometry.fx_px);
    let mut edge_px = drop_foreground_edges(&pp, &mut keep, config, edge_radius_px, None);
    // Edges before returns the filter dropped are marked, not dropped before the averaging:
    // their points still measure the foreground surface for the pixels around them.
    let mut edge_of_dropped = keep.clone();
    if let Some(map) = dropped.as_deref() {
        drop_foreground_edges(&pp, &mut edge_of_dropped, config, edge_radius_px, Some(map));
    }
    let averaged = averaged_disparity(&pp, &keep, &occ.spacing_px, geometry.fx_b_px_m, config);
    let mut disparity = averaged.map(|(d, _)| d);
    let verdicts = averaged.map(|(_, v)| v);
    let (mut too_large, mut unsupported, mut inconsistent) = (0, 0, 0);
    let cells = disparity.as_mut_slice().iter_mut().zip(keep.iter_mut());
    let hidden = occ
        .hidden_by_dropped
        .iter()
        .copied()
        .chain(std::iter::repeat(false));
    let cells = cells
        .zip(verdicts.as_slice())
        .zip(hidden)
        .zip(&edge_of_dropped);
    for ((((d, k), v), hid), &not_edge) in cells {
        if *k && hid {
            occluded_px += 1;
            *k = false;
            *d = f32::NAN;
        } else if *k && !not_edge {
            edge_px += 1;
            *k = false;
            *d = f32::NAN;
        } else if *k && d.is_nan() {
            match v {
                Verdict::Inconsistent => inconsistent += 1,
                _ => unsupported += 1,
            }
            *k = false;
        } else if *k && f64::from(*d) >= config.max_disparity_px {
            too_large += 1;
            *k = false;
            *d = f32::NAN;
        }
    }
    let visible = right_visible(
        &pp,
        &keep,
        &occ.radius_px,
        disparity.as_slice(),
        geometry.fx_b_px_m,
        config,
    );
    let mut noc = disparity.clone();
    for (d, &v) in noc.as_mut_slice().iter_mut().zip(&visible) {
        if !v {
            *d = f32::NAN;
        }
    }
    let valid_px = keep.iter().filter(|&&k| k).count();
    let noc_px = visible.iter().filter(|&&v| v).count();
    let pixels_hit = pp.z_min_m.iter().filter(|z| z.is_finite()).count();
    let report = ProjectionReport {
        points_in: xyz_m.len(),
        dropped_no_return: valid.no_return,
        dropped_non_finite: valid.non_finite,
        dropped_behind_camera: pp.behind_camera,
        dropped_outside_image: pp.outside_image + pp.right_only.len(),
        points_in_image: pp.z_m.len(),
        pixels_hit,
        occluded_px,
        unsupported_px: unsupported,
        inconsistent_px: inconsistent,
        edge_px,
        disparity_too_large_px: too_large,
        sky_px: 0,
        photometric_px: 0,
        filled_px: 0,
        filled_noc_px: 0,
        valid_px,
        not_visible_right_px: valid_px - noc_px,
        noc_px,
    };
    let nearest_z_m = ImageBuf::from_vec(geometry.width, geometry.height, pp.z_min_m)
        .unwrap_or_else(|| ImageBuf::filled(geometry.width, geometry.height, f32::INFINITY));
    Ok(ProjectedDisparity {
        disparity_px: disparity,
        disparity_noc_px: noc,
        report,
        nearest_z_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry(w: u32, h: u32) -> RectifiedGeometry {
        crate::project::geometry::ideal_geometry(w, h, 100.0, 0.1)
    }

    #[test]
    fn a_plane_gives_exact_disparity_at_the_nearest_pixel() {
        let g = geometry(40, 30);
        // One point per pixel centre on the plane z = 2 m (d = 5 px), plus the dropped kinds.
        let mut pts = Vec::new();
        for y in 0..30 {
            for x in 0..40 {
                let (u, v) = (f64::from(x) + 0.3, f64::from(y) - 0.2);
                let z = 2.0;
                let p = [(u - g.cx_px) / 100.0 * z, (v - g.cy_px) / 100.0 * z, z];
                pts.push(p.map(|c| c as f32));
            }
        }
        pts.extend([
            [0.0; 3],
            [f32::NAN, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [50.0, 0.0, 1.0],
        ]);
        let out = project_disparity(&pts, &g, &ProjectionConfig::default()).unwrap();
        let r = &out.report;
        assert_eq!((r.dropped_no_return, r.dropped_non_finite), (1, 1));
        assert_eq!((r.dropped_behind_camera, r.dropped_outside_image), (1, 1));
        assert_eq!(
            (r.points_in_image, r.pixels_hit, r.occluded_px),
            (1200, 1200, 0)
        );
        assert_eq!(r.valid_px, 1200);
        for (i, &d) in out.disparity_px.as_slice().iter().enumerate() {
            assert!((d - 5.0).abs() < 1e-5, "pixel {i}: {d}");
        }
        // Matches at x − 5 < −0.5 fall outside the right image: columns 0..=4.
        assert_eq!(r.noc_px, 1200 - 5 * 30);
        assert!(out.disparity_noc_px.get(4, 10).unwrap().is_nan());
        assert!(out.disparity_noc_px.get(5, 10).unwrap().is_finite());
    }

    #[test]
    fn a_near_box_hides_the_far_plane_in_the_right_view() {
        let g = geometry(60, 20);
        let mut pts = Vec::new();
        let at = |u: f64, v: f64, z: f64| {
            [(u - g.cx_px) / 100.0 * z, (v - g.cy_px) / 100.0 * z, z].map(|c| c as f32)
        };
        for y in 0..20 {
            for x in 0..60 {
                let (u, v) = (f64::from(x), f64::from(y));
                // Columns 30..40 are a near object at 0.5 m (d = 20 px); the rest a wall at
                // 2 m (d = 5 px).
                let z = if (30..40).contains(&x) { 0.5 } else { 2.0 };
                pts.push(at(u, v, z));
                // The wall behind the object, seen through nothing: must be dropped.
                if (30..40).contains(&x) && x % 2 == 0 {
                    pts.push(at(u, v, 2.0));
                }
            }
        }
        let out = project_disparity(&pts, &g, &ProjectionConfig::default()).unwrap();
        assert!((out.disparity_px.get(35, 10).unwrap() - 20.0).abs() < 1e-5);
        // Wall pixels x in 40..55 match x − 5 in 35..50 in the right image; the object covers
        // right columns 30 − 20 .. 40 − 20 = 10..20, so wall pixels 15..25 are hidden there
        // (and, with the window, a pixel or two around them).
        for x in 17..23 {
            assert!(out.disparity_noc_px.get(x, 10).unwrap().is_nan(), "x {x}");
            assert!(out.disparity_px.get(x, 10).unwrap().is_finite(), "x {x}");
        }
        for x in [8, 12, 27, 45] {
            assert!(
                out.disparity_noc_px.get(x, 10).unwrap().is_finite(),
                "x {x}"
            );
        }
    }

    #[test]
    fn background_beside_a_wire_whose_returns_were_filtered_is_dropped() {
        let g = geometry(60, 40);
        let at = |u: f64, v: f64, z: f64| {
            [(u - g.cx_px) / 100.0 * z, (v - g.cy_px) / 100.0 * z, z].map(|c| c as f32)
        };
        // A wall at 2 m, every pixel hit twice; a wire at 1 m along row 20 whose returns a
        // filter removed: only the all-returns map holds them, every second pixel along it.
        let mut wall = Vec::new();
        for y in 0..40 {
            for x in 0..60 {
                wall.push(at(f64::from(x), f64::from(y), 2.0));
                wall.push(at(f64::from(x) + 0.2, f64::from(y), 2.0));
            }
        }
        let mut all = ImageBuf::filled(60, 40, f32::INFINITY);
        for x in (0..60).step_by(2) {
            *all.get_mut(x, 20).unwrap() = 1.0;
        }
        // A lone near return (a range spike) hides nothing: no other return corroborates it.
        *all.get_mut(30, 5).unwrap() = 1.0;
        let cfg = ProjectionConfig::default();
        let plain = project_disparity(&wall, &g, &cfg).unwrap();
        let behind = project_disparity_behind(&wall, Some(&all), &g, &cfg).unwrap();
        assert!(plain.disparity_px.get(31, 20).unwrap().is_finite());
        for x in 5..55 {
            assert!(behind.disparity_px.get(x, 20).unwrap().is_nan(), "x {x}");
        }
        assert!(behind.disparity_px.get(30, 5).unwrap().is_finite());
        // Away from the wire the wall keeps its exact disparity (d = 5 px).
        assert!((behind.disparity_px.get(30, 30).unwrap() - 5.0).abs() < 1e-4);
        assert_eq!(
            behind.report.valid_px + behind.report.occluded_px,
            plain.report.valid_px + plain.report.occluded_px
        );
    }

    #[test]
    fn a_near_patch_is_an_edge_before_a_background_the_filter_dropped() {
        let g = geometry(60, 40);
        let at = |u: f64, v: f64, z: f64| {
            [(u - g.cx_px) / 100.0 * z, (v - g.cy_px) / 100.0 * z, z].map(|c| c as f32)
        };
        // A patch at 1 m over columns 20..40, every pixel hit twice; the wall at 3 m around it
        // only in the all-returns map (stage 1 dropped its sparse returns).
        let mut patch = Vec::new();
        let mut all = ImageBuf::filled(60, 40, f32::INFINITY);
        for y in 0..40 {
            for x in 0..60 {
                if (20..40).contains(&x) {
                    patch.push(at(f64::from(x), f64::from(y), 1.0));
                    patch.push(at(f64::from(x) + 0.2, f64::from(y), 1.0));
                } else {
                    *all.get_mut(x, y).unwrap() = 3.0;
                }
            }
        }
        let cfg = ProjectionConfig {
            edge_radius_px: 2,
            ..ProjectionConfig::default()
        };
        let plain = project_disparity(&patch, &g, &cfg).unwrap();
        let behind = project_disparity_behind(&patch, Some(&all), &g, &cfg).unwrap();
        assert!(plain.disparity_px.get(20, 10).unwrap().is_finite());
        for x in [20, 21, 38, 39] {
            assert!(behind.disparity_px.get(x, 10).unwrap().is_nan(), "x {x}");
        }
        // The patch's inside keeps its exact disparity (d = 10 px), its rim's points included.
        assert!((behind.disparity_px.get(22, 10).unwrap() - 10.0).abs() < 1e-4);
        assert_eq!(behind.report.edge_px, 4 * 40);
    }
}
