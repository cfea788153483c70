//! Adapting a wearer's model to a new session (`--adapt`): `none` keeps it as stored;
//! `unsupervised` tracks the session's feature statistics causally (a window is decided
//! before it is learnt from); `labelled:k` refits the classifier on the first k repetitions
//! of each class of the session (a clinician's minute of recalibration after donning), with
//! what the model kept of its training data. See `docs/cross-session.md`.

use std::str::FromStr;

use ndarray::{Array2, Axis};
use serde::{Deserialize, Serialize};

use super::file::{Model, SubjectCalibration, TrainingWindows};
use super::scaler::Scaler;
use super::svm::FitParams;
use super::train::{fit_on, fit_sigmoids, FitSpec};
use crate::error::{Error, Result};
use crate::features::{FeatureSet, FeatureTable};
use crate::io::Dataset;
use crate::signal::Calibration;

/// How a model meets a new session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", content = "repetitions", rename_all = "lowercase")]
pub enum Adaptation {
    /// The stored model and calibration.
    None,
    /// Causal tracking of the session's feature mean and spread, no labels.
    Unsupervised,
    /// Refit with the first k labelled repetitions of each class of the session.
    Labelled(usize),
}

impl Adaptation {
    /// The name used on the command line and in reports.
    pub fn kind(&self) -> &'static str {
        match self {
            Adaptation::None => "none",
            Adaptation::Unsupervised => "unsupervised",
            Adaptation::Labelled(_) => "labelled",
        }
    }
}

impl FromStr for Adaptation {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(Adaptation::None),
            "unsupervised" => Ok(Adaptation::Unsupervised),
            _ => match s.strip_prefix("labelled:") {
                Some(k) => match k.parse::<usize>() {
                    Ok(k) if (1..=1000).contains(&k) => Ok(Adaptation::Labelled(k)),
                    _ => Err(Error::config(
                        "--adapt",
                        format!("`{s}`: labelled:<k> takes a repetition count from 1 to 1000"),
                    )),
                },
                None => Err(Error::config(
                    "--adapt",
                    format!("`{s}`: expected none, unsupervised or labelled:<k>"),
                )),
            },
        }
    }
}

/// Prior weight of the training statistics, in windows (100 s of 250 ms windows): the
/// session's statistics take over gradually. Chosen by measurement on both multi-day sets
/// (docs/cross-session.md): a prior of 40 windows followed each session too eagerly and lost
/// accuracy on unibo-inail; a prior of 1 000 or more helped unibo-inail a little more and
/// myo-armband less. At 400 it decided better than `none` on both sets, with both
/// configurations measured.
pub const TRACKER_PRIOR_WINDOWS: f64 = 400.0;
/// Memory of the tracker, in windows (10 min of 250 ms windows): older windows fade, so the
/// estimate follows a slow drift within a long session.
pub const TRACKER_MEMORY_WINDOWS: f64 = 2400.0;

/// Causal feature-statistics tracking: each raw feature is mapped from the session's running
/// mean and spread onto the training's, x ← (x − μₛ)/σₛ · σₜ + μₜ, so the stored scaler, PCA
/// and SVM see features distributed as in training. Starts at the training statistics.
#[derive(Clone, Debug)]
pub struct FeatureTracker {
    train_mean: Vec<f64>,
    train_sd: Vec<f64>,
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
}

impl FeatureTracker {
    /// A tracker starting at the training statistics held by `scaler`.
    pub fn new(scaler: &Scaler) -> Self {
        FeatureTracker {
            train_mean: scaler.mean.clone(),
            train_sd: scaler.scale.clone(),
            mean: scaler.mean.clone(),
            var: scaler.scale.iter().map(|s| s * s).collect(),
            count: TRACKER_PRIOR_WINDOWS,
        }
    }

    /// Maps a raw feature vector in place with the statistics learnt so far.
    pub fn map(&self, x: &mut [f64]) {
        for (i, v) in x.iter_mut().enumerate() {
            // A session spread below a thousandth of training's is a flat feature, not a
            // thousandfold gain: the floor keeps the map bounded.
            let sd = self.var[i].sqrt().max(1e-3 * self.train_sd[i]);
            *v = (*v - self.mean[i]) / sd * self.train_sd[i] + self.train_mean[i];
        }
    }

