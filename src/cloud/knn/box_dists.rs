//! A query's squared distances to many boxes at once, stored axis by axis, in `f32`.

/// Boxes, each bound of each axis in its own array.
#[derive(Default)]
pub(super) struct Boxes {
    lo: [Vec<f32>; 3],
    hi: [Vec<f32>; 3],
}

impl Boxes {
    pub(super) fn clear(&mut self) {
        for v in self.lo.iter_mut().chain(&mut self.hi) {
            v.clear();
        }
    }
    pub(super) fn push(&mut self, lo: [f32; 3], hi: [f32; 3]) {
        for a in 0..3 {
            self.lo[a].push(lo[a]);
            self.hi[a].push(hi[a]);
        }
    }
}

/// One query's box distances as a unit of work for [`pulp::Arch::dispatch`]: `out` (cleared
/// first) gets `Σ max(lo − p, p − hi, 0)²` per box, in `f32`, within a relative few 1e-7 of
/// the exact value.
pub(super) struct BoxDists<'a> {
    pub(super) p: &'a [f32; 3],
    pub(super) boxes: &'a Boxes,
    pub(super) out: &'a mut Vec<f32>,
}

impl pulp::WithSimd for BoxDists<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let [lx, ly, lz] = &self.boxes.lo;
        let [hx, hy, hz] = &self.boxes.hi;
        self.out.clear();
        let [px, py, pz] = *self.p;
        let gap = |p: f32, lo: f32, hi: f32| gap_f32(lo - p, p - hi);
        let bounds = lx
            .iter()
            .zip(hx)
            .zip(ly.iter().zip(hy))
            .zip(lz.iter().zip(hz));
        self.out
            .extend(bounds.map(|(((&lx, &hx), (&ly, &hy)), (&lz, &hz))| {
                let (x, y, z) = (gap(px, lx, hx), gap(py, ly, hy), gap(pz, lz, hz));
                (x * x + y * y) + z * z
            }));
    }
}

/// `max(a, b, 0)` for a box gap's two sides, never NaN here: a compare and select, one vector
/// `max` instruction (`f32::max`'s NaN rule takes two more per lane).
#[inline(always)]
pub(super) fn gap_f32(a: f32, b: f32) -> f32 {
    let m = if a > b { a } else { b };
    if m > 0.0 { m } else { 0.0 }
}
