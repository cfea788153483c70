//! The simulated hand (the plant): per finger three flexion joints (the thumb a fourth,
//! its rotation), each driven through a tendon by a geared DC motor with its electrical and
//! mechanical equations, joint limits, return springs and gearbox friction; objects as
//! compliant circular contacts in the finger's plane; a noisy tactile sensor per segment;
//! an external load at the fingertip. Fixed time step, seeded noise: deterministic.
//!
//! Motor (per joint, joint-side quantities, H-bridge duty u ∈ [−1, 1]):
//!   L di/dt = u·V − R·i − kₑ·ω   (integrated implicitly, so any sub-step is stable)
//!   J dω/dt = kₜ·i − b·ω − kₛ·θ + τ_contact + τ_load − friction
//! with kₑ = V / ω₀ (ω₀ the no-load joint speed) and kₜ = η·kₑ.

use serde::{Deserialize, Serialize};

use crate::control::kinematics::Links;
use crate::control::shc::HandGeometry;
use crate::control::{Drive, Finger, FingerSensors, Plant};
use crate::rng::Rng;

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

/// Pad friction coefficient (rubber on a firm object).
pub const FRICTION_MU: f64 = 0.8;
const FRICTION_STIFFNESS: f64 = 5000.0;
const FRICTION_DAMPING: f64 = 5.0;

/// Where along each link its tactile sensor sits (proximal and middle pads, fingertip).
pub const SENSOR_AT: [f64; 3] = [0.7, 0.7, 1.0];

#[derive(Clone, Debug)]
struct SimFinger {
    finger: Finger,
    links: Links,
    limits: [f64; 4],
    theta: [f64; 4],
    omega: [f64; 4],
    current: [f64; 4],
    contacts: Vec<Contact>,
    /// Per contact and sensor point: where the point stuck to the surface (friction).
    anchors: Vec<[Option<[f64; 2]>; 3]>,
    load_kg: f64,
    force: [f64; 3],
}

/// The simulated hand.
#[derive(Clone, Debug)]
pub struct SimHand {
    p: SimParams,
    fingers: Vec<SimFinger>,
    rng: Rng,
    time_s: f64,
}

const GRAVITY: f64 = 9.81;

impl SimHand {
    /// An open hand with no objects.
    pub fn new(p: SimParams, geometry: &HandGeometry) -> Self {
        let fingers = Finger::ALL
            .iter()
            .map(|&f| SimFinger {
                finger: f,
                links: geometry.links[f.index()],
                limits: f.limits(),
                theta: [0.0; 4],
                omega: [0.0; 4],
                current: [0.0; 4],
                contacts: Vec::new(),
                anchors: Vec::new(),
                load_kg: 0.0,
                force: [0.0; 3],
            })
            .collect();
        SimHand {
            rng: Rng::new(p.seed),
            p,
            fingers,
            time_s: 0.0,
        }
    }

