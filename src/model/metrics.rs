//! Offline metrics: window accuracy, trial accuracy by majority vote, per-class recall and
//! precision, and the confusion matrix.

use serde::{Deserialize, Serialize};

/// Classification figures of a set of windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Windows scored.
    pub windows: usize,
    /// Trials scored.
    pub trials: usize,
    /// Share of windows classified correctly.
    pub accuracy_window: f64,
    /// Share of trials whose majority vote over their windows is correct.
    pub accuracy_trial_vote: f64,
    /// `confusion[t][p]`: windows of true class t predicted as p (classes in model order).
    pub confusion: Vec<Vec<usize>>,
    /// Per class: correct / windows of that class (NaN-free: 0 when a class is absent).
    pub recall: Vec<f64>,
    /// Per class: correct / windows predicted as that class (0 when never predicted).
    pub precision: Vec<f64>,
}

/// The majority class of `votes` (counts per class); ties go to the lowest class index.
pub fn majority(votes: &[usize]) -> usize {
    let mut best = 0;
    for (c, &v) in votes.iter().enumerate() {
        if v > votes[best] {
            best = c;
        }
    }
    best
}

/// Scores predictions `pred` against `truth`; `trial[w]` groups windows into trials.
pub fn score(truth: &[usize], pred: &[usize], trial: &[usize], classes: usize) -> Metrics {
    let mut confusion = vec![vec![0usize; classes]; classes];
    for (&t, &p) in truth.iter().zip(pred) {
        confusion[t][p] += 1;
    }
    let n = truth.len();
    let correct: usize = (0..classes).map(|c| confusion[c][c]).sum();
    let recall = (0..classes)
        .map(|c| {
            let row: usize = confusion[c].iter().sum();
            if row == 0 {
                0.0
            } else {
                confusion[c][c] as f64 / row as f64
            }
        })
        .collect();
    let precision = (0..classes)
        .map(|c| {
            let col: usize = (0..classes).map(|t| confusion[t][c]).sum();
            if col == 0 {
                0.0
            } else {
                confusion[c][c] as f64 / col as f64
            }
        })
        .collect();
    // Trial votes, in order of first appearance of each trial.
    let mut trial_ids: Vec<usize> = Vec::new();
    let mut votes: Vec<Vec<usize>> = Vec::new();
    let mut trial_truth: Vec<usize> = Vec::new();
    let mut slot = std::collections::HashMap::new();
    for w in 0..n {
        let s = *slot.entry(trial[w]).or_insert_with(|| {
            trial_ids.push(trial[w]);
            votes.push(vec![0; classes]);
            trial_truth.push(truth[w]);
            votes.len() - 1
        });
        votes[s][pred[w]] += 1;
    }
    let trials = votes.len();
    let trial_correct = votes
        .iter()
        .zip(&trial_truth)
        .filter(|(v, &t)| majority(v) == t)
        .count();
    Metrics {
        windows: n,
        trials,
        accuracy_window: if n == 0 {
            0.0
        } else {
            correct as f64 / n as f64
        },
        accuracy_trial_vote: if trials == 0 {
            0.0
        } else {
            trial_correct as f64 / trials as f64
        },
        confusion,
        recall,
        precision,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_and_trial_scores() {
        // Trial 0 (class 0): 2 of 3 right → vote right. Trial 1 (class 1): 1 of 3 → wrong.
        let truth = [0, 0, 0, 1, 1, 1];
        let pred = [0, 0, 1, 1, 0, 0];
        let trial = [0, 0, 0, 1, 1, 1];
        let m = score(&truth, &pred, &trial, 2);
        assert_eq!(m.confusion, vec![vec![2, 1], vec![2, 1]]);
        assert!((m.accuracy_window - 0.5).abs() < 1e-12);
        assert!((m.accuracy_trial_vote - 0.5).abs() < 1e-12);
        assert!((m.recall[0] - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.precision[1] - 0.5).abs() < 1e-12);
        assert_eq!(majority(&[2, 2, 1]), 0);
    }
}
