//! One finger controller (a thesis "slave", ids `a`–`e`): a plain struct that takes
//! commands, reads its sensors once per control tick and returns motor duties. The
//! [`lhc`](super::lhc) master runs five of them on their own threads and talks to them only
//! through [`FingerCommand`] messages and ticks.
//!
//! Two modes:
//! - **PID** (the paper): move along the plan's reference (on the dynamic constraints for a
//!   curl) with a velocity feedforward and a position correction, slow to a guarded speed
//!   over the last degrees before the expected contact, and once the fingertip sensor reads
//!   contact, hold the target force with a PID whose output is spread over the joints by
//!   Jᵀ statics (the joint with the largest share of the torque gets the PID's duty).
//! - **Fuzzy** (the thesis): every segment runs the fuzzy PD controller to its set point,
//!   with integral action and tactile stops.
//!
//! In both, a fingertip force above the guard level cuts the finger's duty for that tick,
//! and stop and emergency stop zero every duty at the tick they arrive.

use serde::{Deserialize, Serialize};

use super::fuzzy::{FuzzyParams, FuzzySegment};
use super::grasps::FingerGoal;
use super::kinematics::Links;
use super::pid::{Pid, PidGains};
use super::{to_position, Finger};

/// Which controller drives the fingers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// Guarded approach, then PID on fingertip force.
    Pid,
    /// Fuzzy position control with tactile stops.
    Fuzzy,
}

impl std::str::FromStr for ControlMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pid" => Ok(ControlMode::Pid),
            "fuzzy" => Ok(ControlMode::Fuzzy),
            _ => Err(format!("`{s}`: expected `pid` or `fuzzy`")),
        }
    }
}

/// Controller settings (TOML `[control]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Controller type.
    pub mode: ControlMode,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Force loop gains.
    pub pid: PidGains,
    /// Fuzzy controller.
    pub fuzzy: FuzzyParams,
    /// Speed of the fastest joint during the approach, rad/s.
    pub approach_speed: f64,
    /// Speed of the fastest joint in the guarded phase before contact, rad/s.
    pub guarded_speed: f64,
    /// Position correction while following the reference, duty per rad.
    pub position_gain: f64,
    /// The motors' no-load speed at the joint, rad/s (velocity feedforward).
    pub no_load_speed: f64,
    /// The motors' stall torque at the joint, N·m (force feedforward).
    pub stall_torque: f64,
    /// Tactile stop levels of the proximal, middle and distal (fingertip) sensors, N.
    pub tactile_limits_n: [f64; 3],
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            mode: ControlMode::Pid,
            rate_hz: 1000.0,
            pid: PidGains::default(),
            fuzzy: FuzzyParams::default(),
            approach_speed: 9.0,
            guarded_speed: 2.0,
            position_gain: 8.0,
            no_load_speed: 250.0 * std::f64::consts::TAU / 60.0,
            stall_torque: 0.41,
            tactile_limits_n: [1.0, 1.0, 3.0],
        }
    }
}

/// What one finger is asked to do by the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerPlan {
    /// Target posture, contact and forces.
    pub goal: FingerGoal,
    /// Fingertip force that means contact, N.
    pub contact_n: f64,
    /// Holding tolerance, N.
    pub tolerance_n: f64,
    /// Guarded approach over this much MCP angle before the expected contact, rad.
    pub margin: f64,
    /// Joint torques for the target force at the expected contact (Jᵀ statics), N·m.
    pub torques: [f64; 3],
}

/// Messages from the master to a finger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FingerCommand {
    /// Form this finger's part of a grasp (or open it).
    Plan(FingerPlan),
    /// Fuzzy set points in position units (a thesis task).
    Setpoints([u16; 4]),
    /// PWM to zero until `Run`.
    Stop,
    /// Run again after `Stop` or an emergency stop.
    Run,
    /// Forget the plan: idle, duty zero.
    Reset,
    /// Emergency stop: duty zero at once, latched until `Run` or `Reset`.
    EStop,
    /// A new force target for the current plan, N (kept below the plan's limit).
    SetForce(f64),
}

