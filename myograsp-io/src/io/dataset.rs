//! What every reader gives: a [`Dataset`] of labelled [`Trial`]s, and the one check every
//! reader makes of each sample.

use std::path::{Path, PathBuf};

use ndarray::Array2;

use crate::error::{Error, Result};

/// One continuous recording of one grasp: samples × channels, as read (not conditioned).
#[derive(Clone, Debug)]
pub struct Trial {
    /// Who performed it (UCI: the file stem, e.g. `female_1`).
    pub subject: String,
    /// The class label as written in the source (UCI: the grasp prefix, e.g. `cyl`).
    pub label: String,
    /// Trial id within (subject, label) (UCI: the 0-based row of the trial's matrix).
    pub trial: usize,
    /// The file it came from.
    pub source: PathBuf,
    /// Samples × channels.
    pub samples: Array2<f64>,
}

impl Trial {
    /// A short name for messages: `female_1 cyl/3`.
    pub fn describe(&self) -> String {
        format!("{} {}/{}", self.subject, self.label, self.trial)
    }
}

/// Trials from one or more files, with their common sampling rate and channel count.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Sampling rate in Hz.
    pub fs: f64,
    /// Number of channels of every trial.
    pub channels: usize,
    /// Class labels in order of first appearance.
    pub classes: Vec<String>,
    /// All trials, in file order.
    pub trials: Vec<Trial>,
    /// The rest class's label: `[io] rest_label`, else the files' layout default (NinaPro
    /// `0`, UniBo `1`), else `rest` when a class of that name exists.
    pub rest_label: Option<String>,
    /// The filters the trials went through (a description made by `signal::filter::apply`),
    /// `None` while they are as recorded.
    pub filtered: Option<String>,
    /// Each channel's label as the file gives it (`EMG1`; `ch1`… where the file names none).
    pub channel_labels: Vec<String>,
    /// Each channel's physical unit as the file gives it (`uV`; empty where it gives none).
    pub channel_units: Vec<String>,
}

/// Labels `ch1` … `ch<n>`, for files that name no channels.
pub fn numbered_channels(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("ch{i}")).collect()
}

impl Dataset {
    /// The distinct subjects, in order of first appearance.
    pub fn subjects(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for t in &self.trials {
            if !out.contains(&t.subject) {
                out.push(t.subject.clone());
            }
        }
        out
    }

    /// A dataset holding only `subject`'s trials.
    pub fn subject(&self, subject: &str) -> Result<Dataset> {
        let trials: Vec<Trial> = self
            .trials
            .iter()
            .filter(|t| t.subject == subject)
            .cloned()
            .collect();
        if trials.is_empty() {
            return Err(Error::data(
                format!("subject `{subject}`"),
                format!(
                    "not in the data; subjects are {}",
                    self.subjects().join(", ")
                ),
            ));
        }
        Ok(Dataset {
            trials,
            ..self.clone_meta()
        })
    }

    /// Keeps only the channels at `keep` (0-based, in that order; each within range).
    pub fn select_channels(&mut self, keep: &[usize]) {
        for t in &mut self.trials {
            t.samples = t.samples.select(ndarray::Axis(1), keep);
        }
        let pick = |v: &[String]| {
            keep.iter()
                .map(|&i| v.get(i).cloned().unwrap_or_default())
                .collect()
        };
        self.channel_labels = pick(&self.channel_labels);
        self.channel_units = pick(&self.channel_units);
        self.channels = keep.len();
    }

    /// Renames each label found among `names`' keys to its value (trials, classes and the
    /// rest label); two labels renamed to one name become one class.
    pub fn rename_classes(&mut self, names: &std::collections::BTreeMap<String, String>) {
        let rename = |l: &mut String| {
            if let Some(n) = names.get(l.as_str()) {
                l.clone_from(n);
            }
        };
        self.trials.iter_mut().for_each(|t| rename(&mut t.label));
        self.classes.iter_mut().for_each(rename);
        let mut seen = std::collections::HashSet::new();
        self.classes.retain(|c| seen.insert(c.clone()));
        if let Some(r) = self.rest_label.as_mut() {
            rename(r);
        }
    }

    fn clone_meta(&self) -> Dataset {
        Dataset {
            fs: self.fs,
            channels: self.channels,
            classes: self.classes.clone(),
            trials: Vec::new(),
            rest_label: self.rest_label.clone(),
            filtered: self.filtered.clone(),
            channel_labels: self.channel_labels.clone(),
            channel_units: self.channel_units.clone(),
        }
    }
}

pub use myograsp_core::signal::{sample_in_range, MAX_SAMPLE_MAGNITUDE};

/// Rejects a non-finite sample, or one beyond [`MAX_SAMPLE_MAGNITUDE`],
/// naming where it is.
pub(crate) fn check_finite(v: f64, path: &Path, location: impl FnOnce() -> String) -> Result<()> {
    if sample_in_range(v) {
        Ok(())
    } else if v.is_finite() {
        Err(Error::format(
            path,
            location(),
            format!(
                "sample is {v:e}, beyond ±{:e}, which no amplifier gives",
                MAX_SAMPLE_MAGNITUDE
            ),
        ))
    } else {
        Err(Error::format(path, location(), format!("sample is {v}")))
    }
}
