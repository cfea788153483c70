//! Guided recording sessions (`myograsp record`): a cue schedule read from a protocol file
//! (rest, then each grasp in turn, with a countdown, for a number of repetitions, as
//! BioPatRec's recording sessions run), and a recorder that labels every incoming sample
//! with the phase it falls in and writes it to a myograsp CSV as it arrives.
//!
//! The schedule runs on the **sample count**, not the wall clock: with a live amplifier the
//! two agree, and a recording on standard input is labelled exactly the same way. A gap
//! that the source reports (serial frames lost by the counter) advances the schedule by the
//! lost samples, so the labels stay aligned with the cues the wearer saw; the lost samples
//! are counted and reported, never invented. See `docs/recording.md`.

use std::io::Write;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::io::RecordingWriter;
use crate::stream::source::SourceEvent;

/// A cue of the protocol: the class label written to the file and the prompt shown.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CueSpec {
    /// The label in the recording (the class `train` learns), e.g. `cyl`.
    pub label: String,
    /// What the wearer reads, e.g. `power grip`; the label when unset.
    pub prompt: Option<String>,
}

/// An optional block of maximal contractions before the session, written to its own file
/// for `[signal] mvc_recording`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MvcSpec {
    /// Contractions.
    pub repetitions: usize,
    /// Seconds of each contraction.
    pub contraction_s: f64,
    /// Seconds of rest before each.
    pub rest_s: f64,
}

impl Default for MvcSpec {
    fn default() -> Self {
        MvcSpec {
            repetitions: 2,
            contraction_s: 5.0,
            rest_s: 5.0,
        }
    }
}

/// A recording protocol (the `--protocol` TOML file).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// The amplifier's sampling rate in Hz (serial frames do not carry it).
    pub fs_hz: f64,
    /// Channels per sample.
    pub channels: usize,
    /// The wearer's name in the recording; `--subject` wins.
    #[serde(default)]
    pub subject: Option<String>,
    /// Times through the cue list.
    #[serde(default = "default_repetitions")]
    pub repetitions: usize,
    /// Seconds each contraction is held.
    #[serde(default = "default_hold")]
    pub contraction_s: f64,
    /// Seconds of rest before each contraction (recorded, labelled `rest_label`).
    #[serde(default = "default_hold")]
    pub rest_s: f64,
    /// Seconds of countdown shown at the end of each rest.
    #[serde(default = "default_countdown")]
    pub countdown_s: usize,
    /// The label of the rest phases.
    #[serde(default = "default_rest")]
    pub rest_label: String,
    /// The cues, in the order they are shown in each repetition.
    pub cues: Vec<CueSpec>,
    /// Maximal contractions recorded first, to their own file.
    #[serde(default)]
    pub mvc: Option<MvcSpec>,
}

fn default_repetitions() -> usize {
    3
}
fn default_hold() -> f64 {
    3.0
}
fn default_countdown() -> usize {
    3
}
fn default_rest() -> String {
    "rest".into()
}

/// Most phases a protocol may schedule, and longest phase in seconds.
const MAX_PHASES: usize = 10_000;
const MAX_PHASE_S: f64 = 600.0;

