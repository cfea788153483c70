//! `myograsp adapt`: refit a wearer's model on the first repetitions of a new session (the
//! minute of recalibration after donning) and write it for streaming.

use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::features::FeatureTable;
use crate::model::Model;
use crate::train::adapt::{adapt_labelled, labelled_windows, LabelledSession};
use crate::train::KeepTraining;

/// Arguments of `myograsp adapt`.
#[derive(Debug, Args)]
pub struct AdaptArgs {
    /// The wearer's model.
    #[arg(long)]
    pub model: PathBuf,
    /// The new session's labelled recording.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Repetitions of each class to use (the first ones of the session).
    #[arg(long, default_value_t = 1)]
    pub reps: usize,
    /// Calibration of the new windows: the model's (default) or derived from the session.
    #[arg(long, value_enum, default_value = "model")]
    pub calibration: super::choices::CalibrationArg,
    /// Which of the model's calibrations to use (for a model of several subjects).
    #[arg(long)]
    pub subject: Option<String>,
    /// Keep the model's training windows beside the session's: auto, always, never.
    #[arg(long, value_enum, default_value = "auto")]
    pub keep_training: super::choices::KeepArg,
    /// Where to write the adapted model.
    #[arg(long)]
    pub out: PathBuf,
    /// TOML whose `[io]` section (recording layout) applies to the session's files.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs `myograsp adapt`.
pub fn run(a: AdaptArgs) -> Result<()> {
    let mut ins: Vec<&std::path::Path> = a.data.iter().map(PathBuf::as_path).collect();
    ins.push(&a.model);
    ins.extend(a.config.as_deref());
    super::args::refuse_overwrite(&ins, &[("--out", &a.out)])?;
    let keep = KeepTraining::from(a.keep_training);
    if !(1..=1000).contains(&a.reps) {
        return Err(Error::config(
            "--reps",
            "takes a repetition count from 1 to 1000",
        ));
    }
    let model = Model::load(&a.model)?;
    let run_cfg = crate::config::Config::load_or_default(a.config.as_deref())?;
    let (data, cals) = super::eval::open_session(
        &model,
        &a.data,
        &run_cfg,
        a.calibration.into(),
        a.subject.as_deref(),
    )?;
    let [r] = cals.resolved() else {
        return Err(Error::data(
            "adapt",
            "the session holds several subjects; adapt one wearer at a time",
        ));
    };
    let (subject, cal, from) = (&r.subject, &r.calibration, &r.origin);
    let pairs = vec![(subject.clone(), cal.clone())];
    let table = FeatureTable::compute_with(&data, &model.signal, &model.features, &pairs)?;
    let mask = labelled_windows(&data, &table, a.reps);
    let session = LabelledSession {
        data: &data,
        table: &table,
        labelled: &mask,
        calibration: cal,
        subject,
        repetitions: a.reps,
    };
    let adapted = adapt_labelled(&model, &session, keep)?;
    adapted.save(&a.out)?;
    if let Some(r) = &adapted.adaptation {
        outln!(
            "{subject}: calibration {from}; {} labelled windows ({} repetition(s) per class), stored model {:.1} % right on them; {} training windows kept; {} support vectors; model {}",
            r.labelled_windows,
            r.repetitions,
            100.0 * r.stored_accuracy_on_labelled,
            r.kept_training_windows,
            adapted.classifier.svm().map_or(0, |s| s.support_count()),
            a.out.display()
        );
    }
    Ok(())
}
