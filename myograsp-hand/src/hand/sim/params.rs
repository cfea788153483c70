//! The simulated hand's parameters: motor, transmission and joints (`[sim]`), and the
//! objects a finger can touch.

use serde::{Deserialize, Serialize};

use crate::control::kinematics::Links;

/// Motor, transmission and joint parameters (TOML `[sim]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Supply voltage, V.
    pub supply_v: f64,
    /// Armature resistance, Ω (thesis: 13.3).
    pub resistance_ohm: f64,
    /// Armature inductance, H.
    pub inductance_h: f64,
    /// Gear ratio (thesis: 159).
    pub gear_ratio: f64,
    /// No-load speed at the joint, rpm (paper: 250).
    pub no_load_rpm: f64,
    /// Gear and tendon efficiency (kₜ = η·kₑ).
    pub efficiency: f64,
    /// Rotor inertia on the motor side, kg·m² (reflected to the joint by the gear ratio²).
    pub rotor_inertia: f64,
    /// Viscous friction at the joint, N·m·s/rad.
    pub viscous: f64,
    /// Coulomb (gearbox) friction at the joint, N·m.
    pub coulomb_nm: f64,
    /// Return spring, N·m/rad.
    pub spring_nm_per_rad: f64,
    /// Fingertip force sensor noise (standard deviation), N.
    pub sensor_noise_n: f64,
    /// Plant sub-steps per control tick.
    pub substeps: usize,
    /// Noise seed.
    pub seed: u64,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            supply_v: 12.0,
            resistance_ohm: 13.3,
            inductance_h: 0.5e-3,
            gear_ratio: 159.0,
            no_load_rpm: 250.0,
            efficiency: 1.0,
            rotor_inertia: 4.0e-9,
            viscous: 1e-4,
            coulomb_nm: 0.004,
            spring_nm_per_rad: 0.01,
            sensor_noise_n: 0.01,
            substeps: 10,
            seed: 1,
        }
    }
}

impl SimParams {
    /// Back-EMF constant at the joint, V·s/rad.
    pub fn ke(&self) -> f64 {
        self.supply_v / (self.no_load_rpm * std::f64::consts::TAU / 60.0)
    }

    /// Torque constant at the joint, N·m/A.
    pub fn kt(&self) -> f64 {
        self.efficiency * self.ke()
    }

    /// Stall torque at the joint, N·m.
    pub fn stall_torque(&self) -> f64 {
        self.kt() * self.supply_v / self.resistance_ohm
    }

    /// Joint-side inertia, kg·m².
    pub fn joint_inertia(&self) -> f64 {
        self.rotor_inertia * self.gear_ratio * self.gear_ratio
    }
}

/// A compliant circular object (a cylinder's cross-section) in a finger's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Centre, m (finger base frame).
    pub centre: [f64; 2],
    /// Radius, m.
    pub radius: f64,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m.
    pub damping: f64,
}

impl Contact {
    /// An object of `radius` whose surface the fingertip meets exactly at posture `q`,
    /// lying in the direction the pad presses.
    pub fn touching(links: &Links, q: [f64; 3], radius: f64, stiffness: f64) -> Contact {
        let tip = links.points(q)[2];
        let n = links.pad_normal(q);
        Contact {
            centre: [tip[0] + radius * n[0], tip[1] + radius * n[1]],
            radius,
            stiffness,
            damping: 2.0,
        }
    }

    /// An obstacle on the path of segment `link` (0, 1, 2) at its sensor point, met at `q`.
    pub fn blocking(
        links: &Links,
        q: [f64; 3],
        link: usize,
        radius: f64,
        stiffness: f64,
    ) -> Contact {
        let p = links.point_at(q, link, SENSOR_AT[link]);
        let a: f64 = q[..=link].iter().sum();
        let n = [-a.sin(), a.cos()];
        Contact {
            centre: [p[0] + radius * n[0], p[1] + radius * n[1]],
            radius,
            stiffness,
            damping: 2.0,
        }
    }
}

/// Where along each link its tactile sensor sits (proximal and middle pads, fingertip).
pub const SENSOR_AT: [f64; 3] = [0.7, 0.7, 1.0];
