//! Training: feature table → grouped grid search → grouped cross-validation at the chosen
//! point → final fit on everything → [`Model`].

use std::collections::BTreeMap;
use std::time::Instant;

use super::classifier::Classifier;
use super::file::{Model, SubjectCalibration, TrainingWindows, MODEL_FORMAT, MODEL_VERSION};
use super::folds::Folds;
use super::metrics::{score, Metrics};
use super::pca::ReductionKind;
use super::preprocess::Preprocessor;
use super::probability::{fit_sigmoid, PairSigmoids};
use super::report::{CvReport, GridReport, LosoReport, TrainReport};
use super::search::{cross_validate, select_best, CvProblem, GridPoint, GridPreset};
use super::svm::{FitParams, SvmModel};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::features::{FeatureSet, FeatureTable};
use crate::io::Dataset;

/// Training switches that are not part of the model's configuration.
#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Also run leave-one-subject-out evaluation (needs two subjects or more).
    pub loso: bool,
    /// Draw a progress bar on stderr.
    pub progress: bool,
    /// Save the searches' progress here and resume from it (see [`super::checkpoint`]).
    pub checkpoint: Option<std::path::PathBuf>,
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
    pub fn new(data: &Dataset, cfg: &Config) -> Result<Self> {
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

/// Trains a model on `data` (all of it: select a subject beforehand for a per-subject model).
pub fn train(data: &Dataset, cfg: &Config, opts: &TrainOptions) -> Result<Model> {
    let t0 = Instant::now();
    // Checked here as well as at load: a caller may have changed a field since (`--grid`).
    cfg.check()?;
    // The offset decision is made once, on the training data, and stored with the model,
    // so that a session calibration later conditions new data the same way.
    let mut resolved = cfg.clone();
    resolved.signal.remove_offset = Some(crate::signal::resolve_offset(&cfg.signal, data));
    let cfg = &resolved;
    let prep = Prepared::new(data, cfg)?;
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
    let (log2_c, log2_gamma) = grid.axes()?;

    // 1. Grid search.
    let folds = Folds::grouped_stratified(&prep.group, &prep.y, grid.folds, grid.seed)?;
    let bar = progress_bar(
        opts.progress,
        (log2_c.len() * log2_gamma.len() * grid.folds) as u64,
        "grid search",
    );
    let search = cross_validate(
        &problem,
        &folds,
        &log2_c,
        &log2_gamma,
        grid.eps,
        opts.checkpoint.as_deref(),
        &mut |done, _total, best| {
            bar.set_position(done as u64);
            if let Some(b) = best {
                bar.set_message(format!(
                    "best so far C=2^{:.1} γ=2^{:.1} acc {:.1} %",
                    b.log2_c,
                    b.log2_gamma,
                    100.0 * b.cv_accuracy
                ));
            }
        },
    )?;
    bar.finish_and_clear();
    let best = select_best(&search.points)
        .cloned()
        .ok_or_else(|| Error::data("grid search", "no grid points"))?;

    // 2. Cross-validated figures at the chosen point, with the evaluation folds.
    let eval_folds = Folds::grouped_stratified(&prep.group, &prep.y, grid.eval_folds, grid.seed)?;
    let bar = progress_bar(opts.progress, grid.eval_folds as u64, "cross-validation");
    let cv = cross_validate(
        &problem,
        &eval_folds,
        &[best.log2_c],
        &[best.log2_gamma],
        grid.eps,
        opts.checkpoint.as_deref(),
        &mut |d, _, _| bar.set_position(d as u64),
    )?;
    bar.finish_and_clear();
    let pred: Vec<usize> = cv.predictions[0].iter().map(|&p| p as usize).collect();
    let metrics = score(&prep.y, &pred, &prep.group, classes);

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
    classifier.probability = Some(fit_sigmoids(x_all, &prep.y, &prep.group, &spec, grid.seed)?);
    let kept = TrainingWindows::from_rows(x_all, &prep.y, &sv_rows);

    // 4. Leave-one-subject-out, on request.
    let subjects = data.subjects();
    let loso = if opts.loso {
        if subjects.len() < 2 {
            return Err(Error::data(
                "leave-one-subject-out",
                "needs at least two subjects in the data",
            ));
        }
        Some(leave_one_subject_out(data, &prep, cfg, classes, &best)?)
    } else {
        None
    };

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
        grid: GridReport {
            preset: format!("{:?}", grid.preset).to_lowercase(),
            points: search.points.len(),
            folds: grid.folds,
            seed: grid.seed,
            seconds: search.seconds,
            best: best.clone(),
            unconverged: search.unconverged,
            table: search.points,
        },
        cv: CvReport {
            folds: grid.eval_folds,
            metrics,
            fold_accuracy: cv.points[0].fold_accuracy.clone(),
            seconds: cv.seconds,
        },
        loso,
        support_vectors: classifier.svm.support_count(),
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
        config: cfg.clone(),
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
        training_windows: Some(kept),
        report: Some(report),
        adaptation: None,
    };
    model.validate()?;
    Ok(model)
}

/// Fits scaler, reduction and SVM at `point` on the windows in `rows` (all when `None`).
fn fit_classifier(
    prep: &Prepared,
    pre_cfg: &super::preprocess::PreprocessConfig,
    rows: Option<&[usize]>,
    classes: usize,
    point: &GridPoint,
    eps: f64,
) -> Result<Classifier> {
    let all: Vec<usize>;
    let rows = match rows {
        Some(r) => r,
        None => {
            all = (0..prep.y.len()).collect();
            &all
        }
    };
    let x = prep.table.values.select(ndarray::Axis(0), rows);
    let y: Vec<usize> = rows.iter().map(|&w| prep.y[w]).collect();
    let spec = FitSpec {
        matrix_rows: prep.matrix_rows,
        preprocess: pre_cfg,
        classes,
        svm: FitParams {
            c: point.c,
            gamma: point.gamma,
            eps,
        },
    };
    fit_on(x.view(), &y, &spec).map(|(c, _)| c)
}

