//! What training is given: its settings (the sections of the configuration it reads), and a
//! dataset's feature table with the labels and trial groups of its windows.

use super::grid::GridConfig;
use crate::error::{Error, Result};
use crate::features::{FeatureConfig, FeatureSet, FeatureTable};
use crate::io::Dataset;
use crate::model::pca::ReductionKind;
use crate::model::{ClassifierConfig, PreprocessConfig};
use crate::signal::SignalConfig;

/// The settings training reads: the configuration's `[signal]`, `[features]`, `[model]`,
/// `[classifier]` and `[grid]` sections (a `&Config` converts into them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainSettings {
    /// Conditioning and windowing.
    pub signal: SignalConfig,
    /// The feature set.
    pub features: FeatureConfig,
    /// Scaling and reduction.
    pub model: PreprocessConfig,
    /// SVM or LDA.
    pub classifier: ClassifierConfig,
    /// The search and cross-validation.
    pub grid: GridConfig,
}

impl TrainSettings {
    /// Checks every value's range; errors name the field.
    pub fn check(&self) -> Result<()> {
        self.signal.check()?;
        self.features.check()?;
        self.model.check()?;
        self.classifier.check()?;
        self.grid.check()
    }
}

/// A dataset's feature table with labels and trial groups, ready for training.
pub struct Prepared {
    /// The features and calibrations.
    pub table: FeatureTable,
    /// Class index of each window.
    pub y: Vec<usize>,
    /// Trial index of each window.
    pub group: Vec<usize>,
    /// Rows of the feature matrix (wavelets) for `wavelet` PCA.
    pub matrix_rows: usize,
}

impl Prepared {
    /// Computes the table of `data` and the labels of its windows.
    pub fn new(data: &Dataset, cfg: impl Into<TrainSettings>) -> Result<Self> {
        let cfg: TrainSettings = cfg.into();
        if let Some(t) = data.trials.iter().find(|t| t.label.is_empty()) {
            return Err(Error::data(
                t.source.display().to_string(),
                "an unlabelled recording cannot train a classifier: label it with EDF+/BDF+ \
                 annotations, a BDF `Status` channel's trigger codes or a CSV `label` column, \
                 or record a labelled session with `myograsp record`",
            ));
        }
        if data.classes.len() < 2 {
            return Err(Error::data(
                "training data",
                format!("{} class(es); need at least two", data.classes.len()),
            ));
        }
        let matrix_rows = match (cfg.features.set, cfg.model.reduction) {
            (FeatureSet::Paper, _) => cfg.features.wavelets.len(),
            (_, ReductionKind::Wavelet) => {
                return Err(Error::config(
                    "model.reduction",
                    "`wavelet` PCA needs the `paper` feature set; use `feature` or `none`",
                ))
            }
            _ => 1,
        };
        let table = FeatureTable::compute(data, &cfg.signal, &cfg.features)?;
        let class_of = |label: &str| data.classes.iter().position(|c| c == label).unwrap_or(0);
        let y = table
            .windows
            .iter()
            .map(|w| class_of(&data.trials[w.trial_index].label))
            .collect();
        let group = table.windows.iter().map(|w| w.trial_index).collect();
        let mut prepared = Prepared {
            table,
            y,
            group,
            matrix_rows,
        };
        if cfg.model.per_session {
            prepared.standardise_sessions(data);
        }
        Ok(prepared)
    }

    /// Maps each session's (source file's) feature rows onto the statistics of all rows
    /// ([`standardise_sessions`]).
    fn standardise_sessions(&mut self, data: &Dataset) {
        let mut sources: Vec<&std::path::Path> = Vec::new();
        let session_of: Vec<usize> = self
            .table
            .windows
            .iter()
            .map(|w| {
                let s = data.trials[w.trial_index].source.as_path();
                sources.iter().position(|&p| p == s).unwrap_or_else(|| {
                    sources.push(s);
                    sources.len() - 1
                })
            })
            .collect();
        standardise_sessions(&mut self.table.values, &session_of);
    }
}

/// Maps the rows of each session (`session_of[row]`) onto the statistics of all rows:
/// x ← (x − μₛ)/σₛ · σ + μ per feature, population statistics; a feature constant within
/// a session is only shifted. With one session nothing changes.
pub fn standardise_sessions(values: &mut ndarray::Array2<f64>, session_of: &[usize]) {
    let sessions = session_of.iter().max().map_or(0, |m| m + 1);
    if sessions < 2 {
        return;
    }
    for j in 0..values.ncols() {
        let column = values.column(j);
        let (mu, sd) = mean_sd(column.iter().copied());
        let per: Vec<(f64, f64)> = (0..sessions)
            .map(|s| {
                mean_sd(
                    column
                        .iter()
                        .zip(session_of)
                        .filter(|(_, &k)| k == s)
                        .map(|(&v, _)| v),
                )
            })
            .collect();
        for (r, &s) in session_of.iter().enumerate() {
            let (ms, ss) = per[s];
            let v = &mut values[[r, j]];
            *v = if ss > 1e-12 * sd.max(1e-300) {
                (*v - ms) / ss * sd + mu
            } else {
                *v - ms + mu
            };
        }
    }
}

/// Population mean and standard deviation (two passes: features such as energy sit far from
/// zero, where one pass would cancel).
fn mean_sd(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (n, sum) = values
        .clone()
        .fold((0.0, 0.0), |(n, s), v| (n + 1.0, s + v));
    let n = f64::max(n, 1.0);
    let mean = sum / n;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sessions_are_mapped_onto_the_pooled_statistics() {
        // Session 1 is session 0 with a gain of 3 and an offset of 10 on feature 0, and a
        // constant feature 1.
        let base = [1.0, 2.0, 3.0, 4.0];
        let mut values = ndarray::Array2::zeros((8, 2));
        for (i, &b) in base.iter().enumerate() {
            values[[i, 0]] = b;
            values[[i + 4, 0]] = 3.0 * b + 10.0;
            values[[i, 1]] = 5.0;
            values[[i + 4, 1]] = 7.0;
        }
        let pooled = mean_sd(values.column(0).iter().copied());
        let sessions = [0, 0, 0, 0, 1, 1, 1, 1];
        standardise_sessions(&mut values, &sessions);
        for i in 0..4 {
            assert!(
                (values[[i, 0]] - values[[i + 4, 0]]).abs() < 1e-12,
                "row {i}"
            );
            assert!(
                (values[[i, 1]] - 6.0).abs() < 1e-12,
                "a constant is only shifted"
            );
        }
        let after = mean_sd(values.column(0).iter().copied());
        assert!((after.0 - pooled.0).abs() < 1e-12 && (after.1 - pooled.1).abs() < 1e-12);
        let mut one = values.clone();
        standardise_sessions(&mut one, &[0; 8]);
        assert_eq!(one, values, "one session is left as it is");
    }
}
