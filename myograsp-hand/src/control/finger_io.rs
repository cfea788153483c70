//! A finger controller's interface: its settings, the plan and commands the master sends
//! it, the sensors it reads each tick, the duties it returns and the status it reports.

use serde::{Deserialize, Serialize};

use super::fuzzy::FuzzyParams;
use super::grasps::FingerGoal;
use super::pid::PidGains;
use super::Finger;

/// Which controller drives the fingers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// Guarded approach, then PID on fingertip force.
    Pid,
    /// Fuzzy position control with tactile stops.
    Fuzzy,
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
    /// After contact the force set point rises from the contact force to the target at
    /// this rate, N/s (a step would overshoot on a stiff object).
    pub force_ramp_n_per_s: f64,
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
            force_ramp_n_per_s: 100.0,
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
    /// Whether the controller drives its motors in this phase (not idle or stopped).
    pub fn is_active(self) -> bool {
        !matches!(self, Phase::Idle | Phase::Stopped | Phase::EStopped)
    }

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
