//! `myograsp eval`: a saved model on (new) recordings, with an explicit calibration and
//! adaptation, scored with LibEMG's metrics.

use std::collections::BTreeMap;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::parse_adaptation;
use crate::error::{Error, Result};
use crate::features::FeatureTable;
use crate::io::Dataset;
use crate::model::adapt::{adapt_labelled, labelled_windows, LabelledSession};
use crate::model::decoder::{calibrations_for, CalibrationSource};
use crate::model::metrics::{
    decision_metrics, rejection_curve, score, DecisionMetrics, Metrics, RejectionPoint,
};
use crate::model::{Adaptation, Decoder, KeepTraining, Model};

/// Arguments of `myograsp eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Recordings to classify (repeat for several; sampling rate from the model for MAT-files).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Calibration: the model's (default) or derived from this recording.
    #[arg(long, value_enum, default_value = "model")]
    pub calibration: CalibrationSource,
    /// Which of the model's calibrations to use (for a model of several subjects).
    #[arg(long)]
    pub subject: Option<String>,
    /// Adaptation to this session: none, unsupervised, or labelled:<k> (the first k
    /// repetitions of each class are used with their labels and not scored).
    #[arg(long, default_value = "none", value_parser = parse_adaptation)]
    pub adapt: Adaptation,
    /// With labelled:<k>: keep the model's training windows beside the session's: auto
    /// (when the stored model still gets 80 % of the labelled windows right), always, never.
    #[arg(long, value_enum, default_value = "auto")]
    pub keep_training: KeepTraining,
    /// Reject decisions whose confidence is below this (default: the model's
    /// `stream.reject_below`).
    #[arg(long)]
    pub reject_below: Option<f64>,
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

/// What adaptation did, in the report.
#[derive(Debug, Serialize)]
pub struct AdaptationReport {
    /// `none`, `unsupervised` or `labelled`.
    pub kind: String,
    /// Repetitions per class used with labels (labelled only).
    pub repetitions: usize,
    /// Windows used with their labels, and so not scored.
    pub labelled_windows: usize,
    /// Training windows kept in the refit (labelled only).
    pub kept_training_windows: usize,
    /// The stored model's accuracy on the labelled windows (labelled only).
    pub stored_accuracy_on_labelled: Option<f64>,
}

/// The `eval` report.
#[derive(Debug, Serialize)]
pub struct EvalReport {
    /// Class names in model order.
    pub classes: Vec<String>,
    /// For each subject: where its calibration came from (`model` or `session`; stdout
    /// names the model's subject).
    pub calibration: BTreeMap<String, String>,
    /// How the model met the session.
    pub adaptation: AdaptationReport,
    /// Windows scored (all but the labelled ones).
    pub scored_windows: usize,
    /// Share of scored windows decided right (no rejection).
    pub accuracy_window: f64,
    /// Window and trial figures of the scored windows, confusion matrix.
    pub scores: Metrics,
    /// The rejection threshold applied for `metrics`.
    pub reject_below: f64,
    /// LibEMG's metrics with that rejection.
    pub metrics: DecisionMetrics,
    /// Error on accepted windows when the least confident 0, 5, 10 and 20 % are rejected.
    pub rejection_curve: Vec<RejectionPoint>,
    /// Warnings (e.g. evaluating on the training recording).
    pub notes: Vec<String>,
}

