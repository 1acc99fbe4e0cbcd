//! Removal of small 8-connected components from a binary mask, by union-find over the
//! mask's horizontal runs (what imageproc's pixel labelling gives, several times faster: a
//! sky mask is mostly long runs). Finding the runs and painting the kept ones go by rows in
//! parallel; only the union of the runs is serial.

use rayon::prelude::*;

use super::ImageBuf;

/// A run of `true` pixels `x0..x1` in one row.
struct Run {
    x0: usize,
    x1: usize,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while let Some(&p) = parent.get(i) {
        if p == i {
            break;
        }
        // Path halving.
        let gp = parent.get(p).copied().unwrap_or(p);
        if let Some(slot) = parent.get_mut(i) {
            *slot = gp;
        }
        i = gp;
    }
    i
}

/// Sets to `false` the `true` components (8-connected) smaller than `min_px` pixels.
#[must_use]
pub fn drop_small_components(mask: &ImageBuf<bool>, min_px: u32) -> ImageBuf<bool> {
    let w = mask.width() as usize;
    if min_px <= 1 || w == 0 {
        return mask.clone();
    }
    // Each row's runs, rows in parallel.
    let row_runs: Vec<Vec<Run>> = mask.as_slice().par_chunks(w).map(runs_of_row).collect();
    let mut runs: Vec<Run> = Vec::with_capacity(row_runs.iter().map(Vec::len).sum());
    // Index of each row's first run; the last entry ends the last row.
    let mut row_start = Vec::with_capacity(row_runs.len() + 1);
    row_start.push(0usize);
    for r in row_runs {
        runs.extend(r);
        row_start.push(runs.len());
    }
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    // Runs of consecutive rows touch (8-connected) when [x0 − 1, x1] overlaps the other run.
    for pair in row_start.windows(3) {
        let (prev, cur) = (pair[0]..pair[1], pair[1]..pair[2]);
        let mut j = prev.start;
        for i in cur {
            let (Some(a0), Some(a1)) = (runs.get(i).map(|r| r.x0), runs.get(i).map(|r| r.x1))
            else {
                continue;
            };
            // Skip the previous row's runs that end before this one can touch them.
            while j < prev.end && runs.get(j).is_some_and(|r| r.x1 < a0) {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && runs.get(k).is_some_and(|r| r.x0 <= a1) {
                let (ri, rk) = (find(&mut parent, i), find(&mut parent, k));
                if ri != rk {
                    let (lo, hi) = (ri.min(rk), ri.max(rk));
                    if let Some(p) = parent.get_mut(hi) {
                        *p = lo;
                    }
                }
                k += 1;
            }
        }
    }
    let mut size = vec![0u64; runs.len()];
    for i in 0..runs.len() {
        let root = find(&mut parent, i);
        let len = runs.get(i).map_or(0, |r| r.x1 - r.x0) as u64;
        if let Some(s) = size.get_mut(root) {
            *s += len;
        }
    }
    let keep: Vec<bool> = (0..runs.len())
        .map(|i| {
            let root = find(&mut parent, i);
            size.get(root).is_some_and(|&s| s >= u64::from(min_px))
        })
        .collect();
    ImageBuf::from_rows_par(mask.width(), mask.height(), false, |y, out| {
        let (Some(&a), Some(&b)) = (row_start.get(y), row_start.get(y + 1)) else {
            return;
        };
        for (r, _) in runs
            .get(a..b)
            .unwrap_or(&[])
            .iter()
            .zip(keep.get(a..b).unwrap_or(&[]))
            .filter(|(_, k)| **k)
        {
            if let Some(px) = out.get_mut(r.x0..r.x1) {
                px.fill(true);
            }
        }
    })
}

/// The runs of `true` pixels of one row, left to right.
fn runs_of_row(row: &[bool]) -> Vec<Run> {
    let mut runs = Vec::new();
    let mut x = 0;
    while let Some(x0) = row
        .get(x..)
        .and_then(|r| r.iter().position(|&m| m))
        .map(|d| x + d)
    {
        let x1 = row
            .get(x0..)
            .and_then(|r| r.iter().position(|&m| !m))
            .map_or(row.len(), |d| x0 + d);
        runs.push(Run { x0, x1 });
        x = x1;
    }
    runs
}
