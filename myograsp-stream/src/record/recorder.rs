//! The recorder: labels every incoming sample with the phase of the schedule it falls in,
//! tells the wearer each cue, writes the samples, and reports what it wrote and what the
//! source lost. The last finished repetition (a rest and the contraction it leads to) is held
//! in memory until the next one finishes, so it can be redone ([`Recorder::redo`]); every
//! other finished phase is on disk.

use std::io::Write;

use super::protocol::{Block, Phase, PhaseKind, Protocol};
use crate::error::{Error, Result};
use crate::io::RecordingWriter;
use crate::stream::source::SourceEvent;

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
    /// The source lost samples, told when it happens.
    Gap(Gap),
    /// The last repetition is discarded and recorded again from this phase.
    Redo {
        /// The phase the schedule went back to.
        phase: &'a Phase,
        /// Its 1-based number in the schedule.
        number: usize,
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
    /// That phase's 1-based number in the schedule, as the screen shows it.
    pub phase_number: usize,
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
    /// Repetitions discarded and recorded again.
    pub redone: usize,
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
    /// Samples of the phases not yet on disk (from `held_from` to the current one), each
    /// phase's rows in order, `channels` values a row.
    held: Vec<f64>,
    /// Rows held per phase, from `held_from`.
    held_rows: Vec<usize>,
    /// The first phase not yet on disk.
    held_from: usize,
    /// Schedule position where each phase begins.
    starts: Vec<u64>,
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
            held: Vec::new(),
            held_rows: vec![0],
            held_from: 0,
            starts: phases
                .iter()
                .scan(0u64, |at, p| {
                    let here = *at;
                    *at += p.samples as u64;
                    Some(here)
                })
                .collect(),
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
    fn skip(&mut self, mut n: u64, cue: &mut impl FnMut(Cue<'_>)) -> Result<()> {
        while n > 0 && !self.finished() {
            let left = (self.phases[self.current].samples - self.within) as u64;
            let step = n.min(left);
            self.within += step as usize;
            self.position += step;
            n -= step;
            self.end_phase_if_full(cue)?;
        }
        Ok(())
    }

    fn end_phase_if_full(&mut self, cue: &mut impl FnMut(Cue<'_>)) -> Result<()> {
        if self.within >= self.phases[self.current].samples {
            let ended = self.current;
            self.current += 1;
            self.within = 0;
            self.begun = false;
            self.report.phases_done += 1;
            self.held_rows.push(0);
            // A finished contraction ends a repetition: the ones before it go to disk, it
            // stays held until the next one ends (or the session does).
            if self.phases[ended].kind == PhaseKind::Contraction {
                let keep_from = self.repetition_start(ended);
                self.write_held(keep_from)?;
            }
            self.announce(cue);
        }
        Ok(())
    }

    /// The first phase of the repetition that ends with phase `i`: the phase after the
    /// contraction before it.
    fn repetition_start(&self, i: usize) -> usize {
        self.phases[..i]
            .iter()
            .rposition(|p| p.kind == PhaseKind::Contraction)
            .map_or(0, |c| c + 1)
    }

    /// Writes the held phases before `until` to their files and flushes them: a session cut
    /// short keeps everything on disk.
    fn write_held(&mut self, until: usize) -> Result<()> {
        let ch = self.protocol.channels;
        let io = |e: std::io::Error| Error::source("writing the recording", e);
        let mut at = 0usize;
        while self.held_from < until {
            let p = &self.phases[self.held_from];
            let rows = self.held_rows.remove(0);
            for row in self.held[at..at + rows * ch].chunks_exact(ch) {
                match p.block {
                    Block::Session => {
                        self.session.sample(p.trial, &p.label, row).map_err(io)?;
                        self.report.session_samples += 1;
                    }
                    Block::Mvc => {
                        if let Some(m) = self.mvc.as_mut() {
                            m.sample(p.trial, &p.label, row).map_err(io)?;
                            self.report.mvc_samples += 1;
                        }
                    }
                }
            }
            at += rows * ch;
            self.held_from += 1;
        }
        self.held.drain(..at);
        self.report.session_committed = self.report.session_samples;
        self.report.mvc_committed = self.report.mvc_samples;
        self.session.flush().map_err(io)?;
        if let Some(m) = self.mvc.as_mut() {
            m.flush().map_err(io)?;
        }
        Ok(())
    }

    /// Discards the last finished repetition (and the phase under way) and goes back to
    /// the first phase of that repetition; without a finished one, restarts the one under
    /// way. Returns whether anything was discarded.
    pub fn redo(&mut self, cue: &mut impl FnMut(Cue<'_>)) -> bool {
        if self.finished() {
            return false;
        }
        let under_way = self.repetition_start(self.current);
        let back_to = if under_way > self.held_from {
            self.repetition_start(under_way - 1)
        } else {
            under_way
        }
        .max(self.held_from);
        self.report.phases_done -= self.current - back_to;
        let ch = self.protocol.channels;
        let keep: usize = self.held_rows[..back_to - self.held_from].iter().sum();
        self.held.truncate(keep * ch);
        self.held_rows.truncate(back_to - self.held_from);
        self.held_rows.push(0);
        self.current = back_to;
        self.within = 0;
        self.position = self.starts[back_to];
        self.begun = false;
        self.report.redone += 1;
        cue(Cue::Redo {
            phase: &self.phases[back_to],
            number: back_to + 1,
        });
        self.announce(cue);
        true
    }

    /// Starts the phase under way again from its beginning, its samples so far discarded
    /// (after a pause, whose samples are not recorded), and announces it.
    pub fn restart_phase(&mut self, cue: &mut impl FnMut(Cue<'_>)) {
        if self.finished() {
            return;
        }
        let ch = self.protocol.channels;
        let partial = self.held_rows.last().copied().unwrap_or(0);
        self.held.truncate(self.held.len() - partial * ch);
        if let Some(rows) = self.held_rows.last_mut() {
            *rows = 0;
        }
        self.within = 0;
        self.position = self.starts[self.current];
        self.begun = false;
        self.announce(cue);
    }

    /// The current phase's 1-based number (the phase count past the end).
    pub fn phase_number(&self) -> usize {
        (self.current + 1).min(self.phases.len())
    }

    /// Schedule position and length, in samples: elapsed and remaining time follow.
    pub fn progress(&self) -> (u64, u64) {
        let total = self
            .starts
            .last()
            .zip(self.phases.last())
            .map_or(0, |(s, p)| s + p.samples as u64);
        (self.position, total)
    }

    /// Takes one source event. Returns `Ok(false)` once the schedule has ended (the caller
    /// stops the source).
    pub fn push(&mut self, ev: SourceEvent, cue: &mut impl FnMut(Cue<'_>)) -> Result<bool> {
        let ch = self.protocol.channels;
        match ev {
            SourceEvent::Segment(s) => {
                if s.lost_before > 0 && !self.finished() {
                    let p = &self.phases[self.current];
                    let gap = Gap {
                        at_sample: self.position,
                        lost: s.lost_before,
                        phase: format!("{} {}", p.label, p.trial),
                        phase_number: self.current + 1,
                    };
                    self.report.gaps.push(gap.clone());
                    cue(Cue::Gap(gap));
                    self.skip(s.lost_before, cue)?;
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
                    self.held.extend_from_slice(&self.clean);
                    if let Some(rows) = self.held_rows.last_mut() {
                        *rows += 1;
                    }
                    self.within += 1;
                    self.position += 1;
                    self.end_phase_if_full(cue)?;
                }
            }
        }
        Ok(!self.finished())
    }

    /// Writes the finished phases still held (the phase under way is not written), flushes
    /// both files and hands back the report.
    pub fn finish(mut self) -> Result<RecordReport> {
        self.write_held(self.current.min(self.phases.len()))?;
        Ok(self.report)
    }
}

#[cfg(test)]
mod tests {
    use super::super::protocol::CueSpec;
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
                    Cue::Gap(g) => format!("gap {} in phase {}", g.lost, g.phase_number),
                    Cue::Redo { number, .. } => format!("redo from {number}"),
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
                phase: "cyl 0".into(),
                phase_number: 2,
            }]
        );
        // Sample 12 is where the schedule says: 7 samples into the first contraction.
        let rows: Vec<&str> = csv.lines().skip(4).collect();
        assert_eq!(rows[8], "0,cyl,12.0");
        assert_eq!(rows[55], "1,tip,59.0");
    }

    /// Runs `f` on a recorder of [`protocol`] writing one channel, and gives back the CSV
    /// and the report.
    fn with_recorder(
        f: impl FnOnce(&mut Recorder<'_, &mut Vec<u8>, Vec<u8>>),
    ) -> (String, RecordReport) {
        let p = protocol();
        let phases = p.schedule();
        let mut out = Vec::new();
        let report = {
            let w = RecordingWriter::new(&mut out, p.fs_hz, "s", &["ch1".into()], &[]).unwrap();
            let mut r = Recorder::new(&p, &phases, w, None).unwrap();
            f(&mut r);
            r.finish().unwrap()
        };
        (String::from_utf8(out).unwrap(), report)
    }

    #[test]
    fn a_redo_discards_the_last_repetition_and_records_it_again() {
        let mut cues = Vec::new();
        let (csv, report) = with_recorder(|r| {
            let mut say = |c: Cue<'_>| {
                if let Cue::Redo { number, .. } = c {
                    cues.push(number);
                }
            };
            r.start(&mut say);
            // rest 0 (5 samples), cyl 0 (10), then 3 samples into rest 1: redo goes back to
            // rest 0, discarding all 18.
            r.push(
                SourceEvent::Samples((0..18).map(f64::from).collect()),
                &mut say,
            )
            .unwrap();
            assert_eq!(r.phase_number(), 3);
            assert!(r.redo(&mut say));
            assert_eq!((r.phase_number(), r.progress().0), (1, 0));
            // The whole schedule again, from 100: its first repetition is finished and held
            // when a redo in the second's contraction takes that one back too.
            r.push(
                SourceEvent::Samples((100..122).map(f64::from).collect()),
                &mut say,
            )
            .unwrap();
            assert_eq!(r.phase_number(), 4);
            assert!(r.redo(&mut say));
            assert_eq!(r.phase_number(), 1);
            r.push(
                SourceEvent::Samples((200..260).map(f64::from).collect()),
                &mut say,
            )
            .unwrap();
        });
        assert_eq!(cues, [1, 1]);
        assert_eq!(report.redone, 2);
        assert!(report.complete());
        assert_eq!(report.session_samples, 60);
        let rows: Vec<&str> = csv.lines().skip(4).collect();
        assert_eq!(rows.len(), 60);
        assert_eq!(rows[0], "0,rest,200.0");
        assert_eq!(rows[5], "0,cyl,205.0");
        assert_eq!(rows[59], "1,tip,259.0");
    }

    #[test]
    fn a_restarted_phase_discards_only_its_own_samples() {
        let (csv, report) = with_recorder(|r| {
            let mut say = |_: Cue<'_>| {};
            r.start(&mut say);
            // rest 0 whole, 4 samples into cyl 0, then a pause: cyl 0 starts again.
            r.push(
                SourceEvent::Samples((0..9).map(f64::from).collect()),
                &mut say,
            )
            .unwrap();
            r.restart_phase(&mut say);
            assert_eq!((r.phase_number(), r.progress().0), (2, 5));
            r.push(
                SourceEvent::Samples((100..155).map(f64::from).collect()),
                &mut say,
            )
            .unwrap();
        });
        assert!(report.complete());
        let rows: Vec<&str> = csv.lines().skip(4).collect();
        assert_eq!(rows.len(), 60);
        assert_eq!(rows[4], "0,rest,4.0");
        assert_eq!(rows[5], "0,cyl,100.0");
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
