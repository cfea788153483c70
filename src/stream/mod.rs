//! The live classifier: a source of samples, then stages on their own threads joined by
//! bounded channels — windowing and conditioning → features → classifier → smoothing, hand
//! command and outputs. Every window gives exactly one decision, in order; in real-time mode a
//! full channel is counted as an overrun and waited on, never skipped. Buffers for windows
//! and feature vectors circulate through return channels, so memory stays flat. See
//! `docs/streaming.md`.

pub mod frame;
pub mod hand_sink;
pub mod latency;
pub mod smoothing;
pub mod source;

use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use crossbeam_channel::{bounded, TrySendError};
use ndarray::ArrayView2;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::features::FeatureExtractor;
use crate::model::decoder::CalibrationSource;
use crate::model::{Adaptation, Decoder, Model};
use crate::signal::Calibration;

pub use hand_sink::{is_grasp_token, HandConfig, HandReport, HandSink, HandTarget};
pub use latency::{LatencyHistogram, LatencySummary};
pub use smoothing::{Outcome, Smoother, SmoothingConfig};
pub use source::{Input, Segment, SourceEvent, SourceStats, Speed};

/// The decision budget: a grasp decision must reach the hand within 250 ms.
pub const BUDGET_US: f64 = 250_000.0;
/// Capacity of every channel between stages.
pub const CHANNEL_CAPACITY: usize = 64;
/// Windows in flight in `--speed max`. Measured on 2 cores (female_1, `myograsp bench`,
/// 4 runs each): with 2 the stages mostly wait on each other's wake-ups (2 300–3 900 × real
/// time); 4 gives 5 100–6 200 × with p99 latency 310–390 µs; 8 adds queueing latency (p99
/// 420–660 µs) for little more throughput.
pub const MAX_SPEED_IN_FLIGHT: usize = 4;
/// Most classes a model may have in the stream (votes travel in a fixed array).
pub const MAX_CLASSES: usize = 32;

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
    /// One JSON object per decision.
    pub decisions: Option<PathBuf>,
    /// A live status line on stderr.
    pub status: bool,
}

/// What a stream reports at its end.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Decisions made (one per window).
    pub decisions: u64,
    /// Decision latency: last sample of the window in → hand command written.
    pub latency_us: LatencySummary,
    /// Decisions over the 250 ms budget.
    pub over_budget: u64,
    /// Seconds of signal per second of wall time.
    pub realtime_factor: f64,
    /// Times a stage was behind in real-time mode (the source found the pipeline full).
    pub overruns: u64,
    /// Seconds of signal streamed.
    pub stream_seconds: f64,
    /// Wall time.
    pub wall_seconds: f64,
    /// Windows rejected because they held unusable samples.
    pub invalid_windows: u64,
    /// Share of windows labelled with a model class whose raw decision equals the label.
    pub accuracy_raw: Option<f64>,
    /// Share of labelled windows whose grasp sent to the hand is the label's grasp (`rest` for
    /// windows labelled `rest`): the raw decision after smoothing.
    pub accuracy_decided: Option<f64>,
    /// Decisions per grasp sent to the hand.
    pub grasps: BTreeMap<String, u64>,
    /// What the source reported.
    pub source: SourceStats,
    /// What the hand did (`--hand sim` or `serial:`).
    pub hand: HandReport,
}

struct WindowMeta {
    seq: u64,
    end_sample: u64,
    start: usize,
    segment: Arc<Segment>,
    mav: f64,
    valid: bool,
    /// Why an invalid window was rejected.
    flaw: Option<&'static str>,
    entered: Instant,
}

struct WindowMsg {
    meta: WindowMeta,
    data: Vec<f64>,
}

struct FeatureMsg {
    meta: WindowMeta,
    features: Vec<f64>,
}

struct DecisionMsg {
    meta: WindowMeta,
    class: usize,
    confidence: f64,
    votes: [u32; MAX_CLASSES],
}

const STOPPED: &str = "pipeline stopped";

