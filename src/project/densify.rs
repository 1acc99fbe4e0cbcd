//! Surface-aware densification: a Delaunay triangulation (spade) of the kept pixels in the
//! rectified left image, filled by linear interpolation of disparity (inverse depth, which is
//! affine in (u, v) on a plane) only inside triangles that are one surface:
//!
//! - every edge is short in pixels (a few point spacings, so a gap left by missing returns,
//!   where a wire or a branch may hide, is not bridged) and in metres;
//! - the vertices' depths agree within a relative margin and the triangle's normal is not
//!   grazing to the line of sight (a depth step between a leaf and what lies behind it is
//!   either or both);
//! - no pixel inside was hit by the LiDAR and then dropped (by the occlusion, foreground-edge,
//!   support, sky or photometric tests): those mark where the projection saw two surfaces, and
//!   a thin structure's returns are exactly such pixels;
//! - each filled pixel passes the occlusion test: no LiDAR hit within a few point spacings is
//!   nearer than it by more than the margin (a wire's returns lie a few pixels apart along it;
//!   the surface behind is not filled across the wire between them);
//! - where the right image is given, stage 3's photometric check passes on each filled pixel.
//!
//! A filled pixel is in `disp_noc` when all three vertices are.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use spade::handles::FixedVertexHandle;
use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::zbuffer::project_points;
use super::{
    DensifyConfig, PhotometricPair, ProjectError, ProjectedDisparity, ProjectionConfig,
    RectifiedGeometry,
};
use crate::image::ImageBuf;

/// What the densification did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DensifyReport {
    /// Pixels with disparity from LiDAR points (the projection's kept pixels).
    pub point_px: usize,
    /// Pixels filled between them.
    pub filled_px: usize,
    /// Of those, in `disp_noc`.
    pub filled_noc_px: usize,
    /// Triangles of the triangulation.
    pub triangles: usize,
    /// Triangles filled.
    pub triangles_filled: usize,
    /// Triangles refused for an edge too long in pixels or metres.
    pub refused_long: usize,
    /// Triangles refused for disagreeing vertex depths or a grazing normal.
    pub refused_not_one_surface: usize,
    /// Triangles refused for a hit-and-dropped pixel inside.
    pub refused_flagged: usize,
    /// Candidate pixels (counted once per triangle) left unfilled because a LiDAR hit nearby
    /// is nearer.
    pub foreground_px: usize,
    /// Filled pixels the photometric check removed.
    pub photometric_px: usize,
    /// Pixels with ground truth over pixels the LiDAR hit (`(point_px + filled_px) /
    /// pixels_hit`): above 1 where the fill closes the gaps between scan lines.
    pub covered_over_hit: f64,
}

/// A kept pixel as a vertex: where it is, its disparity and its point in the camera frame.
struct Vertex {
    x: f64,
    y: f64,
    d: f64,
    noc: bool,
    xyz: Vector3<f64>,
}

/// Why a triangle was not filled.
enum Outcome {
    Long,
    NotOneSurface,
    Flagged,
    /// Filled: (pixel index, disparity, in noc).
    Fill(Vec<(usize, f32, bool)>),
}