impl Protocol {
    /// Reads and checks a protocol file; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Protocol> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let p: Protocol =
            toml::from_str(&text).map_err(|e| Error::format(path, "", e.message().to_string()))?;
        p.check()
            .map_err(|e| Error::format(path, "", e.to_string()))?;
        Ok(p)
    }

    /// Checks every value's range.
    pub fn check(&self) -> Result<()> {
        use crate::error::check_range as range;
        range("fs_hz", self.fs_hz, 1.0, 1e6)?;
        if !(1..=crate::stream::frame::MAX_CHANNELS).contains(&self.channels) {
            return Err(Error::config(
                "channels",
                format!(
                    "{} is not within 1..={}",
                    self.channels,
                    crate::stream::frame::MAX_CHANNELS
                ),
            ));
        }
        range("contraction_s", self.contraction_s, 0.05, MAX_PHASE_S)?;
        range("rest_s", self.rest_s, 0.0, MAX_PHASE_S)?;
        if self.cues.is_empty() {
            return Err(Error::config("cues", "no cues: add [[cues]] label = \"…\""));
        }
        let mut labels: std::collections::HashSet<&str> = std::collections::HashSet::new();
        for c in &self.cues {
            let l = c.label.trim();
            if l.is_empty() || l == self.rest_label || !labels.insert(l) {
                return Err(Error::config(
                    "cues",
                    format!(
                        "label `{}` is empty, the rest label, or given twice",
                        c.label
                    ),
                ));
            }
        }
        if self.rest_label.trim().is_empty() {
            return Err(Error::config("rest_label", "is empty"));
        }
        let phases = self
            .repetitions
            .saturating_mul(self.cues.len())
            .saturating_mul(2);
        if self.repetitions == 0 || phases > MAX_PHASES {
            return Err(Error::config(
                "repetitions",
                format!(
                    "{} repetitions of {} cues: between 1 and {MAX_PHASES} phases",
                    self.repetitions,
                    self.cues.len()
                ),
            ));
        }
        if let Some(m) = &self.mvc {
            range("mvc.contraction_s", m.contraction_s, 0.05, MAX_PHASE_S)?;
            range("mvc.rest_s", m.rest_s, 0.0, MAX_PHASE_S)?;
            if !(1..=20).contains(&m.repetitions) {
                return Err(Error::config("mvc.repetitions", "not within 1..=20"));
            }
        }
        Ok(())
    }

    fn samples(&self, seconds: f64) -> usize {
        (seconds * self.fs_hz).round() as usize
    }

    /// The phases in order: the MVC block's (when set), then for each repetition and cue a
    /// rest and the contraction.
    pub fn schedule(&self) -> Vec<Phase> {
        let mut phases = Vec::new();
        let mut rest_trial = 0usize;
        if let Some(m) = &self.mvc {
            for r in 0..m.repetitions {
                phases.push(Phase {
                    block: Block::Mvc,
                    kind: PhaseKind::Rest,
                    label: self.rest_label.clone(),
                    prompt: "rest".into(),
                    trial: r,
                    repetition: r,
                    samples: self.samples(m.rest_s),
                });
                phases.push(Phase {
                    block: Block::Mvc,
                    kind: PhaseKind::Contraction,
                    label: "mvc".into(),
                    prompt: "MAXIMAL CONTRACTION".into(),
                    trial: r,
                    repetition: r,
                    samples: self.samples(m.contraction_s),
                });
            }
        }
        for r in 0..self.repetitions {
            for c in &self.cues {
                phases.push(Phase {
                    block: Block::Session,
                    kind: PhaseKind::Rest,
                    label: self.rest_label.clone(),
                    prompt: "rest".into(),
                    trial: rest_trial,
                    repetition: r,
                    samples: self.samples(self.rest_s),
                });
                rest_trial += 1;
                phases.push(Phase {
                    block: Block::Session,
                    kind: PhaseKind::Contraction,
                    label: c.label.trim().to_string(),
                    prompt: c.prompt.clone().unwrap_or_else(|| c.label.clone()),
                    trial: r,
                    repetition: r,
                    samples: self.samples(self.contraction_s),
                });
            }
        }
        phases.retain(|p| p.samples > 0);
        phases
    }
}

/// Which file a phase goes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// The MVC block's own file.
    Mvc,
    /// The session file.
    Session,
}

/// Rest or contraction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseKind {
    /// Relax.
    Rest,
    /// Hold the cued grasp.
    Contraction,
}

/// One scheduled phase.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// The file it is written to.
    pub block: Block,
    /// Rest or contraction.
    pub kind: PhaseKind,
    /// The label written.
    pub label: String,
    /// What the wearer reads.
    pub prompt: String,
    /// The trial id written (per label, in order).
    pub trial: usize,
    /// 0-based repetition.
    pub repetition: usize,
    /// Length in samples.
    pub samples: usize,
}

/// What the recorder tells the wearer, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Cue<'a> {
    /// A phase begins.
    Begin {
        /// The phase.
        phase: &'a Phase,
        /// The next contraction, when this is a rest.
        next: Option<&'a Phase>,
        /// Repetitions in the phase's block.
        repetitions: usize,
    },
    /// Seconds left before the next contraction (shown at the end of a rest).
    Countdown {
        /// Whole seconds left.
        seconds: usize,
        /// The contraction that follows.
        next: &'a Phase,
    },
}

