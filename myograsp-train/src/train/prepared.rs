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
        if data.classes.len() < 2 {
            return Err(Error::data(
                "training data",
                format!("{} class(es); need at least two", data.classes.len()),
            ));
        }
        if let Some(t) = data.trials.iter().find(|t| t.label.is_empty()) {
            return Err(Error::data(
                t.source.display().to_string(),
                "unlabelled samples cannot train a classifier",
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
        Ok(Prepared {
            table,
            y,
            group,
            matrix_rows,
        })
    }
}