/// Densifies `disparity` in place (both maps and the report's `valid_px` and `noc_px`) and
/// returns the mask of filled pixels with what it did. `photometric`: the rectified pair's
/// census codes, when the right image is to confirm each filled pixel. `unfiltered_z_m`: the
/// nearest depth per pixel of the whole cloud when a cloud filter (stage 1) ran before the
/// projection ([`nearest_depth`]): a statistical outlier filter drops a wire's or a branch's
/// sparse returns, and without them the surface behind would be filled across it.
///
/// # Errors
/// [`ProjectError::BadConfig`] for settings out of range; [`ProjectError::SizeMismatch`] when
/// the maps differ in size from the geometry.
pub fn densify(
    disparity: &mut ProjectedDisparity,
    geometry: &RectifiedGeometry,
    config: &DensifyConfig,
    photometric: Option<&PhotometricPair>,
    unfiltered_z_m: Option<&ImageBuf<f32>>,
) -> Result<(ImageBuf<bool>, DensifyReport), ProjectError> {
    config.validate()?;
    let (w, h) = (geometry.width, geometry.height);
    let maps = [
        ("the disparity map", &disparity.disparity_px),
        ("the noc disparity map", &disparity.disparity_noc_px),
        ("the nearest-depth map", &disparity.nearest_z_m),
    ];
    for (what, m) in maps
        .into_iter()
        .chain(unfiltered_z_m.map(|m| ("the unfiltered depth map", m)))
    {
        if (m.width(), m.height()) != (w, h) {
            return Err(ProjectError::SizeMismatch {
                what,
                got_width: m.width(),
                got_height: m.height(),
                width: w,
                height: h,
            });
        }
    }
    let vertices = kept_vertices(disparity, geometry);
    let mut report = DensifyReport {
        point_px: vertices.len(),
        ..DensifyReport::default()
    };
    let mut mask = ImageBuf::filled(w, h, false);
    if vertices.len() >= 3 {
        let points: Vec<Point2<f64>> = vertices.iter().map(|v| Point2::new(v.x, v.y)).collect();
        // Pixel centres are finite and distinct, so insertion cannot fail; `stable` keeps the
        // vertices in input order, so handles index `vertices` and the result is deterministic.
        let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(points).map_err(|e| {
            ProjectError::BadConfig {
                reason: format!("the triangulation of {} pixels failed: {e}", vertices.len()),
            }
        })?;
        let faces: Vec<[usize; 3]> = tri
            .inner_faces()
            .map(|f| f.vertices().map(|v| FixedVertexHandle::index(&v.fix())))
            .collect();
        report.triangles = faces.len();
        let outcomes: Vec<Outcome> = faces
            .par_iter()
            .with_min_len(256)
            .map(|f| triangle(f, &vertices, disparity, geometry, config))
            .collect();
        let mut fills = Vec::new();
        for o in outcomes {
            match o {
                Outcome::Long => report.refused_long += 1,
                Outcome::NotOneSurface => report.refused_not_one_surface += 1,
                Outcome::Flagged => report.refused_flagged += 1,
                Outcome::Fill(px) => {
                    report.triangles_filled += 1;
                    fills.extend(px);
                }
            }
        }
        let hits = match unfiltered_z_m {
            Some(u) => {
                let own = disparity.nearest_z_m.as_slice();
                let both = own.iter().zip(u.as_slice()).map(|(a, b)| a.min(*b));
                ImageBuf::from_vec(w, h, both.collect()).unwrap_or_else(|| u.clone())
            }
            None => disparity.nearest_z_m.clone(),
        };
        let near = nearest_within(&hits, config.foreground_radius_px(geometry.fx_px));
        let fills = fills
            .into_iter()
            .filter(|&(p, v, _)| {
                let z = geometry.fx_b_px_m / f64::from(v);
                let hidden = near
                    .get(p)
                    .is_some_and(|&zn| f64::from(zn) * (1.0 + config.depth_margin) < z);
                report.foreground_px += usize::from(hidden);
                !hidden
            })
            .collect();
        apply(disparity, &mut mask, fills, photometric, &mut report);
    }
    let hit = disparity
        .nearest_z_m
        .as_slice()
        .iter()
        .filter(|z| z.is_finite())
        .count();
    #[allow(clippy::cast_precision_loss)]
    let share = (report.point_px + report.filled_px) as f64 / hit.max(1) as f64;
    report.covered_over_hit = share;
    disparity.report.filled_px = report.filled_px;
    disparity.report.filled_noc_px = report.filled_noc_px;
    Ok((mask, report))
}

