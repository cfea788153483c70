//! Where decisions go: the hand link. A grasp decision becomes the protocol's
//! `>>HG<grasp>Z` (see docs/protocol.md), written to a file, sent over a serial link to a
//! hand, or given to the simulated hand in-process.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::hand::link::HandClient;
use crate::hand::protocol::Command;
use crate::hand::system::{HandSetup, HandSystem};
use crate::model::grasps::is_grasp_token;

/// Which sink `--hand` names.
#[derive(Clone, Debug, PartialEq)]
pub enum HandTarget {
    /// `none`: decisions are not sent anywhere.
    None,
    /// `file:<path>`: one command line per decision.
    File(PathBuf),
    /// `sim`: the simulated hand in-process (planner, master, plant), advanced by one window
    /// increment of simulated time per decision.
    Sim,
    /// `serial:<path>[,baud]`: a hand (or `myograsp hand`) on a serial link; a command is
    /// sent when the grasp changes and its answer awaited.
    Serial(String, u32),
}

impl HandTarget {
    /// Parses `none`, `file:<path>`, `sim` or `serial:<path>[,baud]`.
    pub fn parse(spec: &str) -> Result<Self> {
        if spec == "none" {
            return Ok(HandTarget::None);
        }
        if spec == "sim" {
            return Ok(HandTarget::Sim);
        }
        if let Some(p) = spec.strip_prefix("file:") {
            return Ok(HandTarget::File(PathBuf::from(p)));
        }
        if let Some(p) = spec.strip_prefix("serial:") {
            let (path, baud) = super::source::parse_serial(p, "--hand")?;
            return Ok(HandTarget::Serial(path, baud));
        }
        Err(Error::config(
            "--hand",
            format!("`{spec}`: expected `none`, `file:<path>`, `sim` or `serial:<path>[,baud]`"),
        ))
    }

    /// Opens the sink; `step_s` is the simulated time a decision stands for (the window
    /// increment), used by `sim`.
    pub fn open(&self, step_s: f64) -> Result<HandSink> {
        let out = match self {
            HandTarget::None => Out::None,
            HandTarget::File(p) => {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                Out::File(std::io::BufWriter::new(f), p.clone())
            }
            HandTarget::Sim => {
                // Inline finger controllers: the same code as the threaded master (a test
                // shows identical traces), without five thread hand-offs per 1 ms tick.
                let setup = HandSetup {
                    threaded: false,
                    ..HandSetup::default()
                };
                Out::Sim(Box::new(HandSystem::new(setup)?), step_s)
            }
            HandTarget::Serial(p, baud) => Out::Serial(Box::new(HandClient::open(p, *baud)?)),
        };
        Ok(HandSink {
            out,
            last: String::new(),
            report: HandReport::default(),
        })
    }
}

enum Out {
    None,
    File(std::io::BufWriter<std::fs::File>, PathBuf),
    Sim(Box<HandSystem>, f64),
    Serial(Box<HandClient>),
}

/// What the hand did over a stream (the `sim` and `serial` sinks).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct HandReport {
    /// Grasp commands sent (changes of grasp).
    pub commands: u64,
    /// The largest fingertip force seen in simulation, N.
    pub max_force_n: f64,
    /// Simulated hand time, s.
    pub seconds: f64,
}

/// An open hand link.
pub struct HandSink {
    out: Out,
    /// The grasp last sent (empty before the first; reused, so a change allocates nothing
    /// once it has held the longest name).
    last: String,
    report: HandReport,
}

impl HandSink {
    /// Sends the command for `grasp` (`rest` opens the hand): the command has been written
    /// (and, on a serial link, acknowledged) when this returns. The file sink writes every
    /// decision; the hands get a command only when the grasp changes.
    pub fn send(&mut self, grasp: &str) -> Result<()> {
        // The name goes inside a command line: nothing but a plain token may, whatever the
        // configuration said (the stream also resolves every class to a library grasp).
        if !is_grasp_token(grasp) {
            return Err(Error::data(
                "hand command",
                format!(
                    "grasp name {} is not a plain token; refused",
                    serde_json::Value::from(grasp)
                ),
            ));
        }
        let changed = self.last != grasp;
        if changed {
            self.last.clear();
            self.last.push_str(grasp);
        }
        match &mut self.out {
            Out::None => {}
            Out::File(w, path) => {
                let r = writeln!(w, ">>HG{grasp}Z").and_then(|_| w.flush());
                r.map_err(|e| Error::io(path.as_path(), e))?;
            }
            Out::Sim(h, _) => {
                if changed {
                    h.grasp(grasp)?;
                    self.report.commands += 1;
                }
            }
            Out::Serial(c) => {
                if changed {
                    // On failure the stream stops and puts the hand in its safe state
                    // (`safe_stop`, once).
                    let line = Command::Grasp(grasp.to_string()).encode();
                    c.request(&line)?;
                    self.report.commands += 1;
                }
            }
        }
        Ok(())
    }

    /// Whether grasps reach a hand (simulated, serial or a command file).
    pub fn drives_a_hand(&self) -> bool {
        !matches!(self.out, Out::None)
    }

    /// Lets the simulated hand run for the time one decision stands for (after the
    /// decision's latency has been taken: the command was delivered at `send`).
    pub fn advance(&mut self) -> Result<()> {
        if let Out::Sim(h, step) = &mut self.out {
            let n = (*step / h.master().dt()).round() as u64;
            for _ in 0..n {
                h.run_ticks(1)?;
                for f in crate::control::Finger::ALL {
                    self.report.max_force_n = self.report.max_force_n.max(h.plant().forces(f)[2]);
                }
            }
            self.report.seconds = h.plant().time_s();
        }
        Ok(())
    }

    /// Puts the hand in its safe state after a failed stream: every finger stopped
    /// (`>>HCOF`: over a serial link best effort, in the command log as a line).
    pub fn safe_stop(&mut self) {
        match &mut self.out {
            Out::None => {}
            Out::File(w, _) => {
                let _ = writeln!(w, "{}", Command::StopAll.encode()).and_then(|_| w.flush());
            }
            Out::Sim(h, _) => h.safe_state(),
            Out::Serial(c) => c.stop_all(),
        }
    }

    /// The file written, if any.
    pub fn path(&self) -> Option<&Path> {
        match &self.out {
            Out::File(_, p) => Some(p.as_path()),
            _ => None,
        }
    }

    /// What the hand did (zeros for `none` and `file`).
    pub fn report(&self) -> &HandReport {
        &self.report
    }
}
