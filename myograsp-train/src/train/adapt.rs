//! The labelled refit (`--adapt labelled:k`, `myograsp adapt`): the classifier refitted on the
//! first k repetitions of each class of a new session (a clinician's minute of recalibration
//! after donning), with what the model kept of its training data.

use ndarray::{Array2, Axis};
use serde::{Deserialize, Serialize};

use super::fit::{fit_on, fit_sigmoids, FitSpec};
use crate::error::{Error, Result};
use crate::features::{FeatureSet, FeatureTable};
use crate::io::Dataset;
use crate::model::adapt::AdaptationRecord;
use crate::model::classifier::BackEnd;
use crate::model::file::{Model, SubjectCalibration, TrainingWindows};
use crate::model::svm::FitParams;
use crate::signal::Calibration;

/// Whether a labelled refit keeps the model's training windows beside the session's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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

/// The windows of `table` that belong to the first `k` trials of each class, counted per
/// session (source file) in recording order.
pub fn labelled_windows(data: &Dataset, table: &FeatureTable, k: usize) -> Vec<bool> {
    let chosen = labelled_trials(data, k);
    table
        .windows
        .iter()
        .map(|w| chosen[w.trial_index])
        .collect()
}

/// Whether each trial of `data` is among the first `k` of its class, counted per session
/// (source file) in recording order.
pub fn labelled_trials(data: &Dataset, k: usize) -> Vec<bool> {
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
    chosen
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

/// Refits `model` with the labelled windows of `session`. An SVM keeps the model's feature
/// set, preprocessing and (C, γ), and `keep` decides whether the model's training windows
/// join the session's; an LDA mixes its class means and covariance with the session's
/// ([`super::lda::adapt_lda`]).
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
        // Rest segments of a model without a rest class are not training windows.
        let Some(c) = model.scored_class(t, data.rest_label.as_deref())? else {
            continue;
        };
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
    let stored = model.classifier.compile().predict_rows(new_x.view());
    let stored_accuracy =
        stored.iter().zip(&y).filter(|(p, t)| p == t).count() as f64 / y.len() as f64;
    let classes = model.classes.len();
    let mut sessions: Vec<String> = Vec::new();
    for t in &data.trials {
        let s = t.source.display().to_string();
        if !sessions.contains(&s) {
            sessions.push(s);
        }
    }
    let mut out = model.clone();
    out.calibrations = vec![SubjectCalibration {
        subject: subject.to_string(),
        calibration: calibration.clone(),
    }];
    let mut record = AdaptationRecord {
        kind: crate::model::adapt::AdaptationKind::Labelled,
        repetitions,
        labelled_windows: rows.len(),
        stored_accuracy_on_labelled: stored_accuracy,
        kept_training_windows: 0,
        sessions,
    };
    if matches!(model.classifier.back, BackEnd::Lda(_)) {
        // An LDA mixes its stored means and covariance with the session's; it keeps no
        // training windows.
        out.classifier = super::lda::adapt_lda(
            &model.classifier,
            new_x.view(),
            &y,
            model.classifier_settings.shrinkage,
        )?;
        out.adaptation = Some(record);
        out.validate()?;
        return Ok(out);
    }
    let Some(stored_svm) = model.classifier.svm() else {
        return Err(Error::data("labelled adaptation", "the model has no SVM"));
    };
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
    let matrix_rows = match model.features.set {
        FeatureSet::Paper => model.features.wavelets.len(),
        _ => 1,
    };
    let spec = FitSpec {
        matrix_rows,
        preprocess: &model.preprocess,
        classes,
        svm: FitParams {
            c: stored_svm.c,
            gamma: stored_svm.gamma,
            eps: model.solver.eps,
        },
    };
    let (mut classifier, sv_rows) = fit_on(x.view(), &y, &spec)?;
    let sigmoids = fit_sigmoids(x.view(), &y, &group, &spec, model.solver.seed)?;
    if let BackEnd::Svm { probability, .. } = &mut classifier.back {
        *probability = Some(sigmoids);
    }
    out.training_windows = Some(TrainingWindows::from_rows(x.view(), &y, &sv_rows));
    out.classifier = classifier;
    record.kept_training_windows = old_rows.len();
    out.adaptation = Some(record);
    out.validate()?;
    Ok(out)
}
