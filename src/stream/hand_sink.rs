//! Where decisions go: the hand link. Until the hand controller lands, a sink writes the
//! grasp command the controller would receive (`>>HG<grasp>` + newline, see
//! `docs/streaming.md`) to a file, or discards it.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Class name → grasp name (TOML `[hand.labels]`); unmapped classes keep their own name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandConfig {
    /// The label mapping.
    pub labels: BTreeMap<String, String>,
}

impl Default for HandConfig {
    fn default() -> Self {
        let pairs = [
            ("cyl", "power"),
            ("tip", "precision"),
            ("hook", "hook"),
            ("lat", "pinch"),
            ("palm", "palm-up"),
            ("spher", "oblique"),
        ];
        HandConfig {
            labels: pairs
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect(),
        }
    }
}

impl HandConfig {
    /// The grasp of a class name.
    pub fn grasp_of<'a>(&'a self, class: &'a str) -> &'a str {
        self.labels.get(class).map(String::as_str).unwrap_or(class)
    }
}

/// Which sink `--hand` names.
#[derive(Clone, Debug, PartialEq)]
pub enum HandTarget {
    /// `none`: decisions are not sent anywhere.
    None,
    /// `file:<path>`: one command line per decision.
    File(PathBuf),
}

impl HandTarget {
    /// Parses `none` or `file:<path>`.
    pub fn parse(spec: &str) -> Result<Self> {
        if spec == "none" {
            return Ok(HandTarget::None);
        }
        if let Some(p) = spec.strip_prefix("file:") {
            return Ok(HandTarget::File(PathBuf::from(p)));
        }
        Err(Error::config(
            "--hand",
            format!("`{spec}`: expected `none` or `file:<path>` (the simulated and serial hands arrive with the controller)"),
        ))
    }

    /// Opens the sink.
    pub fn open(&self) -> Result<HandSink> {
        Ok(match self {
            HandTarget::None => HandSink {
                out: None,
                path: PathBuf::new(),
            },
            HandTarget::File(p) => {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                HandSink {
                    out: Some(std::io::BufWriter::new(f)),
                    path: p.clone(),
                }
            }
        })
    }
}

/// An open hand link.
pub struct HandSink {
    out: Option<std::io::BufWriter<std::fs::File>>,
    path: PathBuf,
}

impl HandSink {
    /// Sends the command for `grasp` (`rest` opens the hand) and flushes it: the command has
    /// been written when this returns.
    pub fn send(&mut self, grasp: &str) -> Result<()> {
        if let Some(w) = &mut self.out {
            let r = writeln!(w, ">>HG{grasp}").and_then(|_| w.flush());
            r.map_err(|e| Error::io(&self.path, e))?;
        }
        Ok(())
    }

    /// The file written, if any.
    pub fn path(&self) -> Option<&Path> {
        self.out.as_ref().map(|_| self.path.as_path())
    }
}
