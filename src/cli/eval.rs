//! `myograsp eval`: a saved model on (new) recordings.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::features::FeatureTable;
use crate::io::Dataset;
use crate::model::metrics::{score, Metrics};
use crate::signal::calibrate_subjects;

/// Arguments of `myograsp eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Recordings to classify (sampling rate taken from the model for MAT-files).
    #[arg(long)]
    pub data: PathBuf,
    /// Where to write the report as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Where to write every window's prediction as CSV.
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// Draw the confusion matrix as SVG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The `eval` report.
#[derive(Debug, Serialize)]
pub struct EvalReport {
    /// Class names in model order.
    pub classes: Vec<String>,
    /// For each subject: whether its calibration came from the model or from the data.
    pub calibration: std::collections::BTreeMap<String, String>,
    /// The figures.
    #[serde(flatten)]
    pub metrics: Metrics,
}

/// Runs `myograsp eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    let model = crate::model::Model::load(&a.model)?;
    let data = Dataset::load(&a.data, Some(model.fs_hz))?;
    if data.channels != model.channels {
        return Err(Error::data(
            a.data.display().to_string(),
            format!(
                "{} channels, but the model {} is for {}",
                data.channels,
                a.model.display(),
                model.channels
            ),
        ));
    }
    if (data.fs - model.fs_hz).abs() > 1e-9 {
        return Err(Error::data(
            a.data.display().to_string(),
            format!("sampled at {} Hz, the model at {} Hz", data.fs, model.fs_hz),
        ));
    }
    // The wearer's stored calibration when the model has it, else one from this data.
    let derived = calibrate_subjects(&data, &model.config.signal)?;
    let mut calibrations = Vec::new();
    let mut source = std::collections::BTreeMap::new();
    for (s, c) in derived {
        match model.calibration_for(Some(&s)) {
            Some(stored) => {
                calibrations.push((s.clone(), stored.calibration.clone()));
                source.insert(s, "model".to_string());
            }
            None => {
                calibrations.push((s.clone(), c));
                source.insert(s, "derived from this data".to_string());
            }
        }
    }
    let table = FeatureTable::compute_with(
        &data,
        &model.config.signal,
        &model.config.features,
        &calibrations,
    )?;
    let pred = model.classifier.predict_rows(table.values.view());
    let mut truth = Vec::with_capacity(pred.len());
    for w in &table.windows {
        let t = &data.trials[w.trial_index];
        let c = model
            .classes
            .iter()
            .position(|c| *c == t.label)
            .ok_or_else(|| {
                Error::data(
                    t.source.display().to_string(),
                    format!(
                        "label `{}` is not one of the model's classes ({})",
                        t.label,
                        model.classes.join(", ")
                    ),
                )
            })?;
        truth.push(c);
    }
    let group: Vec<usize> = table.windows.iter().map(|w| w.trial_index).collect();
    let metrics = score(&truth, &pred, &group, model.classes.len());
    println!(
        "{} windows, {} trials: window accuracy {:.1} %, trial (majority vote) {:.1} %",
        metrics.windows,
        metrics.trials,
        100.0 * metrics.accuracy_window,
        100.0 * metrics.accuracy_trial_vote
    );
    super::train::print_confusion(&model.classes, &metrics.confusion, &metrics.recall);
    if let Some(p) = &a.predictions {
        let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
        let mut w = std::io::BufWriter::new(f);
        let io = |e| Error::io(p, e);
        writeln!(w, "subject,trial,label,start_sample,predicted").map_err(io)?;
        for (m, &c) in table.windows.iter().zip(&pred) {
            let t = &data.trials[m.trial_index];
            writeln!(
                w,
                "{},{},{},{},{}",
                t.subject, t.trial, t.label, m.start, model.classes[c]
            )
            .map_err(io)?;
        }
        w.flush().map_err(io)?;
    }
    if let Some(p) = &a.plot {
        super::plot::confusion_svg(p, &model.classes, &metrics.confusion)?;
    }
    if let Some(p) = &a.report {
        super::train::write_json(
            p,
            &EvalReport {
                classes: model.classes.clone(),
                calibration: source,
                metrics,
            },
        )?;
    }
    Ok(())
}
