//! `myograsp bench`: per-stage decision latency on this machine, against the 250 ms budget.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::model::{train, GridConfig, Model, TrainOptions};
use crate::stream::{self, HandTarget, Input, Smoother, Speed, StreamOptions, BUDGET_US};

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
    /// The instruction set prediction's hot loops ran with (`model::isa::Isa::name`).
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
    if data.channels != model.channels {
        return Err(Error::data(
            source,
            format!(
                "{} channels, the model needs {}",
                data.channels, model.channels
            ),
        ));
    }
    let cal = model
        .calibration_for(data.trials.first().map(|t| t.subject.as_str()))
        .or_else(|| model.calibration_for(None))
        .or(model.calibrations.first())
        .map(|c| c.calibration.clone())
        .ok_or_else(|| Error::data("bench", "model has no calibration"))?;
    let w = model.windowing;
    let windows: Vec<_> = data
        .trials
        .iter()
        .flat_map(|t| w.windows(t))
        .take(a.windows)
        .map(|(_, v)| v)
        .collect();
    if windows.is_empty() {
        return Err(Error::data(source, "no complete window"));
    }
    let clf = &model.classifier;
    let mut buf = cal.buffer(w.len);
    // The same decoder `eval` and `stream` decide with, timed step by step.
    let mut decoder = crate::model::Decoder::new(&model, cal, crate::model::Adaptation::None)?;
    let mut feat = vec![0.0; decoder.feature_len()];
    let mut smoother = Smoother::new(&model.config.stream, model.classes.len())?;
    // SHC + LHC: the decision's grasp planned and handed to the five finger controllers
    // (inline master, as `--hand sim`), for every decision rather than only on a change.
    let geometry = crate::control::shc::HandGeometry::default();
    let planner = crate::control::Planner::new(crate::control::GraspLibrary::builtin(), geometry);
    let mut master =
        crate::control::Master::inline(&crate::control::ControllerParams::default(), &geometry);
    let mut times: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let us = |t: Instant| t.elapsed().as_secs_f64() * 1e6;
    for v in &windows {
        let t0 = Instant::now();
        decoder.condition(*v, buf.view_mut())?;
        let t1 = Instant::now();
        decoder.extract(buf.view(), &mut feat)?;
        let t2 = Instant::now();
        let decision = decoder.decide_features(&mut feat);
        let class = decision.class;
        let t3 = Instant::now();
        std::hint::black_box(smoother.push(class, decision.confidence, 0.5));
        let t4 = Instant::now();
        let grasp = model.config.hand.grasp_of(&model.classes[class]);
        let planned = match planner.plan(grasp) {
            Ok(plan) => master.apply(&plan).is_ok(),
            Err(_) => false, // a class the grasp library does not know: not timed
        };
        let t5 = Instant::now();
        let d = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
        times.entry("1 conditioning").or_default().push(d(t0, t1));
        times.entry("2 features").or_default().push(d(t1, t2));
        times
            .entry("3 scaler+pca+svm+confidence")
            .or_default()
            .push(d(t2, t3));
        times.entry("4 smoothing").or_default().push(d(t3, t4));
        if planned {
            times
                .entry("5 hand planning (SHC+LHC)")
                .or_default()
                .push(d(t4, t5));
        }
        times.entry("6 all in-process").or_default().push(us(t0));
    }
    let opts = StreamOptions {
        speed: Speed::Max,
        subject: None,
        calibration: crate::model::decoder::CalibrationSource::Model,
        adapt: crate::model::Adaptation::None,
        smoothing: model.config.stream.clone(),
        hand: model.config.hand.clone(),
        grasps: None,
        decisions: None,
        status: false,
    };
    let summary = stream::run(
        &model,
        &Input::Replay(data_path),
        &opts,
        HandTarget::None.open(0.25)?,
    )?;
    // Keys carry a rank prefix only to keep the table in pipeline order.
    let ordered: Vec<(String, StageFigures)> = times
        .into_iter()
        .map(|(k, v)| (k[2..].to_string(), figures(v)))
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
        support_vectors: clf.svm.support_count(),
        isa: crate::model::isa::Isa::detect().name().to_string(),
        data: source,
    };
    println!(
        "{} windows of {} ({} support vectors, {} threads available, prediction compiled for {})",
        report.windows,
        report.data,
        report.support_vectors,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        report.isa
    );
    println!(
        "{:<28} {:>10} {:>10} {:>10} {:>14}",
        "stage (per decision)", "p50 µs", "p99 µs", "max µs", "p99 of 250 ms"
    );
    let mut rows: Vec<(&String, &StageFigures)> =
        order.iter().map(|k| (k, &report.stages[k])).collect();
    let e2e = "pipeline decision latency".to_string();
    rows.push((&e2e, &report.end_to_end));
    for (name, f) in rows {
        println!(
            "{:<28} {:>10.2} {:>10.2} {:>10.2} {:>13.4} %",
            name,
            f.p50_us,
            f.p99_us,
            f.max_us,
            100.0 * f.budget_share_p99
        );
    }
    println!(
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