    /// Learns from one raw feature vector (after it was decided).
    pub fn learn(&mut self, x: &[f64]) {
        self.count = (self.count + 1.0).min(TRACKER_MEMORY_WINDOWS);
        let w = 1.0 / self.count;
        for (i, &v) in x.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let d = v - self.mean[i];
            self.mean[i] += w * d;
            self.var[i] = (1.0 - w) * (self.var[i] + w * d * d);
        }
    }
}

/// Whether a labelled refit keeps the model's training windows beside the session's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum KeepTraining {
    /// Keep them when the stored model still decides the session's labelled windows at
    /// least [`KEEP_IF_ACCURACY`] right (the old data still describe the wearer today);
    /// otherwise the session's windows alone.
    Auto,
    /// Always keep them.
    Always,
    /// Never: the session's windows alone.
    Never,
}

/// The stored model's accuracy on a session's labelled windows above which `auto` keeps
/// the training windows.
pub const KEEP_IF_ACCURACY: f64 = 0.8;

/// What a labelled refit did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptationRecord {
    /// `labelled`.
    pub kind: String,
    /// Repetitions of each class used.
    pub repetitions: usize,
    /// Windows of the session used with their labels.
    pub labelled_windows: usize,
    /// The stored model's accuracy on those windows before the refit.
    pub stored_accuracy_on_labelled: f64,
    /// Training windows kept beside them (0 when they were left out).
    pub kept_training_windows: usize,
    /// The session's files.
    pub sessions: Vec<String>,
}

/// The windows of `table` that belong to the first `k` trials of each class, counted per
/// session (source file) in recording order.
pub fn labelled_windows(data: &Dataset, table: &FeatureTable, k: usize) -> Vec<bool> {
    let mut chosen = vec![false; data.trials.len()];
    let mut seen: Vec<(&std::path::Path, &str, usize)> = Vec::new();
    for (i, t) in data.trials.iter().enumerate() {
        let entry = seen
            .iter_mut()
            .find(|(p, l, _)| *p == t.source.as_path() && *l == t.label);
        match entry {
            Some(e) if e.2 < k => {
                e.2 += 1;
                chosen[i] = true;
            }
            Some(_) => {}
            None => {
                seen.push((t.source.as_path(), t.label.as_str(), 1));
                chosen[i] = true;
            }
        }
    }
    table
        .windows
        .iter()
        .map(|w| chosen[w.trial_index])
        .collect()
}

/// A new session of one wearer, ready for a labelled refit.
pub struct LabelledSession<'a> {
    /// The session's recordings.
    pub data: &'a Dataset,
    /// Their feature table, conditioned with `calibration`.
    pub table: &'a FeatureTable,
    /// Which windows of `table` are used with their labels ([`labelled_windows`]).
    pub labelled: &'a [bool],
    /// The calibration the adapted model stores for `subject`.
    pub calibration: &'a Calibration,
    /// The wearer.
    pub subject: &'a str,
    /// Repetitions per class that `labelled` holds (for the record).
    pub repetitions: usize,
}

