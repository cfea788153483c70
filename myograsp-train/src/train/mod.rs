//! Training: feature table → grouped grid search → grouped cross-validation at the chosen
//! point → final fit on everything → [`Model`] (an LDA skips the search: [`lda`]). The solver, the search, its folds and
//! checkpoints, and the labelled refit live here; what a model does once trained lives in
//! [`crate::model`].

pub mod adapt;
pub mod checkpoint;
pub mod coarse_to_fine;
pub mod fit;
pub mod folds;
pub mod grid;
pub mod lda;
mod prepared;
pub mod search;
pub mod smo;

pub use adapt::KeepTraining;
pub use grid::{GridConfig, GridPreset};
pub use prepared::{Prepared, TrainSettings};

use std::collections::BTreeMap;
use std::time::Instant;

use fit::{fit_classifier, fit_on, fit_sigmoids, FitSpec};
use folds::Folds;
use grid::select_best;
use search::{cross_validate, CvProblem, SearchBudget};

use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::metrics::{score, Metrics};
use crate::model::classifier::{BackEnd, Classifier};
use crate::model::file::{
    Model, SolverSettings, SubjectCalibration, TrainingWindows, MODEL_FORMAT, MODEL_VERSION,
};
use crate::model::report::{CvReport, GridPoint, GridReport, LosoReport, TrainReport};
use crate::model::svm::FitParams;
use crate::model::ClassifierKind;

/// What training reports while it runs; the command line draws it as a progress bar.
pub trait Progress: Send + Sync {
    /// A phase begins: `what` (e.g. `grid search`), `total` steps of `unit` (0 when unknown).
    fn begin(&self, what: &str, total: u64, unit: &str);
    /// `done` steps of the phase are complete; `note` says who leads, when anyone does.
    fn update(&self, done: u64, note: Option<String>);
    /// The phase is over.
    fn end(&self);
}

/// Where training reports its progress (nowhere by default).
#[derive(Clone, Default)]
pub struct ProgressSink(Option<std::sync::Arc<dyn Progress>>);

impl ProgressSink {
    /// Reports to `p`.
    pub fn to(p: std::sync::Arc<dyn Progress>) -> Self {
        ProgressSink(Some(p))
    }

    fn begin(&self, what: &str, total: u64, unit: &str) {
        if let Some(p) = &self.0 {
            p.begin(what, total, unit);
        }
    }

    fn update(&self, done: u64, note: impl FnOnce() -> Option<String>) {
        if let Some(p) = &self.0 {
            p.update(done, note());
        }
    }

    fn end(&self) {
        if let Some(p) = &self.0 {
            p.end();
        }
    }
}

impl std::fmt::Debug for ProgressSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "ProgressSink(reporting)"
        } else {
            "ProgressSink(none)"
        })
    }
}

/// Training switches that are not part of the model's configuration.
#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Also run leave-one-subject-out evaluation (needs two subjects or more).
    pub loso: bool,
    /// Where to report progress.
    pub progress: ProgressSink,
    /// Save the searches' progress here and resume from it (see [`checkpoint`]).
    pub checkpoint: Option<std::path::PathBuf>,
}

