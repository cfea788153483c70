//! `myograsp stream`: the live classifier.

use std::path::PathBuf;

use clap::Args;

use super::args::parse_adaptation;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::Adaptation;
use crate::stream::{self, HandTarget, Input, Speed, StreamOptions, Summary};

/// Arguments of `myograsp stream`.
#[derive(Debug, Args)]
pub struct StreamArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// A recording (.mat/.csv file or directory) to replay, `-` for CSV on stdin,
    /// `serial:<device>[,baud]` for frames from a serial port, or an OpenBCI board:
    /// `cyton:<device>[,gain=N][,channels=1-4][,inputs=bipolar|referential]` (8 channels,
    /// 250 Hz) or `cyton-daisy:…` (16, 125 Hz); docs/devices.md.
    #[arg(long)]
    pub input: String,
    /// Replay pace: `realtime` (paced by the sampling rate) or `max`.
    #[arg(long, value_enum, default_value = "realtime")]
    pub speed: super::choices::SpeedArg,
    /// Where grasp commands go: `none`, `file:<path>`, `sim` (the simulated hand in-process)
    /// or `serial:<path>[,baud]` (a hand, or `myograsp hand`, on a serial link).
    #[arg(long, default_value = "none")]
    pub hand: String,
    /// Where every decision goes (repeat for several): one JSON object each to a JSONL
    /// file or to `udp:<port>` / `udp:<host>:<port>` (a datagram each); or LibEMG's text
    /// messages to `libemg+udp:<host>:<port>` (LibEMG's listeners default to
    /// 127.0.0.1:12346) or, for a listener that connects, `libemg+tcp:<host>:<port>`; add
    /// `,probabilities` for LibEMG's probabilities form.
    #[arg(long)]
    pub decisions: Vec<String>,
    /// The summary as JSON.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Whose calibration to use (default: the recording's subject or the model's only one).
    #[arg(long)]
    pub subject: Option<String>,
    /// Calibration: the model's (default), or derived from the replayed recording (files only).
    #[arg(long, value_enum, default_value = "model")]
    pub calibration: super::choices::CalibrationArg,
    /// Adaptation: none, or unsupervised (causal feature tracking, and an LDA's class means;
    /// after a labelled refit, the LDA's means alone). A labelled refit is made with
    /// `myograsp adapt` and streamed as a model.
    #[arg(long, default_value = "none", value_parser = parse_adaptation)]
    pub adapt: Adaptation,
    /// The grasp library the hand knows (as `myograsp hand --grasps`); every class must map
    /// to one of its grasps. Default: the built-in library.
    #[arg(long)]
    pub grasps: Option<PathBuf>,
    /// TOML whose `[stream]` (smoothing) and `[hand]` (class → grasp labels) sections apply
    /// to this run (default: no smoothing, the built-in UCI labels).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// The model and input files, each named with its checksum: the stream's first line and
/// its summary's first fields, hashed once.
#[derive(serde::Serialize)]
struct Sources {
    model: String,
    input: String,
}

impl Sources {
    fn of(a: &StreamArgs) -> Result<Self> {
        Ok(Sources {
            model: format!(
                "{} (sha256 {})",
                a.model.display(),
                super::args::sha256_short(&a.model)?
            ),
            input: super::args::describe_inputs(&[PathBuf::from(&a.input)])?.join(", "),
        })
    }
}

/// The `--summary` JSON: the model and input files, then the stream's [`Summary`].
#[derive(serde::Serialize)]
struct NamedSummary<'a> {
    #[serde(flatten)]
    sources: &'a Sources,
    #[serde(flatten)]
    summary: &'a Summary,
}

