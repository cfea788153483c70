//! Where decisions go: the hand link. A grasp decision becomes the protocol's
//! `>>HG<grasp>Z` (see docs/protocol.md), written to a file, sent over a serial link to a
//! hand, or handed to the simulated hand, which runs on its own thread beside the decision
//! path as a real hand runs beside its link: a decision's latency ends at the hand-off.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::control::PlanTarget;
use crate::error::{Error, Result};
use crate::hand::link::HandClient;
use crate::hand::protocol::Command;
use crate::hand::system::{HandSetup, HandSystem};
use crate::model::grasps::{is_grasp_token, GraspId, GraspTable};

use super::settings::FaultAction;

/// Which sink `--hand` names.
#[derive(Clone, Debug, PartialEq)]
pub enum HandTarget {
    /// `none`: decisions are not sent anywhere.
    None,
    /// `file:<path>`: one command line per decision.
    File(PathBuf),
    /// `sim`: the simulated hand in-process (planner, master, plant) on its own thread,
    /// advanced by one window increment of simulated time per decision, in order.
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
            let (path, baud) = super::source::parse_serial(p, "hand")?;
            return Ok(HandTarget::Serial(path, baud));
        }
        Err(Error::config(
            "hand",
            format!("`{spec}`: expected `none`, `file:<path>`, `sim` or `serial:<path>[,baud]`"),
        ))
    }

    /// Opens the sink; `step_s` is the simulated time a decision stands for (the window
    /// increment), and `library` the grasps the simulated hand knows (the built-in ones when
    /// `None`), both used by `sim`.
    pub fn open(
        &self,
        step_s: f64,
        library: Option<&crate::control::GraspLibrary>,
    ) -> Result<HandSink> {
        let out = match self {
            HandTarget::None => Out::None,
            HandTarget::File(p) => {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                Out::File(std::io::BufWriter::new(f), p.clone())
            }
            HandTarget::Sim => {
                // Inline finger controllers: the same code as the threaded master (a test
                // shows identical traces), without five thread hand-offs per 1 ms tick.
                let mut setup = HandSetup {
                    threaded: false,
                    ..HandSetup::default()
                };
                if let Some(l) = library {
                    setup.library = l.clone();
                }
                let library = setup.library.clone();
                Out::Sim(SimLink::start(HandSystem::new(setup)?, step_s)?, library)
            }
            HandTarget::Serial(p, baud) => Out::Serial(Box::new(HandClient::open(p, *baud)?)),
        };
        Ok(HandSink {
            out,
            names: Vec::new(),
            targets: Vec::new(),
            last: None,
            report: HandReport::default(),
            stopped: false,
        })
    }
}

enum Out {
    None,
    File(std::io::BufWriter<std::fs::File>, PathBuf),
    /// The simulated hand, and its grasp library (to resolve the bound grasps' targets).
    Sim(SimLink, crate::control::GraspLibrary),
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

/// An open hand link. It is [`bound`](HandSink::bind) to the run's grasp table before the
/// first decision, and then sent [`GraspId`]s: names are checked and targets resolved once.
pub struct HandSink {
    out: Out,
    /// The bound table's grasp names, by [`GraspId`] index, each a plain token.
    names: Vec<String>,
    /// The simulated hand's target of each bound grasp.
    targets: Vec<PlanTarget>,
    /// The grasp last sent (`None` before the first).
    last: Option<GraspId>,
    report: HandReport,
    /// The safe state was commanded (once is enough).
    stopped: bool,
}

impl HandSink {
    /// Binds the sink to the run's grasps: every name must be a plain token that may travel
    /// inside a command line, and, for the simulated hand, a grasp of its library or `rest`.
    /// Checked here, once, instead of at every decision.
    pub fn bind(&mut self, table: &GraspTable) -> Result<()> {
        let names: Vec<String> = (0..table.len())
            .map(|i| table.name_at(i).to_string())
            .collect();
        if let Some(bad) = names.iter().find(|n| !is_grasp_token(n)) {
            return Err(Error::data(
                "hand command",
                format!(
                    "grasp name {} is not a plain token; refused",
                    serde_json::Value::from(bad.as_str())
                ),
            ));
        }
        self.targets = match &self.out {
            Out::Sim(_, library) => names
                .iter()
                .map(|n| PlanTarget::of(n, library))
                .collect::<Result<_>>()?,
            _ => Vec::new(),
        };
        self.names = names;
        self.last = None;
        Ok(())
    }