/// How to fit a classifier: the front end's settings, the class count and the SVM point.
#[derive(Clone, Copy, Debug)]
pub struct FitSpec<'a> {
    /// Rows of the feature matrix (wavelets) for `wavelet` PCA; 1 otherwise.
    pub matrix_rows: usize,
    /// Scaling and reduction settings.
    pub preprocess: &'a super::preprocess::PreprocessConfig,
    /// Number of classes.
    pub classes: usize,
    /// C, γ and the solver tolerance.
    pub svm: FitParams,
}

/// Fits scaler, reduction and SVM on raw feature rows `x` with classes `y`; also returns
/// the rows of `x` that became support vectors.
pub fn fit_on(
    x: ndarray::ArrayView2<'_, f64>,
    y: &[usize],
    spec: &FitSpec<'_>,
) -> Result<(Classifier, Vec<usize>)> {
    let preprocess = Preprocessor::fit(x, spec.matrix_rows, spec.preprocess)?;
    let z = preprocess.transform(x);
    let (svm, sv_rows) = SvmModel::fit_with_rows(z.view(), y, spec.classes, spec.svm)?;
    Ok((
        Classifier {
            preprocess,
            svm,
            probability: None,
        },
        sv_rows,
    ))
}

/// Folds for fitting the pair sigmoids: 5, grouped by trial where every class has 5 trials
/// or more, else by window.
const SIGMOID_FOLDS: usize = 5;

/// Platt sigmoids for a classifier fitted as `spec` on `x`, `y`: every window's decision
/// values come from a model that did not see its trial (`group`; its window, where a class
/// has too few trials for grouped folds), as libsvm does with its internal cross-validation.
pub fn fit_sigmoids(
    x: ndarray::ArrayView2<'_, f64>,
    y: &[usize],
    group: &[usize],
    spec: &FitSpec<'_>,
    seed: u64,
) -> Result<PairSigmoids> {
    let classes = spec.classes;
    let trials_per_class = (0..classes)
        .map(|k| {
            let mut g: Vec<usize> = (0..y.len())
                .filter(|&w| y[w] == k)
                .map(|w| group[w])
                .collect();
            g.sort_unstable();
            g.dedup();
            g.len()
        })
        .min()
        .unwrap_or(0);
    let by_window: Vec<usize> = (0..y.len()).collect();
    let groups = if trials_per_class >= SIGMOID_FOLDS {
        group
    } else {
        &by_window
    };
    let folds = Folds::grouped_stratified(groups, y, SIGMOID_FOLDS, seed)?;
    let pairs = super::svm::class_pairs(classes);
    let mut dec = vec![Vec::new(); pairs.len()];
    let mut pos = vec![Vec::new(); pairs.len()];
    for f in 0..folds.k() {
        let (train, val) = folds.split(f);
        if val.is_empty() {
            continue;
        }
        let xt = x.select(ndarray::Axis(0), &train);
        let yt: Vec<usize> = train.iter().map(|&w| y[w]).collect();
        let (clf, _) = fit_on(xt.view(), &yt, spec)?;
        let mut scratch = clf.svm.scratch();
        let mut reduced = vec![0.0; clf.preprocess.output_len()];
        let mut buf = vec![0.0; x.ncols()];
        let machine_pairs: Vec<(usize, usize)> =
            clf.svm.machines.iter().map(|m| (m.pos, m.neg)).collect();
        for &w in &val {
            buf.iter_mut().zip(x.row(w)).for_each(|(b, v)| *b = *v);
            clf.predict_features(&mut buf, &mut reduced, &mut scratch);
            for (m, (&(a, b), &d)) in machine_pairs.iter().zip(&scratch.decisions).enumerate() {
                if y[w] == a || y[w] == b {
                    dec[m].push(d);
                    pos[m].push(y[w] == a);
                }
            }
        }
    }
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (d, p) in dec.iter().zip(&pos) {
        let (pa, pb) = fit_sigmoid(d, p);
        a.push(pa);
        b.push(pb);
    }
    Ok(PairSigmoids { a, b })
}

fn leave_one_subject_out(
    data: &Dataset,
    prep: &Prepared,
    cfg: &Config,
    classes: usize,
    point: &GridPoint,
) -> Result<LosoReport> {
    let mut subjects = BTreeMap::new();
    for s in data.subjects() {
        let of = |w: &usize| data.trials[prep.table.windows[*w].trial_index].subject == s;
        let (test, train): (Vec<usize>, Vec<usize>) = (0..prep.y.len()).partition(of);
        let clf = fit_classifier(prep, &cfg.model, Some(&train), classes, point, cfg.grid.eps)?;
        let pred = clf.predict_rows(prep.table.values.select(ndarray::Axis(0), &test).view());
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

fn progress_bar(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{what} {{bar:30}} {{pos}}/{{len}} point×folds · {{msg}} · {{elapsed_precise}} elapsed, ~{{eta}} left"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Whether a preset name is the paper's (used by the CLI's `--grid`).
pub fn parse_preset(name: &str) -> Result<GridPreset> {
    match name {
        "paper" => Ok(GridPreset::Paper),
        "libsvm" => Ok(GridPreset::Libsvm),
        "custom" => Ok(GridPreset::Custom),
        other => Err(Error::config(
            "grid.preset",
            format!("unknown grid `{other}`: paper, libsvm or custom"),
        )),
    }
}