/// What a finger reads each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FingerSensors {
    /// Joint angles (MCP, PIP, DIP, rotation), rad.
    pub joints: [f64; 4],
    /// Tactile sensors (proximal, middle, distal = fingertip), N.
    pub tactile: [f64; 3],
}

/// Motor duties, each in [−1, 1] (positive flexes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drive {
    /// Per joint.
    pub duty: [f64; 4],
}

/// Where a finger is in its sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// No plan: duty zero.
    Idle,
    /// Following the reference towards the target.
    Approach,
    /// Slow approach near the expected contact.
    Guarded,
    /// In contact, holding the force.
    Holding,
    /// At the target posture, no contact.
    Posed,
    /// Fuzzy set-point control.
    Setpoint,
    /// Stopped by command.
    Stopped,
    /// Stopped by the emergency stop.
    EStopped,
}

impl Phase {
    /// Short name for status lines.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Approach => "approach",
            Phase::Guarded => "guarded",
            Phase::Holding => "holding",
            Phase::Posed => "posed",
            Phase::Setpoint => "setpoint",
            Phase::Stopped => "stopped",
            Phase::EStopped => "estop",
        }
    }
}

/// A finger's report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerStatus {
    /// Which finger.
    pub finger: Finger,
    /// Phase.
    pub phase: Phase,
    /// Fingertip force, N.
    pub force_n: f64,
    /// Target force (0 without contact), N.
    pub target_n: f64,
    /// Joint angles, rad.
    pub joints: [f64; 4],
    /// Whether every segment is at its set point (fuzzy) or the force is held (PID).
    pub settled: bool,
    /// Segments halted by their tactile sensor.
    pub tactile_stopped: [bool; 4],
}

/// One finger's controller.
#[derive(Clone, Debug)]
pub struct FingerController {
    finger: Finger,
    links: Links,
    limits: [f64; 4],
    p: ControllerParams,
    dt: f64,
    phase: Phase,
    resume: Phase,
    plan: Option<FingerPlan>,
    start: [f64; 4],
    lambda: f64,
    pid: Pid,
    segments: [FuzzySegment; 4],
    setpoints: [f64; 4],
    tactile_stopped: [bool; 4],
    last: FingerSensors,
}

impl FingerController {
    /// An idle controller for `finger` with its link lengths.
    pub fn new(finger: Finger, links: Links, p: ControllerParams) -> Self {
        let dt = 1.0 / p.rate_hz;
        FingerController {
            finger,
            links,
            limits: finger.limits(),
            pid: Pid::new(p.pid),
            p,
            dt,
            phase: Phase::Idle,
            resume: Phase::Idle,
            plan: None,
            start: [0.0; 4],
            lambda: 0.0,
            segments: Default::default(),
            setpoints: [0.0; 4],
            tactile_stopped: [false; 4],
            last: FingerSensors::default(),
        }
    }

