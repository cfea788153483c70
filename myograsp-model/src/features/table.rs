//! The feature table of a whole dataset: one row per window, with where it came from.

use std::io::Write;

use ndarray::Array2;
use rayon::prelude::*;

use super::{FeatureConfig, FeatureExtractor};
use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::signal::{calibrate_subjects, Calibration, SignalConfig, Windowing};

/// Where one window of a [`FeatureTable`] came from.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowMeta {
    /// Index of the trial in `Dataset::trials`.
    pub trial_index: usize,
    /// First sample of the window within its trial.
    pub start: usize,
}

/// Features of every window of a dataset, conditioned with per-subject calibrations.
#[derive(Clone, Debug)]
pub struct FeatureTable {
    /// Column names of `values`.
    pub names: Vec<String>,
    /// One entry per row of `values`.
    pub windows: Vec<WindowMeta>,
    /// Windows × features.
    pub values: Array2<f64>,
    /// Each subject's calibration, in order of first appearance.
    pub calibrations: Vec<(String, Calibration)>,
    /// The window geometry used.
    pub windowing: Windowing,
}

impl FeatureTable {
    /// Calibrates each subject on all of its trials in `data`, windows every trial and
    /// extracts `features` from every window.
    pub fn compute(
        data: &Dataset,
        signal: &SignalConfig,
        features: &FeatureConfig,
    ) -> Result<Self> {
        let calibrations = calibrate_subjects(data, signal)?;
        Self::compute_with(data, signal, features, &calibrations)
    }

    /// As [`Self::compute`], with given calibrations (one per subject of `data`).
    pub fn compute_with(
        data: &Dataset,
        signal: &SignalConfig,
        features: &FeatureConfig,
        calibrations: &[(String, Calibration)],
    ) -> Result<Self> {
        crate::signal::filter::check(data, &signal.filters())?;
        let windowing = signal.windowing(data.fs)?;
        let extractor: Box<dyn FeatureExtractor> =
            features.build(data.fs, windowing.len, data.channels)?;
        let width = extractor.len();
        let total: usize = data
            .trials
            .iter()
            .map(|t| windowing.starts(t.samples.nrows()).count())
            .sum();
        if total == 0 {
            return Err(Error::data(
                "windowing",
                format!(
                    "no trial is as long as one window ({} samples at {} Hz)",
                    windowing.len, data.fs
                ),
            ));
        }
        let mut windows = Vec::with_capacity(total);
        let mut counts = Vec::with_capacity(data.trials.len());
        for (ti, trial) in data.trials.iter().enumerate() {
            let before = windows.len();
            windows.extend(
                windowing
                    .starts(trial.samples.nrows())
                    .map(|start| WindowMeta {
                        trial_index: ti,
                        start,
                    }),
            );
            counts.push(windows.len() - before);
        }
        let mut values = Array2::<f64>::zeros((total, width));
        let mut rest = values
            .as_slice_mut()
            .ok_or_else(|| Error::data("feature table", "table not contiguous"))?;
        let mut blocks = Vec::with_capacity(counts.len());
        for &c in &counts {
            let (block, after) = rest.split_at_mut(c * width);
            blocks.push(block);
            rest = after;
        }
        // Trials run side by side, each worker with its own extractor (built as the first
        // was, so it cannot fail where that one did not) and window buffer; the first error
        // in trial order is reported.
        let channels = data.channels;
        let done: Vec<Result<()>> = data
            .trials
            .par_iter()
            .zip(blocks)
            .map_init(
                || {
                    (
                        features.build(data.fs, windowing.len, channels).ok(),
                        Array2::<f64>::zeros((channels, windowing.len)),
                    )
                },
                |(ext, buf), (trial, block)| -> Result<()> {
                    let ext = ext
                        .as_mut()
                        .ok_or_else(|| Error::data("feature table", "extractor not built"))?;
                    let cal = calibrations
                        .iter()
                        .find(|(s, _)| *s == trial.subject)
                        .map(|(_, c)| c)
                        .ok_or_else(|| {
                            Error::data(trial.describe(), "no calibration for this subject")
                        })?;
                    for ((start, view), out) in windowing
                        .windows(trial.samples.view())
                        .zip(block.chunks_exact_mut(width.max(1)))
                    {
                        cal.condition(view, buf.view_mut()).map_err(|e| {
                            Error::data(
                                format!("{} at sample {start}", trial.describe()),
                                e.to_string(),
                            )
                        })?;
                        ext.extract(buf.view(), out)?;
                    }
                    Ok(())
                },
            )
            .collect();
        done.into_iter().collect::<Result<()>>()?;
        Ok(FeatureTable {
            names: extractor.names(),
            windows,
            values,
            calibrations: calibrations.to_vec(),
            windowing,
        })
    }

