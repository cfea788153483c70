//! The live classifier: a source of samples, then the steps of one planned
//! [`Decoder`] on their own threads joined by bounded channels — windowing and conditioning
//! → features → classifier → smoothing, hand command and outputs. Every window gives exactly one decision, in order; in real-time mode a
//! full channel is counted as an overrun and waited on, never skipped. Buffers for windows
//! and feature vectors circulate through return channels, so memory stays flat. See
//! `docs/streaming.md`.

pub mod cyton;
pub mod frame;
pub mod hand_sink;
pub mod input;
pub mod latency;
pub mod live;
mod outputs;
pub mod record;
pub mod sequence;
pub mod settings;
pub mod source;
pub mod stages;
mod summary;

use std::io::IsTerminal;
use std::time::Instant;

use crossbeam_channel::{bounded, TrySendError};

use crate::error::{Error, Result};
use crate::model::calibrations::{Calibrations, UnknownSubject};
use crate::model::decoder::Steps;
use crate::model::{Adaptation, CalibrationSource, Decoder, Model, RunPlan};
use outputs::{Outputs, Timing};
use stages::{stage_err, DecisionMsg, FeatureMsg, StageEnd, StageResult, WindowMsg};

pub use crate::model::grasps::{is_grasp_token, HandConfig};
pub use crate::model::smoothing::{Outcome, Smoother, SmoothingConfig};
pub use hand_sink::{HandReport, HandSink, HandTarget};
pub use latency::{LatencyHistogram, LatencySummary};
pub use settings::{FaultAction, StreamConfig};
pub use source::{
    Input, LiveOptions, Segment, SourceEnd, SourceEvent, SourceStats, Speed, StopFlag, Watch,
};
pub use summary::{Summary, BUDGET_US, CHANNEL_CAPACITY, MAX_CLASSES, MAX_SPEED_IN_FLIGHT};

/// Stream settings beyond the model.
#[derive(Clone, Debug)]
pub struct StreamOptions {
    /// Replay pace.
    pub speed: Speed,
    /// Whose calibration to use; default: the recording's subject, or the model's only one.
    pub subject: Option<String>,
    /// The model's calibration, or one derived from the replayed recording.
    pub calibration: CalibrationSource,
    /// `None` or `Unsupervised` (a labelled refit is made beforehand with `myograsp adapt`).
    pub adapt: Adaptation,
    /// Decision smoothing.
    pub smoothing: SmoothingConfig,
    /// Class → grasp names.
    pub hand: HandConfig,
    /// The grasp library the hand knows (`--grasps`; the built-in one when `None`): every
    /// class must map to one of its grasps before the stream drives a hand.
    pub grasps: Option<crate::control::GraspLibrary>,
    /// One JSON object per decision: a JSONL file or UDP datagrams.
    pub decisions: Vec<record::DecisionSink>,
    /// A live status line on stderr.
    pub status: bool,
    /// The live session's guards: source timeout, gap bridging, the hand's safe state.
    pub guard: Guard,
    /// Raised (by a signal handler) to end the stream as if its source had ended: every
    /// decision so far is carried through, the hand gets its safe state, the summary says
    /// who stopped it.
    pub stop: Option<StopFlag>,
    /// Fault injection for the reliability tests: the features stage panics at this window
    /// (the binary sets it from `MYOGRASP_INJECT_PANIC=features:<window>`).
    pub panic_features_at: Option<u64>,
}

/// How a stream guards the wearer (`[stream]`: `source_timeout_ms`, `bridge_gap_samples`,
/// `on_fault`).
#[derive(Clone, Copy, Debug)]
pub struct Guard {
    /// A live source silent this long (once samples have started) has stalled.
    pub source_timeout: std::time::Duration,
    /// Serial gaps of at most this many frames are bridged.
    pub bridge_gap: u64,
    /// The hand's safe state at the end of the stream.
    pub on_fault: FaultAction,
}

impl Default for Guard {
    fn default() -> Self {
        Guard::from(&StreamConfig::default())
    }
}

impl From<&StreamConfig> for Guard {
    fn from(c: &StreamConfig) -> Self {
        Guard {
            source_timeout: c.source_timeout(),
            bridge_gap: c.bridge_gap_samples,
            on_fault: c.on_fault,
        }
    }
}

