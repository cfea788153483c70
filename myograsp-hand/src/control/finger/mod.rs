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

mod fuzzy_mode;
mod pid_mode;

use super::fuzzy::FuzzySegment;
use super::kinematics::Links;
use super::pid::Pid;
use super::{to_position, Finger};

pub use super::finger_io::{
    ControlMode, ControllerParams, Drive, FingerCommand, FingerPlan, FingerSensors, FingerStatus,
    Phase,
};

/// The fingertip limit the approach and guarded speeds are set for, N (the paper's 4 N). A
/// plan with a lower limit moves proportionally slower: the impact on a stiff object grows
/// with the speed it is struck at, and a fingertip can meet the object before the plan's
/// expected contact (at full speed a 5 000 N/m object took 1.8 N in one tick).
const SPEEDS_LIMIT_N: f64 = 4.0;

/// The lowest fingertip limit the fuzzy controller holds, N. It positions instead of
/// regulating force, and its 10-bit potentiometers resolve about 0.15 mm of fingertip travel,
/// 0.75 N on a 5 000 N/m object. Measured over 1 000 random decision sequences each (every
/// grasp, radii 8–40 mm, 300–5 000 N/m, loads 0–400 g; 2026-12-21): limit 2 N, 76 passed it
/// (up to 3.09 N); 3 N, one; 3.5 N and 4 N, none (peaks 3.20 N and 3.81 N). The PID
/// controller regulates force and held every limit from 0.6 N. See docs/control.md.
pub const FUZZY_MIN_LIMIT_N: f64 = 3.5;

/// How far ahead the force guard looks, in ticks of the fingertip force's last rise: a stiff
/// object struck at speed gains a newton or more per tick, past the limit before a guard
/// that waits for the force itself has backed the finger off.
const GUARD_LOOKAHEAD_TICKS: f64 = 1.0;

/// Time constant of the joint-speed estimate, s.
const SPEED_FILTER_S: f64 = 0.003;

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
    /// Ticks in a row the fingertip has read no contact while holding.
    unloaded: u32,
    /// Contact was lost while holding: approach again at the guarded speed.
    reapproach: bool,
    /// The force set point while it ramps up to the target, N.
    ramp_n: f64,
    pid: Pid,
    segments: [FuzzySegment; 4],
    setpoints: [f64; 4],
    tactile_stopped: [bool; 4],
    last: FingerSensors,
    /// Joint speeds estimated from the potentiometers (low-passed), rad/s.
    speed: [f64; 4],
    /// Where each tactile-stopped joint stopped, rad.
    stopped_at: [f64; 4],
    /// The plan's expected contact as a plane, computed once per plan ([`Self::near_contact`]).
    contact_plane: Option<ContactPlane>,
    /// The pad torques of a holding finger and the (potentiometer) posture they are for:
    /// the posture changes only by whole potentiometer steps.
    pad_torques_at: Option<([f64; 3], [f64; 3])>,
}

