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

use super::densify_bands::banded_faces;
use super::densify_near::nearest_within;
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
    /// Triangles with every edge short enough that were not tested: slivers whose
    /// circumcircle is wider than the triangulation bands' margin (a few pixels' area each).
    pub refused_unresolved: usize,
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
        // Pixel centres: whole numbers below the image size, so the casts are exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let xy: Vec<(u32, u32)> = vertices.iter().map(|v| (v.x as u32, v.y as u32)).collect();
        let max_edge_px = config.max_edge_px(geometry.fx_px);
        // The foreground test's map does not need the triangles, so it is built beside them.
        let (tri, near) = rayon::join(
            || banded_faces(&xy, h, band_margin_px(max_edge_px), max_edge_px),
            || {
                let hits = match unfiltered_z_m {
                    Some(u) => {
                        let own = disparity.nearest_z_m.as_slice();
                        let both = own.iter().zip(u.as_slice()).map(|(a, b)| a.min(*b));
                        ImageBuf::from_vec(w, h, both.collect()).unwrap_or_else(|| u.clone())
                    }
                    None => disparity.nearest_z_m.clone(),
                };
                nearest_within(&hits, config.foreground_radius_px(geometry.fx_px))
            },
        );
        // Pixel centres are finite and distinct, so insertion cannot fail.
        let (faces, unresolved) = tri.map_err(|e| ProjectError::BadConfig {
            reason: format!("the triangulation of {} pixels failed: {e}", vertices.len()),
        })?;
        report.triangles = faces.len();
        report.refused_unresolved = unresolved;
        if u32::try_from(faces.len()).is_err() {
            return Err(ProjectError::BadConfig {
                reason: format!("{} triangles are more than 2³² − 1", faces.len()),
            });
        }
        let scene = Scene {
            vs: &vertices,
            d: disparity,
            g: geometry,
            cfg: config,
            near: &near,
            max_edge_px,
            min_cos2: config.max_incidence_deg.to_radians().cos().powi(2),
        };
        // Faces in the order of their top rows (a counting sort on the first vertex, the
        // vertices being row-major): spade's face order jumps about the image, and each test
        // reads a few rows of three maps, which then missed the cache. Chunks run in parallel,
        // each writing its fills into one buffer (no allocation per triangle).
        let order = faces_by_row(&faces, &vertices, h as usize);
        let parts: Vec<Part> = order
            .par_chunks(FACES_PER_TASK)
            .map(|chunk| {
                let mut part = Part::default();
                for &i in chunk {
                    if let Some(f) = faces.get(i as usize) {
                        scene.triangle(i, f, &mut part);
                    }
                }
                part
            })
            .collect();
        // Where triangles share pixels (their edges), the first face in spade's order wins:
        // the smallest face index, whatever order the parts come in.
        let mut first = vec![(u32::MAX, f32::NAN, false); (w as usize) * (h as usize)];
        for p in parts {
            report.refused_long += p.long;
            report.refused_not_one_surface += p.not_one_surface;
            report.refused_flagged += p.flagged;
            report.triangles_filled += p.filled;
            report.foreground_px += p.foreground_px;
            for (face, px, v, noc) in p.fills {
                if let Some(slot) = first.get_mut(px)
                    && face < slot.0
                {
                    *slot = (face, v, noc);
                }
            }
        }
        apply(disparity, &mut mask, &first, photometric, &mut report);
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

/// Face indices ordered by the row of each face's first vertex (stable: face order within a
/// row). `vertices` are row-major, so the smallest vertex index is on the top row.
fn faces_by_row(faces: &[[usize; 3]], vertices: &[Vertex], h: usize) -> Vec<u32> {
    // Pixel rows are whole numbers below `h`, so the casts are exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let row = |f: &[usize; 3]| {
        let top = f[0].min(f[1]).min(f[2]);
        vertices
            .get(top)
            .map_or(0, |v| (v.y as usize).min(h.saturating_sub(1)))
    };
    let mut start = vec![0usize; h + 1];
    for f in faces {
        if let Some(s) = start.get_mut(row(f) + 1) {
            *s += 1;
        }
    }
    let mut sum = 0;
    for s in &mut start {
        sum += *s;
        *s = sum;
    }
    let mut order = vec![0u32; faces.len()];
    for (i, f) in faces.iter().enumerate() {
        if let (Some(s), Ok(i)) = (start.get_mut(row(f)), u32::try_from(i)) {
            if let Some(o) = order.get_mut(*s) {
                *o = i;
            }
            *s += 1;
        }
    }
    order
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

