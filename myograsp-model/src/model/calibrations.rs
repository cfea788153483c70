//! Whose calibration conditions which input: resolved once per run, before any window, by
//! one rule for every command. A subject the input names (a file's stem, `# subject:`) uses
//! its own stored calibration; `--subject` names one for every input; `--calibration
//! session` derives one per subject from the recording itself. What happens to a subject
//! the model does not hold is the run's [`UnknownSubject`] policy.

use crate::error::{Error, Result};
use crate::io::Dataset;
use crate::signal::Calibration;

use super::file::Model;

/// Where a run's calibration comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationSource {
    /// The calibration stored in the model (the wearer's, from training).
    Model,
    /// Derived from the session's own recording (offset and MVC of all its samples): needs
    /// the whole recording first, so it is for files, not live streams.
    Session,
}

/// What a subject the model holds no calibration for gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnknownSubject {
    /// An error: a stream drives a hand, and another wearer's calibration would move it
    /// wrongly without a word.
    Refuse,
    /// The model's only calibration, when it holds exactly one (an offline evaluation of a
    /// wearer's model on another recording); the run reports which was used.
    UseOnly,
}

/// One subject's calibration and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// The input's subject.
    pub subject: String,
    /// Its calibration.
    pub calibration: Calibration,
    /// ``model (`<subject>`)`` or `session (derived from this recording)`.
    pub origin: String,
}

/// The calibrations of one run.
#[derive(Clone, Debug)]
pub struct Calibrations {
    /// Resolved so far: every subject of the input data, then live subjects as they come.
    resolved: Vec<Resolved>,
    /// The model's calibrations, for subjects a live input names later.
    stored: Vec<(String, Calibration)>,
    source: CalibrationSource,
    named: Option<String>,
    unknown: UnknownSubject,
}

impl Calibrations {
    /// Resolves the calibrations of a run of `model` on `data` (`None` for a live input),
    /// failing now for any subject of `data` that cannot be calibrated.
    pub fn resolve(
        model: &Model,
        source: CalibrationSource,
        named: Option<&str>,
        data: Option<&Dataset>,
        unknown: UnknownSubject,
    ) -> Result<Self> {
        if let Some(s) = named {
            if model.calibration_for(Some(s)).is_none() {
                return Err(Error::config(
                    "subject",
                    format!(
                        "the model has no calibration for `{s}` (it has: {})",
                        names(model)
                    ),
                ));
            }
        }
        let mut out = Calibrations {
            resolved: Vec::new(),
            stored: model
                .calibrations
                .iter()
                .map(|c| (c.subject.clone(), c.calibration.clone()))
                .collect(),
            source,
            named: named.map(str::to_string),
            unknown,
        };
        match (source, data) {
            (CalibrationSource::Session, None) => {
                return Err(Error::config(
                    "calibration",
                    "`session` derives the calibration from the whole recording: it needs a file input, not a live stream",
                ))
            }
            (CalibrationSource::Session, Some(d)) => {
                // The session's own samples give its offset and MVC: the MVC recording of
                // the training session is not this session's (and its path is where that
                // session was, not where this one is).
                let signal = crate::signal::SignalConfig {
                    mvc_recording: None,
                    ..model.signal.clone()
                };
                for (subject, calibration) in crate::signal::calibrate_subjects(d, &signal)? {
                    out.resolved.push(Resolved {
                        subject,
                        calibration,
                        origin: "session (derived from this recording)".into(),
                    });
                }
            }
            (CalibrationSource::Model, Some(d)) => {
                for s in d.subjects() {
                    out.resolve_stored(&s)?;
                }
            }
            (CalibrationSource::Model, None) => {}
        }
        Ok(out)
    }

    /// The calibration of `subject`, resolving it from the model on first use (a live
    /// input's subject).
    pub fn of(&mut self, subject: &str) -> Result<&Calibration> {
        let i = match self.resolved.iter().position(|r| r.subject == subject) {
            Some(i) => i,
            None if self.source == CalibrationSource::Session => {
                return Err(Error::data(
                    "calibration",
                    format!("no session calibration for `{subject}`"),
                ))
            }
            None => self.resolve_stored(subject)?,
        };
        Ok(&self.resolved[i].calibration)
    }

    /// Every subject resolved so far, in input order.
    pub fn resolved(&self) -> &[Resolved] {
        &self.resolved
    }

    /// The subject a live input without a `# subject:` line is taken to be: `--subject`, or
    /// the model's only one, or the input data's only subject.
    pub fn default_subject(&self) -> Option<&str> {
        if let Some(n) = &self.named {
            return Some(n);
        }
        match (self.stored.as_slice(), self.resolved.as_slice()) {
            ([(s, _)], _) => Some(s),
            (_, [r]) => Some(&r.subject),
            _ => None,
        }
    }

    fn resolve_stored(&mut self, subject: &str) -> Result<usize> {
        let wanted = self.named.as_deref().unwrap_or(subject);
        let found = self.stored.iter().find(|(s, _)| s == wanted).or(
            match (self.unknown, self.named.as_deref(), self.stored.as_slice()) {
                (UnknownSubject::UseOnly, None, [only]) => Some(only),
                _ => None,
            },
        );
        let (from, cal) = found.cloned().ok_or_else(|| {
            let all: Vec<&str> = self.stored.iter().map(|(s, _)| s.as_str()).collect();
            Error::config(
                "subject",
                format!(
                    "the model has no calibration for `{wanted}` (it has: {}); name another subject, or derive the calibration from the session (a file, not a live stream, which never calibrates on itself)",
                    all.join(", ")
                ),
            )
        })?;
        self.resolved.push(Resolved {
            subject: subject.to_string(),
            calibration: cal,
            origin: format!("model (`{from}`)"),
        });
        Ok(self.resolved.len() - 1)
    }
}

fn names(model: &Model) -> String {
    model
        .calibrations
        .iter()
        .map(|c| c.subject.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
