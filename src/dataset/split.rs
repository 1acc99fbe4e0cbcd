//! Seeded train / val / test split of the built frames.

use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand::seq::SliceRandom;

use super::SplitRatio;

/// The split files, in the ratio's order.
pub const SPLIT_FILES: [&str; 3] = ["train.txt", "val.txt", "test.txt"];
/// The splits' names, in the ratio's order: the folders of `--split-layout folders`.
pub const SPLIT_NAMES: [&str; 3] = ["train", "val", "test"];

/// Splits `frames` (any order) into train, val and test: the frames are sorted, shuffled with
/// ChaCha8 seeded by `seed`, and cut at counts from the weights by largest remainder (ties to
/// the earlier split). Each part comes back sorted.
#[must_use]
pub fn assign_splits(frames: &[u32], ratio: SplitRatio, seed: u64) -> [Vec<u32>; 3] {
    let mut order = frames.to_vec();
    order.sort_unstable();
    order.dedup();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    order.shuffle(&mut rng);
    let n = order.len() as u64;
    let w = ratio.0.map(u64::from);
    let total = w.iter().sum::<u64>().max(1);
    let mut counts = w.map(|x| n * x / total);
    let mut rest = n - counts.iter().sum::<u64>();
    let mut rems: Vec<(u64, usize)> = (0..3).map(|i| (n * w[i] % total, i)).collect();
    rems.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(_, i) in &rems {
        if rest == 0 {
            break;
        }
        if let Some(c) = counts.get_mut(i) {
            *c += 1;
            rest -= 1;
        }
    }
    let mut parts: [Vec<u32>; 3] = Default::default();
    let mut it = order.into_iter();
    for (part, &c) in parts.iter_mut().zip(&counts) {
        part.extend(it.by_ref().take(usize::try_from(c).unwrap_or(usize::MAX)));
        part.sort_unstable();
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_follow_the_weights_and_the_seed_decides() {
        let frames: Vec<u32> = (0..10).collect();
        let a = assign_splits(&frames, SplitRatio([7, 2, 1]), 3);
        assert_eq!(a.each_ref().map(Vec::len), [7, 2, 1]);
        let mut all: Vec<u32> = a.iter().flatten().copied().collect();
        all.sort_unstable();
        assert_eq!(all, frames);
        assert_eq!(a, assign_splits(&frames, SplitRatio([7, 2, 1]), 3));
        assert_ne!(a, assign_splits(&frames, SplitRatio([7, 2, 1]), 4));
        // 7 frames at 7:2:1: 4.9, 1.4, 0.7 → 4 1 0 + remainders .9 .4 .7 → 5 1 1.
        let b = assign_splits(&frames[..7], SplitRatio([7, 2, 1]), 0);
        assert_eq!(b.each_ref().map(Vec::len), [5, 1, 1]);
    }
}
