//! Points → nearest pixel centre in the rectified left image, grouped per pixel (a z-buffer
//! that keeps every point of a pixel, not only the nearest).

use rayon::prelude::*;

use super::ProjectionConfig;
use super::geometry::RectifiedGeometry;

/// Where a valid point landed.
enum Landing {
    /// In front of the camera and inside the left image: pixel index, z, u, v.
    Left(u32, f32, f32, f32),
    /// Outside the left image but inside the right one (it may still occlude there): row, z, u.
    RightOnly(u32, f32, f32),
    /// Outside both images.
    Outside,
    /// Behind the camera or nearer than the minimum depth.
    Behind,
}

/// The projected points of one cloud.
#[derive(Clone, Debug)]
pub(crate) struct PixelPoints {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// `starts[p]..starts[p + 1]` are pixel `p`'s points in `z_m` / `u_px` (row-major `p`).
    pub starts: Vec<u32>,
    /// z of each point in the rectified left frame, grouped by pixel, input order within one.
    pub z_m: Vec<f32>,
    /// u of each point, pixels.
    pub u_px: Vec<f32>,
    /// v of each point, pixels (the surface fit needs both coordinates).
    pub v_px: Vec<f32>,
    /// Nearest z per pixel; +∞ where no point landed.
    pub z_min_m: Vec<f32>,
    /// Points outside the left image that land inside the right one: (row, z, u).
    pub right_only: Vec<(u32, f32, f32)>,
    /// Points behind the camera or nearer than `min_depth_m`.
    pub behind_camera: usize,
    /// Points in front but outside the left image.
    pub outside_image: usize,
}

impl PixelPoints {
    /// Pixel `p`'s points: (z, u) pairs.
    pub fn points(&self, p: usize) -> impl Iterator<Item = (f32, f32)> + '_ {
        let (a, b) = match (self.starts.get(p), self.starts.get(p + 1)) {
            (Some(&a), Some(&b)) => (a as usize, b as usize),
            _ => (0, 0),
        };
        let z = self.z_m.get(a..b).unwrap_or(&[]);
        let u = self.u_px.get(a..b).unwrap_or(&[]);
        z.iter().copied().zip(u.iter().copied())
    }

    /// Pixel `p`'s points: (z, u, v) triples.
    pub fn points_uv(&self, p: usize) -> impl Iterator<Item = (f32, f32, f32)> + '_ {
        let v = match (self.starts.get(p), self.starts.get(p + 1)) {
            (Some(&a), Some(&b)) => self.v_px.get(a as usize..b as usize).unwrap_or(&[]),
            _ => &[],
        };
        self.points(p)
            .zip(v.iter().copied())
            .map(|((z, u), v)| (z, u, v))
    }
}

fn land(g: &RectifiedGeometry, cfg: &ProjectionConfig, p: &[f32; 3]) -> Landing {
    let q = g.to_rect(p);
    if q.z.is_nan() || q.z < cfg.min_depth_m {
        return Landing::Behind;
    }
    let (u, v) = g.pixel(&q);
    #[allow(clippy::cast_possible_truncation)]
    let (z32, u32_, v32) = (q.z as f32, u as f32, v as f32);
    if let Some((x, y)) = g.nearest_pixel(u, v) {
        return Landing::Left(y * g.width + x, z32, u32_, v32);
    }
    let d = g.fx_b_px_m / q.z;
    match g.nearest_pixel(u - d, v) {
        Some((_, y)) => Landing::RightOnly(y, z32, u32_),
        None => Landing::Outside,
    }
}

/// Projects the (valid) points `xyz_m[i]` for `i` in `indices`.
pub(crate) fn project_points(
    xyz_m: &[[f32; 3]],
    indices: &[usize],
    g: &RectifiedGeometry,
    cfg: &ProjectionConfig,
) -> PixelPoints {
    let landings: Vec<Landing> = indices
        .par_iter()
        .with_min_len(4096)
        .map(|&i| xyz_m.get(i).map_or(Landing::Outside, |p| land(g, cfg, p)))
        .collect();
    let n_px = g.width as usize * g.height as usize;
    let mut counts = vec![0u32; n_px + 1];
    let (mut behind, mut outside) = (0, 0);
    let mut right_only = Vec::new();
    for l in &landings {
        match *l {
            Landing::Left(p, _, _, _) => {
                if let Some(c) = counts.get_mut(p as usize + 1) {
                    *c += 1;
                }
            }
            Landing::RightOnly(y, z, u) => right_only.push((y, z, u)),
            Landing::Outside => outside += 1,
            Landing::Behind => behind += 1,
        }
    }
    for i in 1..counts.len() {
        let prev = counts.get(i - 1).copied().unwrap_or(0);
        if let Some(c) = counts.get_mut(i) {
            *c += prev;
        }
    }
    let total = counts.last().copied().unwrap_or(0) as usize;
    let starts = counts.clone();
    let mut cursor = counts;
    let mut z_m = vec![0.0f32; total];
    let mut u_px = vec![0.0f32; total];
    let mut v_px = vec![0.0f32; total];
    let mut z_min_m = vec![f32::INFINITY; n_px];
    for l in &landings {
        if let Landing::Left(p, z, u, v) = *l {
            let p = p as usize;
            if let Some(c) = cursor.get_mut(p) {
                let k = *c as usize;
                *c += 1;
                if let (Some(zs), Some(us), Some(vs)) =
                    (z_m.get_mut(k), u_px.get_mut(k), v_px.get_mut(k))
                {
                    *zs = z;
                    *us = u;
                    *vs = v;
                }
            }
            if let Some(m) = z_min_m.get_mut(p) {
                *m = m.min(z);
            }
        }
    }
    PixelPoints {
        width: g.width,
        height: g.height,
        starts,
        z_m,
        u_px,
        v_px,
        z_min_m,
        right_only,
        behind_camera: behind,
        outside_image: outside,
    }
}

#[cfg(test)]
impl PixelPoints {
    /// For tests: a `w × h` z-buffer whose only hits are the `(x, y, z_m)` given (no points).
    pub(crate) fn with_depths(w: u32, h: u32, z: &[(u32, u32, f32)]) -> Self {
        let n = (w * h) as usize;
        let mut z_min_m = vec![f32::INFINITY; n];
        for &(x, y, d) in z {
            z_min_m[(y * w + x) as usize] = d;
        }
        Self {
            width: w,
            height: h,
            starts: vec![0; n + 1],
            z_m: vec![],
            u_px: vec![],
            v_px: vec![],
            z_min_m,
            right_only: vec![],
            behind_camera: 0,
            outside_image: 0,
        }
    }
}
