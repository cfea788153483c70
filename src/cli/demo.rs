//! `myograsp demo`: the whole chain on data the program generates itself — simulate a
//! training session and a separate test session, train, stream the test session through
//! the live pipeline to the hand link, and report.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use crate::config::Config;
use crate::emgsim::{simulate, SimConfig};
use crate::error::{Error, Result};
use crate::train::{train, GridPreset, TrainOptions};

/// Arguments of `myograsp demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where the generated recordings, model and hand-command log go (default:
    /// `myograsp-demo` in the system's temporary directory, whatever the working directory).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Seed of the simulated subject.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `myograsp demo`.
pub fn run(a: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    let dir = a
        .dir
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("myograsp-demo"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let base = SimConfig {
        subject_seed: a.seed,
        ..SimConfig::default()
    };
    let train_cfg = SimConfig {
        session_seed: 1000 + a.seed,
        trials_per_class: 12,
        ..base.clone()
    };
    let test_cfg = SimConfig {
        session_seed: 2000 + a.seed,
        trials_per_class: 5,
        rest_s: 1.0,
        ..base
    };
    let train_path = dir.join("train.csv");
    let test_path = dir.join("session.csv");
    let training = simulate(&train_cfg)?;
    super::simulate::write(&train_path, &training, &train_cfg.subject)?;
    super::simulate::write(&test_path, &simulate(&test_cfg)?, &test_cfg.subject)?;
    outln!(
        "1. simulated {} training trials and a separate session (5 trials per grasp, 1 s rest before each; {} grasps, 2 channels, 500 Hz) in {}",
        training.trials.len(),
        training.classes.len(),
        dir.display()
    );

    let mut cfg = Config::default();
    cfg.grid.preset = GridPreset::Custom;
    cfg.grid.log2_c = vec![1.0, 3.0, 5.0];
    cfg.grid.log2_gamma = vec![-7.0, -5.0, -3.0];
    let data = crate::io::Dataset::load(&train_path, None)?;
    let model = train(&data, &cfg, &TrainOptions::default())?;
    // Calibrate the rest gate: half the quietest training window (in MVC units), so relaxed
    // muscle opens the hand instead of being forced into a grasp. It is a setting of the
    // run, so it goes in the stream's configuration, not the model.
    let rest_mav = 0.5 * quietest_window_mav(&data, &model)?;
    let model_path = dir.join("model.json");
    model.save(&model_path)?;
    let stream_cfg = dir.join("stream.toml");
    std::fs::write(
        &stream_cfg,
        format!("# The demo's rest gate: half the quietest training window.\n[stream]\nrest_mav = {rest_mav:?}\n"),
    )
    .map_err(|e| Error::io(&stream_cfg, e))?;
    let r = model
        .report
        .as_ref()
        .ok_or_else(|| Error::data("demo", "no report"))?;
    let chosen = match &r.grid {
        Some(g) => format!(
            "grid {} points → C = 2^{:.0}, γ = 2^{:.0}",
            g.points, g.best.log2_c, g.best.log2_gamma
        ),
        None => "LDA".to_string(),
    };
    outln!(
        "2. trained: {chosen}; 10-fold grouped CV window accuracy {:.1} %, trial {:.1} %; rest gate at MAV {:.3}",
        100.0 * r.cv.metrics.accuracy_window, 100.0 * r.cv.metrics.accuracy_trial_vote, rest_mav
    );

    let commands = dir.join("hand_commands.log");
    let args = super::stream::StreamArgs {
        calibration: super::choices::CalibrationArg::Model,
        adapt: crate::model::Adaptation::None,
        grasps: None,
        model: model_path,
        input: test_path.display().to_string(),
        speed: super::choices::SpeedArg::Max,
        hand: format!("file:{}", commands.display()),
        decisions: vec![dir.join("decisions.jsonl").display().to_string()],
        summary: None,
        subject: None,
        config: Some(stream_cfg),
    };
    let s = super::stream::execute(&args)?;
    outln!("3. streamed the unseen session through the live pipeline (--speed max):");
    out!("   ");
    super::stream::print_summary(&s);
    let log = std::fs::read_to_string(&commands).map_err(|e| Error::io(&commands, e))?;
    let first: Vec<&str> = log.lines().take(6).collect();
    outln!(
        "4. hand commands ({} written to {}), first: {}",
        log.lines().count(),
        commands.display(),
        first.join("  ")
    );
    outln!("done in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

/// The smallest mean absolute value (conditioned, averaged over channels) of any training
/// window.
fn quietest_window_mav(data: &crate::io::Dataset, model: &crate::model::Model) -> Result<f64> {
    let cal = &model.calibrations[0].calibration;
    let mut buf = cal.buffer(model.windowing.len);
    let mut quietest = f64::INFINITY;
    for t in &data.trials {
        for (_, w) in model.windowing.windows(t.samples.view()) {
            cal.condition(w, buf.view_mut())?;
            quietest = quietest.min(buf.iter().map(|v| v.abs()).sum::<f64>() / buf.len() as f64);
        }
    }
    Ok(quietest)
}