/// The nearest depth of the points of `xyz_m` (LiDAR frame) landing on each pixel of the
/// rectified left image, metres (+∞: none): what [`densify`] takes as `unfiltered_z_m`.
#[must_use]
pub fn nearest_depth(
    xyz_m: &[[f32; 3]],
    geometry: &RectifiedGeometry,
    config: &ProjectionConfig,
) -> ImageBuf<f32> {
    let valid = crate::cloud::valid_points(xyz_m);
    let pp = project_points(xyz_m, &valid.indices, geometry, config);
    ImageBuf::from_vec(geometry.width, geometry.height, pp.z_min_m)
        .unwrap_or_else(|| ImageBuf::filled(geometry.width, geometry.height, f32::INFINITY))
}

/// The smallest of `z` within a `(2r + 1)²` box around each pixel (separable: rows, then
/// columns).
fn nearest_within(z: &ImageBuf<f32>, r: usize) -> Vec<f32> {
    let (w, h) = (z.width() as usize, z.height() as usize);
    let min_run = |s: &[f32], i: usize, n: usize| {
        s.get(i.saturating_sub(r)..(i + r + 1).min(n))
            .map_or(f32::INFINITY, |run| {
                run.iter().copied().fold(f32::INFINITY, f32::min)
            })
    };
    let rows: Vec<f32> = z
        .as_slice()
        .par_chunks(w.max(1))
        .flat_map_iter(|row| (0..w).map(move |x| min_run(row, x, w)))
        .collect();
    // Columns via the transpose, so each run is contiguous.
    let mut t = vec![f32::INFINITY; w * h];
    for (p, &v) in rows.iter().enumerate() {
        if let Some(s) = t.get_mut((p % w) * h + p / w) {
            *s = v;
        }
    }
    let cols: Vec<f32> = t
        .par_chunks(h.max(1))
        .flat_map_iter(|col| (0..h).map(move |y| min_run(col, y, h)))
        .collect();
    let mut out = vec![f32::INFINITY; w * h];
    for (q, &v) in cols.iter().enumerate() {
        if let Some(s) = out.get_mut((q % h) * w + q / h) {
            *s = v;
        }
    }
    out
}

/// The kept pixels, row-major.
fn kept_vertices(d: &ProjectedDisparity, g: &RectifiedGeometry) -> Vec<Vertex> {
    let w = g.width as usize;
    let occ = d.disparity_px.as_slice();
    let noc = d.disparity_noc_px.as_slice();
    occ.iter()
        .zip(noc)
        .enumerate()
        .filter(|(_, (v, _))| v.is_finite() && **v > 0.0)
        .map(|(p, (&v, n))| {
            #[allow(clippy::cast_precision_loss)]
            let (x, y) = ((p % w) as f64, (p / w) as f64);
            let dd = f64::from(v);
            let z = g.fx_b_px_m / dd;
            let xyz = Vector3::new((x - g.cx_px) / g.fx_px * z, (y - g.cy_px) / g.fy_px * z, z);
            Vertex {
                x,
                y,
                d: dd,
                noc: n.is_finite(),
                xyz,
            }
        })
        .collect()
}