/// Rows each triangulation band reaches beyond its own: four maximum edge lengths `L`. A
/// triangle no band resolves has a circumradius `R` over that, so when all its edges are
/// short its area `abc / 4R` is under `L² / 16` (4 px² at 1280×720).
fn band_margin_px(max_edge_px: f64) -> u32 {
    // Clamped to a frame's rows, so the cast is exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let m = (4.0 * max_edge_px).ceil().clamp(1.0, 65_535.0) as u32;
    m
}

/// Faces per parallel task: enough to amortise a task, few enough to balance two cores.
const FACES_PER_TASK: usize = 2048;

/// What the triangle tests read.
struct Scene<'a> {
    vs: &'a [Vertex],
    d: &'a ProjectedDisparity,
    g: &'a RectifiedGeometry,
    cfg: &'a DensifyConfig,
    /// The nearest hit within the foreground radius of each pixel ([`nearest_within`]).
    near: &'a [f32],
    /// `cfg.max_edge_px(g.fx_px)`.
    max_edge_px: f64,
    /// The squared cosine of `cfg.max_incidence_deg`.
    min_cos2: f64,
}

/// Whether an edge of `dx` by `dy` pixels is longer than `max`: `dx.hypot(dy) > max`, decided
/// from the squares where they are clear of the boundary by far more than hypot's error (under
/// an ulp), so the libm call is made only near it. The offsets are whole pixels, so the squares
/// are exact.
pub(super) fn longer(dx: f64, dy: f64, max: f64) -> bool {
    let (s, m) = (dx * dx + dy * dy, max * max);
    if s > m * (1.0 + 1e-9) {
        true
    } else if s < m * (1.0 - 1e-9) {
        false
    } else {
        dx.hypot(dy) > max
    }
}

/// The outcomes of a run of triangles: counts, and the candidate fills (face index, pixel
/// index, disparity, in noc) that passed the foreground test.
#[derive(Default)]
struct Part {
    long: usize,
    not_one_surface: usize,
    flagged: usize,
    filled: usize,
    foreground_px: usize,
    fills: Vec<(u32, usize, f32, bool)>,
}

