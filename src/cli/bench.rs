//! `myograsp bench`: per-stage decision latency on this machine, against the 250 ms budget.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::model::calibrations::{Calibrations, UnknownSubject};
use crate::model::{CalibrationSource, Decoder, Model, RunPlan};
use crate::stream::{self, HandTarget, Input, Speed, StreamOptions, BUDGET_US};
use crate::train::{train, GridConfig, TrainOptions};

/// Arguments of `myograsp bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// A model to measure (default: one trained here on the data at C = 8, γ = 2^-5).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Recordings whose windows are measured (default: simulated sEMG).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Windows to time per stage (at most the data holds).
    #[arg(long, default_value_t = 5000)]
    pub windows: usize,
    /// TOML whose `[stream]` (smoothing) and `[hand]` (labels) sections apply, as for
    /// `stream --config`.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Percentiles of one stage, µs.
#[derive(Debug, Serialize)]
pub struct StageFigures {
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// Maximum.
    pub max_us: f64,
    /// p99 as a share of the 250 ms budget.
    pub budget_share_p99: f64,
}

/// The `--json` document.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// Per-window time of each stage, measured in-process one after another.
    pub stages: BTreeMap<String, StageFigures>,
    /// The threaded pipeline on a `--speed max` replay: decision latency.
    pub end_to_end: StageFigures,
    /// Replay throughput, seconds of signal per wall second.
    pub realtime_factor: f64,
    /// Windows timed.
    pub windows: usize,
    /// Support vectors of the model.
    pub support_vectors: usize,
    /// The instruction set prediction's hot loops ran with (`isa::Isa::name`).
    pub isa: String,
    /// Where the windows came from.
    pub data: String,
}

fn figures(mut t: Vec<f64>) -> StageFigures {
    t.sort_by(f64::total_cmp);
    let q = |p: f64| t[((p * t.len() as f64).ceil() as usize).clamp(1, t.len()) - 1];
    StageFigures {
        p50_us: q(0.5),
        p99_us: q(0.99),
        max_us: *t.last().unwrap_or(&0.0),
        budget_share_p99: q(0.99) / BUDGET_US,
    }
}

