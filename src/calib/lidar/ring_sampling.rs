//! How a spinning LiDAR samples a surface: its rings (from the cloud's `ring` field, or
//! recovered from the points' elevation angles when the file has none, as KITTI `.bin` and many
//! PCD exports do) and its angular steps. A board is seen only on its rings, so its measured
//! extent across the rings falls short of the true one by up to one ring spacing at each edge;
//! judging a candidate board needs these spacings, not a fixed fraction.

use std::collections::BTreeMap;

use nalgebra::Vector3;

/// Points within this elevation of one another belong to one ring when rings are recovered,
/// radians (0.05°: a ring's points share one elevation to a few hundredths of a degree, the
/// densest spinning LiDARs space rings ≥ 0.1° apart).
const RING_JOIN_RAD: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// A ring's elevations may spread this fraction of the typical ring spacing (a Livox scan's
/// `line` numbers spread over degrees).
const MAX_RING_SPREAD_FRACTION: f64 = 0.25;

/// The rings of a spinning LiDAR as seen in one cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct RingSampling {
    /// Ring elevations, radians, ascending (each ring's median).
    pub elevations_rad: Vec<f64>,
    /// Median azimuth step between neighbouring samples of a ring, radians (accumulated sweeps
    /// make it smaller than one sweep's).
    pub azimuth_step_rad: f64,
    /// True when the rings were recovered from elevations (the cloud had no `ring` field).
    pub recovered: bool,
}

impl RingSampling {
    /// Median spacing of adjacent rings, radians.
    #[must_use]
    pub fn median_spacing_rad(&self) -> f64 {
        let gaps: Vec<f64> = self
            .elevations_rad
            .windows(2)
            .map(|w| w[1] - w[0])
            .collect();
        crate::stats::median(&gaps).unwrap_or(0.0)
    }

    /// The ring spacing at elevation `el` (rad): the gap between the rings around it (the
    /// outer gap beyond the first or last ring). Non-uniform LiDARs (VLP-32C, Pandar) space
    /// their rings unevenly.
    #[must_use]
    pub fn spacing_at_rad(&self, el: f64) -> f64 {
        let e = &self.elevations_rad;
        let k = e.partition_point(|&x| x < el).clamp(1, e.len().max(2) - 1);
        match (e.get(k - 1), e.get(k)) {
            (Some(a), Some(b)) => b - a,
            _ => self.median_spacing_rad(),
        }
    }

    /// The ring whose elevation is nearest `el` (rad): its index in `elevations_rad`.
    #[must_use]
    pub fn nearest_ring(&self, el: f64) -> usize {
        let e = &self.elevations_rad;
        let k = e.partition_point(|&c| c < el);
        match (k.checked_sub(1).and_then(|j| e.get(j)), e.get(k)) {
            (Some(a), Some(b)) if el - a <= b - el => k - 1,
            (Some(_), None) => k - 1,
            _ => k,
        }
    }

    /// The largest ring spacing over elevations `[lo, hi]` (rad), the rings just outside it
    /// included.
    #[must_use]
    pub fn max_spacing_over_rad(&self, lo: f64, hi: f64) -> f64 {
        let mut s = self.spacing_at_rad(lo).max(self.spacing_at_rad(hi));
        for w in self.elevations_rad.windows(2) {
            if w[1] >= lo && w[0] <= hi {
                s = s.max(w[1] - w[0]);
            }
        }
        s
    }
}

/// Elevation of a point seen from the LiDAR's origin, radians.
pub(super) fn elevation(p: &Vector3<f64>) -> f64 {
    p.z.atan2(p.x.hypot(p.y))
}

/// A return in metres (coordinates times `scale`); `None` for a non-finite point or one at the
/// origin (no return, as Livox drivers write them).
pub(super) fn return_m(p: &[f32; 3], scale: f64) -> Option<Vector3<f64>> {
    let v = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale;
    (v.iter().all(|c| c.is_finite()) && v.norm_squared() > 1e-12).then_some(v)
}