    /// Writes `subject,trial,label,start_sample,<features…>`, one row per window, names and
    /// labels quoted by the `csv` writer where they need it; values in the shortest form
    /// that reads back to the same `f64` (`zmij`).
    pub fn write_csv<W: Write>(&self, data: &Dataset, out: W) -> std::io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        let header = ["subject", "trial", "label", "start_sample"];
        w.write_record(
            header
                .iter()
                .copied()
                .chain(self.names.iter().map(String::as_str)),
        )?;
        w.flush()?;
        let mut out = w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        // Rows are formatted side by side in blocks, then written in order. A trial's text
        // fields go through the csv writer once (it quotes what needs quoting); numbers
        // never need quoting, so each value is appended as zmij formats it.
        const BLOCK: usize = 512;
        let width = self.names.len();
        let starts: Vec<usize> = (0..self.windows.len()).step_by(BLOCK).collect();
        let formatted: Vec<std::io::Result<Vec<u8>>> = starts
            .par_iter()
            .map(|&from| {
                let to = (from + BLOCK).min(self.windows.len());
                let mut buf = Vec::with_capacity((to - from) * (width + 4) * 20);
                let mut number = zmij::Buffer::new();
                let mut prefix: (usize, Vec<u8>) = (usize::MAX, Vec::new());
                for r in from..to {
                    let meta = &self.windows[r];
                    if prefix.0 != meta.trial_index {
                        let t = &data.trials[meta.trial_index];
                        prefix = (
                            meta.trial_index,
                            trial_fields(&t.subject, t.trial, &t.label)?,
                        );
                    }
                    buf.extend_from_slice(&prefix.1);
                    write!(buf, "{}", meta.start)?;
                    for &v in self.values.row(r) {
                        buf.push(b',');
                        buf.extend_from_slice(number.format(v).as_bytes());
                    }
                    buf.push(b'\n');
                }
                Ok(buf)
            })
            .collect();
        for block in formatted {
            out.write_all(&block?)?;
        }
        out.flush()
    }
}

/// A trial's `subject,trial,label,` as the csv writer writes them (quoted where needed).
fn trial_fields(subject: &str, trial: usize, label: &str) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([subject, trial.to_string().as_str(), label])?;
    let mut v = w
        .into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    // The record's terminator becomes the separator before the window's start.
    v.pop();
    v.push(b',');
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::trial_fields;

    #[test]
    fn a_trials_text_fields_are_quoted_as_the_csv_writer_quotes_them() {
        assert_eq!(trial_fields("s1", 3, "cyl").unwrap(), b"s1,3,cyl,");
        assert_eq!(
            trial_fields("a,b", 12, "say \"hi\"\nnow").unwrap(),
            b"\"a,b\",12,\"say \"\"hi\"\"\nnow\","
        );
        // Read back by a csv reader, the row's first fields are what was written.
        let mut row = trial_fields("a,b", 12, "x\"y").unwrap();
        row.extend_from_slice(b"250,1.5\n");
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(row.as_slice());
        let rec = r.records().next().unwrap().unwrap();
        assert_eq!(
            rec.iter().collect::<Vec<_>>(),
            ["a,b", "12", "x\"y", "250", "1.5"]
        );
    }
}
