//! Fruit and calyx boxes, and which calyx box belongs to which fruit box.

/// The class of a box (YOLO classes of this project: `kiwi` 0, `calyx` 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum FruitBoxClass {
    /// A whole fruit.
    Kiwi,
    /// A calyx.
    Calyx,
}

impl FruitBoxClass {
    /// The class of YOLO class index `class` (0 kiwi, 1 calyx), `None` for any other.
    #[must_use]
    pub fn from_yolo(class: u32) -> Option<Self> {
        match class {
            0 => Some(Self::Kiwi),
            1 => Some(Self::Calyx),
            _ => None,
        }
    }

    /// The class name in files (`kiwi`, `calyx`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Kiwi => "kiwi",
            Self::Calyx => "calyx",
        }
    }
}

/// An axis-aligned box in pixel-edge coordinates: pixel `x` covers `[x, x + 1]`, so an image of
/// `W × H` pixels spans `[0, W] × [0, H]` (YOLO's normalisation) and the box's centre in the
/// pixel-centre convention is `((x_min + x_max) / 2 − 0.5, (y_min + y_max) / 2 − 0.5)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelBox {
    /// Left edge, px.
    pub x_min: f64,
    /// Top edge, px.
    pub y_min: f64,
    /// Right edge, px.
    pub x_max: f64,
    /// Bottom edge, px.
    pub y_max: f64,
}

impl PixelBox {
    /// Width × height, px² (0 for an inverted box).
    #[must_use]
    pub fn area(&self) -> f64 {
        (self.x_max - self.x_min).max(0.0) * (self.y_max - self.y_min).max(0.0)
    }

    /// The centre in the pixel-centre convention (pixel (0, 0)'s centre at (0, 0)).
    #[must_use]
    pub fn centre_px(&self) -> [f64; 2] {
        [
            (self.x_min + self.x_max) / 2.0 - 0.5,
            (self.y_min + self.y_max) / 2.0 - 0.5,
        ]
    }

    /// The box shrunk about its centre to `fraction` of each side.
    #[must_use]
    pub fn central(&self, fraction: f64) -> Self {
        let (cx, cy) = (
            (self.x_min + self.x_max) / 2.0,
            (self.y_min + self.y_max) / 2.0,
        );
        let (hw, hh) = (
            (self.x_max - self.x_min) * fraction / 2.0,
            (self.y_max - self.y_min) * fraction / 2.0,
        );
        Self {
            x_min: cx - hw,
            y_min: cy - hh,
            x_max: cx + hw,
            y_max: cy + hh,
        }
    }

    /// The fraction of this box's area inside `outer` (0 for an empty box).
    #[must_use]
    pub fn fraction_inside(&self, outer: &Self) -> f64 {
        let a = self.area();
        if a <= 0.0 {
            // A degenerate box is inside when its centre is.
            let [cx, cy] = self.centre_px();
            let inside = cx + 0.5 >= outer.x_min
                && cx + 0.5 <= outer.x_max
                && cy + 0.5 >= outer.y_min
                && cy + 0.5 <= outer.y_max;
            return if inside { 1.0 } else { 0.0 };
        }
        let w = (self.x_max.min(outer.x_max) - self.x_min.max(outer.x_min)).max(0.0);
        let h = (self.y_max.min(outer.y_max) - self.y_min.max(outer.y_min)).max(0.0);
        w * h / a
    }
}

/// One detected (or labelled) box in the raw left image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocateBox {
    /// Kiwi or calyx.
    pub class: FruitBoxClass,
    /// The box, raw left image, pixel-edge coordinates.
    pub bbox: PixelBox,
    /// The detector's confidence, if it gave one.
    pub score: Option<f64>,
}

/// For each kiwi box (in input order), the index of the calyx box that belongs to it, if any.
///
/// A calyx belongs to a fruit when at least `inside_fraction` of its box lies inside the fruit
/// box; each calyx goes to one fruit and each fruit takes one calyx, the pairs with the most
/// overlap first (ties: the smaller fruit box, then input order), so nested or touching fruits
/// do not share a calyx. Returns `(kiwi index, calyx index)` pairs in kiwi order.
#[must_use]
pub fn pair_calyx_boxes(boxes: &[LocateBox], inside_fraction: f64) -> Vec<(usize, Option<usize>)> {
    let kiwis: Vec<usize> = (0..boxes.len())
        .filter(|&i| boxes.get(i).is_some_and(|b| b.class == FruitBoxClass::Kiwi))
        .collect();
    let mut candidates: Vec<(f64, f64, usize, usize)> = Vec::new();
    for (ci, c) in boxes.iter().enumerate() {
        if c.class != FruitBoxClass::Calyx {
            continue;
        }
        for &ki in &kiwis {
            let Some(k) = boxes.get(ki) else { continue };
            let f = c.bbox.fraction_inside(&k.bbox);
            if f >= inside_fraction && f > 0.0 {
                candidates.push((f, k.bbox.area(), ki, ci));
            }
        }
    }
    candidates.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.cmp(&b.3))
    });
    let mut calyx_of = vec![None; boxes.len()];
    let mut calyx_used = vec![false; boxes.len()];
    for (_, _, ki, ci) in candidates {
        let free_kiwi = calyx_of.get(ki).is_some_and(Option::is_none);
        let free_calyx = calyx_used.get(ci).is_some_and(|u| !u);
        if free_kiwi && free_calyx {
            if let Some(slot) = calyx_of.get_mut(ki) {
                *slot = Some(ci);
            }
            if let Some(u) = calyx_used.get_mut(ci) {
                *u = true;
            }
        }
    }
    kiwis
        .into_iter()
        .map(|ki| (ki, calyx_of.get(ki).copied().flatten()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(class: FruitBoxClass, x0: f64, y0: f64, x1: f64, y1: f64) -> LocateBox {
        LocateBox {
            class,
            bbox: PixelBox {
                x_min: x0,
                y_min: y0,
                x_max: x1,
                y_max: y1,
            },
            score: None,
        }
    }

    #[test]
    fn each_calyx_goes_to_one_fruit() {
        use FruitBoxClass::{Calyx, Kiwi};
        let boxes = [
            b(Kiwi, 0.0, 0.0, 20.0, 20.0),
            b(Calyx, 8.0, 16.0, 12.0, 22.0), // 2/3 inside fruit 0
            b(Kiwi, 30.0, 0.0, 50.0, 20.0),
            b(Calyx, 60.0, 0.0, 64.0, 4.0), // inside no fruit
            b(Kiwi, 5.0, 5.0, 15.0, 25.0),  // overlaps fruit 0; the calyx lies fully inside it
        ];
        let pairs = pair_calyx_boxes(&boxes, 0.5);
        assert_eq!(pairs, vec![(0, None), (2, None), (4, Some(1))]);
        assert_eq!(boxes[1].bbox.centre_px(), [9.5, 18.5]);
    }
}