/// A stream that stopped on an error, with the summary of what it did until then (absent
/// when it failed before starting).
#[derive(Debug)]
pub struct Failed {
    /// Why it stopped.
    pub error: Error,
    /// Decisions, latencies and the hand's report up to the failure.
    pub summary: Option<Box<Summary>>,
}

impl From<Error> for Failed {
    fn from(error: Error) -> Self {
        Failed {
            error,
            summary: None,
        }
    }
}

/// Streams `input` through `model` to `sink`.
pub fn run(model: &Model, input: &Input, opts: &StreamOptions, sink: HandSink) -> Result<Summary> {
    run_reporting(model, input, opts, sink).map_err(|f| f.error)
}

/// As [`run`], keeping the summary of a stream that failed (`--summary` is written then too).
pub fn run_reporting(
    model: &Model,
    input: &Input,
    opts: &StreamOptions,
    mut sink: HandSink,
) -> std::result::Result<Summary, Failed> {
    let classes = model.classes.len();
    let ch = model.channels;
    let fs = model.fs_hz;
    let Planned {
        replay_data,
        default_subject,
        calibration,
        decoder,
    } = plan(model, input, opts, sink.drives_a_hand())?;
    let (
        Steps {
            conditioner,
            features,
            classify,
            grasping,
        },
        calibrations,
    ) = decoder.into_steps();
    sink.bind(grasping.table())?;
    let len = model.windowing.len;
    let live = !matches!(input, Input::Replay(_));
    // On a live input every decision is on disk as soon as it is made: a session killed
    // any way keeps them all.
    if opts
        .decisions
        .iter()
        .any(record::DecisionSink::needs_probabilities)
        && !model.classifier.has_probabilities()
    {
        return Err(Error::config(
            "decisions",
            "LibEMG's probabilities form needs calibrated probabilities, and this model has no pair sigmoids; send its predictions form (without `,probabilities`)",
        )
        .into());
    }
    let mut decisions_out = opts
        .decisions
        .iter()
        .map(|s| record::DecisionWriter::open(s, live))
        .collect::<Result<Vec<_>>>()?;
    // The pipeline's own stop, raised when deciding ends for any reason, so a source
    // waiting on a silent device ends too.
    let halt = StopFlag::new();
    let watch = Watch {
        stop: opts.stop.iter().cloned().chain([halt.clone()]).collect(),
        silence: live.then_some(opts.guard.source_timeout),
    };
    let live_opts = LiveOptions {
        bridge_limit: opts.guard.bridge_gap,
        ..LiveOptions::default()
    };

    let (tx_src, rx_src) = bounded::<SourceEvent>(CHANNEL_CAPACITY);
    let (tx_win, rx_win) = bounded::<WindowMsg>(CHANNEL_CAPACITY);
    let (tx_feat, rx_feat) = bounded::<FeatureMsg>(CHANNEL_CAPACITY);
    let (tx_dec, rx_dec) = bounded::<DecisionMsg>(CHANNEL_CAPACITY);
    // Return channels: buffers go back upstream for reuse.
    let (free_win_tx, free_win_rx) = bounded::<Vec<f64>>(CHANNEL_CAPACITY * 3);
    let (free_feat_tx, free_feat_rx) = bounded::<Vec<f64>>(CHANNEL_CAPACITY * 3);
    // Windows in flight: as fast as possible means a few windows per stage, not a queue
    // whose waiting time would pass for latency. Each decision returns its credit.
    let in_flight = if opts.speed == Speed::Max {
        MAX_SPEED_IN_FLIGHT
    } else {
        CHANNEL_CAPACITY
    };
    let (credit_tx, credit_rx) = bounded::<()>(in_flight);
    for _ in 0..in_flight {
        let _ = credit_tx.try_send(());
    }
    let overruns = std::sync::atomic::AtomicU64::new(0);
    let realtime = opts.speed == Speed::Realtime;
    let t0 = Instant::now();

    let result = std::thread::scope(|scope| -> std::result::Result<Summary, Failed> {
        // Owned here, so it can be dropped when deciding ends.
        let credit_tx = credit_tx;
        let (replay_data, overruns) = (&replay_data, &overruns);
        let default_subject = default_subject.as_str();
        let (watch, live_opts) = (&watch, &live_opts);
        let source = scope.spawn(move || -> StageResult<SourceStats> {
            let tx = tx_src;
            let emit = |ev: SourceEvent| -> Result<()> {
                let ev = if realtime {
                    match tx.try_send(ev) {
                        Ok(()) => return Ok(()),
                        Err(TrySendError::Full(ev)) => {
                            overruns.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            ev
                        }
                        Err(TrySendError::Disconnected(_)) => return Err(Error::Stopped),
                    }
                } else {
                    ev
                };
                tx.send(ev).map_err(|_| Error::Stopped)
            };
            let stats = match input {
                Input::Replay(_) => {
                    let d = replay_data
                        .as_ref()
                        .ok_or_else(|| stage_err("source", "no data"))?;
                    source::replay(d, opts.speed, fs, watch, emit)
                }
                Input::Stdin => source::stdin_stream(ch, fs, default_subject, watch, emit),
                Input::Serial { path, baud } => {
                    live::serial(path, *baud, ch, default_subject, live_opts, watch, emit)
                }
                Input::Cyton(board) => {
                    cyton::board::stream(board, default_subject, live_opts, watch, emit)
                }
            };
            stats.map_err(|e| match e {
                Error::Stopped => StageEnd::Stopped,
                e => StageEnd::Failed(e),
            })
        });
        let windower = scope.spawn(move || {
            stages::windowing(
                conditioner,
                calibrations,
                stages::WindowingIo {
                    rx: rx_src,
                    tx: tx_win,
                    free: free_win_rx,
                    credits: credit_rx,
                },
                realtime,
            )
        });
        let featurer = scope.spawn(move || {
            stages::features(
                features,
                (ch, len),
                opts.panic_features_at,
                stages::FeaturesIo {
                    rx: rx_win,
                    tx: tx_feat,
                    free_back: free_win_tx,
                    free: free_feat_rx,
                },
            )
        });
        let classifier = scope.spawn(move || {
            stages::classify(
                classify,
                classes,
                stages::ClassifyIo {
                    rx: rx_feat,
                    tx: tx_dec,
                    free_back: free_feat_tx,
                },
            )
        });

        // Smoothing, hand command, outputs (this thread).
        let mut out = Outputs::new(model, grasping);
        let decide = out.run(
            &rx_dec,
            &credit_tx,
            &mut sink,
            &mut decisions_out,
            opts.status,
            t0,
        );
        halt.raise(source::PIPELINE_STOP);
        if opts.status {
            eprintln!();
        }
        // Hang up both ways so every upstream stage sees the end: decisions no longer
        // taken, and no more credits (the windower may be waiting for one).
        drop(rx_dec);
        drop(credit_tx);
        // Join every stage; the first failure (or panic) wins, upstream first. A stage
        // that only saw the pipeline stop is not the cause.
        let mut stats = None;
        let mut failure = decide.err();
        let mut note = |name: &str, j: std::thread::Result<StageResult>| match j {
            Err(_) => {
                failure.get_or_insert(stage_err(name, "panicked"));
            }
            Ok(Err(StageEnd::Failed(e))) => {
                failure.get_or_insert(e);
            }
            Ok(_) => {}
        };
        match source.join() {
            Ok(Ok(s)) => stats = Some(s),
            Ok(Err(e)) => note("source", Ok(Err(e))),
            Err(p) => note("source", Err(p)),
        }
        note("windowing", windower.join());
        note("features", featurer.join());
        note("classifier", classifier.join());
        let failure = failure.or_else(|| {
            stats
                .is_none()
                .then(|| stage_err("source", "stopped before the end of its input"))
        });
        // However the stream ends (its input done, lost, stalled or stopped, a stage
        // failed), the hand is not left driving towards the last grasp: this is the one
        // place it is put in its safe state. The simulated hand runs beside the decisions,
        // and the run ends when it has run every decision's time (the wall clock counts
        // its wait).
        let safe_state = sink.safe_stop(opts.guard.on_fault);
        let failure = match (failure, sink.finish()) {
            (Some(f), _) => Some(f),
            (None, Err(e)) => Some(e),
            (None, Ok(())) => None,
        };
        let source = stats.unwrap_or_default();
        let wall = t0.elapsed().as_secs_f64();
        let stream_seconds = source.samples as f64 / fs;
        let ended = match &failure {
            Some(e) => format!("failed: {e}"),
            None => source.ended.to_string(),
        };
        let mut summary = out.summary(
            Timing {
                wall,
                stream_seconds,
                overruns: overruns.load(std::sync::atomic::Ordering::Relaxed),
            },
            source,
            sink.report().clone(),
        );
        summary.ended = ended;
        summary.safe_state = safe_state;
        summary.calibration = calibration;
        match failure {
            Some(e) => Err(Failed {
                error: e,
                summary: Some(Box::new(summary)),
            }),
            None => Ok(summary),
        }
    });
    for w in &mut decisions_out {
        w.flush()?;
    }
    result
}

