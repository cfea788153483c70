//! The protocol file and the cue schedule it gives: blocks of rest and grasp phases, with
//! countdowns and repetitions, checked before a session starts.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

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
