//! Which messages of a recording make which capture: left and right images paired by header
//! stamp, the captures thinned to one every so often, and the cloud messages (or LiDAR frames)
//! whose times fall in each capture's window. Pure functions of stamps: the plan is the same
//! whatever order the file holds the messages in (MCAP chunks may overlap in time), because
//! every list is sorted by stamp, ties by position in the file.

/// A message of one topic: its position among that topic's messages in the file and its
/// header stamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Stamped {
    /// Header stamp, ns.
    pub stamp_ns: i64,
    /// Position among the topic's messages in file order (0-based).
    pub ordinal: u64,
}

/// A cloud message or LiDAR frame: where it is and the time span of its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CloudSpan {
    /// Position among the cloud topic's messages (or the file's frames), 0-based.
    pub ordinal: u64,
    /// Earliest time, ns (the header stamp for a message).
    pub start_ns: i64,
    /// Latest time, ns (the header stamp for a message).
    pub end_ns: i64,
}

/// How captures are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairingOptions {
    /// Left and right stamps may differ by at most this, ns.
    pub max_skew_ns: i64,
    /// Length of the cloud window centred on each capture's stamp, ns.
    pub window_ns: i64,
    /// Keep one capture every this many ns (`None`: all).
    pub every_ns: Option<i64>,
    /// Plan captures whose window holds no cloud message too (else they are counted, not
    /// planned).
    pub keep_empty: bool,
}

/// One planned capture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedCapture {
    /// The capture's time: the left image stamp, or the window centre without images, ns.
    pub stamp_ns: i64,
    /// The left image.
    pub left: Option<Stamped>,
    /// The right image.
    pub right: Option<Stamped>,
    /// The cloud window `[start, end)`, ns, clipped to the cloud data (first stamp to last
    /// stamp inclusive): the span the capture's cloud truly covers.
    pub window_ns: [i64; 2],
    /// Ordinals of the cloud messages or frames that overlap the window, by time.
    pub clouds: Vec<u64>,
}

/// A plan and what it left out.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CapturePlan {
    /// The captures, by time.
    pub captures: Vec<PlannedCapture>,
    /// Left images without a right image within the skew.
    pub unpaired_left: u64,
    /// Right images not paired with a left image.
    pub unpaired_right: u64,
    /// Captures dropped by the `every` thinning.
    pub thinned: u64,
    /// Windows (cloud-only) or image captures whose window held no cloud message, not planned
    /// (planned, and counted here too, with `keep_empty`).
    pub empty_windows: u64,
    /// Cloud messages (or frames) in no planned capture's window.
    pub clouds_outside: u64,
}

fn sorted(v: &[Stamped]) -> Vec<Stamped> {
    let mut v = v.to_vec();
    v.sort_unstable();
    v
}

/// Index of the element of `v` (sorted by stamp) nearest to `t`; the earlier one on a tie.
fn nearest(v: &[Stamped], t: i64) -> Option<usize> {
    let i = v.partition_point(|s| s.stamp_ns < t);
    let before = i.checked_sub(1);
    let after = (i < v.len()).then_some(i);
    match (before, after) {
        (Some(b), Some(a)) => {
            let db = t.abs_diff(v.get(b)?.stamp_ns);
            let da = v.get(a)?.stamp_ns.abs_diff(t);
            Some(if da < db { a } else { b })
        }
        (b, a) => b.or(a),
    }
}

/// Pairs left and right images: each left with its nearest right and that right's nearest left
/// being this one (mutual nearest neighbours, so no image is used twice), within
/// `max_skew_ns`. Returns the pairs by left stamp.
#[must_use]
pub fn pair_by_stamp(
    left: &[Stamped],
    right: &[Stamped],
    max_skew_ns: i64,
) -> Vec<(Stamped, Stamped)> {
    let (left, right) = (sorted(left), sorted(right));
    let mut pairs = Vec::new();
    for (i, l) in left.iter().enumerate() {
        let Some(j) = nearest(&right, l.stamp_ns) else {
            break;
        };
        let Some(r) = right.get(j) else { continue };
        if l.stamp_ns.abs_diff(r.stamp_ns) > max_skew_ns.unsigned_abs() {
            continue;
        }
        if nearest(&left, r.stamp_ns) == Some(i) {
            pairs.push((*l, *r));
        }
    }
    pairs
}