/// The tangent plane at a plan's expected contact: the fingertip there, the pad normal there,
/// and how far the guarded margin reaches (the plan's margin times the fingertip's reach).
#[derive(Clone, Copy, Debug)]
struct ContactPlane {
    tip: [f64; 2],
    normal: [f64; 2],
    margin: f64,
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
            unloaded: 0,
            reapproach: false,
            ramp_n: 0.0,
            segments: Default::default(),
            setpoints: [0.0; 4],
            tactile_stopped: [false; 4],
            last: FingerSensors::default(),
            speed: [0.0; 4],
            stopped_at: [0.0; 4],
            contact_plane: None,
            pad_torques_at: None,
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
                self.contact_plane = None;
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
                self.contact_plane = None;
                self.phase = Phase::Idle;
                self.resume = Phase::Idle;
                self.tactile_stopped = [false; 4];
                self.pid.reset();
            }
        }
    }

    fn begin_plan(&mut self, plan: FingerPlan) {
        self.plan = Some(plan);
        self.contact_plane = plan.goal.contact.map(|c| {
            let qc = if plan.goal.on_constraints {
                super::kinematics::curl(c)
            } else {
                [c, plan.goal.joints[1], plan.goal.joints[2]]
            };
            let tip = self.links.points(qc)[2];
            let reach = (tip[0] * tip[0] + tip[1] * tip[1]).sqrt();
            ContactPlane {
                tip,
                normal: self.links.pad_normal(qc),
                margin: plan.margin * reach,
            }
        });
        self.start = self.last.joints;
        self.lambda = 0.0;
        self.unloaded = 0;
        self.reapproach = false;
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
        let a = self.dt / (SPEED_FILTER_S + self.dt);
        for j in 0..4 {
            let v = (s.joints[j] - self.last.joints[j]) / self.dt;
            self.speed[j] += a * (v - self.speed[j]);
        }
        let rise = (s.tactile[2] - self.last.tactile[2]).max(0.0);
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
        // Force guard: above the middle of target and limit no joint flexes, and the pad
        // backs off along its normal (the Jᵀ direction of a pad force) with a duty that
        // grows to full at the limit: cutting flexion alone lets a finger's momentum, or
        // an opening path, carry it on into the object.
        if let (Some(plan), true) = (&self.plan, self.phase.is_active()) {
            let guard = 0.5 * (plan.goal.force_n + plan.goal.limit_n);
            let excess = s.tactile[2] + GUARD_LOOKAHEAD_TICKS * rise - guard;
            if excess > 0.0 {
                let back = (excess / (plan.goal.limit_n - guard).max(1e-9)).min(1.0);
                let t = self
                    .links
                    .pad_torques([s.joints[0], s.joints[1], s.joints[2]], 1.0);
                let peak = t.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-12);
                for j in 0..3 {
                    out.duty[j] = if plan.goal.used {
                        (out.duty[j].min(0.0) - back * t[j] / peak).clamp(-1.0, 1.0)
                    } else {
                        // Opening: the object is behind a curled tip, not under its pad;
                        // the finger brakes every joint's motion instead.
                        (-back * self.speed[j].signum()).clamp(-1.0, 1.0)
                    };
                }
                out.duty[3] = out.duty[3].min(0.0);
            }
        }
        out
    }

    /// Whether the fingertip at posture `q` is within the guarded margin of where the plan
    /// expects the object: the tangent plane at the expected contact, whose distance is
    /// measured along the pad normal there. A finger retargeted from another grasp's
    /// posture reaches that plane at another MCP angle than the expected one.
    fn near_contact(&self, q: [f64; 3]) -> bool {
        let Some(c) = &self.contact_plane else {
            return false;
        };
        let tip = self.links.points(q)[2];
        let ahead = (tip[0] - c.tip[0]) * c.normal[0] + (tip[1] - c.tip[1]) * c.normal[1];
        ahead >= -c.margin
    }

    /// [`Links::pad_torques`] for a unit force at posture `q3`, reused while the
    /// potentiometers read the same posture.
    fn pad_torques(&mut self, q3: [f64; 3]) -> [f64; 3] {
        match self.pad_torques_at {
            Some((at, t)) if at.map(f64::to_bits) == q3.map(f64::to_bits) => t,
            _ => {
                let t = self.links.pad_torques(q3, 1.0);
                self.pad_torques_at = Some((q3, t));
                t
            }
        }
    }

    /// How much slower than the configured speeds this plan moves: 1 for a fingertip limit of
    /// [`SPEEDS_LIMIT_N`] or more, in proportion below it.
    fn speed_scale(&self) -> f64 {
        let limit = self.plan.map_or(SPEEDS_LIMIT_N, |p| p.goal.limit_n);
        (limit / SPEEDS_LIMIT_N).clamp(0.0, 1.0)
    }

    /// The guarded speed for this plan, rad/s.
    fn guarded_speed(&self) -> f64 {
        self.p.guarded_speed * self.speed_scale()
    }

    /// Position servo: velocity feedforward plus a proportional correction.
    fn servo(&self, j: usize, reference: f64, velocity: f64, s: &FingerSensors) -> f64 {
        (velocity / self.p.no_load_speed + self.p.position_gain * (reference - s.joints[j]))
            .clamp(-1.0, 1.0)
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