/// A gap the source reported.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Gap {
    /// Schedule position (in samples) where the lost samples began.
    pub at_sample: u64,
    /// Samples lost.
    pub lost: u64,
    /// The phase they fell in (label and trial).
    pub phase: String,
}

/// What a finished (or interrupted) session holds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RecordReport {
    /// Samples written to the session file.
    pub session_samples: u64,
    /// Samples written to the MVC file.
    pub mvc_samples: u64,
    /// Samples the source delivered after the last phase ended (not written).
    pub after_end: u64,
    /// Gaps in the source too long to bridge.
    pub gaps: Vec<Gap>,
    /// Samples interpolated across short gaps of the source (written, and counted here).
    pub bridged: u64,
    /// Samples with a value that was not finite or beyond
    /// ±[`crate::signal::MAX_SAMPLE_MAGNITUDE`]: each such value is written as its channel's
    /// last usable one, so the file stays trainable.
    pub replaced: u64,
    /// Session samples in finished phases (what a cut session keeps).
    pub session_committed: u64,
    /// MVC samples in finished phases.
    pub mvc_committed: u64,
    /// Phases completed, of all scheduled.
    pub phases_done: usize,
    /// Phases scheduled.
    pub phases: usize,
}

impl RecordReport {
    /// Whether every phase was recorded.
    pub fn complete(&self) -> bool {
        self.phases_done == self.phases
    }

    /// Samples the source lost in gaps too long to bridge.
    pub fn lost(&self) -> u64 {
        self.gaps.iter().map(|g| g.lost).sum()
    }

    /// Samples not measured as they should have been: lost, bridged, or holding a
    /// replaced value, as a share of the samples scheduled so far.
    pub fn degraded_share(&self) -> f64 {
        let scheduled = self.session_samples + self.mvc_samples + self.lost();
        let bad = self.lost() + self.bridged + self.replaced;
        bad as f64 / scheduled.max(1) as f64
    }
}

/// Labels incoming samples by the schedule and writes them; hand it every source event.
pub struct Recorder<'a, W: Write, M: Write> {
    phases: &'a [Phase],
    protocol: &'a Protocol,
    session: RecordingWriter<W>,
    mvc: Option<RecordingWriter<M>>,
    /// Index of the current phase.
    current: usize,
    /// Schedule position within the current phase, in samples.
    within: usize,
    /// Schedule position overall.
    position: u64,
    begun: bool,
    last_countdown: Option<usize>,
    /// Each channel's last usable value (what an unusable one is written as).
    last_good: Vec<f64>,
    /// The sample being written, its unusable values replaced.
    clean: Vec<f64>,
    report: RecordReport,
}

impl<'a, W: Write, M: Write> Recorder<'a, W, M> {
    /// A recorder for `phases` (from `protocol.schedule()`), writing the session to
    /// `session` and the MVC block, when scheduled, to `mvc`.
    pub fn new(
        protocol: &'a Protocol,
        phases: &'a [Phase],
        session: RecordingWriter<W>,
        mvc: Option<RecordingWriter<M>>,
    ) -> Result<Self> {
        if phases.iter().any(|p| p.block == Block::Mvc) && mvc.is_none() {
            return Err(Error::config(
                "mvc",
                "the schedule has an MVC block but no MVC file",
            ));
        }
        Ok(Recorder {
            phases,
            protocol,
            session,
            mvc,
            current: 0,
            within: 0,
            position: 0,
            begun: false,
            last_countdown: None,
            last_good: vec![0.0; protocol.channels],
            clean: vec![0.0; protocol.channels],
            report: RecordReport {
                phases: phases.len(),
                ..RecordReport::default()
            },
        })
    }

    /// Announces the first phase (before any sample arrives).
    pub fn start(&mut self, cue: &mut impl FnMut(Cue<'_>)) {
        self.announce(cue);
    }

    /// Whether the schedule has ended.
    pub fn finished(&self) -> bool {
        self.current >= self.phases.len()
    }

    fn next_contraction(&self, from: usize) -> Option<&'a Phase> {
        self.phases
            .get(from + 1)
            .filter(|p| p.kind == PhaseKind::Contraction)
    }

    fn repetitions(&self, block: Block) -> usize {
        match block {
            Block::Mvc => self.protocol.mvc.as_ref().map_or(0, |m| m.repetitions),
            Block::Session => self.protocol.repetitions,
        }
    }