/// Runs `myograsp stream`.
pub fn run(a: StreamArgs) -> Result<()> {
    // The summary names what it summarises, as the stream's first line did (the files are
    // named once the model has been opened; a summary is only made after that).
    let mut sources = None;
    let write = |p: &std::path::Path, summary: &Summary, sources: &Option<Sources>| {
        let sources = match sources {
            Some(s) => s,
            None => &Sources::of(&a)?,
        };
        super::train::write_json(p, &NamedSummary { sources, summary })
    };
    let summary = match execute_reporting(&a, &mut sources) {
        Ok(s) => s,
        Err(f) => {
            // What the stream did before it stopped is still reported.
            if let (Some(s), Some(p)) = (&f.summary, &a.summary) {
                write(p, s, &sources)?;
            }
            return Err(f.error);
        }
    };
    print_summary(&summary);
    if let Some(p) = &a.summary {
        write(p, &summary, &sources)?;
    }
    let kept = if a.decisions.is_empty() {
        format!("{} decisions were made", summary.decisions)
    } else {
        format!(
            "the {} decisions made were all written to {}",
            summary.decisions,
            a.decisions.join(" and ")
        )
    };
    match &summary.source.ended {
        stream::SourceEnd::Interrupted(signal) => Err(Error::Interrupted {
            signal: *signal,
            message: kept,
        }),
        e if e.is_fault() => Err(Error::data("stream input", format!("{e} ({kept})"))),
        _ => Ok(()),
    }
}

/// Runs the stream and returns its summary (used by `demo` too).
pub fn execute(a: &StreamArgs) -> Result<Summary> {
    execute_reporting(a, &mut None).map_err(|f| f.error)
}

/// As [`execute`], keeping the summary of a stream that failed.
/// `sources` receives the model and input files as named on the first line.
fn execute_reporting(
    a: &StreamArgs,
    sources: &mut Option<Sources>,
) -> std::result::Result<Summary, stream::Failed> {
    let input = Input::parse(&a.input)?;
    let mut ins = vec![a.model.as_path()];
    ins.extend(a.config.as_deref());
    ins.extend(a.grasps.as_deref());
    if let Input::Replay(p) = &input {
        ins.push(p.as_path());
    }
    let mut outs = Vec::new();
    let decisions = a
        .decisions
        .iter()
        .map(|d| stream::record::DecisionSink::parse(d))
        .collect::<Result<Vec<_>>>()?;
    for d in &decisions {
        if let stream::record::DecisionSink::File(p) = d {
            outs.push(("--decisions", p.as_path()));
        }
    }
    outs.extend(a.summary.as_deref().map(|p| ("--summary", p)));
    if let Some(f) = a.hand.strip_prefix("file:") {
        outs.push(("--hand", std::path::Path::new(f)));
    }
    super::args::refuse_overwrite(&ins, &outs)?;
    let model = crate::model::Model::load(&a.model)?;
    if let Input::Replay(p) = &input {
        if model.holds_training_recordings(p) {
            outln!(
                "note: {} holds the model's training recordings: its accuracy figures are in-sample",
                p.display()
            );
        }
    }
    if decisions
        .iter()
        .any(|d| matches!(d, stream::record::DecisionSink::Libemg { .. }))
    {
        let order: Vec<String> = model
            .classes
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{i} {c}"))
            .collect();
        outln!(
            "LibEMG class indices (the model's order): {}; -1 is no decision",
            order.join(", ")
        );
    }
    let run_cfg = Config::load_or_default(a.config.as_deref())?;
    let speed = Speed::from(a.speed);
    let opts = StreamOptions {
        speed,
        subject: a.subject.clone(),
        calibration: a.calibration.into(),
        adapt: a.adapt,
        smoothing: run_cfg.stream.smoothing(),
        guard: stream::Guard::from(&run_cfg.stream),
        stop: Some(super::args::stop_on_signals()?),
        hand: run_cfg.hand,
        grasps: match &a.grasps {
            Some(p) => Some(crate::control::GraspLibrary::load(p)?),
            None => None,
        },
        decisions,
        status: stream::status_wanted(),
        panic_features_at: injected_panic("features"),
    };
    // The adaptation this run makes, and the one the model already carries (`myograsp
    // adapt` refits a model to a session's labelled repetitions before it is streamed).
    let carried = match &model.adaptation {
        Some(r) => format!(
            "; the model was adapted to {} ({} labelled repetition(s) per class, {} windows)",
            r.sessions.join(", "),
            r.repetitions,
            r.labelled_windows
        ),
        None => String::new(),
    };
    let named = sources.insert(Sources::of(a)?);
    outln!("model: {}; input: {}", named.model, named.input);
    outln!(
        "calibration: {} (whose, in the summary); adaptation during this run: {}{}{carried}",
        match crate::model::CalibrationSource::from(a.calibration) {
            crate::model::CalibrationSource::Model => "model",
            crate::model::CalibrationSource::Session => "session (derived from the recording)",
        },
        opts.adapt.kind(),
        if opts.adapt == Adaptation::Unsupervised {
            format!(" ({})", model.unsupervised_steps())
        } else {
            String::new()
        }
    );
    let step_s = model.windowing.inc as f64 / model.fs_hz;
    let sink = HandTarget::parse(&a.hand)?.open(step_s, opts.grasps.as_ref())?;
    stream::run_reporting(&model, &input, &opts, sink)
}