    /// Parameters.
    pub fn params(&self) -> &SimParams {
        &self.p
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Adds an object contact for one finger.
    pub fn add_contact(&mut self, f: Finger, c: Contact) {
        self.fingers[f.index()].contacts.push(c);
        self.fingers[f.index()].anchors.push([None; 3]);
    }

    /// Removes every object.
    pub fn clear_contacts(&mut self) {
        for f in &mut self.fingers {
            f.contacts.clear();
            f.anchors.clear();
        }
    }

    /// Hangs a load (kg) at a fingertip, pulling against flexion (−y in the finger frame).
    pub fn set_load(&mut self, f: Finger, kg: f64) {
        self.fingers[f.index()].load_kg = kg.max(0.0);
    }

    /// Places a finger at a posture, at rest (for tests that start mid-range).
    pub fn set_posture(&mut self, f: Finger, q: [f64; 4]) {
        let s = &mut self.fingers[f.index()];
        for j in 0..4 {
            s.theta[j] = q[j].clamp(0.0, s.limits[j]);
        }
        s.omega = [0.0; 4];
        s.current = [0.0; 4];
    }

    /// Whether a finger already reaches into `c`: a sensor point inside it, or the
    /// fingertip past the surface point the object was placed to touch.
    pub fn penetrates(&self, f: Finger, c: &Contact) -> bool {
        let s = &self.fingers[f.index()];
        let q3 = [s.theta[0], s.theta[1], s.theta[2]];
        let inside = (0..3).any(|link| {
            let p = s.links.point_at(q3, link, SENSOR_AT[link]);
            ((p[0] - c.centre[0]).powi(2) + (p[1] - c.centre[1]).powi(2)).sqrt() < c.radius
        });
        // The side of the object's tangent at its touching point: the tip is past it when
        // it lies closer to the centre along the pad normal than one radius.
        let tip = s.links.points(q3)[2];
        let n = s.links.pad_normal(q3);
        let along = (c.centre[0] - tip[0]) * n[0] + (c.centre[1] - tip[1]) * n[1];
        inside || (s.theta[0] > 0.0 && along < c.radius)
    }

    /// True joint angles, rad.
    pub fn joints(&self, f: Finger) -> [f64; 4] {
        self.fingers[f.index()].theta
    }

    /// True segment contact forces (proximal, middle, fingertip), N.
    pub fn forces(&self, f: Finger) -> [f64; 3] {
        self.fingers[f.index()].force
    }

    fn substep(&mut self, drives: &[Drive; 5], h: f64) {
        let p = self.p.clone();
        let (ke, kt, jm) = (p.ke(), p.kt(), p.joint_inertia());
        for s in &mut self.fingers {
            let n = s.finger.joints();
            let q3 = [s.theta[0], s.theta[1], s.theta[2]];
            let w3 = [s.omega[0], s.omega[1], s.omega[2]];
            let mut tau_ext = [0.0f64; 4];
            let mut force = [0.0f64; 3];
            // Without an object there is no contact to find, and no angle to compute.
            if !s.contacts.is_empty() {
                let angles = crate::control::kinematics::LinkAngles::new(q3);
                for link in 0..3 {
                    let pt = s.links.point_at_with(&angles, link, SENSOR_AT[link]);
                    let jac = s.links.point_jacobian_with(&angles, link, SENSOR_AT[link]);
                    let vel = [
                        jac[0][0] * w3[0] + jac[0][1] * w3[1] + jac[0][2] * w3[2],
                        jac[1][0] * w3[0] + jac[1][1] * w3[1] + jac[1][2] * w3[2],
                    ];
                    for (c, anchor) in s.contacts.iter().zip(s.anchors.iter_mut()) {
                        let d = [pt[0] - c.centre[0], pt[1] - c.centre[1]];
                        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-12);
                        let depth = c.radius - dist;
                        if depth <= 0.0 {
                            anchor[link] = None;
                            continue;
                        }
                        let nrm = [d[0] / dist, d[1] / dist];
                        let rate = -(vel[0] * nrm[0] + vel[1] * nrm[1]);
                        let f = (c.stiffness * depth + c.damping * rate).max(0.0);
                        // Friction: a tangential spring to where the point first touched, which
                        // slips (the anchor follows) beyond μ times the normal force.
                        let tan = [-nrm[1], nrm[0]];
                        let a = anchor[link].get_or_insert(pt);
                        let slip = (pt[0] - a[0]) * tan[0] + (pt[1] - a[1]) * tan[1];
                        let vt = vel[0] * tan[0] + vel[1] * tan[1];
                        let mut ft = -FRICTION_STIFFNESS * slip - FRICTION_DAMPING * vt;
                        let max_t = FRICTION_MU * f;
                        if ft.abs() > max_t {
                            ft = ft.signum() * max_t;
                            let keep = -ft / FRICTION_STIFFNESS;
                            a[0] = pt[0] - keep * tan[0];
                            a[1] = pt[1] - keep * tan[1];
                        }
                        force[link] += f;
                        let fv = [f * nrm[0] + ft * tan[0], f * nrm[1] + ft * tan[1]];
                        for j in 0..=link {
                            tau_ext[j] += jac[0][j] * fv[0] + jac[1][j] * fv[1];
                        }
                    }
                }
            }
            if s.load_kg > 0.0 {
                let jac = s.links.jacobian(q3);
                for j in 0..3 {
                    tau_ext[j] += jac[1][j] * (-s.load_kg * GRAVITY);
                }
            }
            s.force = force;
            for j in 0..n {
                let u = drives[s.finger.index()].duty[j].clamp(-1.0, 1.0);
                // Implicit Euler on the armature current.
                let l = p.inductance_h;
                s.current[j] = (s.current[j] + h / l * (u * p.supply_v - ke * s.omega[j]))
                    / (1.0 + h * p.resistance_ohm / l);
                let drive = kt * s.current[j] + tau_ext[j] - p.spring_nm_per_rad * s.theta[j];
                let moving = s.omega[j].abs() > 1e-6;
                let net = if !moving && drive.abs() <= p.coulomb_nm {
                    // Static friction holds the joint.
                    s.omega[j] = 0.0;
                    continue;
                } else {
                    let dir = if moving {
                        s.omega[j].signum()
                    } else {
                        drive.signum()
                    };
                    drive - p.viscous * s.omega[j] - p.coulomb_nm * dir
                };
                let before = s.omega[j];
                s.omega[j] += net / jm * h;
                if moving && before.signum() != s.omega[j].signum() && (drive.abs() <= p.coulomb_nm)
                {
                    // Friction stops the joint rather than reversing it.
                    s.omega[j] = 0.0;
                }
                s.theta[j] += s.omega[j] * h;
                if s.theta[j] < 0.0 {
                    s.theta[j] = 0.0;
                    s.omega[j] = s.omega[j].max(0.0);
                } else if s.theta[j] > s.limits[j] {
                    s.theta[j] = s.limits[j];
                    s.omega[j] = s.omega[j].min(0.0);
                }
            }
        }
    }
}