/// Indices of `stamps_ns` (sorted) kept when at most one capture per `every_ns` is wanted:
/// the first, then each one at least `every_ns` after the last kept.
#[must_use]
pub fn thin_every(stamps_ns: &[i64], every_ns: i64) -> Vec<usize> {
    let mut keep = Vec::new();
    let mut last: Option<i64> = None;
    for (i, &t) in stamps_ns.iter().enumerate() {
        if last.is_none_or(|l| t.saturating_sub(l) >= every_ns) {
            keep.push(i);
            last = Some(t);
        }
    }
    keep
}

/// The window `[centre − w/2, centre − w/2 + w)` of length `window_ns` centred on `centre_ns`.
#[must_use]
pub fn window_around(centre_ns: i64, window_ns: i64) -> [i64; 2] {
    let lo = centre_ns.saturating_sub(window_ns / 2);
    [lo, lo.saturating_add(window_ns)]
}

/// `window` clipped to the data `[first, last]` (inclusive, so the end is `last + 1`); the window
/// itself when it misses the data.
#[must_use]
pub fn clip_window([lo, hi]: [i64; 2], [first, last]: [i64; 2]) -> [i64; 2] {
    let (a, b) = (lo.max(first), hi.min(last.saturating_add(1)));
    if a < b { [a, b] } else { [lo, hi] }
}

/// The ordinals of `clouds` that overlap `[lo, hi)`: a span overlaps when it starts before `hi`
/// and ends at or after `lo`. `clouds` must be sorted by start; `longest_ns` is the longest
/// span among them. Result by start time, ties by ordinal.
fn clouds_in(clouds: &[CloudSpan], longest_ns: i64, [lo, hi]: [i64; 2]) -> Vec<u64> {
    let first = clouds.partition_point(|c| c.start_ns < lo.saturating_sub(longest_ns));
    clouds
        .get(first..)
        .unwrap_or_default()
        .iter()
        .take_while(|c| c.start_ns < hi)
        .filter(|c| c.end_ns >= lo)
        .map(|c| c.ordinal)
        .collect()
}

/// First start and last end of `clouds`.
fn data_span(clouds: &[CloudSpan]) -> Option<[i64; 2]> {
    Some([
        clouds.iter().map(|s| s.start_ns).min()?,
        clouds.iter().map(|s| s.end_ns).max()?,
    ])
}

/// Keeps the captures that hold a cloud (all with `keep_empty`), counting the empty ones, and
/// counts the clouds no kept capture holds.
fn finish_plan(
    mut plan: CapturePlan,
    captures: Vec<PlannedCapture>,
    clouds: &[CloudSpan],
    keep_empty: bool,
) -> CapturePlan {
    plan.empty_windows = captures.iter().filter(|c| c.clouds.is_empty()).count() as u64;
    plan.captures = captures
        .into_iter()
        .filter(|c| keep_empty || !c.clouds.is_empty())
        .collect();
    let held: std::collections::HashSet<u64> = plan
        .captures
        .iter()
        .flat_map(|c| c.clouds.iter().copied())
        .collect();
    plan.clouds_outside = clouds.iter().filter(|c| !held.contains(&c.ordinal)).count() as u64;
    plan
}

fn sort_spans(clouds: &[CloudSpan]) -> (Vec<CloudSpan>, i64) {
    let mut c = clouds.to_vec();
    c.sort_unstable_by_key(|s| (s.start_ns, s.ordinal));
    let longest = c
        .iter()
        .map(|s| s.end_ns.saturating_sub(s.start_ns))
        .max()
        .unwrap_or(0);
    (c, longest)
}