    /// Announces the current phase if it has not been, and the countdown when due.
    fn announce(&mut self, cue: &mut impl FnMut(Cue<'_>)) {
        let phases = self.phases;
        let Some(p) = phases.get(self.current) else {
            return;
        };
        if !self.begun {
            self.begun = true;
            self.last_countdown = None;
            cue(Cue::Begin {
                phase: p,
                next: if p.kind == PhaseKind::Rest {
                    self.next_contraction(self.current)
                } else {
                    None
                },
                repetitions: self.repetitions(p.block),
            });
        }
        if p.kind == PhaseKind::Rest {
            if let Some(next) = self.next_contraction(self.current) {
                let left = (p.samples - self.within) as f64 / self.protocol.fs_hz;
                let secs = left.ceil() as usize;
                if secs <= self.protocol.countdown_s
                    && secs > 0
                    && self.last_countdown != Some(secs)
                {
                    self.last_countdown = Some(secs);
                    cue(Cue::Countdown {
                        seconds: secs,
                        next,
                    });
                }
            }
        }
    }

    /// Moves the schedule on by `n` samples without writing (lost samples), announcing the
    /// phases it crosses.
    fn skip(&mut self, mut n: u64, cue: &mut impl FnMut(Cue<'_>)) {
        while n > 0 && !self.finished() {
            let left = (self.phases[self.current].samples - self.within) as u64;
            let step = n.min(left);
            self.within += step as usize;
            self.position += step;
            n -= step;
            self.end_phase_if_full(cue);
        }
    }

    fn end_phase_if_full(&mut self, cue: &mut impl FnMut(Cue<'_>)) {
        if self.within >= self.phases[self.current].samples {
            self.current += 1;
            self.within = 0;
            self.begun = false;
            self.report.phases_done += 1;
            self.report.session_committed = self.report.session_samples;
            self.report.mvc_committed = self.report.mvc_samples;
            // The phase is whole on disk: a session cut short keeps everything so far.
            let _ = self.session.flush();
            if let Some(m) = self.mvc.as_mut() {
                let _ = m.flush();
            }
            self.announce(cue);
        }
    }

    /// Takes one source event. Returns `Ok(false)` once the schedule has ended (the caller
    /// stops the source).
    pub fn push(&mut self, ev: SourceEvent, cue: &mut impl FnMut(Cue<'_>)) -> Result<bool> {
        let ch = self.protocol.channels;
        match ev {
            SourceEvent::Segment(s) => {
                if s.lost_before > 0 && !self.finished() {
                    let p = &self.phases[self.current];
                    self.report.gaps.push(Gap {
                        at_sample: self.position,
                        lost: s.lost_before,
                        phase: format!("{} {}", p.label, p.trial),
                    });
                    self.skip(s.lost_before, cue);
                }
            }
            SourceEvent::Bridged(n) => self.report.bridged += n,
            SourceEvent::Samples(values) => {
                for frame in values.chunks_exact(ch) {
                    if self.finished() {
                        self.report.after_end += 1;
                        continue;
                    }
                    self.announce(cue);
                    let mut unusable = false;
                    let values = frame.iter().zip(&mut self.last_good).zip(&mut self.clean);
                    for ((v, good), out) in values {
                        if v.is_finite() && v.abs() <= crate::signal::MAX_SAMPLE_MAGNITUDE {
                            *good = *v;
                        } else {
                            unusable = true;
                        }
                        *out = *good;
                    }
                    self.report.replaced += u64::from(unusable);
                    let p = &self.phases[self.current];
                    let io = |e: std::io::Error| Error::source("writing the recording", e);
                    match p.block {
                        Block::Session => {
                            self.session
                                .sample(p.trial, &p.label, &self.clean)
                                .map_err(io)?;
                            self.report.session_samples += 1;
                        }
                        Block::Mvc => {
                            if let Some(m) = self.mvc.as_mut() {
                                m.sample(p.trial, &p.label, &self.clean).map_err(io)?;
                                self.report.mvc_samples += 1;
                            }
                        }
                    }
                    self.within += 1;
                    self.position += 1;
                    self.end_phase_if_full(cue);
                }
            }
        }
        Ok(!self.finished())
    }

    /// Flushes both files and hands back the report.
    pub fn finish(mut self) -> Result<RecordReport> {
        let io = |e: std::io::Error| Error::source("writing the recording", e);
        self.session.flush().map_err(io)?;
        if let Some(m) = self.mvc.as_mut() {
            m.flush().map_err(io)?;
        }
        Ok(self.report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn protocol() -> Protocol {
        toml::from_str(
            r#"
            fs_hz = 10.0
            channels = 1
            repetitions = 2
            contraction_s = 1.0
            rest_s = 0.5
            countdown_s = 1
            [[cues]]
            label = "cyl"
            prompt = "power grip"
            [[cues]]
            label = "tip"
            "#,
        )
        .unwrap()
    }

    fn run(events: Vec<SourceEvent>) -> (String, RecordReport, Vec<String>) {
        let p = protocol();
        p.check().unwrap();
        let phases = p.schedule();
        let mut out = Vec::new();
        let mut cues = Vec::new();
        let report = {
            let w = RecordingWriter::new(&mut out, p.fs_hz, "s", &["ch1".into()], &[]).unwrap();
            let mut r = Recorder::new(&p, &phases, w, None::<RecordingWriter<Vec<u8>>>).unwrap();
            let mut say = |c: Cue<'_>| {
                cues.push(match c {
                    Cue::Begin { phase, .. } => format!("{} {}", phase.label, phase.trial),
                    Cue::Countdown { seconds, next } => format!("{seconds}>{}", next.label),
                })
            };
            for ev in events {
                if !r.push(ev, &mut say).unwrap() {
                    break;
                }
            }
            r.finish().unwrap()
        };
        (String::from_utf8(out).unwrap(), report, cues)
    }

    #[test]
    fn samples_are_labelled_by_the_schedule_and_cues_come_in_order() {
        // 2 repetitions × 2 cues × (5 rest + 10 contraction samples) = 60 samples, then 7
        // more that are past the end.
        let values: Vec<f64> = (0..67).map(f64::from).collect();
        let (csv, report, cues) = run(vec![SourceEvent::Samples(values)]);
        assert_eq!(
            cues,
            [
                "rest 0", "1>cyl", "cyl 0", "rest 1", "1>tip", "tip 0", "rest 2", "1>cyl", "cyl 1",
                "rest 3", "1>tip", "tip 1"
            ]
        );
        assert_eq!(report.session_samples, 60);
        assert_eq!(report.after_end, 7);
        assert!(report.complete());
        let rows: Vec<&str> = csv.lines().skip(3).collect();
        assert_eq!(rows[0], "trial,label,ch1");
        assert_eq!(rows[1], "0,rest,0.0");
        assert_eq!(rows[6], "0,cyl,5.0");
        assert_eq!(rows[60], "1,tip,59.0");
        assert_eq!(rows.len(), 61);
    }

    #[test]
    fn a_gap_advances_the_schedule_and_is_reported() {
        let seg = |lost| {
            SourceEvent::Segment(Arc::new(crate::stream::source::Segment {
                lost_before: lost,
                ..Default::default()
            }))
        };
        let (csv, report, _) = run(vec![
            seg(0),
            SourceEvent::Samples((0..8).map(f64::from).collect()),
            seg(4),
            SourceEvent::Samples((12..60).map(f64::from).collect()),
        ]);
        assert_eq!(report.session_samples, 56);
        assert_eq!(
            report.gaps,
            [Gap {
                at_sample: 8,
                lost: 4,
                phase: "cyl 0".into()
            }]
        );
        // Sample 12 is where the schedule says: 7 samples into the first contraction.
        let rows: Vec<&str> = csv.lines().skip(4).collect();
        assert_eq!(rows[8], "0,cyl,12.0");
        assert_eq!(rows[55], "1,tip,59.0");
    }

    #[test]
    fn bad_protocols_name_the_field() {
        let mut p = protocol();
        p.cues.push(CueSpec {
            label: "rest".into(),
            prompt: None,
        });
        assert!(p.check().unwrap_err().to_string().contains("cues"));
        let mut p = protocol();
        p.channels = 0;
        assert!(p.check().unwrap_err().to_string().contains("channels"));
        let mut p = protocol();
        p.repetitions = usize::MAX;
        assert!(p.check().unwrap_err().to_string().contains("repetitions"));
        let mut p = protocol();
        p.contraction_s = f64::NAN;
        assert!(p.check().unwrap_err().to_string().contains("contraction_s"));
    }
}
