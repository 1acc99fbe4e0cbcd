//! The second pass's bookkeeping for `capture extract`: which message goes to which planned
//! capture, what each capture has gathered, and when it is whole.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use crate::capture::accumulate::CloudPiece;
use crate::capture::meta::{CaptureImage, CaptureImageSource};
use crate::capture::pairing::{CapturePlan, PlannedCapture};

/// What the second pass has gathered for one capture.
#[derive(Default)]
pub(super) struct Pending {
    pub(super) left: Option<(CaptureImage, CaptureImageSource)>,
    pub(super) right: Option<(CaptureImage, CaptureImageSource)>,
    pub(super) pieces: HashMap<u64, Arc<CloudPiece>>,
    pub(super) clouds_left: usize,
    pub(super) dropped: bool,
    pub(super) outcome: Outcome,
}

/// What became of a planned capture.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) enum Outcome {
    /// Not (yet) written.
    #[default]
    Pending,
    Written,
    /// Not written: no cloud point in its window.
    Empty,
    /// Not written: a message of its was bad, or the read stopped before it was whole.
    Dropped,
}

/// The second pass's bookkeeping: which message goes to which capture.
pub(super) struct Assembly {
    pub(super) plan: CapturePlan,
    pub(super) pending: Vec<Pending>,
    pub(super) left_of: HashMap<u64, usize>,
    pub(super) right_of: HashMap<u64, usize>,
    pub(super) cloud_of: HashMap<u64, Vec<usize>>,
    pub(super) done: HashSet<usize>,
    /// Planned cloud ordinals that were bad in the second pass.
    pub(super) bad_clouds: HashSet<u64>,
    /// Planned left and right image ordinals that were bad in the second pass.
    pub(super) bad_images: [HashSet<u64>; 2],
    /// Cloud ordinals in a written capture.
    pub(super) used_clouds: HashSet<u64>,
}

impl Assembly {
    pub(super) fn new(plan: CapturePlan) -> Self {
        let mut a = Self {
            pending: plan
                .captures
                .iter()
                .map(|c| Pending {
                    clouds_left: c.clouds.len(),
                    ..Pending::default()
                })
                .collect(),
            left_of: HashMap::new(),
            right_of: HashMap::new(),
            cloud_of: HashMap::new(),
            done: HashSet::new(),
            bad_clouds: HashSet::new(),
            bad_images: [HashSet::new(), HashSet::new()],
            used_clouds: HashSet::new(),
            plan: CapturePlan::default(),
        };
        for (k, c) in plan.captures.iter().enumerate() {
            if let Some(l) = c.left {
                a.left_of.insert(l.ordinal, k);
            }
            if let Some(r) = c.right {
                a.right_of.insert(r.ordinal, k);
            }
            for &o in &c.clouds {
                a.cloud_of.entry(o).or_default().push(k);
            }
        }
        a.plan = plan;
        a
    }

    pub(super) fn capture(&self, k: usize) -> Option<&PlannedCapture> {
        self.plan.captures.get(k)
    }

    pub(super) fn is_complete(&self, k: usize) -> bool {
        let (Some(c), Some(p)) = (self.plan.captures.get(k), self.pending.get(k)) else {
            return false;
        };
        !p.dropped
            && !self.done.contains(&k)
            && p.clouds_left == 0
            && (c.left.is_none() || p.left.is_some())
            && (c.right.is_none() || p.right.is_some())
    }

    /// A cloud message arrived (`None`: it was bad and skipped).
    pub(super) fn add_cloud(&mut self, ordinal: u64, piece: Option<Arc<CloudPiece>>) -> Vec<usize> {
        let ks = self.cloud_of.remove(&ordinal).unwrap_or_default();
        if piece.is_none() && !ks.is_empty() {
            self.bad_clouds.insert(ordinal);
        }
        for &k in &ks {
            if let Some(p) = self.pending.get_mut(k) {
                p.clouds_left = p.clouds_left.saturating_sub(1);
                if let Some(piece) = &piece {
                    p.pieces.insert(ordinal, Arc::clone(piece));
                }
            }
        }
        ks
    }

    pub(super) fn set_outcome(&mut self, k: usize, outcome: Outcome) {
        if let Some(p) = self.pending.get_mut(k) {
            p.outcome = outcome;
        }
    }

    pub(super) fn drop_capture(&mut self, k: usize) {
        if let Some(p) = self.pending.get_mut(k) {
            *p = Pending {
                dropped: true,
                outcome: Outcome::Dropped,
                ..Pending::default()
            };
        }
    }
}