fn stage_err(stage: &str, e: impl std::fmt::Display) -> Error {
    Error::data(format!("stream stage `{stage}`"), e.to_string())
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
    if classes > MAX_CLASSES {
        return Err(Error::data(
            "stream",
            format!("{classes} classes; the stream carries at most {MAX_CLASSES}"),
        )
        .into());
    }
    let mut smoother = Smoother::new(&opts.smoothing, classes)?;
    // Every class resolved to its grasp before the stream starts: a class that the grasp
    // library does not know is an error now, not a command the hand would be sent later.
    if sink.drives_a_hand() {
        let builtin;
        let library = match &opts.grasps {
            Some(l) => l,
            None => {
                builtin = crate::control::GraspLibrary::builtin();
                &builtin
            }
        };
        for c in &model.classes {
            let g = opts.hand.grasp_of(c);
            if g != "rest" && library.grasp(g).is_none() {
                return Err(Error::config(
                    "hand.labels",
                    format!(
                        "class {} maps to {}, which is not a grasp of the library (rest, {}); map it in [hand.labels]",
                        serde_json::Value::from(c.as_str()),
                        serde_json::Value::from(g),
                        library.names()
                    ),
                ).into());
            }
        }
    }
    let (len, inc) = (model.windowing.len, model.windowing.inc);
    let clip_run = crate::signal::clip_run(model.fs_hz);
    let ch = model.channels;
    let fs = model.fs_hz;
    let replay_data = match input {
        Input::Replay(p) => {
            let d = crate::io::Dataset::load(p, Some(fs))?;
            model.check_fits(&d, &p.display().to_string())?;
            Some(d)
        }
        _ => None,
    };
    // The calibration of every subject the stream may meet, fixed before it starts.
    let default_subject = match (&opts.subject, &replay_data) {
        (Some(s), _) => s.clone(),
        (None, _) if model.calibrations.len() == 1 => model.calibrations[0].subject.clone(),
        (None, Some(d)) if d.subjects().len() == 1 => d.subjects()[0].clone(),
        (None, _) => {
            let names: Vec<&str> = model
                .calibrations
                .iter()
                .map(|c| c.subject.as_str())
                .collect();
            return Err(Error::config(
                "--subject",
                format!(
                    "the model holds several calibrations ({}); name one",
                    names.join(", ")
                ),
            )
            .into());
        }
    };
    if matches!(opts.adapt, Adaptation::Labelled(_)) {
        return Err(Error::config(
            "--adapt",
            "a stream adapts `none` or `unsupervised`; make a labelled refit first with `myograsp adapt`",
        ).into());
    }
    let session_calibrations = match (opts.calibration, &replay_data) {
        (CalibrationSource::Model, _) => None,
        (CalibrationSource::Session, Some(d)) => {
            Some(crate::signal::calibrate_subjects(d, &model.config.signal)?)
        }
        (CalibrationSource::Session, None) => {
            return Err(Error::config(
                "--calibration",
                "`session` derives the calibration from the whole recording: it needs a file input, not a live stream",
            ).into())
        }
    };
    // A subject named on the command line must be in the model. Otherwise each segment's own
    // subject is used, or the model's only calibration (the wearer's) when it has one.
    let calibration_of = |subject: &str| -> Result<Calibration> {
        if let Some(cals) = &session_calibrations {
            return cals
                .iter()
                .find(|(s, _)| s == subject)
                .map(|(_, c)| c.clone())
                .ok_or_else(|| {
                    stage_err(
                        "calibration",
                        format!("no session calibration for `{subject}`"),
                    )
                });
        }
        // A subject the input names (`# subject:`, a file's stem) must be in the model, as
        // one named with --subject must: no silent fallback to another wearer's calibration.
        let found = match &opts.subject {
            Some(named) => model.calibration_for(Some(named)),
            None => model.calibration_for(Some(subject)),
        };
        found.map(|c| c.calibration.clone()).ok_or_else(|| {
            let wanted = opts.subject.as_deref().unwrap_or(subject);
            let names: Vec<&str> = model.calibrations.iter().map(|c| c.subject.as_str()).collect();
            Error::config(
                "--subject",
                format!(
                    "the model has no calibration for `{wanted}` (it has: {}); name one with --subject, or use --calibration session on a file; a live stream never calibrates on itself",
                    names.join(", ")
                ),
            )
        })
    };
    // Check every replayed subject up front, so a stream cannot fail half-way for this.
    if let Some(d) = &replay_data {
        for s in d.subjects() {
            calibration_of(&s)?;
        }
    }
    let mut decisions_out = match &opts.decisions {
        Some(p) => Some((
            std::io::BufWriter::new(std::fs::File::create(p).map_err(|e| Error::io(p, e))?),
            p.clone(),
        )),
        None => None,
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
        let credit_tx = credit_tx; // owned here, so it can be dropped when deciding ends
                                   // Source.
        let source = scope.spawn(|| -> Result<SourceStats> {
            let tx = tx_src;
            let emit = |ev: SourceEvent| -> Result<()> {
                let ev = if realtime {
                    match tx.try_send(ev) {
                        Ok(()) => return Ok(()),
                        Err(TrySendError::Full(ev)) => {
                            overruns.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            ev
                        }
                        Err(TrySendError::Disconnected(_)) => {
                            return Err(stage_err("source", STOPPED))
                        }
                    }
                } else {
                    ev
                };
                tx.send(ev).map_err(|_| stage_err("source", STOPPED))
            };
            match input {
                Input::Replay(_) => {
                    let d = replay_data
                        .as_ref()
                        .ok_or_else(|| stage_err("source", "no data"))?;
                    source::replay(d, opts.speed, fs, emit)
                }
                Input::Stdin => {
                    source::csv_stream(std::io::stdin().lock(), ch, fs, &default_subject, emit)
                }
                Input::Serial { path, baud } => {
                    source::serial(path, *baud, ch, &default_subject, emit)
                }
            }
        });

        // Windowing and conditioning.
        let windower = scope.spawn(|| -> Result<()> {
            let (rx, tx, free, credits) = (rx_src, tx_win, free_win_rx, credit_rx);
            let mut ring = vec![0.0f64; len * ch];
            let mut raw = ndarray::Array2::<f64>::zeros((len, ch));
            let mut count = 0usize; // samples in the current segment
            let mut global = 0u64;
            let mut seq = 0u64;
            let mut segment: Option<(Arc<Segment>, Calibration)> = None;
            for ev in rx {
                match ev {
                    SourceEvent::Segment(s) => {
                        let cal = calibration_of(&s.subject)?;
                        segment = Some((s, cal));
                        count = 0;
                    }
                    SourceEvent::Samples(data) => {
                        // The samples enter the pipeline now (time spent queued in front of
                        // it in `--speed max` is the replay's, not the pipeline's).
                        let entered = Instant::now();
                        let (seg, cal) = segment
                            .as_ref()
                            .ok_or_else(|| stage_err("windowing", "samples before a segment"))?;
                        for sample in data.chunks_exact(ch) {
                            let slot = count % len;
                            ring[slot * ch..(slot + 1) * ch].copy_from_slice(sample);
                            count += 1;
                            global += 1;
                            if count >= len && (count - len).is_multiple_of(inc) {
                                credits
                                    .recv()
                                    .map_err(|_| stage_err("windowing", STOPPED))?;
                                // Waiting for a credit is the replay being held back, not
                                // pipeline latency: the window enters when it may proceed.
                                let entered = if realtime { entered } else { Instant::now() };
                                // Unroll the ring into time order, then condition.
                                for k in 0..len {
                                    let src = (count - len + k) % len;
                                    for c in 0..ch {
                                        raw[[k, c]] = ring[src * ch + c];
                                    }
                                }
                                let mut buf =
                                    free.try_recv().unwrap_or_else(|_| vec![0.0; ch * len]);
                                let view = ndarray::ArrayViewMut2::from_shape((ch, len), &mut buf)
                                    .map_err(|e| stage_err("windowing", e))?;
                                let flaw = if cal.condition(raw.view(), view).is_err() {
                                    if raw.iter().any(|v| !v.is_finite()) {
                                        Some("non-finite")
                                    } else {
                                        Some("out of range")
                                    }
                                } else if crate::signal::clipped(raw.view(), clip_run) {
                                    Some("clipped")
                                } else {
                                    None
                                };
                                let valid = flaw.is_none();
                                let mav = if valid {
                                    buf.iter().map(|v| v.abs()).sum::<f64>() / buf.len() as f64
                                } else {
                                    0.0
                                };
                                let meta = WindowMeta {
                                    seq,
                                    end_sample: global - 1,
                                    start: count - len,
                                    segment: seg.clone(),
                                    mav,
                                    valid,
                                    flaw,
                                    entered,
                                };
                                seq += 1;
                                tx.send(WindowMsg { meta, data: buf })
                                    .map_err(|_| stage_err("windowing", STOPPED))?;
                            }
                        }
                    }
                }
            }
            Ok(())
        });

        // Features.
        let featurer = scope.spawn(|| -> Result<()> {
            let (rx, tx, free_back, free) = (rx_win, tx_feat, free_win_tx, free_feat_rx);
            let mut ex: Box<dyn FeatureExtractor> = model.config.features.build(len, ch)?;
            let n = ex.len();
            let panic_at = injected_panic("features");
            for msg in rx {
                if panic_at == Some(msg.meta.seq) {
                    panic!("injected fault: features stage at window {}", msg.meta.seq);
                }
                let mut f = free.try_recv().unwrap_or_else(|_| vec![0.0; n]);
                if msg.meta.valid {
                    let view = ArrayView2::from_shape((ch, len), &msg.data)
                        .map_err(|e| stage_err("features", e))?;
                    ex.extract(view, &mut f)?;
                }
                let _ = free_back.try_send(msg.data);
                tx.send(FeatureMsg {
                    meta: msg.meta,
                    features: f,
                })
                .map_err(|_| stage_err("features", STOPPED))?;
            }
            Ok(())
        });

        // Classifier.
        let classifier = scope.spawn(|| -> Result<()> {
            let (rx, tx, free_back) = (rx_feat, tx_dec, free_feat_tx);
            // The decoder's calibration does not matter here: windows arrive conditioned.
            let cal = model.calibrations[0].calibration.clone();
            let mut decoder = Decoder::new(model, cal, opts.adapt)?;
            for mut msg in rx {
                let mut votes = [0u32; MAX_CLASSES];
                let (class, confidence) = if msg.meta.valid {
                    let d = decoder.decide_features(&mut msg.features);
                    votes[..classes].copy_from_slice(decoder.votes());
                    (d.class, d.confidence)
                } else {
                    (0, 0.0)
                };
                let _ = free_back.try_send(msg.features);
                tx.send(DecisionMsg {
                    meta: msg.meta,
                    class,
                    confidence,
                    votes,
                })
                .map_err(|_| stage_err("classifier", STOPPED))?;
            }
            Ok(())
        });

        // Smoothing, hand command, outputs (this thread).
        let mut hist = LatencyHistogram::default();
        let mut over = 0u64;
        let mut grasps: BTreeMap<String, u64> = BTreeMap::new();
        let (mut labelled, mut correct, mut invalid) = (0u64, 0u64, 0u64);
        let (mut judged, mut right) = (0u64, 0u64);
        let mut expected_seq = 0u64;
        // Decisions carried through to the hand and the outputs (a decision whose hand
        // command failed is not one of them).
        let mut completed = 0u64;
        let mut last_status = Instant::now();
        let mut current_grasp = String::from("rest");
        let decide = (|| -> Result<()> {
            for d in rx_dec.iter() {
                if d.meta.seq != expected_seq {
                    return Err(stage_err(
                        "decision",
                        format!("window {} arrived, {} expected", d.meta.seq, expected_seq),
                    ));
                }
                expected_seq += 1;
                let outcome = if d.meta.valid {
                    smoother.push(d.class, d.confidence, d.meta.mav)
                } else {
                    invalid += 1;
                    Outcome::Rejected
                };
                match outcome {
                    Outcome::Class(c) => {
                        current_grasp = opts.hand.grasp_of(&model.classes[c]).to_string()
                    }
                    Outcome::Rest => current_grasp = "rest".into(),
                    Outcome::Rejected => {} // the hand keeps its grasp
                }
                sink.send(&current_grasp)?;
                let latency = d.meta.entered.elapsed().as_secs_f64() * 1e6;
                sink.advance()?;
                let _ = credit_tx.try_send(());
                hist.record(latency);
                if latency > BUDGET_US {
                    over += 1;
                }
                *grasps.entry(current_grasp.clone()).or_default() += 1;
                if let Some(label) = &d.meta.segment.label {
                    let is_class = model.classes.iter().any(|c| c == label);
                    if is_class && d.meta.valid {
                        labelled += 1;
                        if model.classes[d.class] == *label {
                            correct += 1;
                        }
                    }
                    if is_class || label == "rest" {
                        judged += 1;
                        let expected = if is_class {
                            opts.hand.grasp_of(label)
                        } else {
                            "rest"
                        };
                        if current_grasp == expected {
                            right += 1;
                        }
                    }
                }
                if let Some((w, p)) = &mut decisions_out {
                    write_decision(w, &d, model, &current_grasp, outcome, latency, classes)
                        .map_err(|e| Error::io(p.as_path(), e))?;
                }
                completed += 1;
                if opts.status && last_status.elapsed().as_millis() >= 200 {
                    last_status = Instant::now();
                    let rate = expected_seq as f64 / t0.elapsed().as_secs_f64().max(1e-9);
                    eprint!(
                        "\r{:<10} latency {:>8.0} µs  {:>8.1} decisions/s  {} decisions",
                        current_grasp, latency, rate, expected_seq
                    );
                }
            }
            Ok(())
        })();
        if opts.status {
            eprintln!();
        }
        // Hang up both ways so every upstream stage sees the end: decisions no longer
        // taken, and no more credits (the windower may be waiting for one).
        drop(rx_dec);
        drop(credit_tx);
        // Join every stage; the first error (or panic) wins, upstream errors first.
        let joined = [
            ("source", source.join().map(|r| r.map(Some))),
            ("windowing", windower.join().map(|r| r.map(|_| None))),
            ("features", featurer.join().map(|r| r.map(|_| None))),
            ("classifier", classifier.join().map(|r| r.map(|_| None))),
        ];
        let mut stats = None;
        let mut errors: Vec<Error> = Vec::new();
        for (name, j) in joined {
            match j {
                Err(_) => errors.push(stage_err(name, "panicked")),
                Ok(Err(e)) => errors.push(e),
                Ok(Ok(Some(s))) => stats = Some(s),
                Ok(Ok(None)) => {}
            }
        }
        // Report the cause, not the stages that merely saw the pipeline stop after it.
        let failure = match decide {
            Err(e) => Some(e),
            Ok(()) => match errors
                .iter()
                .position(|e| !e.to_string().ends_with(STOPPED))
            {
                Some(i) => Some(errors.swap_remove(i)),
                None => errors.pop(),
            },
        };
        let failure = failure.or_else(|| {
            stats
                .is_none()
                .then(|| stage_err("source", "no statistics"))
        });
        let source = stats.unwrap_or_default();
        let wall = t0.elapsed().as_secs_f64();
        let stream_seconds = source.samples as f64 / fs;
        let summary = Summary {
            decisions: completed,
            latency_us: hist.summary(),
            over_budget: over,
            realtime_factor: stream_seconds / wall.max(1e-9),
            overruns: overruns.load(std::sync::atomic::Ordering::Relaxed),
            stream_seconds,
            wall_seconds: wall,
            invalid_windows: invalid,
            accuracy_raw: (labelled > 0).then(|| correct as f64 / labelled as f64),
            accuracy_decided: (judged > 0).then(|| right as f64 / judged as f64),
            grasps,
            source,
            hand: sink.report().clone(),
        };
        match failure {
            Some(e) => Err(Failed {
                error: e,
                summary: Some(Box::new(summary)),
            }),
            None => Ok(summary),
        }
    });
    if let Some((w, p)) = &mut decisions_out {
        w.flush().map_err(|e| Error::io(p.as_path(), e))?;
    }
    if result.is_err() {
        // Whatever stopped the stream, the hand is not left driving towards the last grasp.
        sink.safe_stop();
    }
    result
}

