//! Bookkeeping of labels and trials while a recording is read, bounded by construction: a
//! label is found by hashing, not by scanning the labels so far, and a file may hold at
//! most [`MAX_LABELS`] distinct labels and [`MAX_TRIALS`] trials. A recording whose label
//! changes every few samples (a wrong column taken for labels, or a hostile file) is
//! refused with the reason instead of growing one trial per sample.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

/// Most distinct labels a recording may hold (the stream carries at most 32 classes; this
/// leaves room for recordings with many annotation kinds).
pub const MAX_LABELS: usize = 1024;

/// Most trials a recording may hold (UCI DB1 holds 900 in all, a NinaPro session about
/// 1 000).
pub const MAX_TRIALS: usize = 100_000;

/// The distinct labels of a recording in order of first appearance, each with the number
/// of trials seen so far.
#[derive(Clone, Debug, Default)]
pub struct LabelIndex {
    names: Vec<String>,
    counts: Vec<usize>,
    index: HashMap<String, usize>,
    trials: usize,
}

impl LabelIndex {
    /// An empty index.
    pub fn new() -> Self {
        LabelIndex::default()
    }

    /// Counts one more trial of `label` and returns its 0-based number among the trials
    /// of that label. Errors (naming `path` and `place`) past [`MAX_LABELS`] labels or
    /// [`MAX_TRIALS`] trials.
    pub fn next_trial(&mut self, label: &str, path: &Path, place: &str) -> Result<usize> {
        let i = self.intern(label, path, place)?;
        self.trials += 1;
        if self.trials > MAX_TRIALS {
            return Err(Error::format(
                path,
                place,
                format!(
                    "more than {MAX_TRIALS} trials (the label changes every few samples): is the label column right?"
                ),
            ));
        }
        self.counts[i] += 1;
        Ok(self.counts[i] - 1)
    }

    /// The index of `label`, adding it if new (errors past [`MAX_LABELS`]).
    pub fn intern(&mut self, label: &str, path: &Path, place: &str) -> Result<usize> {
        if let Some(&i) = self.index.get(label) {
            return Ok(i);
        }
        if self.names.len() >= MAX_LABELS {
            return Err(Error::format(
                path,
                place,
                format!("more than {MAX_LABELS} distinct labels: is the label column right?"),
            ));
        }
        self.index.insert(label.to_string(), self.names.len());
        self.names.push(label.to_string());
        self.counts.push(0);
        Ok(self.names.len() - 1)
    }

    /// The labels in order of first appearance.
    pub fn into_names(self) -> Vec<String> {
        self.names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trials_are_numbered_per_label_and_the_caps_hold() {
        let p = Path::new("r.csv");
        let mut l = LabelIndex::new();
        let got: Vec<usize> = ["a", "b", "a", "a", "b"]
            .iter()
            .map(|x| l.next_trial(x, p, "").unwrap())
            .collect();
        assert_eq!(got, [0, 0, 1, 2, 1]);
        assert_eq!(l.clone().into_names(), ["a", "b"]);
        let mut l = LabelIndex::new();
        for i in 0..MAX_LABELS {
            l.intern(&format!("L{i}"), p, "").unwrap();
        }
        let e = l.intern("one more", p, "line 9").unwrap_err().to_string();
        assert!(e.contains("r.csv") && e.contains("distinct labels"), "{e}");
        let mut l = LabelIndex::new();
        for _ in 0..MAX_TRIALS {
            l.next_trial("a", p, "").unwrap();
        }
        assert!(l.next_trial("a", p, "").is_err());
    }
}