impl Scene<'_> {
    /// Tests one triangle and, when it is one surface, appends the pixels it fills that pass
    /// the foreground test to `part.fills`.
    fn triangle(&self, face: u32, f: &[usize; 3], part: &mut Part) {
        let (vs, d, g, cfg) = (self.vs, self.d, self.g, self.cfg);
        let (Some(a), Some(b), Some(c)) = (vs.get(f[0]), vs.get(f[1]), vs.get(f[2])) else {
            part.long += 1;
            return;
        };
        let max_m2 = cfg.max_edge_m * cfg.max_edge_m;
        let long = [(a, b), (b, c), (c, a)].iter().any(|(p, q)| {
            longer(p.x - q.x, p.y - q.y, self.max_edge_px)
                || (p.xyz - q.xyz).norm_squared() > max_m2
        });
        if long {
            part.long += 1;
            return;
        }
        let zs = [a.xyz.z, b.xyz.z, c.xyz.z];
        let z_lo = zs.iter().copied().fold(f64::INFINITY, f64::min);
        let z_hi = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // The normal's angle to the line of sight, compared as squares (no square roots).
        let n = (b.xyz - a.xyz).cross(&(c.xyz - a.xyz));
        let centroid = a.xyz + b.xyz + c.xyz;
        let (nn, cc, dot) = (n.norm_squared(), centroid.norm_squared(), n.dot(&centroid));
        let grazing = !(nn > 0.0 && cc > 0.0) || dot * dot < self.min_cos2 * nn * cc;
        if z_hi - z_lo > cfg.depth_margin * z_lo || grazing {
            part.not_one_surface += 1;
            return;
        }
        // Barycentric coordinates of pixel centres, affine in (x, y); a pixel on an edge
        // belongs to both triangles (the first one applied wins).
        let det = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
        if det.abs() < 1e-12 {
            part.not_one_surface += 1;
            return;
        }
        let inv = 1.0 / det;
        let (l1x, l1y) = ((b.y - c.y) * inv, (c.x - b.x) * inv);
        let (l2x, l2y) = ((c.y - a.y) * inv, (a.x - c.x) * inv);
        // Disparity is affine in the barycentric coordinates, so in (x, y): exact on a plane,
        // whose disparity is affine.
        let (dx_a, dx_b) = (a.d - c.d, b.d - c.d);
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
        // The occlusion test, `fx·B / v > z_near·(1 + margin)`, without a division.
        let near_scale = 1.0 + cfg.depth_margin;
        let start = part.fills.len();
        let mut foreground = 0;
        for y in y0..=y1 {
            #[allow(clippy::cast_precision_loss)]
            let ry = y as f64 - c.y;
            for x in x0..=x1 {
                #[allow(clippy::cast_precision_loss)]
                let rx = x as f64 - c.x;
                let l1 = l1x * rx + l1y * ry;
                let l2 = l2x * rx + l2y * ry;
                let l3 = 1.0 - l1 - l2;
                if l1 < eps || l2 < eps || l3 < eps {
                    continue;
                }
                let p = y * w + x;
                if occ.get(p).is_some_and(|v| v.is_finite()) {
                    continue;
                }
                if zmin.get(p).is_some_and(|z| z.is_finite()) {
                    part.fills.truncate(start);
                    part.flagged += 1;
                    return;
                }
                #[allow(clippy::cast_possible_truncation)]
                let v = (c.d + l1 * dx_a + l2 * dx_b) as f32;
                // A hit nearby nearer by more than the margin hides it.
                let hidden = self
                    .near
                    .get(p)
                    .is_some_and(|&zn| f64::from(zn) * near_scale * f64::from(v) < g.fx_b_px_m);
                if hidden {
                    foreground += 1;
                } else {
                    part.fills.push((face, p, v, noc));
                }
            }
        }
        part.filled += 1;
        part.foreground_px += foreground;
    }
}

/// Writes the fills (`first`: per pixel the winning face, u32::MAX for none, with its
/// disparity and noc flag), confirms them with the right image and updates the counts.
fn apply(
    d: &mut ProjectedDisparity,
    mask: &mut ImageBuf<bool>,
    first: &[(u32, f32, bool)],
    photometric: Option<&PhotometricPair>,
    report: &mut DensifyReport,
) {
    let w = mask.width() as usize;
    // In row order: the photometric check of neighbouring pixels then reads the same census
    // rows one after another. The order changes no pixel's outcome and no count.
    let chosen: Vec<(usize, f32, bool)> = first
        .iter()
        .enumerate()
        .filter(|(_, f)| f.0 != u32::MAX)
        .map(|(p, &(_, v, noc))| (p, v, noc))
        .collect();
    for &(p, _, _) in &chosen {
        if let Some(m) = mask.as_mut_slice().get_mut(p) {
            *m = true;
        }
    }
    let contradicted: Vec<bool> = match photometric {
        None => vec![false; chosen.len()],
        Some(pair) => pair.contradicted(&chosen, |_, &(p, v, _)| {
            // Within the image, so the casts are exact.
            #[allow(clippy::cast_possible_truncation)]
            let (x, y) = ((p % w) as u32, (p / w) as u32);
            Some((x, y, v))
        }),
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

    #[test]
    fn edge_length_from_squares_is_hypot() {
        for max in [
            0.5,
            1.0,
            2.0,
            5.0,
            7.68,
            8.0,
            5f64.sqrt(),
            50f64.sqrt(),
            12.000_000_1,
        ] {
            for dx in -20..=20 {
                for dy in -20..=20 {
                    let (dx, dy) = (f64::from(dx), f64::from(dy));
                    assert_eq!(longer(dx, dy, max), dx.hypot(dy) > max, "{dx} {dy} {max}");
                }
            }
        }
    }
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