/// Trains a model on `data` (all of it: select a subject beforehand for a per-subject model).
pub fn train(
    data: &Dataset,
    settings: impl Into<TrainSettings>,
    opts: &TrainOptions,
) -> Result<Model> {
    let t0 = Instant::now();
    let mut resolved: TrainSettings = settings.into();
    // Checked here as well as at load: a caller may have changed a field since (`--grid`).
    resolved.check()?;
    // The filters run on whole trials from their first sample, as a stream runs them on a
    // segment, before anything else sees the samples.
    let filtered = crate::signal::filter::filtered(data, &resolved.signal.filters())?;
    let data = &*filtered;
    // The offset decision is made once, on the training data, and stored with the model,
    // so that a session calibration later conditions new data the same way.
    resolved.signal.remove_offset = Some(crate::signal::resolve_offset(&resolved.signal, data));
    let cfg = &resolved;
    let prep = Prepared::new(data, cfg.clone())?;
    let classes = data.classes.len();
    let x = prep.table.values.view();
    let problem = CvProblem {
        x,
        y: &prep.y,
        classes,
        matrix_rows: prep.matrix_rows,
        preprocess: &cfg.model,
    };
    let grid = &cfg.grid;
    let eval_folds = Folds::grouped_stratified(&prep.group, &prep.y, grid.eval_folds, grid.seed)?;
    let fitted = match cfg.classifier.kind {
        ClassifierKind::Svm => train_svm(&problem, &prep, cfg, &eval_folds, opts)?,
        ClassifierKind::Lda => {
            let bar = &opts.progress;
            bar.begin("cross-validation", grid.eval_folds as u64, "folds");
            let shrinkage = cfg.classifier.shrinkage;
            let (pred, fold_accuracy, seconds) =
                lda::cross_validate_lda(&prep, &eval_folds, &cfg.model, classes, shrinkage)?;
            bar.update(grid.eval_folds as u64, || None);
            bar.end();
            let x = prep.table.values.view();
            let mut classifier = lda::fit_lda_classifier(
                x,
                &prep.y,
                prep.matrix_rows,
                &cfg.model,
                classes,
                shrinkage,
            )?;
            if let BackEnd::Lda(model) = &mut classifier.back {
                cfg.classifier.apply_adaptation_weights(model);
            }
            Fitted {
                classifier,
                predictions: pred,
                fold_accuracy,
                cv_seconds: seconds,
                grid: None,
                kept: None,
            }
        }
    };
    let metrics = score(&prep.y, &fitted.predictions, &prep.group, classes);

    // Leave-one-subject-out, on request.
    let subjects = data.subjects();
    let loso = if opts.loso {
        if subjects.len() < 2 {
            return Err(Error::data(
                "leave-one-subject-out",
                "needs at least two subjects in the data",
            ));
        }
        let best = fitted.grid.as_ref().map(|g| g.best.clone());
        Some(leave_one_subject_out(
            data,
            &prep,
            classes,
            |train| match &best {
                Some(point) => {
                    fit_classifier(&prep, &cfg.model, Some(train), classes, point, grid.eps)
                }
                None => lda::fit_lda_on_rows(
                    &prep,
                    train,
                    &cfg.model,
                    classes,
                    cfg.classifier.shrinkage,
                ),
            },
        )?)
    } else {
        None
    };
    let classifier = fitted.classifier;

    let report = TrainReport {
        classes: data.classes.clone(),
        subjects: subjects.clone(),
        sources: {
            let mut v: Vec<String> = Vec::new();
            for t in &data.trials {
                // The file itself, whatever path named it, so `eval` can recognise it.
                let file = t.source.canonicalize().unwrap_or_else(|_| t.source.clone());
                let s = file.display().to_string();
                if !v.contains(&s) {
                    v.push(s);
                }
            }
            v
        },
        windows: prep.y.len(),
        trials: data.trials.len(),
        feature_dim: prep.table.values.ncols(),
        reduced_dim: classifier.preprocess.output_len(),
        grid: fitted.grid,
        cv: CvReport {
            folds: grid.eval_folds,
            metrics,
            fold_accuracy: fitted.fold_accuracy,
            seconds: fitted.cv_seconds,
        },
        loso,
        support_vectors: classifier.svm().map_or(0, |s| s.support_count()),
        seconds: t0.elapsed().as_secs_f64(),
    };
    let model = Model {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        created_by: format!("myograsp {}", env!("CARGO_PKG_VERSION")),
        classes: data.classes.clone(),
        fs_hz: data.fs,
        channels: data.channels,
        windowing: prep.table.windowing,
        signal: cfg.signal.clone(),
        features: cfg.features.clone(),
        preprocess: cfg.model.clone(),
        classifier_settings: cfg.classifier.clone(),
        solver: SolverSettings {
            eps: grid.eps,
            seed: grid.seed,
        },
        calibrations: prep
            .table
            .calibrations
            .iter()
            .map(|(s, c)| SubjectCalibration {
                subject: s.clone(),
                calibration: c.clone(),
            })
            .collect(),
        classifier,
        training_windows: fitted.kept,
        report: Some(report),
        adaptation: None,
    };
    model.validate()?;
    Ok(model)
}

