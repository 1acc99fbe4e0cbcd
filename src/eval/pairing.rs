//! Pairing two lists of file names by stem (`000000_10.pfm` with `000000_10.png`), as the
//! evaluators pair predictions with ground truth. Pure: names in, indices and names out.

use std::collections::BTreeMap;

/// The outcome of [`pair_by_stem`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Pairing {
    /// `(index in the first list, index in the second list)`, in stem order.
    pub pairs: Vec<(usize, usize)>,
    /// Stems only in the first list (predictions without ground truth), in stem order.
    pub only_first: Vec<String>,
    /// Stems only in the second list (ground truth without prediction), in stem order.
    pub only_second: Vec<String>,
    /// File names whose stem appears more than once in the same list (`a.png` and `a.pfm`),
    /// left out of the pairs, in stem order.
    pub ambiguous: Vec<String>,
}

impl Pairing {
    /// Whether every name found its partner and none was ambiguous.
    #[must_use]
    pub fn is_complete(&self) -> bool {
        self.only_first.is_empty() && self.only_second.is_empty() && self.ambiguous.is_empty()
    }
}

/// A file name's stem: everything before the last `.` (a leading dot does not count, so
/// `.hidden` is its own stem).
#[must_use]
pub fn file_stem(name: &str) -> &str {
    match name.rfind('.') {
        Some(i) if i > 0 => name.get(..i).unwrap_or(name),
        _ => name,
    }
}

/// Stem → indices, in input order.
fn by_stem<S: AsRef<str>>(names: &[S]) -> BTreeMap<&str, Vec<usize>> {
    let mut map: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, n) in names.iter().enumerate() {
        map.entry(file_stem(n.as_ref())).or_default().push(i);
    }
    map
}

/// Pairs the names of `first` and `second` (file names, not paths) by stem.
#[must_use]
pub fn pair_by_stem<A: AsRef<str>, B: AsRef<str>>(first: &[A], second: &[B]) -> Pairing {
    let a = by_stem(first);
    let b = by_stem(second);
    let mut out = Pairing::default();
    let mut stems: Vec<&str> = a.keys().chain(b.keys()).copied().collect();
    stems.sort_unstable();
    stems.dedup();
    for stem in stems {
        let (ia, ib) = (a.get(stem), b.get(stem));
        let (amb_a, amb_b) = (
            ia.is_some_and(|v| v.len() > 1),
            ib.is_some_and(|v| v.len() > 1),
        );
        if amb_a || amb_b {
            if let (true, Some(ix)) = (amb_a, ia) {
                out.ambiguous.extend(
                    ix.iter()
                        .filter_map(|&i| first.get(i))
                        .map(|s| s.as_ref().to_owned()),
                );
            }
            if let (true, Some(ix)) = (amb_b, ib) {
                out.ambiguous.extend(
                    ix.iter()
                        .filter_map(|&i| second.get(i))
                        .map(|s| s.as_ref().to_owned()),
                );
            }
            continue;
        }
        match (ia.and_then(|v| v.first()), ib.and_then(|v| v.first())) {
            (Some(&i), Some(&j)) => out.pairs.push((i, j)),
            (Some(_), None) => out.only_first.push(stem.to_owned()),
            (None, Some(_)) => out.only_second.push(stem.to_owned()),
            (None, None) => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_by_stem_and_lists_the_rest() {
        let pred = [
            "000001_10.pfm",
            "000000_10.pfm",
            "000009_10.pfm",
            "x.png",
            "x.pfm",
        ];
        let gt = ["000000_10.png", "000001_10.png", "000002_10.png", "x.png"];
        let p = pair_by_stem(&pred, &gt);
        assert_eq!(p.pairs, vec![(1, 0), (0, 1)]);
        assert_eq!(p.only_first, vec!["000009_10"]);
        assert_eq!(p.only_second, vec!["000002_10"]);
        assert_eq!(p.ambiguous, vec!["x.png", "x.pfm"]);
        assert!(!p.is_complete());
        assert_eq!(file_stem("a.b.png"), "a.b");
        assert_eq!(file_stem(".hidden"), ".hidden");
        assert_eq!(file_stem("noext"), "noext");
        let ok = pair_by_stem(&["a.pfm"], &["a.png"]);
        assert!(ok.is_complete());
    }
}