/// Tests one triangle and, when it is one surface, lists the pixels it fills.
fn triangle(
    f: &[usize; 3],
    vs: &[Vertex],
    d: &ProjectedDisparity,
    g: &RectifiedGeometry,
    cfg: &DensifyConfig,
) -> Outcome {
    let (Some(a), Some(b), Some(c)) = (vs.get(f[0]), vs.get(f[1]), vs.get(f[2])) else {
        return Outcome::Long;
    };
    let max_px = cfg.max_edge_px(g.fx_px);
    let long = [(a, b), (b, c), (c, a)].iter().any(|(p, q)| {
        let px = (p.x - q.x).hypot(p.y - q.y);
        px > max_px || (p.xyz - q.xyz).norm() > cfg.max_edge_m
    });
    if long {
        return Outcome::Long;
    }
    let zs = [a.xyz.z, b.xyz.z, c.xyz.z];
    let z_lo = zs.iter().copied().fold(f64::INFINITY, f64::min);
    let z_hi = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = (b.xyz - a.xyz).cross(&(c.xyz - a.xyz));
    let centroid = (a.xyz + b.xyz + c.xyz) / 3.0;
    let cos = n.dot(&centroid).abs() / (n.norm() * centroid.norm());
    if z_hi - z_lo > cfg.depth_margin * z_lo
        || cos.is_nan()
        || cos < cfg.max_incidence_deg.to_radians().cos()
    {
        return Outcome::NotOneSurface;
    }
    // Barycentric coordinates of pixel centres; a pixel on an edge belongs to both triangles
    // (the first one applied wins).
    let det = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
    if det.abs() < 1e-12 {
        return Outcome::NotOneSurface;
    }
    let w = g.width as usize;
    let lo = |p: f64, q: f64, r: f64| p.min(q).min(r).ceil().max(0.0);
    let hi = |p: f64, q: f64, r: f64, n: u32| p.max(q).max(r).floor().min(f64::from(n) - 1.0);
    // Within the image (clamped above), so the casts are exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (x0, x1, y0, y1) = (
        lo(a.x, b.x, c.x) as usize,
        hi(a.x, b.x, c.x, g.width) as usize,
        lo(a.y, b.y, c.y) as usize,
        hi(a.y, b.y, c.y, g.height) as usize,
    );
    let occ = d.disparity_px.as_slice();
    let zmin = d.nearest_z_m.as_slice();
    let noc = a.noc && b.noc && c.noc;
    let eps = -1e-9;
    let mut out = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            #[allow(clippy::cast_precision_loss)]
            let (px, py) = (x as f64, y as f64);
            let l1 = ((b.y - c.y) * (px - c.x) + (c.x - b.x) * (py - c.y)) / det;
            let l2 = ((c.y - a.y) * (px - c.x) + (a.x - c.x) * (py - c.y)) / det;
            let l3 = 1.0 - l1 - l2;
            if l1 < eps || l2 < eps || l3 < eps {
                continue;
            }
            let p = y * w + x;
            if occ.get(p).is_some_and(|v| v.is_finite()) {
                continue;
            }
            if zmin.get(p).is_some_and(|z| z.is_finite()) {
                return Outcome::Flagged;
            }
            // An affine function of (u, v): exact on a plane, whose disparity is affine.
            #[allow(clippy::cast_possible_truncation)]
            let v = (l1 * a.d + l2 * b.d + l3 * c.d) as f32;
            out.push((p, v, noc));
        }
    }
    Outcome::Fill(out)
}