    /// The finger this controls.
    pub fn finger(&self) -> Finger {
        self.finger
    }

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Applies a command; it takes effect at the next tick (stops: at this tick's output,
    /// since the master sends them before the tick).
    pub fn command(&mut self, cmd: FingerCommand) {
        match cmd {
            FingerCommand::Plan(plan) => {
                if matches!(self.phase, Phase::EStopped | Phase::Stopped) {
                    // A plan does not override a stop: it becomes what `Run` resumes.
                    self.begin_plan(plan);
                    self.resume = Phase::Approach;
                    self.phase = if self.phase == Phase::EStopped {
                        Phase::EStopped
                    } else {
                        Phase::Stopped
                    };
                    return;
                }
                self.begin_plan(plan);
                self.phase = Phase::Approach;
            }
            FingerCommand::Setpoints(sp) => {
                self.plan = None;
                self.tactile_stopped = [false; 4];
                for j in 0..4 {
                    self.setpoints[j] = if j < self.finger.joints() {
                        sp[j] as f64
                    } else {
                        0.0
                    };
                    self.segments[j].reset();
                }
                if matches!(self.phase, Phase::EStopped | Phase::Stopped) {
                    self.resume = Phase::Setpoint;
                } else {
                    self.phase = Phase::Setpoint;
                }
            }
            FingerCommand::Stop => {
                if !matches!(self.phase, Phase::Stopped | Phase::EStopped) {
                    self.resume = self.phase;
                    self.phase = Phase::Stopped;
                }
            }
            FingerCommand::EStop => {
                if !matches!(self.phase, Phase::Stopped | Phase::EStopped) {
                    self.resume = self.phase;
                }
                self.phase = Phase::EStopped;
            }
            FingerCommand::Run => {
                if matches!(self.phase, Phase::Stopped | Phase::EStopped) {
                    self.phase = self.resume;
                    if self.phase == Phase::Holding {
                        self.pid.reset();
                    }
                }
            }
            FingerCommand::SetForce(n) => {
                if let Some(p) = &mut self.plan {
                    p.goal.force_n = n.clamp(0.0, p.goal.limit_n - 2.0 * p.tolerance_n);
                }
            }
            FingerCommand::Reset => {
                self.plan = None;
                self.phase = Phase::Idle;
                self.resume = Phase::Idle;
                self.tactile_stopped = [false; 4];
                self.pid.reset();
            }
        }
    }

    fn begin_plan(&mut self, plan: FingerPlan) {
        self.plan = Some(plan);
        self.start = self.last.joints;
        self.lambda = 0.0;
        self.pid.reset();
        self.tactile_stopped = [false; 4];
        let mut sp = [0.0; 4];
        for j in 0..self.finger.joints() {
            sp[j] = to_position(plan.goal.joints[j], self.limits[j]);
        }
        self.setpoints = sp;
        for s in &mut self.segments {
            s.reset();
        }
    }

    /// One control tick.
    pub fn tick(&mut self, s: &FingerSensors) -> Drive {
        self.last = *s;
        let mut out = Drive::default();
        match self.phase {
            Phase::Idle | Phase::Stopped | Phase::EStopped => {}
            Phase::Setpoint => self.fuzzy(s, &mut out),
            Phase::Approach | Phase::Guarded | Phase::Posed | Phase::Holding => match self.p.mode {
                ControlMode::Fuzzy => self.fuzzy(s, &mut out),
                ControlMode::Pid => self.pid_mode(s, &mut out),
            },
        }
        // Force guard: never push a fingertip beyond the middle of target and limit.
        if let Some(plan) = &self.plan {
            let guard = 0.5 * (plan.goal.force_n + plan.goal.limit_n);
            if s.tactile[2] > guard {
                for d in &mut out.duty {
                    *d = d.min(0.0);
                }
            }
        }
        out
    }

    fn pid_mode(&mut self, s: &FingerSensors, out: &mut Drive) {
        let Some(plan) = self.plan else { return };
        let n = self.finger.joints();
        let q3 = [s.joints[0], s.joints[1], s.joints[2]];
        if self.phase == Phase::Holding {
            let torques = self.links.pad_torques(q3, plan.goal.force_n);
            let peak = torques.iter().fold(0.0f64, |m, t| m.max(t.abs())).max(1e-9);
            // The PID works on the most loaded joint's torque (mN·m) around the statics
            // feedforward; every joint gets the same fraction of its own statics torque.
            let u = self
                .pid
                .step(plan.goal.force_n, s.tactile[2], 1000.0 * peak, self.dt)
                / 1000.0;
            for j in 0..3 {
                out.duty[j] = (u * torques[j] / peak / self.p.stall_torque).clamp(-1.0, 1.0);
            }
            if n == 4 {
                out.duty[3] = self.servo(3, plan.goal.joints[3], 0.0, s);
            }
            return;
        }
        if plan.goal.used && plan.goal.contact.is_some() && s.tactile[2] >= plan.contact_n {
            self.phase = Phase::Holding;
            self.pid.reset();
            return self.pid_mode(s, out);
        }
        // Reference: start + λ (target − start), λ advancing at the phase's speed for the
        // joint that moves the most.
        let target = plan.goal.joints;
        let span = (0..n)
            .map(|j| (target[j] - self.start[j]).abs())
            .fold(0.0, f64::max);
        let guarded = match plan.goal.contact {
            Some(c) if plan.goal.used => {
                let d1 = target[0] - self.start[0];
                d1.abs() > 1e-9 && self.start[0] + self.lambda * d1 >= c - plan.margin
            }
            _ => false,
        };
        let speed = if guarded {
            self.p.guarded_speed
        } else {
            self.p.approach_speed
        };
        let dl = if span > 1e-9 {
            speed * self.dt / span
        } else {
            1.0
        };
        let prev = self.lambda;
        self.lambda = (self.lambda + dl).min(1.0);
        let rate = (self.lambda - prev) / self.dt;
        if self.phase != Phase::Posed {
            self.phase = if self.lambda >= 1.0 {
                Phase::Posed
            } else if guarded {
                Phase::Guarded
            } else {
                Phase::Approach
            };
        }
        for j in 0..n {
            let r = self.start[j] + self.lambda * (target[j] - self.start[j]);
            let v = rate * (target[j] - self.start[j]);
            out.duty[j] = self.servo(j, r, v, s);
        }
    }

    /// Position servo: velocity feedforward plus a proportional correction.
    fn servo(&self, j: usize, reference: f64, velocity: f64, s: &FingerSensors) -> f64 {
        (velocity / self.p.no_load_speed + self.p.position_gain * (reference - s.joints[j]))
            .clamp(-1.0, 1.0)
    }

    fn fuzzy(&mut self, s: &FingerSensors, out: &mut Drive) {
        let n = self.finger.joints();
        let limits = self.p.tactile_limits_n;
        // Tactile stops (latched until a new command): a segment's sensor stops it and the
        // segments proximal to it (which would otherwise press it into the object: the
        // thesis stops only the segment, and then the MCP crushes what the middle segment
        // touches); the fingertip sensor stops the whole finger, as in the thesis.
        for seg in 0..3 {
            if s.tactile[seg] > limits[seg] {
                if seg == 2 {
                    self.tactile_stopped = [true; 4];
                } else {
                    for k in 0..=seg {
                        self.tactile_stopped[k] = true;
                    }
                }
            }
        }
        for j in 0..n {
            if self.tactile_stopped[j] {
                continue;
            }
            let pos = to_position(s.joints[j], self.limits[j]);
            out.duty[j] = self.segments[j].step(self.setpoints[j], pos, self.dt, &self.p.fuzzy);
        }
        if self.phase != Phase::Setpoint {
            let reached = (0..n).all(|j| {
                self.tactile_stopped[j]
                    || (to_position(s.joints[j], self.limits[j]) - self.setpoints[j]).abs()
                        <= self.p.fuzzy.tolerance
            });
            self.phase =
                if s.tactile[2] > 0.0 && self.plan.is_some_and(|p| p.goal.contact.is_some()) {
                    Phase::Holding
                } else if reached {
                    Phase::Posed
                } else {
                    Phase::Approach
                };
        }
    }

    /// The finger's report.
    pub fn status(&self) -> FingerStatus {
        let n = self.finger.joints();
        let target_n = match (self.phase, self.plan) {
            (Phase::Holding, Some(p)) => p.goal.force_n,
            _ => 0.0,
        };
        let settled = match self.phase {
            Phase::Holding => self
                .plan
                .is_some_and(|p| (self.last.tactile[2] - p.goal.force_n).abs() <= p.tolerance_n),
            Phase::Posed | Phase::Setpoint => (0..n).all(|j| {
                self.tactile_stopped[j]
                    || (to_position(self.last.joints[j], self.limits[j]) - self.setpoints[j]).abs()
                        <= self.p.fuzzy.tolerance
            }),
            Phase::Idle => true,
            _ => false,
        };
        FingerStatus {
            finger: self.finger,
            phase: self.phase,
            force_n: self.last.tactile[2],
            target_n,
            joints: self.last.joints,
            settled,
            tactile_stopped: self.tactile_stopped,
        }
    }
}