/// Median azimuth step between consecutive samples of each ring (rings given per point).
fn azimuth_step(xyz: &[[f32; 3]], ring: &[u16], scale: f64) -> f64 {
    let mut per_ring: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    for (p, r) in xyz.iter().zip(ring) {
        if let Some(v) = return_m(p, scale) {
            per_ring.entry(*r).or_default().push(v.y.atan2(v.x));
        }
    }
    let mut steps = Vec::new();
    for az in per_ring.values_mut() {
        az.sort_by(f64::total_cmp);
        let d: Vec<f64> = az
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        if let Some(m) = crate::stats::median(&d) {
            steps.push(m);
        }
    }
    crate::stats::median(&steps).unwrap_or(0.0)
}

/// The rings of a cloud with a `ring` field, when each ring keeps one elevation (a spinning
/// LiDAR's rings do; a Livox scan's line numbers do not). `None` below 4 rings.
#[must_use]
pub fn rings_from_field(xyz: &[[f32; 3]], ring: &[u16], scale: f64) -> Option<RingSampling> {
    let mut per_ring: BTreeMap<u16, Vec<f64>> = BTreeMap::new();
    for (p, r) in xyz.iter().zip(ring) {
        if let Some(v) = return_m(p, scale) {
            per_ring.entry(*r).or_default().push(elevation(&v));
        }
    }
    let mut rings: Vec<(f64, f64)> = per_ring
        .values_mut()
        .filter(|e| e.len() >= 3)
        .filter_map(|e| {
            e.sort_by(f64::total_cmp);
            let n = e.len();
            let spread = e.get(n * 95 / 100)? - e.get(n * 5 / 100)?;
            Some((*e.get(n / 2)?, spread))
        })
        .collect();
    rings.sort_by(|a, b| a.0.total_cmp(&b.0));
    let sampling = RingSampling {
        elevations_rad: rings.iter().map(|r| r.0).collect(),
        azimuth_step_rad: azimuth_step(xyz, ring, scale),
        recovered: false,
    };
    let spacing = sampling.median_spacing_rad();
    let horizontal = rings
        .iter()
        .all(|r| r.1 <= MAX_RING_SPREAD_FRACTION * spacing);
    (rings.len() >= 4 && spacing > 0.0 && horizontal).then_some(sampling)
}

