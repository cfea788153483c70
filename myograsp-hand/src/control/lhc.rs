//! The local layer: a master (`m`) and five finger controllers that communicate only
//! through messages. In-process each finger controller runs on its own thread behind a pair
//! of crossbeam channels; the master sends commands and, once per control tick, each
//! finger's sensor frame, and collects the five duties in finger order, so a run is
//! deterministic. [`Master::inline`] runs the same controllers in the caller's thread (for
//! property tests and benchmarks; a test shows both give identical traces).
//!
//! Safety lives in the master too: an emergency stop zeroes the duties it hands the plant
//! from the very tick it is raised, whatever the finger threads do, and a finger whose
//! thread has gone stops the whole hand with an error naming it.

use std::thread::JoinHandle;

use crossbeam_channel::{bounded, Receiver, Sender};
use rayon::prelude::*;

use super::finger::{
    ControllerParams, Drive, FingerCommand, FingerController, FingerSensors, FingerStatus,
};
use super::shc::{GraspPlan, HandGeometry};
use super::Finger;
use crate::error::{Error, Result};

/// What the master drives: a hand, real or simulated.
pub trait Plant {
    /// Reads every finger's sensors.
    fn sense(&mut self) -> [FingerSensors; 5];
    /// Applies the duties for one control tick of `dt` seconds.
    fn actuate(&mut self, drives: &[Drive; 5], dt: f64);
}

/// Zero duty on every joint.
const STOPPED: Drive = Drive { duty: [0.0; 4] };

/// One finger of a plant whose fingers do not act on one another (a simulated hand), which
/// can therefore run through many ticks apart from the others ([`Master::run_apart`]).
pub trait FingerPlant: Send {
    /// Reads this finger's sensors.
    fn sense(&mut self) -> FingerSensors;
    /// Applies this finger's duties for one control tick of `dt` seconds.
    fn actuate(&mut self, drive: &Drive, dt: f64);
}

enum ToFinger {
    Command(FingerCommand),
    Tick(FingerSensors),
    Status,
}

enum FromFinger {
    Drive(Drive),
    Status(FingerStatus),
}

struct Worker {
    tx: Option<Sender<ToFinger>>,
    rx: Receiver<FromFinger>,
    handle: Option<JoinHandle<()>>,
}

enum Bus {
    Inline(Box<[FingerController; 5]>),
    Threads(Vec<Worker>),
}

/// The master.
pub struct Master {
    bus: Bus,
    estop: bool,
    failed: Option<Finger>,
    ticks: u64,
    dt: f64,
}

fn gone(f: Finger) -> Error {
    Error::data(
        format!("finger {} controller", f.id()),
        "stopped answering; the hand is stopped",
    )
}

impl Master {
    /// Five finger controllers on their own threads.
    pub fn threaded(params: &ControllerParams, geometry: &HandGeometry) -> Result<Self> {
        let mut workers = Vec::with_capacity(5);
        for f in Finger::ALL {
            let (tx, rx_cmd) = bounded::<ToFinger>(16);
            let (tx_out, rx) = bounded::<FromFinger>(2);
            let mut ctl = FingerController::new(f, geometry.links[f.index()], params.clone());
            let handle = std::thread::Builder::new()
                .name(format!("finger-{}", f.id()))
                .spawn(move || {
                    for msg in rx_cmd.iter() {
                        let reply = match msg {
                            ToFinger::Command(c) => {
                                ctl.command(c);
                                continue;
                            }
                            ToFinger::Tick(s) => FromFinger::Drive(ctl.tick(&s)),
                            ToFinger::Status => FromFinger::Status(ctl.status()),
                        };
                        if tx_out.send(reply).is_err() {
                            break;
                        }
                    }
                })
                .map_err(|e| {
                    Error::data(
                        "hand control",
                        format!("cannot start finger {} thread: {e}", f.id()),
                    )
                })?;
            workers.push(Worker {
                tx: Some(tx),
                rx,
                handle: Some(handle),
            });
        }
        Ok(Master {
            bus: Bus::Threads(workers),
            estop: false,
            failed: None,
            ticks: 0,
            dt: 1.0 / params.rate_hz,
        })
    }