/// What fitting one kind of classifier gave training.
struct Fitted {
    classifier: Classifier,
    /// Held-out prediction of every window.
    predictions: Vec<usize>,
    fold_accuracy: Vec<f64>,
    cv_seconds: f64,
    grid: Option<GridReport>,
    kept: Option<TrainingWindows>,
}

/// The SVM: the search, cross-validated figures at its point, the final fit with its pair
/// sigmoids, and the windows it keeps for refits.
fn train_svm(
    problem: &CvProblem<'_>,
    prep: &Prepared,
    cfg: &TrainSettings,
    eval_folds: &Folds,
    opts: &TrainOptions,
) -> Result<Fitted> {
    let grid = &cfg.grid;
    let classes = problem.classes;
    let (log2_c, log2_gamma) = grid.axes()?;

    // 1. The search.
    let folds = Folds::grouped_stratified(&prep.group, &prep.y, grid.folds, grid.seed)?;
    let search = search(problem, &folds, grid, &log2_c, &log2_gamma, opts)?;
    let best = select_best(&search.points)
        .cloned()
        .ok_or_else(|| Error::data("grid search", "no grid points"))?;

    // 2. Cross-validated figures at the chosen point, with the evaluation folds.
    let bar = &opts.progress;
    bar.begin("cross-validation", grid.eval_folds as u64, "folds");
    let cv = cross_validate(
        problem,
        eval_folds,
        &[best.log2_c],
        &[best.log2_gamma],
        grid.eps,
        opts.checkpoint.as_deref(),
        &mut |d, _, _| bar.update(d as u64, || None),
    )?;
    bar.end();
    let pred: Vec<usize> = cv.predictions[0].iter().map(|&p| p as usize).collect();

    // 3. The final model on every window, its pair sigmoids, and the windows it keeps.
    let x_all = prep.table.values.view();
    let spec = FitSpec {
        matrix_rows: prep.matrix_rows,
        preprocess: &cfg.model,
        classes,
        svm: FitParams {
            c: best.c,
            gamma: best.gamma,
            eps: grid.eps,
        },
    };
    let (mut classifier, sv_rows) = fit_on(x_all, &prep.y, &spec)?;
    // The pair sigmoids from the evaluation's held-out decision values (every window's from
    // a model that did not see its trial, as libsvm's internal cross-validation does), or by
    // their own 5-fold cross-validation where the evaluation came from a checkpoint without
    // them.
    let pairs: Vec<(usize, usize)> = classifier
        .svm()
        .map(|s| s.machines.iter().map(|m| (m.pos, m.neg)).collect())
        .unwrap_or_default();
    let sigmoids = match cv
        .decisions
        .as_deref()
        .and_then(|d| fit::sigmoids_from_decisions(&prep.y, d, &pairs))
    {
        Some(s) => s,
        None => fit_sigmoids(x_all, &prep.y, &prep.group, &spec, grid.seed)?,
    };
    if let BackEnd::Svm { probability, .. } = &mut classifier.back {
        *probability = Some(sigmoids);
    }
    let kept = TrainingWindows::from_rows(x_all, &prep.y, &sv_rows);
    Ok(Fitted {
        classifier,
        predictions: pred,
        fold_accuracy: cv.points[0].fold_accuracy.clone(),
        cv_seconds: cv.seconds,
        grid: Some(GridReport {
            preset: format!("{:?}", grid.preset).to_lowercase(),
            points: search.points.len(),
            folds: grid.folds,
            seed: grid.seed,
            seconds: search.seconds,
            best,
            unconverged: search.unconverged,
            table: search.points,
            stages: search.stages,
            screening: search.screening,
        }),
        kept: Some(kept),
    })
}

