//! Cross-validation folds grouped by trial: every window of a trial is in the same fold
//! (windows of one trial overlap in time and share a session, so splitting a trial would
//! inflate the accuracy), stratified by class, seeded.

use crate::error::{Error, Result};
use crate::rng::Rng;

/// A fold number for every window, with the guarantee that no group spans two folds.
#[derive(Clone, Debug, PartialEq)]
pub struct Folds {
    k: usize,
    fold_of_window: Vec<usize>,
}

impl Folds {
    /// Deals the groups of each class, shuffled with `seed`, round-robin into `k` folds
    /// (continuing the rotation from class to class so fold sizes stay even).
    /// `group[w]` is the trial of window w, `label[w]` its class.
    pub fn grouped_stratified(
        group: &[usize],
        label: &[usize],
        k: usize,
        seed: u64,
    ) -> Result<Self> {
        if group.len() != label.len() {
            return Err(Error::data(
                "folds",
                "one group and one label per window needed",
            ));
        }
        let n_groups = group.iter().copied().max().map_or(0, |m| m + 1);
        let mut group_label = vec![usize::MAX; n_groups];
        for (&g, &l) in group.iter().zip(label) {
            if group_label[g] != usize::MAX && group_label[g] != l {
                return Err(Error::data(
                    "folds",
                    format!("trial {g} holds windows of two classes"),
                ));
            }
            group_label[g] = l;
        }
        let present: Vec<usize> = (0..n_groups)
            .filter(|&g| group_label[g] != usize::MAX)
            .collect();
        if k < 2 || k > present.len() {
            return Err(Error::config(
                "model.folds",
                format!(
                    "{k} folds for {} trials: need 2 ≤ folds ≤ trials",
                    present.len()
                ),
            ));
        }
        let n_classes = label.iter().copied().max().map_or(0, |m| m + 1);
        let mut rng = Rng::new(seed);
        let mut fold_of_group = vec![usize::MAX; n_groups];
        let mut next = 0;
        for c in 0..n_classes {
            let mut gs: Vec<usize> = present
                .iter()
                .copied()
                .filter(|&g| group_label[g] == c)
                .collect();
            rng.shuffle(&mut gs);
            for g in gs {
                fold_of_group[g] = next % k;
                next += 1;
            }
        }
        let fold_of_window = group.iter().map(|&g| fold_of_group[g]).collect();
        Ok(Folds { k, fold_of_window })
    }

    /// Wraps a given assignment, refusing one in which a group's windows are in two folds.
    pub fn from_assignment(group: &[usize], fold_of_window: Vec<usize>, k: usize) -> Result<Self> {
        if group.len() != fold_of_window.len() {
            return Err(Error::data("folds", "one fold per window needed"));
        }
        let mut seen = std::collections::HashMap::new();
        for (w, (&g, &f)) in group.iter().zip(&fold_of_window).enumerate() {
            if f >= k {
                return Err(Error::data(
                    "folds",
                    format!("window {w} in fold {f} of {k}"),
                ));
            }
            if let Some(&prev) = seen.get(&g) {
                if prev != f {
                    return Err(Error::data(
                        "folds",
                        format!("trial {g} has windows in folds {prev} and {f}: a trial must stay in one fold"),
                    ));
                }
            }
            seen.insert(g, f);
        }
        Ok(Folds { k, fold_of_window })
    }

    /// Number of folds.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The fold of each window.
    pub fn assignment(&self) -> &[usize] {
        &self.fold_of_window
    }

    /// (training windows, validation windows) of fold `f`, each in ascending order.
    pub fn split(&self, f: usize) -> (Vec<usize>, Vec<usize>) {
        let (mut train, mut val) = (Vec::new(), Vec::new());
        for (w, &fw) in self.fold_of_window.iter().enumerate() {
            if fw == f {
                val.push(w);
            } else {
                train.push(w);
            }
        }
        (train, val)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> (Vec<usize>, Vec<usize>) {
        // 6 classes × 10 trials × 4 windows.
        let mut group = Vec::new();
        let mut label = Vec::new();
        for g in 0..60 {
            for _ in 0..4 {
                group.push(g);
                label.push(g % 6);
            }
        }
        (group, label)
    }

    #[test]
    fn groups_never_span_folds_and_classes_are_balanced() {
        let (group, label) = layout();
        let f = Folds::grouped_stratified(&group, &label, 5, 9).unwrap();
        for fold in 0..5 {
            let (train, val) = f.split(fold);
            let tg: std::collections::HashSet<_> = train.iter().map(|&w| group[w]).collect();
            assert!(val.iter().all(|&w| !tg.contains(&group[w])));
            for c in 0..6 {
                let n = val.iter().filter(|&&w| label[w] == c).count();
                assert_eq!(n, 2 * 4, "fold {fold} class {c}");
            }
        }
        assert_eq!(f, Folds::grouped_stratified(&group, &label, 5, 9).unwrap());
        assert_ne!(f, Folds::grouped_stratified(&group, &label, 5, 10).unwrap());
    }

    #[test]
    fn a_leaking_assignment_is_refused() {
        let (group, _) = layout();
        // Window-level round robin: every trial's windows land in different folds.
        let leaky: Vec<usize> = (0..group.len()).map(|w| w % 5).collect();
        let err = Folds::from_assignment(&group, leaky, 5)
            .unwrap_err()
            .to_string();
        assert!(err.contains("must stay in one fold"), "{err}");
        let ok: Vec<usize> = group.iter().map(|g| g % 5).collect();
        assert!(Folds::from_assignment(&group, ok, 5).is_ok());
    }
}