/// What a stream plans before its threads start.
struct Planned {
    replay_data: Option<crate::io::Dataset>,
    default_subject: String,
    calibration: String,
    decoder: Decoder,
}

/// Loads a replayed recording and plans the decoder: every class resolved to its grasp (a
/// hand is driven when `drives_a_hand`), every replayed subject to its calibration, so that
/// nothing of this can fail half-way through a stream.
fn plan(
    model: &Model,
    input: &Input,
    opts: &StreamOptions,
    drives_a_hand: bool,
) -> Result<Planned> {
    let classes = model.classes.len();
    if classes > MAX_CLASSES {
        return Err(Error::data(
            "stream",
            format!("{classes} classes; the stream carries at most {MAX_CLASSES}"),
        ));
    }
    let fs = model.fs_hz;
    let replay_data = match input {
        Input::Replay(p) => {
            let d = crate::io::Dataset::load(p, Some(fs))?;
            model.check_fits(&d, &p.display().to_string())?;
            Some(d)
        }
        Input::Cyton(board) => {
            board.check_fits("the model", fs, model.channels)?;
            None
        }
        _ => None,
    };
    // The source replays the samples as recorded (the windowing stage filters them, as it
    // does a serial amplifier's); a session calibration is taken on them filtered.
    let calibration_data = match &replay_data {
        Some(d) => Some(crate::signal::filter::filtered(d, &model.signal.filters())?),
        None => None,
    };
    let library = match (drives_a_hand, &opts.grasps) {
        (false, _) => None,
        (true, Some(l)) => Some(l.grasp_names()),
        (true, None) => Some(crate::control::GraspLibrary::builtin().grasp_names()),
    };
    let grasps =
        crate::model::grasps::resolve_grasps(&model.classes, &opts.hand, library.as_deref())?;
    let mut calibrations = Calibrations::resolve(
        model,
        opts.calibration,
        opts.subject.as_deref(),
        calibration_data.as_deref(),
        UnknownSubject::Refuse,
    )?;
    let default_subject = calibrations
        .default_subject()
        .map(str::to_string)
        .ok_or_else(|| {
            let names: Vec<&str> = model
                .calibrations
                .iter()
                .map(|c| c.subject.as_str())
                .collect();
            Error::config(
                "subject",
                format!(
                    "the model holds several calibrations ({}); name one",
                    names.join(", ")
                ),
            )
        })?;
    // Every replayed subject is resolved; a live input's is resolved here, so that the run
    // can say whose calibration it uses before the first window.
    if opts.calibration == crate::model::CalibrationSource::Model {
        calibrations.of(&default_subject)?;
    }
    let calibration = calibrations
        .resolved()
        .iter()
        .map(|r| format!("{}: {}", r.subject, r.origin))
        .collect::<Vec<_>>()
        .join("; ");
    if opts.adapt.labelled_repetitions().is_some() {
        return Err(Error::config(
            "adaptation",
            "a stream adapts `none` or `unsupervised`; make a labelled refit first with `myograsp adapt`",
        )
        );
    }
    let decoder = Decoder::plan(
        model,
        RunPlan {
            calibrations,
            adapt: opts.adapt,
            smoothing: &opts.smoothing,
            grasps,
        },
    )?;
    Ok(Planned {
        replay_data,
        default_subject,
        calibration,
        decoder,
    })
}

/// Whether to draw the live status line: only on a terminal.
pub fn status_wanted() -> bool {
    std::io::stderr().is_terminal()
}
