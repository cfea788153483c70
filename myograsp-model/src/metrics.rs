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

/// LibEMG's offline metrics of a decision sequence with rejection (`None` = rejected):
/// CA, AER, INS and the rejection rate, and per-class precision, recall and F1 over the
/// accepted decisions (LibEMG's `extract_offline_metrics` drops rejected ones first).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionMetrics {
    /// Classification accuracy over accepted decisions.
    pub ca: f64,
    /// Active error rate: the share of accepted decisions of an active (non-rest) class that
    /// are wrong; `None` without a rest class.
    pub aer: Option<f64>,
    /// Instability: (decision changes − label changes) per decision, floored at 0.
    pub ins: f64,
    /// Share of decisions rejected.
    pub rejection_rate: f64,
    /// 1 − CA: the error rate on accepted decisions.
    pub error_accepted: f64,
    /// Per class (model order), over accepted decisions.
    pub precision: Vec<f64>,
    /// Per class (model order), over accepted decisions.
    pub recall: Vec<f64>,
    /// Per class (model order): 2PR / (P + R), 0 where both are 0.
    pub f1: Vec<f64>,
}

/// [`DecisionMetrics`] of `pred` (in time order) against `truth`; `rest` is the rest class.
pub fn decision_metrics(
    truth: &[usize],
    pred: &[Option<usize>],
    rest: Option<usize>,
    classes: usize,
) -> DecisionMetrics {
    let accepted: Vec<(usize, usize)> = truth
        .iter()
        .zip(pred)
        .filter_map(|(&t, p)| p.map(|p| (t, p)))
        .collect();
    let n = accepted.len();
    let frac = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let correct = accepted.iter().filter(|(t, p)| t == p).count();
    let aer = rest.map(|r| {
        let active: Vec<&(usize, usize)> = accepted.iter().filter(|(_, p)| *p != r).collect();
        frac(active.iter().filter(|(t, p)| t != p).count(), active.len())
    });
    let changes = |v: &mut dyn Iterator<Item = usize>| {
        let mut last = None;
        let mut c = 0usize;
        for x in v {
            if last.is_some_and(|l| l != x) {
                c += 1;
            }
            last = Some(x);
        }
        c
    };
    let pred_changes = changes(&mut accepted.iter().map(|a| a.1));
    let truth_changes = changes(&mut accepted.iter().map(|a| a.0));
    let ins = if n == 0 {
        0.0
    } else {
        ((pred_changes as f64 - truth_changes as f64) / n as f64).max(0.0)
    };
    let mut precision = Vec::with_capacity(classes);
    let mut recall = Vec::with_capacity(classes);
    let mut f1 = Vec::with_capacity(classes);
    for c in 0..classes {
        let tp = accepted.iter().filter(|&&(t, p)| t == c && p == c).count();
        let pp = accepted.iter().filter(|&&(_, p)| p == c).count();
        let ap = accepted.iter().filter(|&&(t, _)| t == c).count();
        let (pr, rc) = (frac(tp, pp), frac(tp, ap));
        precision.push(pr);
        recall.push(rc);
        f1.push(if pr + rc > 0.0 {
            2.0 * pr * rc / (pr + rc)
        } else {
            0.0
        });
    }
    let ca = frac(correct, n);
    DecisionMetrics {
        ca,
        aer,
        ins,
        rejection_rate: frac(pred.len() - n, pred.len()),
        error_accepted: if n == 0 { 0.0 } else { 1.0 - ca },
        precision,
        recall,
        f1,
    }
}

/// One point of a rejection curve: reject the decisions least confident, to `rate`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RejectionPoint {
    /// Share of decisions rejected.
    pub rate: f64,
    /// The confidence below which a decision is rejected.
    pub threshold: f64,
    /// Error rate on the accepted decisions.
    pub error_accepted: f64,
}

/// Error on accepted decisions when the least confident `rates` shares are rejected.
pub fn rejection_curve(
    truth: &[usize],
    pred: &[usize],
    confidence: &[f64],
    rates: &[f64],
) -> Vec<RejectionPoint> {
    let mut order: Vec<usize> = (0..pred.len()).collect();
    order.sort_by(|&a, &b| confidence[a].total_cmp(&confidence[b]));
    rates
        .iter()
        .map(|&rate| {
            let cut = ((rate * pred.len() as f64).round() as usize).min(pred.len());
            let kept = &order[cut..];
            let wrong = kept.iter().filter(|&&w| truth[w] != pred[w]).count();
            RejectionPoint {
                rate: if pred.is_empty() {
                    0.0
                } else {
                    cut as f64 / pred.len() as f64
                },
                threshold: kept.first().map(|&w| confidence[w]).unwrap_or(1.0),
                error_accepted: if kept.is_empty() {
                    0.0
                } else {
                    wrong as f64 / kept.len() as f64
                },
            }
        })
        .collect()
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

    #[test]
    fn libemg_metrics_by_hand() {
        // Rest = class 0. Decisions: one rejected, one active error, one rest error.
        let truth = [0, 0, 1, 1, 1, 2, 2];
        let pred = [Some(0), Some(1), None, Some(1), Some(1), Some(2), Some(0)];
        let m = decision_metrics(&truth, &pred, Some(0), 3);
        assert!((m.rejection_rate - 1.0 / 7.0).abs() < 1e-12);
        assert!((m.ca - 4.0 / 6.0).abs() < 1e-12);
        // Active decisions: 1, 1, 1, 2 → one wrong (the first, truth 0).
        assert!((m.aer.unwrap() - 0.25).abs() < 1e-12);
        // Accepted truth 0 0 1 1 2 2: 2 changes; decisions 0 1 1 1 2 0: 3 changes.
        assert!((m.ins - 1.0 / 6.0).abs() < 1e-12);
        assert!((m.recall[2] - 0.5).abs() < 1e-12 && (m.precision[2] - 1.0).abs() < 1e-12);
        assert!((m.f1[2] - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn rejecting_the_least_confident_removes_their_errors() {
        let truth = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        let pred = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1];
        let conf = [0.9, 0.9, 0.8, 0.9, 0.95, 0.9, 0.7, 0.9, 0.3, 0.4];
        let c = rejection_curve(&truth, &pred, &conf, &[0.0, 0.2]);
        assert!((c[0].error_accepted - 0.2).abs() < 1e-12);
        assert_eq!(c[1].error_accepted, 0.0);
        assert_eq!(c[1].threshold, 0.7);
    }
}
