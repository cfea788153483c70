//! `myograsp eval`: a saved model on (new) recordings, with an explicit calibration and
//! adaptation, scored with LibEMG's metrics.

use std::collections::BTreeMap;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::args::parse_adaptation;
use crate::error::{Error, Result};
use crate::features::FeatureTable;
use crate::io::Dataset;
use crate::metrics::{
    decision_metrics, rejection_curve, score, DecisionMetrics, Metrics, RejectionPoint,
};
use crate::model::adapt::AdaptationKind;
use crate::model::calibrations::{Calibrations, UnknownSubject};
use crate::model::{
    Adaptation, CalibrationSource, Decoder, HandConfig, Model, RunPlan, SmoothingConfig,
};
use crate::train::adapt::{adapt_labelled, labelled_trials, LabelledSession};
use crate::train::KeepTraining;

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
    pub calibration: super::choices::CalibrationArg,
    /// Which of the model's calibrations to use (for a model of several subjects).
    #[arg(long)]
    pub subject: Option<String>,
    /// Adaptation to this session: none, unsupervised, labelled:<k> (the first k
    /// repetitions of each class are used with their labels and not scored), or
    /// labelled:<k>+unsupervised (that refit, then unsupervised for the rest).
    #[arg(long, default_value = "none", value_parser = parse_adaptation)]
    pub adapt: Adaptation,
    /// With labelled:<k>: keep the model's training windows beside the session's: auto
    /// (when the stored model still gets 80 % of the labelled windows right), always, never.
    #[arg(long, value_enum, default_value = "auto")]
    pub keep_training: super::choices::KeepArg,
    /// Reject decisions whose confidence is below this (default: `[stream] reject_below` of
    /// --config, else 0).
    #[arg(long)]
    pub reject_below: Option<f64>,
    /// TOML whose `[io]` (recording layout) and `[stream]` (rejection) sections apply to this
    /// run; the model brings its own windowing, features and classifier.
    #[arg(long)]
    pub config: Option<PathBuf>,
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
    pub kind: AdaptationKind,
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
    /// The model file, with the first 16 hex digits of its SHA-256.
    pub model: String,
    /// The recordings, each file with its checksum.
    pub data: Vec<String>,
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
    ins.extend(a.config.as_deref());
    let mut outs = Vec::new();
    outs.extend(a.report.as_deref().map(|p| ("--report", p)));
    outs.extend(a.predictions.as_deref().map(|p| ("--predictions", p)));
    outs.extend(a.plot.as_deref().map(|p| ("--plot", p)));
    super::args::refuse_overwrite(&ins, &outs)?;
    let model = Model::load(&a.model)?;
    // The files, each with its checksum (hashed once: this line and the report name them).
    let model_named = format!(
        "{} (sha256 {})",
        a.model.display(),
        super::args::sha256_short(&a.model)?
    );
    let data_named = super::args::describe_inputs(&a.data)?;
    outln!("model: {model_named}; data: {}", data_named.join(", "));
    let run_cfg = crate::config::Config::load_or_default(a.config.as_deref())?;
    let adapt = a.adapt;
    let keep = KeepTraining::from(a.keep_training);
    let reject_below = a.reject_below.unwrap_or(run_cfg.stream.reject_below);
    if !(0.0..=1.0).contains(&reject_below) {
        return Err(Error::config("--reject-below", "must be within 0..=1"));
    }
    let (data, cals) = open_session(
        &model,
        &a.data,
        &run_cfg,
        a.calibration.into(),
        a.subject.as_deref(),
    )?;
    let mut source = BTreeMap::new();
    for r in cals.resolved() {
        outln!("calibration of {}: {}", r.subject, r.origin);
        let kind = match CalibrationSource::from(a.calibration) {
            CalibrationSource::Model => "model",
            CalibrationSource::Session => "session",
        };
        source.insert(r.subject.clone(), kind.to_string());
    }
    // Every window of the recordings' labelled trials, in recording order: (trial, start).
    // Rest segments of a model without a rest class are not scored (and said so).
    let mut notes = Vec::new();
    let mut truth_of_trial = Vec::with_capacity(data.trials.len());
    for t in &data.trials {
        truth_of_trial.push(model.scored_class(t, data.rest_label.as_deref())?);
    }
    let windows: Vec<(usize, usize)> = data
        .trials
        .iter()
        .enumerate()
        .filter(|(i, _)| truth_of_trial[*i].is_some())
        .flat_map(|(i, t)| {
            model
                .windowing
                .starts(t.samples.nrows())
                .map(move |s| (i, s))
        })
        .collect();
    let unscored: usize = data
        .trials
        .iter()
        .zip(&truth_of_trial)
        .filter(|(_, c)| c.is_none())
        .map(|(t, _)| model.windowing.starts(t.samples.nrows()).count())
        .sum();
    if unscored > 0 {
        notes.push(format!(
            "{unscored} windows of rest segments are not scored: the model has no rest class"
        ));
    }
    let truth: Vec<usize> = windows
        .iter()
        .filter_map(|&(t, _)| truth_of_trial[t])
        .collect();

    // The model that decides, and the windows it may not be scored on.
    let (decider, labelled, adaptation) = match adapt.labelled_repetitions() {
        Some(k) => {
            let [r] = cals.resolved() else {
                return Err(Error::data(
                    "labelled adaptation",
                    "the recordings hold several subjects; adapt one wearer at a time",
                ));
            };
            let pairs = vec![(r.subject.clone(), r.calibration.clone())];
            let table = FeatureTable::compute_with(&data, &model.signal, &model.features, &pairs)?;
            let trials = labelled_trials(&data, k);
            let session_mask: Vec<bool> = table
                .windows
                .iter()
                .map(|w| trials[w.trial_index])
                .collect();
            let session = LabelledSession {
                data: &data,
                table: &table,
                labelled: &session_mask,
                calibration: &r.calibration,
                subject: &r.subject,
                repetitions: k,
            };
            let mask: Vec<bool> = windows.iter().map(|&(t, _)| trials[t]).collect();
            let adapted = adapt_labelled(&model, &session, keep)?;
            let rec = adapted.adaptation.clone();
            let report = AdaptationReport {
                kind: adapt.kind(),
                repetitions: k,
                labelled_windows: mask.iter().filter(|&&m| m).count(),
                kept_training_windows: rec.as_ref().map_or(0, |r| r.kept_training_windows),
                stored_accuracy_on_labelled: rec.map(|r| r.stored_accuracy_on_labelled),
            };
            (adapted, mask, report)
        }
        None => (
            model.clone(),
            vec![false; windows.len()],
            AdaptationReport {
                kind: adapt.kind(),
                repetitions: 0,
                labelled_windows: 0,
                kept_training_windows: 0,
                stored_accuracy_on_labelled: None,
            },
        ),
    };
    outln!(
        "adaptation: {}{}{}",
        adaptation.kind,
        if adapt.labelled_repetitions().is_some() {
            format!(
                " ({} repetition(s) per class: {} windows used with labels and not scored; {} training windows kept)",
                adaptation.repetitions, adaptation.labelled_windows, adaptation.kept_training_windows
            )
        } else {
            String::new()
        },
        if adapt.after_refit() == Adaptation::Unsupervised {
            format!("; unsupervised: {}", decider.unsupervised_steps())
        } else {
            String::new()
        }
    );

    // Decide every window in recording order through the decoder the stream runs; a new
    // session (file) restarts adaptation. A labelled refit is already in `decider`: the
    // decoder then only conditions and decides.
    let mut decoder = Decoder::plan(
        &decider,
        RunPlan {
            calibrations: cals,
            adapt: adapt.after_refit(),
            smoothing: &SmoothingConfig::default(),
            grasps: crate::model::grasps::resolve_grasps(
                &decider.classes,
                &HandConfig::default(),
                None,
            )?,
        },
    )?;
    let mut pred = vec![0usize; windows.len()];
    let mut confidence = vec![0.0f64; windows.len()];
    let mut session: Option<&std::path::Path> = None;
    let mut clipped = 0usize;
    for (w, &(ti, start)) in windows.iter().enumerate() {
        let t = &data.trials[ti];
        if session != Some(t.source.as_path()) {
            decoder.new_session();
            session = Some(t.source.as_path());
        }
        let raw = t
            .samples
            .slice(ndarray::s![start..start + decider.windowing.len, ..]);
        let (d, was_clipped) = decoder.decide(&t.subject, raw)?;
        pred[w] = d.class;
        confidence[w] = d.confidence;
        clipped += usize::from(was_clipped);
    }
    if clipped > 0 {
        notes.push(format!(
            "{clipped} windows are clipped (a channel held at its peak): they are scored here, and a stream would decide them `invalid`"
        ));
    }

    let scored: Vec<usize> = (0..pred.len()).filter(|&w| !labelled[w]).collect();
    if scored.is_empty() {
        return Err(Error::data("eval", "no windows left to score"));
    }
    let st: Vec<usize> = scored.iter().map(|&w| truth[w]).collect();
    let sp: Vec<usize> = scored.iter().map(|&w| pred[w]).collect();
    let sc: Vec<f64> = scored.iter().map(|&w| confidence[w]).collect();
    let sg: Vec<usize> = scored.iter().map(|&w| windows[w].0).collect();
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
    for t in &data.trials {
        let s = t.source.display().to_string();
        if model.holds_training_recordings(&t.source)
            && !notes.iter().any(|n: &String| n.contains(&s))
        {
            notes.push(format!(
                "{s} is one of the model's training recordings: these figures are in-sample"
            ));
        }
    }
    for n in &notes {
        outln!("note: {n}");
    }
    outln!(
        "{} windows scored, {} trials: window accuracy {:.1} %, trial (majority vote) {:.1} %",
        scores.windows,
        scores.trials,
        100.0 * scores.accuracy_window,
        100.0 * scores.accuracy_trial_vote
    );
    outln!(
        "LibEMG metrics (reject below {reject_below}): CA {:.1} %, AER {}, INS {:.3}, rejection {:.1} %",
        100.0 * metrics.ca,
        metrics
            .aer
            .map(|v| format!("{:.1} %", 100.0 * v))
            .unwrap_or_else(|| "— (no rest class)".into()),
        metrics.ins,
        100.0 * metrics.rejection_rate
    );
    outln!(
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
    outln!(
        "F1 per class (accepted decisions): {}",
        model
            .classes
            .iter()
            .zip(&metrics.f1)
            .map(|(c, f)| format!("{c} {f:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(p) = &a.predictions {
        let mut w = csv::Writer::from_path(p)
            .map_err(|e| Error::source(format!("writing {}", p.display()), e))?;
        let err = |e: csv::Error| Error::source(format!("writing {}", p.display()), e);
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
        for (i, &(ti, start)) in windows.iter().enumerate() {
            let t = &data.trials[ti];
            w.write_record([
                t.subject.as_str(),
                &t.trial.to_string(),
                t.label.as_str(),
                &start.to_string(),
                model.classes[pred[i]].as_str(),
                &format!("{:.6}", confidence[i]),
                if labelled[i] { "false" } else { "true" },
            ])
            .map_err(err)?;
        }
        w.flush().map_err(|e| Error::io(p, e))?;
    }
    if let Some(p) = &a.plot {
        super::figures::confusion::confusion_svg(
            p,
            &model.classes,
            &scores.confusion,
            &format!(
                "{} · {} · evaluation of {} · adaptation {adapt}",
                super::figures::subjects_phrase(&data.subjects()),
                super::figures::file_names(&a.data),
                super::figures::file_name(&a.model),
            ),
        )?;
    }
    if let Some(p) = &a.report {
        super::train::write_json(
            p,
            &EvalReport {
                model: model_named,
                data: data_named,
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

/// A model's new session: the recordings (read as the run's `[io]` says), checked against the
/// model, and their calibrations (the model's only one for a subject it does not hold, as
/// offline commands do).
pub(super) fn open_session(
    model: &Model,
    paths: &[PathBuf],
    run_cfg: &crate::config::Config,
    calibration: CalibrationSource,
    subject: Option<&str>,
) -> Result<(Dataset, Calibrations)> {
    let mut data = Dataset::load_all(paths, Some(model.fs_hz), &run_cfg.io).map_err(|e| {
        if matches!(e, Error::Rate { .. }) {
            Error::source(format!("the model was trained at {} Hz", model.fs_hz), e)
        } else {
            e
        }
    })?;
    model.check_fits(&data, &paths_of(paths))?;
    crate::signal::filter::apply(&mut data, &model.signal.filters())?;
    let cals = Calibrations::resolve(
        model,
        calibration,
        subject,
        Some(&data),
        UnknownSubject::UseOnly,
    )?;
    Ok((data, cals))
}

/// The recordings' paths, for messages.
pub(super) fn paths_of(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