/// Plans image captures: left images (paired with right ones when `right` is given), thinned
/// by `every_ns`, each with the clouds of the window centred on its left stamp.
#[must_use]
pub fn plan_image_captures(
    left: &[Stamped],
    right: Option<&[Stamped]>,
    clouds: &[CloudSpan],
    options: &PairingOptions,
) -> CapturePlan {
    let mut plan = CapturePlan::default();
    let mut captures: Vec<(Stamped, Option<Stamped>)> = match right {
        Some(right) => {
            let pairs = pair_by_stamp(left, right, options.max_skew_ns);
            plan.unpaired_left = (left.len() - pairs.len()) as u64;
            plan.unpaired_right = (right.len() - pairs.len()) as u64;
            pairs.into_iter().map(|(l, r)| (l, Some(r))).collect()
        }
        None => sorted(left).into_iter().map(|l| (l, None)).collect(),
    };
    if let Some(every) = options.every_ns {
        let stamps: Vec<i64> = captures.iter().map(|c| c.0.stamp_ns).collect();
        let keep = thin_every(&stamps, every);
        plan.thinned = (captures.len() - keep.len()) as u64;
        captures = keep
            .into_iter()
            .filter_map(|i| captures.get(i).copied())
            .collect();
    }
    let (spans, longest) = sort_spans(clouds);
    let data = data_span(&spans);
    let planned = captures
        .into_iter()
        .map(|(l, r)| {
            let window = window_around(l.stamp_ns, options.window_ns);
            PlannedCapture {
                stamp_ns: l.stamp_ns,
                left: Some(l),
                right: r,
                window_ns: data.map_or(window, |d| clip_window(window, d)),
                clouds: clouds_in(&spans, longest, window),
            }
        })
        .collect();
    finish_plan(plan, planned, &spans, options.keep_empty)
}

