//! The whole hand behind the protocol: the SHC planner, the LHC master with its five finger
//! controllers, and the simulated hand, advanced tick by tick. `myograsp hand` serves it on
//! a serial port, the stream's `--hand sim` runs it in-process, and `myograsp sim` runs one
//! grasp on it and measures how the grasp forms ([`GraspReport`]).

use super::protocol::{Command, Reply, HELP};
use super::sim::{Contact, SimHand, SimParams};
use crate::control::finger::FUZZY_MIN_LIMIT_N;
use crate::control::kinematics::curl;
use crate::control::shc::HandGeometry;
use crate::control::{
    ControlMode, ControllerParams, Finger, FingerCommand, GraspLibrary, Master, PlanChange,
    PlanTarget, Planner,
};
use crate::error::{Error, Result};

/// The fewest ticks worth handing to the thread pool finger by finger (each hand-off costs
/// microseconds; a tick of the whole hand costs about one).
const APART_MIN_TICKS: u64 = 16;

/// Which object a grasp meets in simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectChoice {
    /// Nothing: fingers close on air.
    None,
    /// Each grasp's standard object: a compliant cylinder of this radius (m) and stiffness
    /// (N/m), placed where the grasp library expects the contact.
    Standard {
        /// Radius, m.
        radius: f64,
        /// Stiffness, N/m.
        stiffness: f64,
    },
}

/// Stiffest object the simulated hand is given, N/m. Its fingertips are rigid (no pad in
/// series with the object), so contact stiffness is the object's. Up to 4 000 N/m, 20 000
/// random decision sequences per controller kept every limit; from 4 600 N/m a finger
/// changing grasp at full speed can meet the new grasp's object before it slows (5.6 N at
/// 4 620 N/m), and at 10 000 N/m the built-in grasps' impact reached 7.4 N.
pub const MAX_OBJECT_STIFFNESS: f64 = 4000.0;

/// Smallest object radius the simulated hand is given, mm: 8–500 mm kept every limit over
/// 5 000 random decision sequences; a 3 mm object, which a finger opening from a grasp can
/// hook, was pressed to 3.58 N against a 3.5 N limit.
pub const MIN_OBJECT_RADIUS_MM: f64 = 8.0;

/// Softest object the simulated hand is given, N/m (the tested range starts here).
pub const MIN_OBJECT_STIFFNESS: f64 = 10.0;

impl ObjectChoice {
    /// The default standard object: 20 mm radius, 1 000 N/m.
    pub const STANDARD: ObjectChoice = ObjectChoice::Standard {
        radius: 0.02,
        stiffness: 1000.0,
    };

    /// Parses `standard`, `none` or `<radius_mm>,<stiffness_N_per_m>` (radius from
    /// [`MIN_OBJECT_RADIUS_MM`] to 500 mm, stiffness from [`MIN_OBJECT_STIFFNESS`] to
    /// [`MAX_OBJECT_STIFFNESS`]).
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "standard" => Ok(Self::STANDARD),
            "none" => Ok(ObjectChoice::None),
            _ => {
                let bad = || {
                    Error::config("object", format!("`{s}`: expected `standard`, `none` or `<radius mm>,<stiffness N/m>` like `20,1000`"))
                };
                let (r, k) = s.split_once(',').ok_or_else(bad)?;
                let (r, k): (f64, f64) = (
                    r.trim().parse().map_err(|_| bad())?,
                    k.trim().parse().map_err(|_| bad())?,
                );
                if !(r > 0.0 && r < 500.0 && k > 0.0 && k.is_finite()) {
                    return Err(bad());
                }
                if r < MIN_OBJECT_RADIUS_MM || k < MIN_OBJECT_STIFFNESS {
                    return Err(Error::config(
                        "object",
                        format!(
                            "`{s}`: the simulated hand holds its force limits for objects of at least {MIN_OBJECT_RADIUS_MM} mm and {MIN_OBJECT_STIFFNESS} N/m (a 3 mm object opened from was pressed past its limit)"
                        ),
                    ));
                }
                if k > MAX_OBJECT_STIFFNESS {
                    return Err(Error::config(
                        "object",
                        format!(
                            "stiffness {k} N/m is above {MAX_OBJECT_STIFFNESS} N/m: the simulated fingertip has no pad compliance, and a stiffer contact is struck past the 4 N limit before the force guard can act (7.4 N at 10 000 N/m)"
                        ),
                    ));
                }
                Ok(ObjectChoice::Standard {
                    radius: r / 1000.0,
                    stiffness: k,
                })
            }
        }
    }
}

/// Everything a simulated hand is built from.
#[derive(Clone, Debug)]
pub struct HandSetup {
    /// Controllers.
    pub control: ControllerParams,
    /// Plant.
    pub sim: SimParams,
    /// Grasps and tasks.
    pub library: GraspLibrary,
    /// Link lengths.
    pub geometry: HandGeometry,
    /// Objects met by grasps.
    pub object: ObjectChoice,
    /// Load at every fingertip, kg.
    pub load_kg: f64,
    /// Finger controllers on their own threads (true) or inline.
    pub threaded: bool,
}

