//! Properties of the capture planning, as a pure function of stamps: every cloud message lands
//! in exactly the windows that contain it, none is lost or counted twice beyond the windows'
//! overlap, no empty capture is planned, and the points add up.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::HashMap;

use proptest::prelude::*;

use crate::capture::pairing::{
    CloudSpan, PairingOptions, Stamped, plan_cloud_captures, plan_image_captures, window_around,
};

const S: i64 = 1_000_000_000;

fn spans(stamps: &[i64]) -> Vec<CloudSpan> {
    stamps
        .iter()
        .enumerate()
        .map(|(i, &t)| CloudSpan {
            ordinal: i as u64,
            start_ns: t,
            end_ns: t,
        })
        .collect()
}

fn options(window_ns: i64, every_ns: Option<i64>) -> PairingOptions {
    PairingOptions {
        max_skew_ns: 0,
        window_ns,
        every_ns,
        keep_empty: false,
    }
}

/// How many planned captures hold each cloud ordinal.
fn holders(plan: &crate::capture::pairing::CapturePlan) -> HashMap<u64, usize> {
    let mut n = HashMap::new();
    for c in &plan.captures {
        for &o in &c.clouds {
            *n.entry(o).or_insert(0) += 1;
        }
    }
    n
}

#[test]
fn the_users_three_clouds_one_second_apart_make_three_captures() {
    let t0 = 1_700_000_000 * S;
    let clouds = spans(&[t0, t0 + S, t0 + 2 * S]);
    let plan = plan_cloud_captures(&clouds, &options(S / 2, None));
    let held: Vec<Vec<u64>> = plan.captures.iter().map(|c| c.clouds.clone()).collect();
    assert_eq!(held, vec![vec![0], vec![1], vec![2]]);
    assert_eq!((plan.empty_windows, plan.clouds_outside), (2, 0));
    // The last window runs past the data: its true span ends just after the last stamp.
    assert_eq!(plan.captures[2].window_ns, [t0 + 2 * S, t0 + 2 * S + 1]);
    // With --keep-empty the two empty windows are planned too.
    let mut keep = options(S / 2, None);
    keep.keep_empty = true;
    let plan = plan_cloud_captures(&clouds, &keep);
    assert_eq!((plan.captures.len(), plan.empty_windows), (5, 2));
}

#[test]
fn an_image_window_past_the_end_is_clipped_to_the_data() {
    let clouds = spans(&[0, S / 10, S / 5]);
    let plan = plan_image_captures(
        &[Stamped {
            stamp_ns: S / 5,
            ordinal: 0,
        }],
        None,
        &clouds,
        &options(S, None),
    );
    assert_eq!(plan.captures[0].window_ns, [0, S / 5 + 1]);
    assert_eq!(plan.captures[0].clouds, vec![0, 1, 2]);
}

proptest! {
    #[test]
    fn cloud_windows_hold_exactly_the_messages_they_contain(
        stamps in prop::collection::vec(-5_000_i64..5_000, 1..40),
        points in prop::collection::vec(1_u64..1_000, 40),
        window in 1_i64..3_000,
        every in prop::option::of(1_i64..4_000),
    ) {
        let clouds = spans(&stamps);
        let plan = plan_cloud_captures(&clouds, &options(window, every));
        let (t0, t1) = (*stamps.iter().min().unwrap(), *stamps.iter().max().unwrap());
        let step = every.unwrap_or(window);
        let starts: Vec<i64> = (0..).map(|k| t0 + k * step).take_while(|s| *s <= t1).collect();
        let member = |t: i64| starts.iter().filter(|s| (**s..**s + window).contains(&t)).count();
        // Each capture is one of the windows, clipped to the data, and holds a message.
        for c in &plan.captures {
            prop_assert!(starts.contains(&c.window_ns[0]));
            prop_assert_eq!(c.window_ns[1], (c.window_ns[0] + window).min(t1 + 1));
            prop_assert!(!c.clouds.is_empty());
            let mut sorted = c.clouds.clone();
            sorted.dedup();
            prop_assert_eq!(sorted.len(), c.clouds.len());
        }
        prop_assert_eq!(plan.captures.len() as u64 + plan.empty_windows, starts.len() as u64);
        // Every message is in exactly the windows that contain it.
        let held = holders(&plan);
        let mut outside = 0;
        for (o, &t) in stamps.iter().enumerate() {
            let n = held.get(&(o as u64)).copied().unwrap_or(0);
            prop_assert_eq!(n, member(t), "message {} at {}", o, t);
            outside += u64::from(n == 0);
        }
        prop_assert_eq!(plan.clouds_outside, outside);
        if step <= window {
            // Windows tile the recording, its last stamp included.
            prop_assert_eq!(outside, 0);
        }
        // Points: each message counted once per window holding it; once when windows tile.
        let got: u64 = plan.captures.iter().flat_map(|c| &c.clouds).map(|&o| points[o as usize]).sum();
        let want: u64 = stamps.iter().enumerate().map(|(o, &t)| points[o] * member(t) as u64).sum();
        prop_assert_eq!(got, want);
        if every.is_none() {
            prop_assert_eq!(got, points.iter().take(stamps.len()).sum::<u64>());
        }
    }

    #[test]
    fn image_windows_hold_the_clouds_around_their_stamp(
        left in prop::collection::vec(-5_000_i64..5_000, 1..20),
        stamps in prop::collection::vec(-5_000_i64..5_000, 1..40),
        window in 1_i64..3_000,
    ) {
        let left: Vec<Stamped> = left
            .iter()
            .enumerate()
            .map(|(i, &s)| Stamped { stamp_ns: s, ordinal: i as u64 })
            .collect();
        let clouds = spans(&stamps);
        let plan = plan_image_captures(&left, None, &clouds, &options(window, None));
        let (t0, t1) = (*stamps.iter().min().unwrap(), *stamps.iter().max().unwrap());
        prop_assert_eq!(plan.captures.len() as u64 + plan.empty_windows, left.len() as u64);
        let mut covered = vec![false; stamps.len()];
        for c in &plan.captures {
            let [lo, hi] = window_around(c.stamp_ns, window);
            let want: Vec<u64> = {
                let mut v: Vec<(i64, u64)> = stamps
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| (lo..hi).contains(*t))
                    .map(|(o, &t)| (t, o as u64))
                    .collect();
                v.sort_unstable();
                v.into_iter().map(|(_, o)| o).collect()
            };
            prop_assert!(!want.is_empty());
            prop_assert_eq!(&c.clouds, &want);
            for &o in &want {
                covered[o as usize] = true;
            }
            // The written span is the window clipped to the data.
            prop_assert_eq!(c.window_ns, [lo.max(t0), hi.min(t1 + 1)]);
        }
        prop_assert_eq!(plan.clouds_outside, covered.iter().filter(|c| !**c).count() as u64);
    }
}