/// Runs `myograsp bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    let dir = tempfile_dir()?;
    let (data, data_path, source) = match &a.data {
        Some(p) => (Dataset::load(p, None)?, p.clone(), p.display().to_string()),
        None => {
            let d = crate::emgsim::demo_dataset(7)?;
            let p = dir.join("bench.csv");
            super::simulate::write(&p, &d, "sim01")?;
            (d, p, "simulated sEMG (2 channels, 500 Hz)".into())
        }
    };
    let model = match &a.model {
        Some(p) => Model::load(p)?,
        None => {
            let cfg = Config {
                grid: GridConfig::point(3.0, -5.0, 2),
                ..Config::default()
            };
            let first = data.subjects()[0].clone();
            train(&data.subject(&first)?, &cfg, &TrainOptions::default())?
        }
    };
    // Channels only: a recording at another rate still times the path (its windows are
    // the model's length), so `Model::check_fits`, which also compares rates, is not used.
    if data.channels != model.channels {
        return Err(Error::data(
            source,
            format!(
                "{} channels, the model needs {}",
                data.channels, model.channels
            ),
        ));
    }
    // The steps below time filtered windows, as the stream's windowing stage hands them
    // on; the filter itself is timed by `cargo bench --bench features -- filter`.
    let mut data = data;
    crate::signal::filter::apply(&mut data, &model.signal.filters())?;
    let run_cfg = Config::load_or_default(a.config.as_deref())?;
    let library = crate::control::GraspLibrary::builtin();
    // The decoder `eval` and `stream` decide with, planned as a stream plans it (the
    // recording's subject, the model's calibration), and timed step by step.
    let mut decoder = Decoder::plan(
        &model,
        RunPlan {
            calibrations: Calibrations::resolve(
                &model,
                CalibrationSource::Model,
                None,
                Some(&data),
                UnknownSubject::UseOnly,
            )?,
            adapt: crate::model::Adaptation::None,
            smoothing: &run_cfg.stream.smoothing(),
            grasps: crate::model::grasps::resolve_grasps(&model.classes, &run_cfg.hand, None)?,
        },
    )?;
    let w = model.windowing;
    let windows: Vec<_> = data
        .trials
        .iter()
        .flat_map(|t| {
            w.windows(t.samples.view())
                .map(move |(_, v)| (t.subject.as_str(), v))
        })
        .take(a.windows)
        .collect();
    if windows.is_empty() {
        return Err(Error::data(source, "no complete window"));
    }
    let (steps, calibrations) = decoder.steps_mut();
    let mut buf = ndarray::Array2::<f64>::zeros((model.channels, w.len));
    let mut feat = vec![0.0; steps.features.len()];
    // SHC + LHC: the decision's grasp planned and handed to the five finger controllers
    // (inline master, as `--hand sim`), for every decision rather than only on a change.
    let geometry = crate::control::shc::HandGeometry::default();
    let planner = crate::control::Planner::new(library, geometry);
    let mut master =
        crate::control::Master::inline(&crate::control::ControllerParams::default(), &geometry);
    let mut times: BTreeMap<Stage, Vec<f64>> = BTreeMap::new();
    let us = |t: Instant| t.elapsed().as_secs_f64() * 1e6;
    for (subject, v) in &windows {
        let cal = calibrations.of(subject)?.clone();
        let t0 = Instant::now();
        let checked = steps.conditioner.condition(&cal, *v, buf.view_mut());
        let t1 = Instant::now();
        steps.features.extract(buf.view(), &mut feat)?;
        let t2 = Instant::now();
        let decision = steps.classify.decide(&mut feat);
        let t3 = Instant::now();
        let (_, grasp) = steps.grasping.push(Some(decision), checked.mav);
        let t4 = Instant::now();
        let planned = match planner
            .target(steps.grasping.table().name(grasp))
            .and_then(|t| planner.plan(t))
        {
            Ok(plan) => master.apply(&plan).is_ok(),
            Err(_) => false, // a class the grasp library does not know: not timed
        };
        let t5 = Instant::now();
        let d = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
        times
            .entry(Stage::Conditioning)
            .or_default()
            .push(d(t0, t1));
        times.entry(Stage::Features).or_default().push(d(t1, t2));
        times.entry(Stage::Classifier).or_default().push(d(t2, t3));
        times.entry(Stage::Smoothing).or_default().push(d(t3, t4));
        if planned {
            times
                .entry(Stage::HandPlanning)
                .or_default()
                .push(d(t4, t5));
        }
        times.entry(Stage::AllInProcess).or_default().push(us(t0));
    }
    let isa = steps.classify.classifier().isa();
    let opts = StreamOptions {
        speed: Speed::Max,
        subject: None,
        calibration: CalibrationSource::Model,
        adapt: crate::model::Adaptation::None,
        smoothing: run_cfg.stream.smoothing(),
        guard: crate::stream::Guard::from(&run_cfg.stream),
        stop: None,
        hand: run_cfg.hand.clone(),
        grasps: None,
        decisions: Vec::new(),
        status: false,
        panic_features_at: None,
    };
    let summary = stream::run(
        &model,
        &Input::Replay(data_path),
        &opts,
        HandTarget::None.open(0.25, None)?,
    )?;
    // A stage's order is the pipeline's (the enum's).
    let ordered: Vec<(String, StageFigures)> = times
        .into_iter()
        .map(|(k, v)| (k.name().to_string(), figures(v)))
        .collect();
    let order: Vec<String> = ordered.iter().map(|(k, _)| k.clone()).collect();
    let report = BenchReport {
        stages: ordered.into_iter().collect(),
        end_to_end: StageFigures {
            p50_us: summary.latency_us.p50,
            p99_us: summary.latency_us.p99,
            max_us: summary.latency_us.max,
            budget_share_p99: summary.latency_us.p99 / BUDGET_US,
        },
        realtime_factor: summary.realtime_factor,
        windows: windows.len(),
        support_vectors: model.classifier.svm().map_or(0, |s| s.support_count()),
        isa: isa.name().to_string(),
        data: source,
    };
    outln!(
        "{} windows of {} ({} support vectors, {} threads available, prediction compiled for {})",
        report.windows,
        report.data,
        report.support_vectors,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        report.isa
    );
    outln!(
        "{:<28} {:>10} {:>10} {:>10} {:>14}",
        "stage (per decision)",
        "p50 µs",
        "p99 µs",
        "max µs",
        "p99 of 250 ms"
    );
    let mut rows: Vec<(&String, &StageFigures)> =
        order.iter().map(|k| (k, &report.stages[k])).collect();
    let e2e = "pipeline decision latency".to_string();
    rows.push((&e2e, &report.end_to_end));
    for (name, f) in rows {
        outln!(
            "{:<28} {:>10.2} {:>10.2} {:>10.2} {:>13.4} %",
            name,
            f.p50_us,
            f.p99_us,
            f.max_us,
            100.0 * f.budget_share_p99
        );
    }
    outln!(
        "replay throughput: {:.0} × real time (--speed max, threaded pipeline)",
        report.realtime_factor
    );
    if let Some(p) = &a.json {
        super::train::write_json(p, &report)?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

fn tempfile_dir() -> Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("myograsp-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
    Ok(d)
}

/// The stages `bench` times, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Stage {
    Conditioning,
    Features,
    Classifier,
    Smoothing,
    HandPlanning,
    AllInProcess,
}

impl Stage {
    /// The name in the table and the JSON report.
    fn name(self) -> &'static str {
        match self {
            Stage::Conditioning => "conditioning",
            Stage::Features => "features",
            Stage::Classifier => "scaler+pca+svm+confidence",
            Stage::Smoothing => "smoothing",
            Stage::HandPlanning => "hand planning (SHC+LHC)",
            Stage::AllInProcess => "all in-process",
        }
    }
}