/// Recovers rings from elevations: the sorted elevations split wherever two neighbours lie
/// more than 0.05° apart; the groups holding at least 0.2% of the points (and 10) are rings
/// when there are at least 4 of them, they hold 95% of the points and each is narrow beside
/// the spacing. Points between rings join the nearest. A Livox rosette fills its field of view
/// with elevations and is recognised as having no rings. Returns the ring of every point (0
/// for invalid points) and the sampling.
#[must_use]
pub fn recover_rings(xyz: &[[f32; 3]], scale: f64) -> Option<(Vec<u16>, RingSampling)> {
    let mut el: Vec<(f64, usize)> = xyz
        .iter()
        .enumerate()
        .filter_map(|(i, p)| return_m(p, scale).map(|v| (elevation(&v), i)))
        .collect();
    if el.len() < 100 {
        return None;
    }
    el.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    for k in 1..=el.len() {
        let split = k == el.len() || el[k].0 - el[k - 1].0 > RING_JOIN_RAD;
        if split {
            groups.push((start, k));
            start = k;
        }
    }
    let min_size = (el.len() / 500).max(10);
    let rings: Vec<(usize, usize)> = groups
        .into_iter()
        .filter(|(a, b)| b - a >= min_size)
        .collect();
    let in_rings: usize = rings.iter().map(|(a, b)| b - a).sum();
    if rings.len() < 4 || rings.len() > usize::from(u16::MAX) || in_rings * 100 < el.len() * 95 {
        return None;
    }
    let centres: Vec<f64> = rings.iter().map(|&(a, b)| el[(a + b) / 2].0).collect();
    let sampling = RingSampling {
        elevations_rad: centres,
        azimuth_step_rad: 0.0,
        recovered: true,
    };
    let spacing = sampling.median_spacing_rad();
    let narrow = rings
        .iter()
        .all(|&(a, b)| el[b - 1].0 - el[a].0 <= MAX_RING_SPREAD_FRACTION * spacing);
    if !narrow || spacing <= 0.0 {
        return None;
    }
    let mut ring = vec![0u16; xyz.len()];
    for &(e, i) in &el {
        if let (Some(r), Ok(n)) = (ring.get_mut(i), u16::try_from(sampling.nearest_ring(e))) {
            *r = n;
        }
    }
    let azimuth_step_rad = azimuth_step(xyz, &ring, scale);
    Some((
        ring,
        RingSampling {
            azimuth_step_rad,
            ..sampling
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring_cloud(elevations_deg: &[f64], az_step_deg: f64) -> (Vec<[f32; 3]>, Vec<u16>) {
        let mut pts = Vec::new();
        let mut rings = Vec::new();
        for (r, e) in elevations_deg.iter().enumerate() {
            let e = e.to_radians();
            let mut a: f64 = -1.2;
            let mut k = 0u32;
            while a < 1.2 {
                // Ranges vary (walls at 2–8 m); elevations carry 0.01° of jitter.
                let range = 2.0 + 6.0 * (f64::from(k) * 0.37).sin().abs();
                let e = e + (0.01f64).to_radians() * (f64::from(k) * 1.3).sin();
                pts.push([
                    (range * e.cos() * a.cos()) as f32,
                    (range * e.cos() * a.sin()) as f32,
                    (range * e.sin()) as f32,
                ]);
                rings.push(u16::try_from(r).unwrap());
                a += az_step_deg.to_radians();
                k += 1;
            }
        }
        (pts, rings)
    }

    #[test]
    fn recovers_sixteen_rings_two_degrees_apart_and_not_a_rosette() {
        let els: Vec<f64> = (0..16).map(|i| -15.0 + 2.0 * f64::from(i)).collect();
        let (pts, truth) = ring_cloud(&els, 0.2);
        let (ring, s) = recover_rings(&pts, 1.0).unwrap();
        assert_eq!(s.elevations_rad.len(), 16);
        assert!((s.median_spacing_rad().to_degrees() - 2.0).abs() < 0.01);
        assert!((s.azimuth_step_rad.to_degrees() - 0.2).abs() < 0.01);
        assert_eq!(ring, truth);
        let f = rings_from_field(&pts, &truth, 1.0).unwrap();
        assert!((f.median_spacing_rad() - s.median_spacing_rad()).abs() < 1e-4);
        // Non-uniform rings: the spacing where the board is.
        let els = [
            -25.0, -15.0, -8.0, -4.0, -2.0, -1.0, 0.0, 1.0, 3.0, 7.0, 15.0,
        ];
        let (pts, _) = ring_cloud(&els, 0.2);
        let (_, s) = recover_rings(&pts, 1.0).unwrap();
        assert!((s.spacing_at_rad(0.5f64.to_radians()).to_degrees() - 1.0).abs() < 0.02);
        assert!((s.spacing_at_rad(-20f64.to_radians()).to_degrees() - 10.0).abs() < 0.02);
        // A rosette-like cloud: elevations fill the field of view.
        let mut rosette = Vec::new();
        for k in 0..20_000u32 {
            let t = f64::from(k) * 0.013;
            let (e, a) = (0.5 * (t * 1.618).sin(), 0.5 * (t * 0.731).cos());
            rosette.push([
                (3.0 * e.cos() * a.cos()) as f32,
                (3.0 * e.cos() * a.sin()) as f32,
                (3.0 * e.sin()) as f32,
            ]);
        }
        assert!(recover_rings(&rosette, 1.0).is_none());
        // Livox-style line numbers spread over the field: not rings.
        let lines: Vec<u16> = (0..20_000u16).map(|k| k % 6).collect();
        assert!(rings_from_field(&rosette, &lines, 1.0).is_none());
    }
}