impl Default for HandSetup {
    fn default() -> Self {
        HandSetup {
            control: ControllerParams::default(),
            sim: SimParams::default(),
            library: GraspLibrary::builtin(),
            geometry: HandGeometry::default(),
            object: ObjectChoice::STANDARD,
            load_kg: 0.0,
            threaded: true,
        }
    }
}

impl HandSetup {
    /// The default setup with the command line's choices: controller (`pid` / `fuzzy`),
    /// object (see [`ObjectChoice::parse`]) and an optional grasp library file.
    pub fn from_options(
        controller: ControlMode,
        object: &str,
        grasps: Option<&std::path::Path>,
    ) -> Result<Self> {
        let mut setup = HandSetup::default();
        setup.control.mode = controller;
        setup.object = ObjectChoice::parse(object)?;
        if let Some(p) = grasps {
            setup.library = GraspLibrary::load(p)?;
        }
        Ok(setup)
    }
}

/// One recorded tick (true plant values).
#[derive(Clone, Debug)]
pub struct TraceRow {
    /// Time since the start, s.
    pub t: f64,
    /// Joint angles per finger, rad.
    pub joints: [[f64; 4]; 5],
    /// Fingertip forces per finger, N.
    pub force: [f64; 5],
}

/// Planner + master + simulated hand.
pub struct HandSystem {
    pub(super) planner: Planner,
    master: Master,
    plant: SimHand,
    setup: HandSetup,
    pub(super) trace: Option<Vec<TraceRow>>,
}

impl HandSystem {
    /// Builds the hand, open and idle.
    pub fn new(setup: HandSetup) -> Result<Self> {
        if setup.control.mode == ControlMode::Fuzzy {
            if let Some((limit, grasp, finger)) = setup.library.lowest_limit() {
                if limit < FUZZY_MIN_LIMIT_N {
                    return Err(Error::config(
                        format!("grasp {grasp}, finger {}", finger.id()),
                        format!(
                            "limit_n {limit} N is below the {FUZZY_MIN_LIMIT_N} N the fuzzy controller can hold (it positions, it does not regulate force): use the pid controller or raise the limit"
                        ),
                    ));
                }
            }
        }
        let master = if setup.threaded {
            Master::threaded(&setup.control, &setup.geometry)?
        } else {
            Master::inline(&setup.control, &setup.geometry)
        };
        let mut plant = SimHand::new(setup.sim.clone(), &setup.geometry);
        for f in Finger::ALL {
            plant.set_load(f, setup.load_kg);
        }
        Ok(HandSystem {
            planner: Planner::new(setup.library.clone(), setup.geometry),
            master,
            plant,
            setup,
            trace: None,
        })
    }

    /// Starts recording every tick.
    pub fn record(&mut self) {
        self.trace = Some(Vec::new());
    }

    /// The recording.
    pub fn trace(&self) -> &[TraceRow] {
        self.trace.as_deref().unwrap_or(&[])
    }

    /// The plant.
    pub fn plant(&self) -> &SimHand {
        &self.plant
    }

    /// The plant, to place objects and loads.
    pub fn plant_mut(&mut self) -> &mut SimHand {
        &mut self.plant
    }

    /// The master.
    pub fn master(&mut self) -> &mut Master {
        &mut self.master
    }

    /// The setup.
    pub fn setup(&self) -> &HandSetup {
        &self.setup
    }

    /// Forms a grasp by name (`rest` / `open` open the hand). Returns whether anything was
    /// sent (a repeated grasp sends nothing).
    pub fn grasp(&mut self, name: &str) -> Result<bool> {
        let target = self.planner.target(name)?;
        self.grasp_target(target)
    }

    /// [`Self::grasp`] of a target resolved beforehand ([`PlanTarget::of`]).
    pub fn grasp_target(&mut self, target: PlanTarget) -> Result<bool> {
        match self.planner.decide(target)? {
            PlanChange::Same => Ok(false),
            PlanChange::New(plan) => {
                if let ObjectChoice::Standard { radius, stiffness } = self.setup.object {
                    if plan.target != PlanTarget::Open {
                        self.plant.clear_contacts();
                        for f in Finger::ALL {
                            let g = plan.fingers[f.index()].goal;
                            if let (true, Some(c)) = (g.used, g.contact) {
                                let q = if g.on_constraints {
                                    curl(c)
                                } else {
                                    [c, g.joints[1], g.joints[2]]
                                };
                                let links = self.planner.links(f);
                                let c = Contact::touching(&links, q, radius, stiffness);
                                // An object appears only in front of a finger: every joint at
                                // or below the posture that meets it, so the finger comes at
                                // it from the open side. A finger caught elsewhere by a grasp
                                // change (curled past it, or in another grasp's shape) closes
                                // on air: an object may not appear inside a finger or in the
                                // path its back sweeps.
                                let now = self.plant.joints(f);
                                let in_front = (0..3).all(|j| now[j] <= q[j] + 1e-9);
                                if in_front && !self.plant.penetrates(f, &c) {
                                    self.plant.add_contact(f, c);
                                }
                            }
                        }
                    }
                }
                self.master.apply(&plan)?;
                Ok(true)
            }
        }
    }