impl Plant for SimHand {
    fn sense(&mut self) -> [FingerSensors; 5] {
        let noise = self.p.sensor_noise_n;
        let mut out = [FingerSensors::default(); 5];
        for (k, s) in self.fingers.iter().enumerate() {
            for j in 0..4 {
                // 10-bit potentiometers.
                let lim = s.limits[j];
                out[k].joints[j] = if lim > 0.0 {
                    (s.theta[j] / lim * 1023.0).round() / 1023.0 * lim
                } else {
                    0.0
                };
            }
            for seg in 0..3 {
                let f = s.force[seg];
                let v = if f > 0.0 {
                    f + noise * self.rng.normal()
                } else {
                    0.0
                };
                out[k].tactile[seg] = v.max(0.0);
            }
        }
        out
    }

    fn actuate(&mut self, drives: &[Drive; 5], dt: f64) {
        let n = self.p.substeps.max(1);
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(drives, h);
        }
        self.time_s += dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_reaches_its_no_load_speed_and_stalls_at_its_torque() {
        let p = SimParams::default();
        let mut h = SimHand::new(
            SimParams {
                coulomb_nm: 0.0,
                viscous: 0.0,
                spring_nm_per_rad: 0.0,
                ..p.clone()
            },
            &HandGeometry::default(),
        );
        let mut d = [Drive::default(); 5];
        d[0].duty = [1.0, 0.0, 0.0, 0.0];
        for _ in 0..30 {
            h.actuate(&d, 1e-3);
        }
        let w = h.fingers[0].omega[0];
        let w0 = 250.0 * std::f64::consts::TAU / 60.0;
        assert!((w - w0).abs() / w0 < 0.02, "{w} vs {w0}");
        assert!(
            (p.stall_torque() - 0.41).abs() < 0.01,
            "{}",
            p.stall_torque()
        );
    }

    #[test]
    fn an_object_pushes_back_with_its_stiffness() {
        let g = HandGeometry::default();
        let mut h = SimHand::new(SimParams::default(), &g);
        let q = [0.2, 0.4, 0.4 / 1.5];
        let c = Contact::touching(&g.links[3], q, 0.02, 1000.0);
        h.add_contact(Finger::Index, c);
        h.set_posture(Finger::Index, [q[0] + 0.01, q[1] + 0.02, q[2] + 0.013, 0.0]);
        h.actuate(&[Drive::default(); 5], 1e-3);
        let f = h.forces(Finger::Index)[2];
        assert!(f > 0.5 && f < 3.0, "{f}");
    }
}
