//! The stream's last stage, on the calling thread: smoothing and the grasp (the decoder's
//! last step), the hand command, the decision records and the summary's counts.

use std::sync::Arc;
use std::time::Instant;

use super::hand_sink::{HandReport, HandSink};
use super::latency::LatencyHistogram;
use super::record::{rounded, DecisionRecord, DecisionWriter};
use super::source::{Segment, SourceStats};
use super::stages::{stage_err, DecisionMsg};
use super::summary::{Summary, BUDGET_US};
use crate::error::Result;
use crate::model::decoder::Grasping;
use crate::model::{Model, Outcome};

/// Wall-clock figures of a finished stream.
pub(super) struct Timing {
    pub(super) wall: f64,
    pub(super) stream_seconds: f64,
    pub(super) overruns: u64,
}

/// The decision thread: smoothing, the hand command, the records and the counts.
pub(super) struct Outputs<'m> {
    model: &'m Model,
    grasping: Grasping,
    hist: LatencyHistogram,
    over: u64,
    per_grasp: Vec<u64>,
    labelled: u64,
    correct: u64,
    invalid: u64,
    bridged: u64,
    judged: u64,
    right: u64,
    /// Decisions carried through to the hand and the outputs (a decision whose hand
    /// command failed is not one of them).
    completed: u64,
    /// The class named `rest`, if the model has one (a rest decision's class index).
    rest_class: Option<usize>,
    /// The label's class and expected grasp of the latest segment, by segment.
    segment: Option<(Arc<Segment>, Option<usize>, Option<crate::model::GraspId>)>,
}

impl<'m> Outputs<'m> {
    pub(super) fn new(model: &'m Model, grasping: Grasping) -> Self {
        Outputs {
            per_grasp: vec![0; grasping.table().len()],
            model,
            grasping,
            hist: LatencyHistogram::default(),
            over: 0,
            labelled: 0,
            correct: 0,
            invalid: 0,
            bridged: 0,
            judged: 0,
            right: 0,
            completed: 0,
            rest_class: model.classes.iter().position(|c| c == "rest"),
            segment: None,
        }
    }

    pub(super) fn run(
        &mut self,
        rx: &crossbeam_channel::Receiver<DecisionMsg>,
        credits: &crossbeam_channel::Sender<()>,
        sink: &mut HandSink,
        decisions: &mut [DecisionWriter],
        status: bool,
        t0: Instant,
    ) -> Result<()> {
        let classes = &self.model.classes;
        let mut expected_seq = 0u64;
        let mut last_status = Instant::now();
        for d in rx.iter() {
            if d.meta.seq != expected_seq {
                return Err(stage_err(
                    "decision",
                    format!("window {} arrived, {} expected", d.meta.seq, expected_seq),
                ));
            }
            expected_seq += 1;
            if d.meta.flaw.is_some() {
                self.invalid += 1;
            }
            if d.meta.bridged > 0 {
                self.bridged += 1;
            }
            let (outcome, grasp) = self.grasping.push(d.decision, d.meta.mav);
            sink.send(grasp)?;
            let name = self.grasping.table().name(grasp);
            let latency = d.meta.entered.elapsed().as_secs_f64() * 1e6;
            sink.advance()?;
            let _ = credits.try_send(());
            self.hist.record(latency);
            if latency > BUDGET_US {
                self.over += 1;
            }
            if let Some(n) = self.per_grasp.get_mut(grasp.index()) {
                *n += 1;
            }
            if d.meta.segment.label.is_some() {
                let same = self
                    .segment
                    .as_ref()
                    .is_some_and(|(s, _, _)| Arc::ptr_eq(s, &d.meta.segment));
                if !same {
                    let label = d.meta.segment.label.as_deref().unwrap_or_default();
                    let class = classes.iter().position(|c| c == label);
                    let expected = self.grasping.table().expected(classes, label);
                    self.segment = Some((d.meta.segment.clone(), class, expected));
                }
                if let Some((_, class, expected)) = &self.segment {
                    if let (Some(c), Some(dec)) = (class, d.decision) {
                        self.labelled += 1;
                        if dec.class == *c {
                            self.correct += 1;
                        }
                    }
                    if let Some(e) = expected {
                        self.judged += 1;
                        if grasp == *e {
                            self.right += 1;
                        }
                    }
                }
            }
            if !decisions.is_empty() {
                let m = &d.meta;
                let record = DecisionRecord {
                    seq: m.seq,
                    window_end_sample: m.end_sample,
                    start_sample: m.start,
                    label: m.segment.label.as_deref(),
                    trial: m.segment.trial,
                    class: d.decision.map_or("", |x| classes[x.class].as_str()),
                    grasp: name,
                    smoothing: match outcome {
                        Outcome::Class(_) => "class",
                        Outcome::Rejected if m.flaw.is_some() => "invalid",
                        Outcome::Rejected => "rejected",
                        Outcome::Rest => "rest",
                    },
                    flaw: m.flaw.map(|f| f.as_str()),
                    bridged: m.bridged,
                    mav: m.mav,
                    scores: &d.votes[..classes.len()],
                    confidence: rounded(d.decision.map_or(0.0, |x| x.confidence), 6),
                    latency_us: rounded(latency, 1),
                    decided: match outcome {
                        Outcome::Class(c) => Some(c),
                        Outcome::Rest => self.rest_class,
                        Outcome::Rejected => None,
                    },
                    probabilities: d.probabilities.as_ref().map(|p| &p[..classes.len()]),
                };
                for w in decisions.iter_mut() {
                    w.write(&record)?;
                }
            }
            self.completed += 1;
            if status && last_status.elapsed().as_millis() >= 200 {
                last_status = Instant::now();
                let rate = expected_seq as f64 / t0.elapsed().as_secs_f64().max(1e-9);
                eprint!(
                    "\r{:<10} latency {:>8.0} µs  {:>8.1} decisions/s  {} decisions",
                    name, latency, rate, expected_seq
                );
            }
        }
        Ok(())
    }

    pub(super) fn summary(&self, t: Timing, source: SourceStats, hand: HandReport) -> Summary {
        let table = self.grasping.table();
        let grasps = self
            .per_grasp
            .iter()
            .enumerate()
            .filter(|(_, &n)| n > 0)
            .map(|(i, &n)| (table.name_at(i).to_string(), n))
            .collect();
        Summary {
            decisions: self.completed,
            latency_us: self.hist.summary(),
            over_budget: self.over,
            realtime_factor: t.stream_seconds / t.wall.max(1e-9),
            overruns: t.overruns,
            stream_seconds: t.stream_seconds,
            wall_seconds: t.wall,
            invalid_windows: self.invalid,
            bridged_windows: self.bridged,
            accuracy_raw: (self.labelled > 0).then(|| self.correct as f64 / self.labelled as f64),
            accuracy_decided: (self.judged > 0).then(|| self.right as f64 / self.judged as f64),
            grasps,
            source,
            hand,
            ended: String::new(),
            safe_state: None,
            calibration: String::new(),
        }
    }
}
