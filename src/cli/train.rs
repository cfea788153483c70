//! `myograsp train`: grid search, cross-validation, model file and report.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::error::{Error, Result};
use crate::model::report::{MeanFigures, PerSubjectReport, TrainReport};
use crate::train::{train, GridPreset, Progress, ProgressSink, TrainOptions};

/// Arguments of `myograsp train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Recordings and configuration.
    #[command(flatten)]
    pub input: super::args::DataArgs,
    /// Where to write the model (a directory with --per-subject).
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write the report as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Train on this subject only (e.g. `female_1`): a prosthesis is fitted to its wearer.
    #[arg(long, conflicts_with = "per_subject")]
    pub subject: Option<String>,
    /// Train and report every subject separately, one model per subject in --out.
    #[arg(long)]
    pub per_subject: bool,
    /// Also evaluate leave-one-subject-out (pooled training only).
    #[arg(long)]
    pub loso: bool,
    /// Grid preset, overriding the configuration's `[grid] preset`.
    #[arg(long, value_enum)]
    pub grid: Option<super::choices::GridArg>,
    /// Draw the (10-fold CV) confusion matrix as SVG (with --per-subject: one per subject,
    /// `<stem>_<subject>.svg` beside it).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Save the search's progress to this file after every (fold, γ), and resume from it:
    /// a stopped search started again with the same file, data and settings continues
    /// where it was, with the same results.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
}

/// Runs `myograsp train`.
pub fn run(a: TrainArgs) -> Result<()> {
    let t0 = Instant::now();
    // Checked before the search, so a bad path does not cost its minutes.
    let mut outs = vec![("--out", a.out.as_path())];
    outs.extend(a.report.as_deref().map(|p| ("--report", p)));
    outs.extend(a.plot.as_deref().map(|p| ("--plot", p)));
    super::args::refuse_overwrite(&a.input.inputs(), &outs)?;
    // Every output's directory must exist before the search, not after it.
    for (flag, p) in &outs {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        // With --per-subject, --out is a directory that training creates.
        let created = *flag == "--out" && a.per_subject;
        if !(created || dir.is_dir()) {
            return Err(Error::config(
                *flag,
                format!(
                    "{}: the directory {} does not exist",
                    p.display(),
                    dir.display()
                ),
            ));
        }
    }
    let mut cfg = a.input.config()?;
    if let Some(g) = a.grid {
        cfg.grid.preset = GridPreset::from(g);
    }
    let data = a.input.load(&cfg)?;
    let opts = TrainOptions {
        loso: a.loso,
        progress: if std::io::stderr().is_terminal() {
            ProgressSink::to(std::sync::Arc::new(Bar::default()))
        } else {
            ProgressSink::default()
        },
        checkpoint: a.checkpoint.clone(),
    };
    if a.per_subject {
        if a.loso {
            return Err(Error::config(
                "--loso",
                "leave-one-subject-out is for pooled training, not --per-subject",
            ));
        }
        std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;
        let mut subjects = BTreeMap::new();
        for s in data.subjects() {
            eprintln!("training {s}");
            let model = train(&data.subject(&s)?, &cfg, &opts)?;
            let path = a.out.join(format!("{s}.json"));
            model.save(&path)?;
            let report = model
                .report
                .clone()
                .ok_or_else(|| Error::data("train", "no report"))?;
            print_summary(&s, &report, &path);
            if let Some(p) = &a.plot {
                let stem = p
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("confusion");
                let one = p.with_file_name(format!("{stem}_{s}.svg"));
                super::figures::confusion::confusion_svg(
                    &one,
                    &report.classes,
                    &report.cv.metrics.confusion,
                    &format!(
                        "subject {s} · {} · {}-fold grouped cross-validation",
                        super::figures::file_names(&a.input.data),
                        report.cv.folds
                    ),
                )?;
                outln!("  confusion matrix: {}", one.display());
            }
            subjects.insert(s, report);
        }
        let n = subjects.len() as f64;
        let report = PerSubjectReport {
            classes: data.classes.clone(),
            mean: MeanFigures {
                accuracy_window: subjects
                    .values()
                    .map(|r| r.cv.metrics.accuracy_window)
                    .sum::<f64>()
                    / n,
                accuracy_trial_vote: subjects
                    .values()
                    .map(|r| r.cv.metrics.accuracy_trial_vote)
                    .sum::<f64>()
                    / n,
            },
            subjects,
            seconds: t0.elapsed().as_secs_f64(),
        };
        outln!(
            "mean over {} subjects: window {:.1} %, trial (vote) {:.1} %",
            report.subjects.len(),
            100.0 * report.mean.accuracy_window,
            100.0 * report.mean.accuracy_trial_vote
        );
        if let Some(p) = &a.report {
            write_json(p, &named(&a.input.data, &report)?)?;
        }
        return Ok(());
    }
    let data = match &a.subject {
        Some(s) => data.subject(s)?,
        None => data,
    };
    let model = train(&data, &cfg, &opts)?;
    model.save(&a.out)?;
    let report = model
        .report
        .as_ref()
        .ok_or_else(|| Error::data("train", "no report"))?;
    let scope = match &a.subject {
        Some(s) => s.clone(),
        None if report.subjects.len() == 1 => report.subjects[0].clone(),
        None => format!("pooled ({} subjects)", report.subjects.len()),
    };
    print_summary(&scope, report, &a.out);
    print_confusion(
        &report.classes,
        &report.cv.metrics.confusion,
        &report.cv.metrics.recall,
    );
    if let Some(l) = &report.loso {
        outln!("leave-one-subject-out:");
        for (s, m) in &l.subjects {
            outln!(
                "  {s:<12} window {:5.1} %  trial {:5.1} %",
                100.0 * m.accuracy_window,
                100.0 * m.accuracy_trial_vote
            );
        }
        outln!(
            "  {:<12} window {:5.1} %  trial {:5.1} %",
            "mean",
            100.0 * l.mean_accuracy_window,
            100.0 * l.mean_accuracy_trial_vote
        );
    }
    if let Some(p) = &a.report {
        write_json(p, &named(&a.input.data, report)?)?;
    }
    if let Some(p) = &a.plot {
        super::figures::confusion::confusion_svg(
            p,
            &report.classes,
            &report.cv.metrics.confusion,
            &format!(
                "{} · {} · {}-fold grouped cross-validation",
                super::figures::subjects_phrase(&data.subjects()),
                super::figures::file_names(&a.input.data),
                report.cv.folds
            ),
        )?;
    }
    Ok(())
}