/// Plans cloud-only captures: windows of `window_ns` starting at the first point and then every
/// `every_ns` (the window length when `None`, so that they tile), as long as a window starts at
/// or before the last point: the recording is covered from its first to its last stamp
/// inclusive, and a message at the last stamp is in the last window. With `every_ns` longer
/// than the window, messages between windows are in none (counted in `clouds_outside`). Each
/// window is clipped to the data and stamped at the centre of what remains.
#[must_use]
pub fn plan_cloud_captures(clouds: &[CloudSpan], options: &PairingOptions) -> CapturePlan {
    let (spans, longest) = sort_spans(clouds);
    let Some([t0, t1]) = data_span(&spans) else {
        return CapturePlan::default();
    };
    let w = options.window_ns.max(1);
    let step = options.every_ns.unwrap_or(w).max(1);
    let mut planned = Vec::new();
    let mut lo = t0;
    loop {
        let window = [lo, lo.saturating_add(w)];
        let win = clip_window(window, [t0, t1]);
        planned.push(PlannedCapture {
            stamp_ns: win[0] + (win[1] - win[0]) / 2,
            left: None,
            right: None,
            window_ns: win,
            clouds: clouds_in(&spans, longest, window),
        });
        match lo.checked_add(step) {
            Some(next) if next <= t1 => lo = next,
            _ => break,
        }
    }
    finish_plan(CapturePlan::default(), planned, &spans, options.keep_empty)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    fn st(stamps: &[i64]) -> Vec<Stamped> {
        stamps
            .iter()
            .enumerate()
            .map(|(i, &s)| Stamped {
                stamp_ns: s,
                ordinal: i as u64,
            })
            .collect()
    }

    const MS: i64 = 1_000_000;

    /// 10 Hz cameras, right 4 ms late, each stamp jittered by up to ±3 ms with a fixed
    /// pseudo-random sequence; right frames 3 and 7 dropped, one stray right frame 50 ms
    /// between left frames 5 and 6; files list the right topic out of order.
    #[test]
    fn jittered_stamps_pair_with_their_true_partners() {
        let jitter = |k: i64| ((k * 7_919) % 7 - 3) * MS;
        let left: Vec<i64> = (0..10).map(|k| k * 100 * MS + jitter(k)).collect();
        let mut right_true: Vec<(i64, i64)> = (0..10)
            .filter(|k| *k != 3 && *k != 7)
            .map(|k| (k, k * 100 * MS + 4 * MS + jitter(k + 5)))
            .collect();
        right_true.push((-1, 550 * MS));
        right_true.reverse();
        let right: Vec<Stamped> = right_true
            .iter()
            .enumerate()
            .map(|(i, &(_, s))| Stamped {
                stamp_ns: s,
                ordinal: i as u64,
            })
            .collect();
        let pairs = pair_by_stamp(&st(&left), &right, 20 * MS);
        let got: Vec<(u64, i64)> = pairs
            .iter()
            .map(|(l, r)| (l.ordinal, right_true[r.ordinal as usize].0))
            .collect();
        let want: Vec<(u64, i64)> = (0..10)
            .filter(|k| *k != 3 && *k != 7)
            .map(|k| (k as u64, k))
            .collect();
        assert_eq!(got, want);
        // A tighter skew than the 4 ms offset plus jitter drops the pairs that exceed it.
        let tight = pair_by_stamp(&st(&left), &right, 2 * MS);
        for (l, r) in &tight {
            assert!(l.stamp_ns.abs_diff(r.stamp_ns) <= 2 * MS as u64);
        }
        assert!(tight.len() < want.len());
    }

    #[test]
    fn one_right_image_is_not_used_twice() {
        // Two left images 6 ms either side of one right image: only the nearer pairs.
        let pairs = pair_by_stamp(&st(&[0, 13 * MS]), &st(&[7 * MS]), 20 * MS);
        assert_eq!(pairs.len(), 1);
        assert_eq!(pairs[0].0.ordinal, 1);
    }

    #[test]
    fn thinning_keeps_one_per_interval() {
        let t: Vec<i64> = (0..20).map(|k| k * 100 * MS).collect();
        assert_eq!(thin_every(&t, 450 * MS), vec![0, 5, 10, 15]);
        assert_eq!(thin_every(&t, 1), (0..20).collect::<Vec<_>>());
    }

    #[test]
    fn windows_take_the_clouds_around_the_image() {
        // Clouds every 100 ms; an image at 1.03 s with a 0.5 s window takes 0.8 … 1.2 s.
        let clouds: Vec<CloudSpan> = (0..30)
            .rev()
            .map(|k| CloudSpan {
                ordinal: k,
                start_ns: k as i64 * 100 * MS,
                end_ns: k as i64 * 100 * MS,
            })
            .collect();
        let opts = PairingOptions {
            max_skew_ns: 20 * MS,
            window_ns: 500 * MS,
            every_ns: None,
            keep_empty: false,
        };
        let plan = plan_image_captures(&st(&[1030 * MS]), None, &clouds, &opts);
        assert_eq!(plan.captures[0].window_ns, [780 * MS, 1280 * MS]);
        assert_eq!(plan.captures[0].clouds, vec![8, 9, 10, 11, 12]);
    }

    #[test]
    fn cloud_only_windows_step_through_the_recording() {
        // Frames of 50 ms spans covering 0 … 10 s: 3 s windows every 2 s start at 0, 2, 4, 6,
        // 8 s; the last is clipped to the data's end.
        let clouds: Vec<CloudSpan> = (0..200)
            .map(|k| CloudSpan {
                ordinal: k,
                start_ns: k as i64 * 50 * MS,
                end_ns: k as i64 * 50 * MS + 50 * MS - 1,
            })
            .collect();
        let opts = PairingOptions {
            max_skew_ns: 0,
            window_ns: 3000 * MS,
            every_ns: Some(2000 * MS),
            keep_empty: false,
        };
        let plan = plan_cloud_captures(&clouds, &opts);
        let starts: Vec<i64> = plan.captures.iter().map(|c| c.window_ns[0] / MS).collect();
        assert_eq!(starts, vec![0, 2000, 4000, 6000, 8000]);
        assert_eq!(plan.captures[1].clouds, (40..100).collect::<Vec<u64>>());
        assert_eq!(plan.captures[4].window_ns, [8000 * MS, 10_000 * MS]);
        assert_eq!(plan.captures[4].clouds, (160..200).collect::<Vec<u64>>());
        assert_eq!((plan.empty_windows, plan.clouds_outside), (0, 0));
        // Shorter than one window: a single window over everything.
        let plan = plan_cloud_captures(&clouds[..10], &opts);
        assert_eq!(plan.captures.len(), 1);
        assert_eq!(plan.captures[0].clouds.len(), 10);
    }
}