/// What the search stage of training found.
struct Searched {
    points: Vec<GridPoint>,
    screening: Vec<GridPoint>,
    stages: Vec<crate::model::report::SearchStage>,
    unconverged: usize,
    seconds: f64,
}

/// Runs the configured search: coarse to fine on a budget (`fast`), or every point of the
/// grid to the tolerance (the other presets).
fn search(
    problem: &CvProblem<'_>,
    folds: &Folds,
    grid: &GridConfig,
    log2_c: &[f64],
    log2_gamma: &[f64],
    opts: &TrainOptions,
) -> Result<Searched> {
    if grid.preset == GridPreset::Fast {
        let bar = &opts.progress;
        bar.begin("coarse-to-fine search", 0, "point×folds");
        let out = coarse_to_fine::search(
            problem,
            folds,
            log2_c,
            log2_gamma,
            grid.eps,
            SearchBudget {
                iterations_per_sample: Some(grid.iterations_per_sample),
                window_stride: 1,
            },
            grid.coarse_window_stride,
            opts.checkpoint.as_deref(),
            &mut |done, best| {
                bar.update(done as u64, || {
                    best.map(|b| {
                        format!(
                            " · leader C=2^{:.1} γ=2^{:.1}, {:.1} %",
                            b.log2_c,
                            b.log2_gamma,
                            100.0 * b.cv_accuracy
                        )
                    })
                })
            },
        )?;
        bar.end();
        return Ok(Searched {
            points: out.points,
            screening: out.screening,
            stages: out.stages,
            unconverged: out.unconverged,
            seconds: out.seconds,
        });
    }
    let points = log2_c.len() * log2_gamma.len();
    let bar = &opts.progress;
    bar.begin("grid search", (points * grid.folds) as u64, "point×folds");
    let out = cross_validate(
        problem,
        folds,
        log2_c,
        log2_gamma,
        grid.eps,
        opts.checkpoint.as_deref(),
        &mut |done, _total, best| {
            // The leader's mean is over the folds completed so far, so it may fall as
            // folds are added: the message says over how many.
            bar.update(done as u64, || {
                best.map(|b| {
                    format!(
                        " · leader over {} of {} folds: C=2^{:.1} γ=2^{:.1}, {:.1} %",
                        (done / points.max(1)).max(1),
                        grid.folds,
                        b.log2_c,
                        b.log2_gamma,
                        100.0 * b.cv_accuracy
                    )
                })
            })
        },
    )?;
    bar.end();
    Ok(Searched {
        points: out.points,
        screening: Vec::new(),
        stages: Vec::new(),
        unconverged: out.unconverged,
        seconds: out.seconds,
    })
}

fn leave_one_subject_out(
    data: &Dataset,
    prep: &Prepared,
    classes: usize,
    fit: impl Fn(&[usize]) -> Result<Classifier>,
) -> Result<LosoReport> {
    let mut subjects = BTreeMap::new();
    for s in data.subjects() {
        let of = |w: &usize| data.trials[prep.table.windows[*w].trial_index].subject == s;
        let (test, train): (Vec<usize>, Vec<usize>) = (0..prep.y.len()).partition(of);
        let clf = fit(&train)?;
        let pred = clf
            .compile()
            .predict_rows(prep.table.values.select(ndarray::Axis(0), &test).view());
        let truth: Vec<usize> = test.iter().map(|&w| prep.y[w]).collect();
        let group: Vec<usize> = test.iter().map(|&w| prep.group[w]).collect();
        subjects.insert(s, score(&truth, &pred, &group, classes));
    }
    let mean =
        |f: fn(&Metrics) -> f64| subjects.values().map(f).sum::<f64>() / subjects.len() as f64;
    Ok(LosoReport {
        mean_accuracy_window: mean(|m| m.accuracy_window),
        mean_accuracy_trial_vote: mean(|m| m.accuracy_trial_vote),
        subjects,
    })
}