/// Fault injection for the reliability tests: `MYOGRASP_INJECT_PANIC=<stage>:<window>`
/// makes that stage panic at that window (the `features` stage). Read once per
/// stream; unset, it costs one comparison per window.
fn injected_panic(stage: &str) -> Option<u64> {
    let v = std::env::var("MYOGRASP_INJECT_PANIC").ok()?;
    let (s, at) = v.split_once(':')?;
    (s == stage).then(|| at.parse().ok()).flatten()
}

fn write_decision(
    w: &mut impl Write,
    d: &DecisionMsg,
    model: &Model,
    grasp: &str,
    outcome: Outcome,
    latency: f64,
    classes: usize,
) -> std::io::Result<()> {
    let m = &d.meta;
    write!(
        w,
        "{{\"seq\":{},\"window_end_sample\":{},\"start_sample\":{}",
        m.seq, m.end_sample, m.start
    )?;
    if let Some(l) = &m.segment.label {
        write!(w, ",\"label\":{}", serde_json::Value::from(l.as_str()))?;
    }
    if let Some(t) = m.segment.trial {
        write!(w, ",\"trial\":{t}")?;
    }
    let class = if m.valid {
        model.classes[d.class].as_str()
    } else {
        ""
    };
    let what = match outcome {
        Outcome::Class(_) => "class",
        Outcome::Rejected if !m.valid => "invalid",
        Outcome::Rejected => "rejected",
        Outcome::Rest => "rest",
    };
    write!(
        w,
        ",\"class\":{},\"grasp\":{},\"smoothing\":\"{what}\"",
        serde_json::Value::from(class),
        serde_json::Value::from(grasp)
    )?;
    if let Some(f) = m.flaw {
        write!(w, ",\"flaw\":\"{f}\"")?;
    }
    // Through serde_json, so a number can never be written as `inf` or `NaN`.
    write!(
        w,
        ",\"mav\":{},\"scores\":[",
        serde_json::Value::from(m.mav)
    )?;
    for (i, v) in d.votes[..classes].iter().enumerate() {
        if i > 0 {
            write!(w, ",")?;
        }
        write!(w, "{v}")?;
    }
    writeln!(
        w,
        "],\"confidence\":{:.6},\"latency_us\":{latency:.1}}}",
        d.confidence
    )
}

/// Whether to draw the live status line: only on a terminal.
pub fn status_wanted() -> bool {
    std::io::stderr().is_terminal()
}