    /// Sends the command for `grasp` of the bound table (`rest` opens the hand): the command
    /// has been written (and, on a serial link, acknowledged) when this returns. The file
    /// sink writes every decision; the hands get a command only when the grasp changes.
    pub fn send(&mut self, grasp: GraspId) -> Result<()> {
        let Some(name) = self.names.get(grasp.index()) else {
            return Err(Error::data(
                "hand command",
                format!(
                    "grasp {} of a table of {} (the sink was not bound to the run's grasps)",
                    grasp.index(),
                    self.names.len()
                ),
            ));
        };
        let changed = self.last != Some(grasp);
        self.last = Some(grasp);
        match &mut self.out {
            Out::None => {}
            Out::File(w, path) => {
                let r = writeln!(w, ">>HG{name}Z").and_then(|_| w.flush());
                r.map_err(|e| Error::io(path.as_path(), e))?;
            }
            Out::Sim(link, _) => {
                if changed {
                    let target = self.targets.get(grasp.index()).copied().ok_or_else(|| {
                        Error::data("simulated hand", "the grasp has no resolved target")
                    })?;
                    link.send(SimCmd::Grasp(target))?;
                    self.report.commands += 1;
                }
            }
            Out::Serial(c) => {
                if changed {
                    // On failure the stream stops and puts the hand in its safe state
                    // (`safe_stop`, once).
                    let line = Command::Grasp(name.clone()).encode();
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
    /// decision's latency has been taken: the command was handed over at `send`). The hand's
    /// thread runs it; this only queues the step, in order.
    pub fn advance(&mut self) -> Result<()> {
        if let Out::Sim(link, _) = &mut self.out {
            link.send(SimCmd::Advance)?;
        }
        Ok(())
    }

    /// Waits for the simulated hand to run every queued step and takes its figures; the
    /// other sinks have nothing to wait for. A failure of the hand's thread is returned.
    pub fn finish(&mut self) -> Result<()> {
        if let Out::Sim(link, _) = &mut self.out {
            if let Some(r) = link.finish()? {
                self.report.max_force_n = r.max_force_n;
                self.report.seconds = r.seconds;
            }
        }
        Ok(())
    }

    /// Puts the hand in its safe state at the end of a stream (`action`): every finger
    /// stopped (`>>HCOF`), or the hand opened (`>>HGrestZ`, and `>>HCOF` after it if the
    /// hand refuses or does not answer). Over a serial link best effort, in the command log
    /// as a line. Returns the command sent, `None` without a hand. Once: a second call
    /// sends nothing.
    pub fn safe_stop(&mut self, action: FaultAction) -> Option<String> {
        if std::mem::replace(&mut self.stopped, true) {
            return None;
        }
        let stop = Command::StopAll.encode();
        let open = Command::Grasp("rest".into()).encode();
        let sent = match (&mut self.out, action) {
            (Out::None, _) => return None,
            (Out::File(w, _), FaultAction::Stop) => {
                let _ = writeln!(w, "{stop}").and_then(|_| w.flush());
                stop
            }
            (Out::File(w, _), FaultAction::Open) => {
                let _ = writeln!(w, "{open}").and_then(|_| w.flush());
                open
            }
            (Out::Sim(link, _), FaultAction::Stop) => {
                let _ = link.send(SimCmd::SafeStop);
                stop
            }
            (Out::Sim(link, _), FaultAction::Open) => {
                let _ = link.send(SimCmd::Grasp(PlanTarget::Open));
                let _ = link.send(SimCmd::Advance);
                open
            }
            (Out::Serial(c), FaultAction::Stop) => {
                c.stop_all();
                stop
            }
            (Out::Serial(c), FaultAction::Open) => match c.request(&open) {
                Ok(_) => open,
                Err(_) => {
                    c.stop_all();
                    stop
                }
            },
        };
        Some(sent)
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

/// What the decision path hands the simulated hand's thread.
enum SimCmd {
    /// Form this grasp (a changed decision).
    Grasp(PlanTarget),
    /// Run the time one decision stands for.
    Advance,
    /// Stop every finger (the stream failed).
    SafeStop,
}

/// The simulated hand on its own thread, fed in order through an unbounded channel, so the
/// decision path never waits for the physics; [`SimLink::finish`] waits for it to catch up.
struct SimLink {
    tx: Option<crossbeam_channel::Sender<SimCmd>>,
    thread: Option<std::thread::JoinHandle<Result<HandReport>>>,
}

impl SimLink {
    fn start(mut hand: HandSystem, step_s: f64) -> Result<Self> {
        let (tx, rx) = crossbeam_channel::unbounded::<SimCmd>();
        let thread = std::thread::Builder::new()
            .name("sim-hand".into())
            .spawn(move || {
                let mut report = HandReport::default();
                let ticks = (step_s / hand.master().dt()).round() as u64;
                for cmd in rx.iter() {
                    match cmd {
                        SimCmd::Grasp(target) => {
                            hand.grasp_target(target)?;
                        }
                        SimCmd::Advance => {
                            hand.run_ticks(ticks)?;
                            report.max_force_n = hand.plant().peak_tip_force();
                            report.seconds = hand.plant().time_s();
                        }
                        SimCmd::SafeStop => hand.safe_state(),
                    }
                }
                Ok(report)
            })
            .map_err(|e| Error::io("sim-hand thread", e))?;
        Ok(SimLink {
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    fn send(&mut self, cmd: SimCmd) -> Result<()> {
        let Some(tx) = &self.tx else {
            return Ok(());
        };
        if tx.send(cmd).is_ok() {
            return Ok(());
        }
        // The hand's thread stopped: its own error is the cause.
        match self.finish() {
            Err(e) => Err(e),
            Ok(_) => Err(Error::data(
                "simulated hand",
                "its thread stopped without an error",
            )),
        }
    }

    /// Closes the queue and joins the thread: its report, once (`None` after).
    fn finish(&mut self) -> Result<Option<HandReport>> {
        self.tx = None;
        match self.thread.take() {
            None => Ok(None),
            Some(t) => match t.join() {
                Ok(r) => r.map(Some),
                Err(_) => Err(Error::data("simulated hand", "its thread panicked")),
            },
        }
    }
}

impl Drop for SimLink {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