    /// Runs `n` control ticks. Unless it records a trace, a run of at least 16 ticks goes
    /// finger by finger, side by side ([`Master::run_apart`]), with the same result.
    pub fn run_ticks(&mut self, n: u64) -> Result<()> {
        if self.trace.is_none() && n >= APART_MIN_TICKS {
            // Nothing to record tick by tick: the fingers run side by side.
            let dt = self.master.dt();
            let [a, b, c, d, e] = &mut self.plant.fingers_apart();
            if self.master.run_apart([a, b, c, d, e], n)? {
                self.plant.advance_clock(n, dt);
                return Ok(());
            }
        }
        for _ in 0..n {
            self.master.step(&mut self.plant)?;
            if let Some(tr) = &mut self.trace {
                tr.push(TraceRow {
                    t: self.plant.time_s(),
                    joints: std::array::from_fn(|k| self.plant.joints(Finger::ALL[k])),
                    force: std::array::from_fn(|k| self.plant.forces(Finger::ALL[k])[2]),
                });
            }
        }
        Ok(())
    }

    /// Runs for `seconds` of simulated time.
    pub fn run_for(&mut self, seconds: f64) -> Result<()> {
        let n = (seconds / self.master.dt()).round().max(0.0) as u64;
        self.run_ticks(n)
    }

    /// Safe state after a lost link or a fault: every finger stopped (duty zero), so no
    /// fingertip force can rise above what it was.
    pub fn safe_state(&mut self) {
        let _ = self.master.broadcast(FingerCommand::Stop);
        self.planner.forget();
    }

    /// The status fields (`<<ST` line body).
    pub fn status(&mut self, which: Option<Finger>) -> Result<String> {
        let st = self.master.status()?;
        let mut s = format!(
            "t={:.0} grasp={} estop={}",
            self.plant.time_s() * 1000.0,
            self.planner.current().unwrap_or("none"),
            u8::from(self.master.estopped())
        );
        for f in Finger::ALL {
            if which.is_some_and(|w| w != f) {
                continue;
            }
            let x = &st[f.index()];
            let lim = f.limits();
            let pos: Vec<String> = (0..f.joints())
                .map(|j| format!("{:.0}", crate::control::to_position(x.joints[j], lim[j])))
                .collect();
            s.push_str(&format!(
                " {}={},{:.2}N,{},{}",
                f.id(),
                x.phase.name(),
                x.force_n,
                u8::from(x.settled),
                pos.join("/")
            ));
        }
        Ok(s)
    }

    /// Executes one protocol command; the reply says what happened or why not.
    pub fn execute(&mut self, cmd: &Command) -> Reply {
        let echo = cmd.encode();
        let r: Result<Reply> = (|| {
            match cmd {
                Command::Help => return Ok(Reply::Help(HELP.into())),
                Command::Status(w) => return Ok(Reply::Status(self.status(*w)?)),
                Command::EmergencyStop => self.master.emergency_stop(),
                Command::StopAll => self.master.broadcast(FingerCommand::Stop)?,
                Command::Stop(f) => self.master.send(*f, FingerCommand::Stop)?,
                Command::RunAll => self.master.release()?,
                Command::Run(f) => {
                    if self.master.estopped() {
                        return Ok(Reply::Err(
                            "emergency stop is latched: `>>HCON` releases every finger".into(),
                        ));
                    }
                    self.master.send(*f, FingerCommand::Run)?
                }
                Command::ResetAll => {
                    self.master.release()?;
                    self.master.broadcast(FingerCommand::Reset)?;
                    self.planner.forget();
                }
                Command::ResetFingers => {
                    self.master.broadcast(FingerCommand::Reset)?;
                    self.planner.forget();
                }
                Command::Reset(f) => self.master.send(*f, FingerCommand::Reset)?,
                Command::Task(code) => {
                    let sp = self.planner.task(code)?;
                    for f in Finger::ALL {
                        self.master
                            .send(f, FingerCommand::Setpoints(sp[f.index()]))?;
                    }
                    self.planner.forget();
                }
                Command::Grasp(g) => {
                    self.grasp(g)?;
                }
                Command::Targets(f, v) => {
                    let mut sp = [0u16; 4];
                    sp[..v.len()].copy_from_slice(v);
                    self.master.send(*f, FingerCommand::Setpoints(sp))?;
                    self.planner.forget();
                }
                Command::Force(f, n) => {
                    let limit = self.setup.library.defaults.limit_n;
                    if *n <= 0.0 || *n >= limit {
                        return Ok(Reply::Err(format!("force {n} N outside (0, {limit}) N")));
                    }
                    self.master.send(*f, FingerCommand::SetForce(*n))?
                }
            }
            Ok(Reply::Ok(echo.clone()))
        })();
        r.unwrap_or_else(|e| Reply::Err(e.to_string()))
    }
}
