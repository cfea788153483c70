//! Hand control, the two layers of Kakoty & Hazarika with the thesis's distributed fingers:
//! [`shc`] turns a grasp decision into a [`GraspPlan`] from the [`grasps`] library and the
//! finger [`kinematics`]; [`lhc`] is the master and the five [`finger`] controllers (PID on
//! fingertip force, [`pid`], or the thesis's fuzzy position controller, [`fuzzy`]), which
//! talk only through messages. The hand itself (simulated or over a serial link) is the
//! `hand` module's; this one knows it only through the [`lhc::Plant`] trait.

pub mod finger;
pub mod finger_io;
pub mod fuzzy;
pub mod grasps;
pub mod kinematics;
pub mod lhc;
pub mod pid;
pub mod shc;

pub use finger::{
    ControlMode, ControllerParams, Drive, FingerCommand, FingerController, FingerSensors,
    FingerStatus, Phase,
};
pub use grasps::{Grasp, GraspLibrary, Task};
pub use lhc::{Master, Plant};
pub use shc::{GraspPlan, PlanChange, PlanTarget, Planner};

/// Joint limits of a finger (MCP, PIP, DIP), degrees (spec B).
pub const JOINT_LIMITS_DEG: [f64; 3] = [90.0, 70.0, 110.0];
/// The thumb's rotation (opposition) joint limit, degrees.
pub const THUMB_ROTATION_LIMIT_DEG: f64 = 90.0;
/// Full scale of the 10-bit joint potentiometers (thesis): 0 = extended, 1023 = the limit.
pub const POSITION_FULL_SCALE: u16 = 1023;

/// The five digits, with the thesis's controller ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Finger {
    /// `a`.
    Little,
    /// `b`.
    Ring,
    /// `c`.
    Middle,
    /// `d`.
    Index,
    /// `e`: three flexion joints and a rotation.
    Thumb,
}

impl Finger {
    /// All five, in id order.
    pub const ALL: [Finger; 5] = [
        Finger::Little,
        Finger::Ring,
        Finger::Middle,
        Finger::Index,
        Finger::Thumb,
    ];

    /// Position in [`Finger::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The controller id letter.
    pub fn id(self) -> char {
        (b'a' + self as u8) as char
    }

    /// The finger with id `c`.
    pub fn from_id(c: char) -> Option<Finger> {
        Finger::ALL.into_iter().find(|f| f.id() == c)
    }

    /// The finger with a one-letter id string.
    pub fn from_id_str(s: &str) -> Option<Finger> {
        let mut it = s.chars();
        match (it.next(), it.next()) {
            (Some(c), None) => Finger::from_id(c),
            _ => None,
        }
    }

    /// Actuated joints: 3, the thumb 4.
    pub fn joints(self) -> usize {
        if self == Finger::Thumb {
            4
        } else {
            3
        }
    }

    /// Joint limits, rad (the thumb's fourth is the rotation).
    pub fn limits(self) -> [f64; 4] {
        let l = JOINT_LIMITS_DEG;
        let r = if self == Finger::Thumb {
            THUMB_ROTATION_LIMIT_DEG
        } else {
            0.0
        };
        [
            l[0].to_radians(),
            l[1].to_radians(),
            l[2].to_radians(),
            r.to_radians(),
        ]
    }
}

/// Joint angle (rad) → 10-bit position units for a joint whose limit is `limit` rad.
pub fn to_position(angle: f64, limit: f64) -> f64 {
    if limit <= 0.0 {
        return 0.0;
    }
    (angle / limit * POSITION_FULL_SCALE as f64).clamp(0.0, POSITION_FULL_SCALE as f64)
}

/// 10-bit position units → joint angle (rad).
pub fn from_position(pos: f64, limit: f64) -> f64 {
    pos.clamp(0.0, POSITION_FULL_SCALE as f64) / POSITION_FULL_SCALE as f64 * limit
}