    /// The same five controllers run in the caller's thread.
    pub fn inline(params: &ControllerParams, geometry: &HandGeometry) -> Self {
        let ctls = Finger::ALL
            .map(|f| FingerController::new(f, geometry.links[f.index()], params.clone()));
        Master {
            bus: Bus::Inline(Box::new(ctls)),
            estop: false,
            failed: None,
            ticks: 0,
            dt: 1.0 / params.rate_hz,
        }
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Ticks run so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Whether the emergency stop is latched.
    pub fn estopped(&self) -> bool {
        self.estop
    }

    /// Sends one finger a command.
    pub fn send(&mut self, f: Finger, cmd: FingerCommand) -> Result<()> {
        if let Some(g) = self.failed {
            return Err(gone(g));
        }
        match &mut self.bus {
            Bus::Inline(c) => c[f.index()].command(cmd),
            Bus::Threads(w) => {
                let ok = w[f.index()]
                    .tx
                    .as_ref()
                    .is_some_and(|tx| tx.send(ToFinger::Command(cmd)).is_ok());
                if !ok {
                    self.failed = Some(f);
                    return Err(gone(f));
                }
            }
        }
        Ok(())
    }

    /// Sends every finger the same command.
    pub fn broadcast(&mut self, cmd: FingerCommand) -> Result<()> {
        for f in Finger::ALL {
            self.send(f, cmd)?;
        }
        Ok(())
    }

    /// Sends each finger its part of a plan.
    pub fn apply(&mut self, plan: &GraspPlan) -> Result<()> {
        for f in Finger::ALL {
            self.send(f, FingerCommand::Plan(plan.fingers[f.index()]))?;
        }
        Ok(())
    }

    /// Emergency stop: from this tick on every duty is zero, and every finger is told.
    pub fn emergency_stop(&mut self) {
        self.estop = true;
        // Telling the fingers is best effort: the gate above holds even if one is gone.
        let _ = self.broadcast(FingerCommand::EStop);
    }

    /// Releases the emergency stop (`Run` to every finger).
    pub fn release(&mut self) -> Result<()> {
        self.estop = false;
        self.broadcast(FingerCommand::Run)
    }

    /// One control tick: the fingers' duties for these sensor frames. With the emergency
    /// stop latched, or after a failure, every duty is zero.
    pub fn tick(&mut self, sensors: &[FingerSensors; 5]) -> Result<[Drive; 5]> {
        let mut out = [Drive::default(); 5];
        if let Some(f) = self.failed {
            return Err(gone(f));
        }
        match &mut self.bus {
            Bus::Inline(c) => {
                for k in 0..5 {
                    out[k] = c[k].tick(&sensors[k]);
                }
            }
            Bus::Threads(w) => {
                for (k, wk) in w.iter().enumerate() {
                    let ok = wk
                        .tx
                        .as_ref()
                        .is_some_and(|tx| tx.send(ToFinger::Tick(sensors[k])).is_ok());
                    if !ok {
                        self.failed = Some(Finger::ALL[k]);
                        return Err(gone(Finger::ALL[k]));
                    }
                }
                for (k, wk) in w.iter().enumerate() {
                    match wk.rx.recv() {
                        Ok(FromFinger::Drive(d)) => out[k] = d,
                        _ => {
                            self.failed = Some(Finger::ALL[k]);
                            return Err(gone(Finger::ALL[k]));
                        }
                    }
                }
            }
        }
        self.ticks += 1;
        if self.estop {
            out = [Drive::default(); 5];
        }
        Ok(out)
    }

    /// Every finger's report.
    pub fn status(&mut self) -> Result<[FingerStatus; 5]> {
        if let Some(f) = self.failed {
            return Err(gone(f));
        }
        let mut out = Vec::with_capacity(5);
        match &mut self.bus {
            Bus::Inline(c) => out.extend(c.iter().map(|c| c.status())),
            Bus::Threads(w) => {
                for (k, wk) in w.iter().enumerate() {
                    let sent = wk
                        .tx
                        .as_ref()
                        .is_some_and(|tx| tx.send(ToFinger::Status).is_ok());
                    match (sent, wk.rx.recv()) {
                        (true, Ok(FromFinger::Status(s))) => out.push(s),
                        _ => {
                            self.failed = Some(Finger::ALL[k]);
                            return Err(gone(Finger::ALL[k]));
                        }
                    }
                }
            }
        }
        Ok(std::array::from_fn(|k| out[k]))
    }

    /// `n` closed-loop ticks with every finger on its own, the fingers side by side on the
    /// rayon pool: each controller meets only its own finger of the plant, so this is `n`
    /// calls of [`Self::step`] on a plant whose fingers do not act on one another, with the
    /// same result (no command, and so no emergency stop, can arrive in between). For
    /// controllers on their own threads it runs nothing and returns `false`: those tick
    /// through their channels, one tick for all five at a time.
    pub fn run_apart(&mut self, fingers: [&mut dyn FingerPlant; 5], n: u64) -> Result<bool> {
        if let Some(f) = self.failed {
            return Err(gone(f));
        }
        let Bus::Inline(ctls) = &mut self.bus else {
            return Ok(false);
        };
        let (estop, dt) = (self.estop, self.dt);
        let [c0, c1, c2, c3, c4] = ctls.each_mut();
        let [f0, f1, f2, f3, f4] = fingers;
        let mut pairs = [(c0, f0), (c1, f1), (c2, f2), (c3, f3), (c4, f4)];
        pairs
            .par_iter_mut()
            .with_max_len(1)
            .for_each(|(ctl, plant)| {
                for _ in 0..n {
                    let s = plant.sense();
                    // The controller ticks under an emergency stop too (as in `tick`); its duty
                    // does not reach the plant.
                    let drive = ctl.tick(&s);
                    plant.actuate(if estop { &STOPPED } else { &drive }, dt);
                }
            });
        self.ticks += n;
        Ok(true)
    }

    /// One closed-loop tick against a plant: sense, control, actuate.
    pub fn step(&mut self, plant: &mut dyn Plant) -> Result<[Drive; 5]> {
        let s = plant.sense();
        match self.tick(&s) {
            Ok(d) => {
                plant.actuate(&d, self.dt);
                Ok(d)
            }
            Err(e) => {
                // A failed controller: the plant gets zero duty, never a stale one.
                plant.actuate(&[Drive::default(); 5], self.dt);
                Err(e)
            }
        }
    }
}

impl Drop for Master {
    fn drop(&mut self) {
        if let Bus::Threads(w) = &mut self.bus {
            for wk in w.iter_mut() {
                wk.tx.take();
            }
            for wk in w.iter_mut() {
                if let Some(h) = wk.handle.take() {
                    let _ = h.join();
                }
            }
        }
    }
}