/// Writes the fills (first one per pixel wins), confirms them with the right image and updates
/// the counts.
fn apply(
    d: &mut ProjectedDisparity,
    mask: &mut ImageBuf<bool>,
    fills: Vec<(usize, f32, bool)>,
    photometric: Option<&PhotometricPair>,
    report: &mut DensifyReport,
) {
    let w = mask.width() as usize;
    let mut chosen = Vec::with_capacity(fills.len());
    {
        let m = mask.as_mut_slice();
        for f in fills {
            if let Some(slot) = m.get_mut(f.0)
                && !*slot
            {
                *slot = true;
                chosen.push(f);
            }
        }
    }
    let contradicted: Vec<bool> = match photometric {
        None => vec![false; chosen.len()],
        Some(pair) => chosen
            .par_iter()
            .with_min_len(512)
            .map(|&(p, v, _)| {
                #[allow(clippy::cast_possible_truncation)]
                let (x, y) = ((p % w) as u32, (p / w) as u32);
                pair.contradicts(x, y, v)
            })
            .collect(),
    };
    let m = mask.as_mut_slice();
    let occ = d.disparity_px.as_mut_slice();
    let noc_map = d.disparity_noc_px.as_mut_slice();
    for (&(p, v, noc), &bad) in chosen.iter().zip(&contradicted) {
        if bad {
            report.photometric_px += 1;
            if let Some(s) = m.get_mut(p) {
                *s = false;
            }
            continue;
        }
        if let Some(o) = occ.get_mut(p) {
            *o = v;
        }
        report.filled_px += 1;
        if noc && let Some(n) = noc_map.get_mut(p) {
            *n = v;
            report.filled_noc_px += 1;
        }
    }
    d.report.valid_px += report.filled_px;
    d.report.noc_px += report.filled_noc_px;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::{ProjectionConfig, project_disparity};

    fn geometry(w: u32, h: u32) -> RectifiedGeometry {
        crate::project::geometry::ideal_geometry(w, h, 600.0, 0.12)
    }

    /// A point at pixel (u, v) and depth z.
    fn at(g: &RectifiedGeometry, u: f64, v: f64, z: f64) -> [f32; 3] {
        [(u - g.cx_px) / g.fx_px * z, (v - g.cy_px) / g.fy_px * z, z].map(|c| c as f32)
    }

    #[test]
    fn a_sparse_slanted_plane_is_filled_exactly() {
        let g = geometry(120, 80);
        // Points every 3 px on a plane slanted in depth: z = 1.5 + 0.002·u (m).
        let mut pts = Vec::new();
        for y in (0..80).step_by(3) {
            for x in (0..120).step_by(3) {
                let (u, v) = (f64::from(x), f64::from(y));
                for k in 0..2 {
                    pts.push(at(&g, u + 0.1 * f64::from(k), v, 1.5 + 0.002 * u));
                }
            }
        }
        let cfg = ProjectionConfig {
            smooth_radius_px: 0,
            min_support_points: 1,
            ..ProjectionConfig::default()
        };
        let mut d = project_disparity(&pts, &g, &cfg).unwrap();
        let before = d.report.valid_px;
        let (mask, r) = densify(&mut d, &g, &DensifyConfig::default(), None, None).unwrap();
        assert_eq!(r.point_px, before);
        assert!(r.filled_px > 4 * before, "{r:?}");
        assert_eq!(d.report.valid_px, before + r.filled_px);
        for y in 3..75u32 {
            for x in 3..115u32 {
                let v = d.disparity_px.get(x, y).unwrap();
                assert!(v.is_finite(), "({x}, {y}) not filled");
                let truth = g.fx_b_px_m / (1.5 + 0.002 * f64::from(x));
                // Within the projection's rounding of u to the pixel centre.
                assert!(
                    (f64::from(v) - truth).abs() < 0.01,
                    "({x}, {y}): {v} vs {truth}"
                );
            }
        }
        assert_eq!(mask.as_slice().iter().filter(|&&m| m).count(), r.filled_px);
    }

    #[test]
    fn a_wire_before_a_wall_is_not_bridged() {
        let g = geometry(120, 80);
        // A wall at 3 m sampled every 3 px, and a wire 2 px wide at 1 m across rows 39..41
        // sampled along its length: the wall's triangles across the wire must not be filled.
        let mut pts = Vec::new();
        for y in (0..80).step_by(3) {
            for x in (0..120).step_by(3) {
                pts.push(at(&g, f64::from(x), f64::from(y), 3.0));
                pts.push(at(&g, f64::from(x) + 0.2, f64::from(y), 3.0));
            }
        }
        for x in (0..120).step_by(2) {
            pts.push(at(&g, f64::from(x), 40.0, 1.0));
        }
        let cfg = ProjectionConfig {
            edge_radius_px: 2,
            ..ProjectionConfig::default()
        };
        let mut d = project_disparity(&pts, &g, &cfg).unwrap();
        densify(&mut d, &g, &DensifyConfig::default(), None, None).unwrap();
        let wall = (g.fx_b_px_m / 3.0) as f32;
        for x in 0..120 {
            for y in 38..=42 {
                let v = d.disparity_px.get(x, y).unwrap();
                assert!(
                    v.is_nan() || (v - wall).abs() >= 1.0,
                    "({x}, {y}) bridged with the wall's {v}"
                );
            }
        }
        // Away from the wire the wall is filled.
        assert!(d.disparity_px.get(61, 10).unwrap().is_finite());
    }
}
