//! Where every message of the selected topics went, once an extraction is over: in a written
//! capture, outside every window, unpaired, thinned, in an empty window, dropped or bad. Users
//! must never lose messages without a word, so each one is counted in exactly one bucket.

use crate::capture::extract_assembly::{Assembly, Outcome};
use crate::capture::extract_options::TopicAccount;
use crate::capture::pairing::PairingOptions;

/// What pass 1 saw of one topic.
pub(super) struct TopicSeen<'a> {
    /// The topic (none for LVX frames).
    pub(super) topic: Option<&'a str>,
    /// Messages read (LVX: frames with points).
    pub(super) messages: u64,
    /// Messages whose header could not be decoded (`skip_bad`).
    pub(super) bad: u64,
}

/// Why clouds fall outside every window, in the options' own words.
fn outside_reason(cloud_only: bool, pairing: &PairingOptions) -> String {
    let s = |ns: i64| ns as f64 * 1e-9;
    match (cloud_only, pairing.every_ns) {
        (true, Some(every)) if every > pairing.window_ns => format!(
            "between windows: --every-s {} s steps past the end of each {} s window",
            s(every),
            s(pairing.window_ns)
        ),
        (true, _) => "in no window".into(),
        (false, _) => format!(
            "more than {} s (half of --window-s) from every kept left image",
            s(pairing.window_ns) / 2.0
        ),
    }
}

/// The cloud topic's account.
pub(super) fn cloud_account(
    a: &Assembly,
    seen: &TopicSeen,
    cloud_only: bool,
    pairing: &PairingOptions,
) -> TopicAccount {
    let used = a.used_clouds.len() as u64;
    let outside = a.plan.clouds_outside;
    let bad = seen.bad + a.bad_clouds.len() as u64;
    TopicAccount {
        role: "cloud".into(),
        topic: seen.topic.map(str::to_string),
        messages: seen.messages,
        used,
        outside_windows: outside,
        outside_reason: (outside > 0).then(|| outside_reason(cloud_only, pairing)),
        // Planned for a capture, in none written, and not bad.
        dropped: seen
            .messages
            .saturating_sub(used)
            .saturating_sub(outside)
            .saturating_sub(bad),
        bad,
        ..TopicAccount::default()
    }
}

/// The account of the left (`side` 0) or right (`side` 1) image topic.
pub(super) fn image_account(
    a: &Assembly,
    side: usize,
    seen: &TopicSeen,
    keep_empty: bool,
) -> TopicAccount {
    let plan = &a.plan;
    let mut t = TopicAccount {
        role: if side == 0 { "left" } else { "right" }.into(),
        topic: seen.topic.map(str::to_string),
        messages: seen.messages,
        unpaired: if side == 0 {
            plan.unpaired_left
        } else {
            plan.unpaired_right
        },
        thinned: plan.thinned,
        // Captures left out of the plan as empty each had this image.
        in_empty_windows: if keep_empty { 0 } else { plan.empty_windows },
        bad: seen.bad,
        ..TopicAccount::default()
    };
    let bad = a.bad_images.get(side);
    for (c, p) in plan.captures.iter().zip(&a.pending) {
        let Some(image) = (if side == 0 { c.left } else { c.right }) else {
            continue;
        };
        match p.outcome {
            Outcome::Written => t.used += 1,
            Outcome::Empty => t.in_empty_windows += 1,
            Outcome::Dropped | Outcome::Pending => {
                if bad.is_some_and(|b| b.contains(&image.ordinal)) {
                    t.bad += 1;
                } else {
                    t.dropped += 1;
                }
            }
        }
    }
    t
}