/// Refits `model` with the labelled windows of `session`. The classifier keeps the model's
/// feature set, preprocessing and (C, γ); `keep` decides whether the model's training
/// windows join the session's.
pub fn adapt_labelled(
    model: &Model,
    session: &LabelledSession<'_>,
    keep: KeepTraining,
) -> Result<Model> {
    let LabelledSession {
        data,
        table,
        labelled,
        calibration,
        subject,
        repetitions,
    } = *session;
    let mut rows = Vec::new();
    let mut y = Vec::new();
    let mut group = Vec::new();
    for (w, meta) in table.windows.iter().enumerate() {
        if !labelled[w] {
            continue;
        }
        let t = &data.trials[meta.trial_index];
        let c = model.class_of(t)?;
        rows.push(w);
        y.push(c);
        group.push(meta.trial_index);
    }
    if rows.is_empty() {
        return Err(Error::data(
            "labelled adaptation",
            "no labelled windows in the session",
        ));
    }
    let new_x = table.values.select(Axis(0), &rows);
    // How well the stored model still decides them.
    let stored = model.classifier.predict_rows(new_x.view());
    let stored_accuracy =
        stored.iter().zip(&y).filter(|(p, t)| p == t).count() as f64 / y.len() as f64;
    let classes = model.classes.len();
    let missing: Vec<usize> = (0..classes).filter(|c| !y.contains(c)).collect();
    let keep_all = match keep {
        KeepTraining::Always => true,
        KeepTraining::Never => false,
        KeepTraining::Auto => stored_accuracy >= KEEP_IF_ACCURACY,
    };
    let empty = TrainingWindows {
        dim: new_x.ncols(),
        features: Vec::new(),
        classes: Vec::new(),
    };
    let old = model.training_windows.as_ref().unwrap_or(&empty);
    // Old windows kept: all of them, or only those of classes the session did not label.
    let old_rows: Vec<usize> = (0..old.len())
        .filter(|&r| keep_all || missing.contains(&old.classes[r]))
        .collect();
    let still_missing: Vec<&str> = missing
        .iter()
        .filter(|&&c| !old_rows.iter().any(|&r| old.classes[r] == c))
        .map(|&c| model.classes[c].as_str())
        .collect();
    if !still_missing.is_empty() {
        return Err(Error::data(
            "labelled adaptation",
            format!(
                "the session labels no window of class(es) {} and the model keeps none",
                still_missing.join(", ")
            ),
        ));
    }
    let dim = new_x.ncols();
    let n = rows.len() + old_rows.len();
    let mut x = Array2::<f64>::zeros((n, dim));
    x.slice_mut(ndarray::s![..rows.len(), ..]).assign(&new_x);
    let first_old_group = data.trials.len();
    for (i, &r) in old_rows.iter().enumerate() {
        x.row_mut(rows.len() + i)
            .iter_mut()
            .zip(&old.features[r * dim..(r + 1) * dim])
            .for_each(|(d, s)| *d = *s);
        y.push(old.classes[r]);
        group.push(first_old_group + i);
    }
    let cfg = &model.config;
    let matrix_rows = match cfg.features.set {
        FeatureSet::Paper => cfg.features.wavelets.len(),
        _ => 1,
    };
    let spec = FitSpec {
        matrix_rows,
        preprocess: &cfg.model,
        classes,
        svm: FitParams {
            c: model.classifier.svm.c,
            gamma: model.classifier.svm.gamma,
            eps: cfg.grid.eps,
        },
    };
    let (mut classifier, sv_rows) = fit_on(x.view(), &y, &spec)?;
    classifier.probability = Some(fit_sigmoids(x.view(), &y, &group, &spec, cfg.grid.seed)?);
    let mut sessions: Vec<String> = Vec::new();
    for t in &data.trials {
        let s = t.source.display().to_string();
        if !sessions.contains(&s) {
            sessions.push(s);
        }
    }
    let mut out = model.clone();
    out.training_windows = Some(TrainingWindows::from_rows(x.view(), &y, &sv_rows));
    out.classifier = classifier;
    out.calibrations = vec![SubjectCalibration {
        subject: subject.to_string(),
        calibration: calibration.clone(),
    }];
    out.adaptation = Some(AdaptationRecord {
        kind: "labelled".into(),
        repetitions,
        labelled_windows: rows.len(),
        stored_accuracy_on_labelled: stored_accuracy,
        kept_training_windows: old_rows.len(),
        sessions,
    });
    out.validate()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptation_names_parse() {
        assert_eq!("none".parse::<Adaptation>().unwrap(), Adaptation::None);
        assert_eq!(
            "labelled:3".parse::<Adaptation>().unwrap(),
            Adaptation::Labelled(3)
        );
        for bad in ["labelled:0", "labelled:x", "labelled", "semi"] {
            let e = bad.parse::<Adaptation>().unwrap_err().to_string();
            assert!(e.contains("--adapt"), "{e}");
        }
    }

    #[test]
    fn the_tracker_maps_a_shifted_session_onto_training() {
        let scaler = Scaler {
            mean: vec![1.0, 10.0],
            scale: vec![0.5, 2.0],
        };
        let mut t = FeatureTracker::new(&scaler);
        let mut x = [1.0, 10.0];
        t.map(&mut x);
        assert_eq!(x, [1.0, 10.0], "untrained, the map is the identity");
        // A session whose features are doubled and offset.
        let mut rng = crate::rng::Rng::new(5);
        for _ in 0..20_000 {
            let v = [
                2.0 * (1.0 + 0.5 * rng.normal()) + 3.0,
                2.0 * (10.0 + 2.0 * rng.normal()) + 3.0,
            ];
            t.learn(&v);
        }
        let mut x = [2.0 * 1.5 + 3.0, 2.0 * 8.0 + 3.0];
        t.map(&mut x);
        assert!(
            (x[0] - 1.5).abs() < 0.05 && (x[1] - 8.0).abs() < 0.2,
            "{x:?}"
        );
    }
}