fn print_summary(scope: &str, r: &TrainReport, out: &Path) {
    match &r.grid {
        Some(g) => outln!(
            "{scope}: {} windows, {} trials; grid {} ({} points × {} folds) in {:.1} s → C = 2^{:.1}, γ = 2^{:.1} (CV {:.1} %)",
            r.windows,
            r.trials,
            g.preset,
            g.points,
            g.folds,
            g.seconds,
            g.best.log2_c,
            g.best.log2_gamma,
            100.0 * g.best.cv_accuracy
        ),
        None => outln!(
            "{scope}: {} windows, {} trials; LDA (no grid) on {} inputs",
            r.windows,
            r.trials,
            r.reduced_dim
        ),
    }
    let size = match &r.grid {
        Some(_) => format!("{} support vectors", r.support_vectors),
        None => "LDA".to_string(),
    };
    outln!(
        "  {}-fold grouped CV: window {:.1} %, trial (majority vote) {:.1} %; {size}; model {}",
        r.cv.folds,
        100.0 * r.cv.metrics.accuracy_window,
        100.0 * r.cv.metrics.accuracy_trial_vote,
        out.display()
    );
    if let Some(g) = r.grid.as_ref().filter(|g| g.unconverged > 0) {
        outln!(
            "  note: {} binary SMO runs stopped at the iteration cap",
            g.unconverged
        );
    }
}

/// Prints a confusion matrix (rows = true class) with recall per row.
pub fn print_confusion(classes: &[String], confusion: &[Vec<usize>], recall: &[f64]) {
    out!("  {:>8} |", "true\\pred");
    for c in classes {
        out!("{c:>7}");
    }
    outln!(" | recall");
    for (i, row) in confusion.iter().enumerate() {
        out!("  {:>9} |", classes[i]);
        for v in row {
            out!("{v:>7}");
        }
        outln!(" | {:5.1} %", 100.0 * recall[i]);
    }
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::source(format!("writing {}", path.display()), e))?;
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

/// Training's progress as an `indicatif` bar on stderr, one phase after another.
#[derive(Default)]
struct Bar(std::sync::Mutex<Option<indicatif::ProgressBar>>);

impl Progress for Bar {
    fn begin(&self, what: &str, total: u64, unit: &str) {
        // A search whose length is not known beforehand (coarse to fine) counts what it has
        // done, with no total and no time left to guess.
        let (bar, template) = if total == 0 {
            (
                indicatif::ProgressBar::new_spinner(),
                format!(
                    "{what} {{spinner}} {{pos}} {unit} done{{msg}} · {{elapsed_precise}} elapsed"
                ),
            )
        } else {
            (
                indicatif::ProgressBar::new(total),
                format!("{what} {{bar:30}} {{pos}}/{{len}} {unit}{{msg}} · {{elapsed_precise}} elapsed, ~{{eta}} left"),
            )
        };
        let style = indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        if let Ok(mut b) = self.0.lock() {
            *b = Some(bar);
        }
    }

    fn update(&self, done: u64, note: Option<String>) {
        if let Ok(b) = self.0.lock() {
            if let Some(bar) = b.as_ref() {
                bar.set_position(done);
                if let Some(n) = note {
                    bar.set_message(n);
                }
            }
        }
    }

    fn end(&self) {
        if let Ok(mut b) = self.0.lock() {
            if let Some(bar) = b.take() {
                bar.finish_and_clear();
            }
        }
    }
}

/// A `--report` document: the recordings read, then the report itself.
#[derive(serde::Serialize)]
struct Named<'a, T: serde::Serialize> {
    data: Vec<String>,
    #[serde(flatten)]
    report: &'a T,
}

/// `report` with the recordings it was made from (`data`), each with its checksum.
fn named<'a, T: serde::Serialize>(data: &[PathBuf], report: &'a T) -> Result<Named<'a, T>> {
    Ok(Named {
        data: super::args::describe_inputs(data)?,
        report,
    })
}