/// Runs `myograsp eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    let mut ins: Vec<&std::path::Path> = a.data.iter().map(PathBuf::as_path).collect();
    ins.push(&a.model);
    let mut outs = Vec::new();
    outs.extend(a.report.as_deref().map(|p| ("--report", p)));
    outs.extend(a.predictions.as_deref().map(|p| ("--predictions", p)));
    outs.extend(a.plot.as_deref().map(|p| ("--plot", p)));
    super::refuse_overwrite(&ins, &outs)?;
    let model = Model::load(&a.model)?;
    let adapt = a.adapt;
    let keep = a.keep_training;
    let reject_below = a.reject_below.unwrap_or(model.config.stream.reject_below);
    if !(0.0..=1.0).contains(&reject_below) {
        return Err(Error::config("--reject-below", "must be within 0..=1"));
    }
    let data = Dataset::load_all(&a.data, Some(model.fs_hz), &model.config.io)?;
    model.check_fits(&data, &paths_of(&a.data))?;
    let cals = calibrations_for(&model, &data, a.calibration, a.subject.as_deref())?;
    let mut source = BTreeMap::new();
    for (s, _, from) in &cals {
        println!("calibration of {s}: {from}");
        let kind = match a.calibration {
            CalibrationSource::Model => "model",
            CalibrationSource::Session => "session",
        };
        source.insert(s.clone(), kind.to_string());
    }
    let pairs: Vec<(String, crate::signal::Calibration)> = cals
        .iter()
        .map(|(s, c, _)| (s.clone(), c.clone()))
        .collect();
    let table =
        FeatureTable::compute_with(&data, &model.config.signal, &model.config.features, &pairs)?;
    let truth = truth_of(&model, &data, &table)?;

    // The model that decides, and the windows it may not be scored on.
    let (decider, labelled, adaptation) = match adapt {
        Adaptation::Labelled(k) => {
            if cals.len() != 1 {
                return Err(Error::data(
                    "labelled adaptation",
                    "the recordings hold several subjects; adapt one wearer at a time",
                ));
            }
            let mask = labelled_windows(&data, &table, k);
            let (s, cal, _) = &cals[0];
            let session = LabelledSession {
                data: &data,
                table: &table,
                labelled: &mask,
                calibration: cal,
                subject: s,
                repetitions: k,
            };
            let adapted = adapt_labelled(&model, &session, keep)?;
            let rec = adapted.adaptation.clone();
            let report = AdaptationReport {
                kind: "labelled".into(),
                repetitions: k,
                labelled_windows: mask.iter().filter(|&&m| m).count(),
                kept_training_windows: rec.as_ref().map_or(0, |r| r.kept_training_windows),
                stored_accuracy_on_labelled: rec.map(|r| r.stored_accuracy_on_labelled),
            };
            (adapted, mask, report)
        }
        other => (
            model.clone(),
            vec![false; table.windows.len()],
            AdaptationReport {
                kind: other.kind().into(),
                repetitions: 0,
                labelled_windows: 0,
                kept_training_windows: 0,
                stored_accuracy_on_labelled: None,
            },
        ),
    };
    println!(
        "adaptation: {}{}",
        adaptation.kind,
        if adaptation.kind == "labelled" {
            format!(
                " ({} repetition(s) per class: {} windows used with labels and not scored; {} training windows kept)",
                adaptation.repetitions, adaptation.labelled_windows, adaptation.kept_training_windows
            )
        } else {
            String::new()
        }
    );

    // Decide every window in recording order; one decoder (and tracker) per session file.
    let mut pred = vec![0usize; table.windows.len()];
    let mut confidence = vec![0.0f64; table.windows.len()];
    let mut buf = vec![0.0; table.values.ncols()];
    let mut decoder: Option<(PathBuf, Decoder)> = None;
    for (w, meta) in table.windows.iter().enumerate() {
        let t = &data.trials[meta.trial_index];
        if decoder.as_ref().is_none_or(|(p, _)| *p != t.source) {
            let cal = pairs
                .iter()
                .find(|(s, _)| *s == t.subject)
                .map(|(_, c)| c.clone())
                .ok_or_else(|| Error::data(t.describe(), "no calibration"))?;
            // A labelled refit is already in `decider`; the decoder adds only tracking.
            decoder = Some((t.source.clone(), Decoder::new(&decider, cal, adapt)?));
        }
        let Some((_, dec)) = decoder.as_mut() else {
            continue;
        };
        buf.iter_mut()
            .zip(table.values.row(w))
            .for_each(|(b, v)| *b = *v);
        let d = dec.decide_features(&mut buf);
        pred[w] = d.class;
        confidence[w] = d.confidence;
    }

    let scored: Vec<usize> = (0..pred.len()).filter(|&w| !labelled[w]).collect();
    if scored.is_empty() {
        return Err(Error::data("eval", "no windows left to score"));
    }
    let st: Vec<usize> = scored.iter().map(|&w| truth[w]).collect();
    let sp: Vec<usize> = scored.iter().map(|&w| pred[w]).collect();
    let sc: Vec<f64> = scored.iter().map(|&w| confidence[w]).collect();
    let sg: Vec<usize> = scored
        .iter()
        .map(|&w| table.windows[w].trial_index)
        .collect();
    let scores = score(&st, &sp, &sg, model.classes.len());
    let rest = data
        .rest_label
        .as_ref()
        .and_then(|r| model.classes.iter().position(|c| c == r));
    let with_rejection: Vec<Option<usize>> = sp
        .iter()
        .zip(&sc)
        .map(|(&p, &c)| (reject_below == 0.0 || c >= reject_below).then_some(p))
        .collect();
    let metrics = decision_metrics(&st, &with_rejection, rest, model.classes.len());
    let curve = rejection_curve(&st, &sp, &sc, &[0.0, 0.05, 0.1, 0.2]);
    let mut notes = Vec::new();
    if let Some(files) = training_files(&model) {
        for t in &data.trials {
            let file = t.source.canonicalize().unwrap_or_else(|_| t.source.clone());
            let s = t.source.display().to_string();
            if files.contains(&file.display().to_string())
                && !notes.iter().any(|n: &String| n.contains(&s))
            {
                notes.push(format!(
                    "{s} is one of the model's training recordings: these figures are in-sample"
                ));
            }
        }
    }
    for n in &notes {
        println!("note: {n}");
    }
    println!(
        "{} windows scored, {} trials: window accuracy {:.1} %, trial (majority vote) {:.1} %",
        scores.windows,
        scores.trials,
        100.0 * scores.accuracy_window,
        100.0 * scores.accuracy_trial_vote
    );
    println!(
        "LibEMG metrics (reject below {reject_below}): CA {:.1} %, AER {}, INS {:.3}, rejection {:.1} %",
        100.0 * metrics.ca,
        metrics
            .aer
            .map(|v| format!("{:.1} %", 100.0 * v))
            .unwrap_or_else(|| "— (no rest class)".into()),
        metrics.ins,
        100.0 * metrics.rejection_rate
    );
    println!(
        "error on accepted windows: {}",
        curve
            .iter()
            .map(|p| format!(
                "{:.1} % at {:.0} % rejected",
                100.0 * p.error_accepted,
                100.0 * p.rate
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    super::train::print_confusion(&model.classes, &scores.confusion, &scores.recall);
    if let Some(p) = &a.predictions {
        let mut w = csv::Writer::from_path(p)
            .map_err(|e| Error::data(p.display().to_string(), e.to_string()))?;
        let err = |e: csv::Error| Error::data(p.display().to_string(), e.to_string());
        w.write_record([
            "subject",
            "trial",
            "label",
            "start_sample",
            "predicted",
            "confidence",
            "scored",
        ])
        .map_err(err)?;
        for (i, m) in table.windows.iter().enumerate() {
            let t = &data.trials[m.trial_index];
            w.write_record([
                t.subject.as_str(),
                &t.trial.to_string(),
                t.label.as_str(),
                &m.start.to_string(),
                model.classes[pred[i]].as_str(),
                &format!("{:.6}", confidence[i]),
                if labelled[i] { "false" } else { "true" },
            ])
            .map_err(err)?;
        }
        w.flush().map_err(|e| Error::io(p, e))?;
    }
    if let Some(p) = &a.plot {
        super::plot::confusion_svg(p, &model.classes, &scores.confusion)?;
    }
    if let Some(p) = &a.report {
        super::train::write_json(
            p,
            &EvalReport {
                classes: model.classes.clone(),
                calibration: source,
                adaptation,
                scored_windows: scored.len(),
                accuracy_window: scores.accuracy_window,
                scores,
                reject_below,
                metrics,
                rejection_curve: curve,
                notes,
            },
        )?;
    }
    Ok(())
}

/// The recordings' paths, for messages.
pub(super) fn paths_of(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The class index of every window's trial label.
fn truth_of(model: &Model, data: &Dataset, table: &FeatureTable) -> Result<Vec<usize>> {
    table
        .windows
        .iter()
        .map(|w| model.class_of(&data.trials[w.trial_index]))
        .collect()
}

/// The recordings the model was trained on, when its report names them.
fn training_files(model: &Model) -> Option<Vec<String>> {
    model.report.as_ref().map(|r| r.sources.clone())
}