/// Prints the summary table.
pub fn print_summary(s: &Summary) {
    outln!(
        "{} decisions over {:.1} s of signal in {:.2} s ({:.0} × real time); latency p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs; {} over the 250 ms budget; {} overruns",
        s.decisions, s.stream_seconds, s.wall_seconds, s.realtime_factor, s.latency_us.p50, s.latency_us.p99, s.latency_us.max, s.over_budget, s.overruns
    );
    if let Some(acc) = s.accuracy_raw {
        outln!(
            "window accuracy against the recording's labels: {:.1} %",
            100.0 * acc
        );
    }
    if let (Some(acc), Some(_)) = (s.accuracy_decided, s.grasps.get("rest")) {
        outln!(
            "grasp sent to the hand right (rest windows included): {:.1} %",
            100.0 * acc
        );
    }
    if let Some(f) = &s.source.frames {
        outln!(
            "frames: {} good, {} bad checksum, {} bad channel count, {} of another width, {} bytes skipped",
            f.frames,
            f.bad_checksum,
            f.bad_channels,
            f.other_width,
            f.skipped_bytes
        );
    }
    if let Some(p) = &s.source.packets {
        outln!(
            "packets: {} good, {} with a bad footer, {} Daisy halves unpaired, {} bytes skipped",
            p.packets,
            p.bad_footer,
            p.unpaired,
            p.skipped_bytes
        );
    }
    if let Some(q) = &s.source.sequence {
        if q.bridged + q.lost + q.duplicates + q.late + q.restarts > 0 {
            outln!(
                "sequence: {} samples bridged in {} short gaps ({} windows decided with them), {} lost in {} longer gaps, {} repeated and {} late frames dropped, {} counter restarts",
                q.bridged, q.bridges, s.bridged_windows, q.lost, q.gaps, q.duplicates, q.late, q.restarts
            );
        }
    }
    if s.invalid_windows > 0 {
        outln!(
            "{} windows held unusable samples and were rejected",
            s.invalid_windows
        );
    }
    if s.hand.commands > 0 {
        outln!(
            "hand: {} grasp commands; largest fingertip force {:.2} N over {:.1} s of hand time",
            s.hand.commands,
            s.hand.max_force_n,
            s.hand.seconds
        );
    }
    outln!("source: {}", s.source.ended);
    if !s.calibration.is_empty() {
        outln!("calibration: {}", s.calibration);
    }
    if let Some(cmd) = &s.safe_state {
        outln!("hand: safe state {cmd} sent at the end");
    }
}

/// Fault injection for the reliability tests: `MYOGRASP_INJECT_PANIC=<stage>:<window>` makes
/// that stage panic at that window (only the `features` stage).
fn injected_panic(stage: &str) -> Option<u64> {
    let v = std::env::var("MYOGRASP_INJECT_PANIC").ok()?;
    let (s, at) = v.split_once(':')?;
    (s == stage).then(|| at.parse().ok()).flatten()
}
