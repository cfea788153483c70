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

use crate::control::kinematics::{LinkAngles, Links};
use crate::control::lhc::FingerPlant;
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
    /// The largest fingertip force at the end of a tick so far, N.
    peak_tip_n: f64,
    /// The finger's own tactile noise (so that fingers can run apart, in any order).
    rng: Rng,
    /// The links' angles, at the absolute angles `angles_at` (see [`SimFinger::angles`]).
    angles: LinkAngles,
    angles_at: Option<[f64; 3]>,
    /// The last [`External`] and the posture and speed it was computed at.
    external_at: Option<([f64; 3], [f64; 3], External)>,
}

/// The simulated hand.
#[derive(Clone, Debug)]
pub struct SimHand {
    p: SimParams,
    fingers: [SimFinger; 5],
    time_s: f64,
}

/// One finger of a [`SimHand`] with the hand's parameters, run apart from the others
/// ([`SimHand::fingers_apart`]).
pub struct SimFingerPlant<'a> {
    finger: &'a mut SimFinger,
    p: &'a SimParams,
}

impl FingerPlant for SimFingerPlant<'_> {
    fn sense(&mut self) -> FingerSensors {
        self.finger.sense(self.p.sensor_noise_n)
    }

    fn actuate(&mut self, drive: &Drive, dt: f64) {
        self.finger.actuate(drive, self.p, dt);
    }
}

const GRAVITY: f64 = 9.81;

impl SimHand {
    /// An open hand with no objects.
    pub fn new(p: SimParams, geometry: &HandGeometry) -> Self {
        // Each finger's noise from its own generator, seeded from the hand's.
        let mut seeds = Rng::new(p.seed);
        let fingers = Finger::ALL.map(|f| SimFinger {
            rng: Rng::new(seeds.next_u64()),
            peak_tip_n: 0.0,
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
            angles: LinkAngles::new([0.0; 3]),
            angles_at: None,
            external_at: None,
        });
        SimHand {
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
        self.fingers[f.index()].external_at = None;
        self.fingers[f.index()].anchors.push([None; 3]);
    }

    /// Removes every object.
    pub fn clear_contacts(&mut self) {
        for f in &mut self.fingers {
            f.contacts.clear();
            f.external_at = None;
            f.anchors.clear();
        }
    }

    /// Hangs a load (kg) at a fingertip, pulling against flexion (−y in the finger frame).
    pub fn set_load(&mut self, f: Finger, kg: f64) {
        self.fingers[f.index()].load_kg = kg.max(0.0);
        self.fingers[f.index()].external_at = None;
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

    /// The largest fingertip force of any finger at the end of any tick so far, N.
    pub fn peak_tip_force(&self) -> f64 {
        self.fingers
            .iter()
            .map(|s| s.peak_tip_n)
            .fold(0.0, f64::max)
    }

    /// True segment contact forces (proximal, middle, fingertip), N.
    pub fn forces(&self, f: Finger) -> [f64; 3] {
        self.fingers[f.index()].force
    }
}

/// The motor and joint constants of one sub-step of length `h`, computed once per tick.
#[derive(Clone, Copy, Debug)]
struct Step {
    h: f64,
    supply_v: f64,
    ke: f64,
    kt: f64,
    viscous: f64,
    coulomb_nm: f64,
    spring: f64,
    /// h / L: the current's step per volt.
    h_over_l: f64,
    /// 1 / (1 + h·R / L): implicit Euler's division of the current.
    current_keep: f64,
    /// h / J: the joint speed's step per newton-metre.
    h_over_j: f64,
}

impl Step {
    fn new(p: &SimParams, h: f64) -> Self {
        let l = p.inductance_h;
        Step {
            h,
            supply_v: p.supply_v,
            ke: p.ke(),
            kt: p.kt(),
            viscous: p.viscous,
            coulomb_nm: p.coulomb_nm,
            spring: p.spring_nm_per_rad,
            h_over_l: h / l,
            current_keep: 1.0 / (1.0 + h * p.resistance_ohm / l),
            h_over_j: h / p.joint_inertia(),
        }
    }
}

impl SimFinger {
    /// The links' angles at posture `q3` ([`LinkAngles::new`]), each link's sine and cosine
    /// computed again only when its absolute angle has moved (a joint held by static
    /// friction keeps its angle bit for bit, and so do the links before a moving joint).
    fn angles(&mut self, q3: [f64; 3]) -> LinkAngles {
        let a = LinkAngles::absolute(q3);
        for k in 0..3 {
            if self
                .angles_at
                .is_none_or(|at| at[k].to_bits() != a[k].to_bits())
            {
                (self.angles.sin[k], self.angles.cos[k]) = a[k].sin_cos();
            }
        }
        self.angles_at = Some(a);
        self.angles
    }

    /// The external joint torques (contacts and load) and the segments' contact forces at
    /// this posture and speed, with the friction anchors they move. They are a function of
    /// the posture, the speed and the anchors, so while a holding finger stands still
    /// (posture and speed the same bits, anchors unmoved) the last ones are reused.
    fn external(&mut self) -> External {
        let q3 = [self.theta[0], self.theta[1], self.theta[2]];
        let w3 = [self.omega[0], self.omega[1], self.omega[2]];
        if let Some((at_q, at_w, e)) = &self.external_at {
            if same_bits(at_q, &q3) && same_bits(at_w, &w3) && !e.anchors_moved {
                return *e;
            }
        }
        let mut e = External::default();
        // Without an object there is no contact to find, and no angle to compute.
        if !self.contacts.is_empty() {
            let angles = self.angles(q3);
            for link in 0..3 {
                let pt = self.links.point_at_with(&angles, link, SENSOR_AT[link]);
                // The point's Jacobian and velocity, once a contact needs them.
                let mut motion: Option<([[f64; 3]; 3], [f64; 2])> = None;
                for (c, anchor) in self.contacts.iter().zip(self.anchors.iter_mut()) {
                    let d = [pt[0] - c.centre[0], pt[1] - c.centre[1]];
                    let d2 = d[0] * d[0] + d[1] * d[1];
                    // A point clearly outside (the margin covers the rounding of r²) needs
                    // no square root to know its depth is not positive.
                    let inside = (d2 <= c.radius * c.radius * (1.0 + 1e-9))
                        .then(|| {
                            let dist = d2.sqrt().max(1e-12);
                            (dist, c.radius - dist)
                        })
                        .filter(|&(_, depth)| depth > 0.0);
                    let Some((dist, depth)) = inside else {
                        e.anchors_moved |= anchor[link].take().is_some();
                        continue;
                    };
                    let (jac, vel) = *motion.get_or_insert_with(|| {
                        let jac = self
                            .links
                            .point_jacobian_with(&angles, link, SENSOR_AT[link]);
                        let vel = [
                            jac[0][0] * w3[0] + jac[0][1] * w3[1] + jac[0][2] * w3[2],
                            jac[1][0] * w3[0] + jac[1][1] * w3[1] + jac[1][2] * w3[2],
                        ];
                        (jac, vel)
                    });
                    let nrm = [d[0] / dist, d[1] / dist];
                    let rate = -(vel[0] * nrm[0] + vel[1] * nrm[1]);
                    let f = (c.stiffness * depth + c.damping * rate).max(0.0);
                    // Friction: a tangential spring to where the point first touched, which
                    // slips (the anchor follows) beyond μ times the normal force.
                    let tan = [-nrm[1], nrm[0]];
                    e.anchors_moved |= anchor[link].is_none();
                    let a = anchor[link].get_or_insert(pt);
                    let slip = (pt[0] - a[0]) * tan[0] + (pt[1] - a[1]) * tan[1];
                    let vt = vel[0] * tan[0] + vel[1] * tan[1];
                    let mut ft = -FRICTION_STIFFNESS * slip - FRICTION_DAMPING * vt;
                    let max_t = FRICTION_MU * f;
                    if ft.abs() > max_t {
                        ft = ft.signum() * max_t;
                        let keep = -ft / FRICTION_STIFFNESS;
                        let moved = [pt[0] - keep * tan[0], pt[1] - keep * tan[1]];
                        e.anchors_moved |= !same_bits(a, &moved);
                        *a = moved;
                    }
                    e.force[link] += f;
                    let fv = [f * nrm[0] + ft * tan[0], f * nrm[1] + ft * tan[1]];
                    for j in 0..=link {
                        e.torque[j] += jac[0][j] * fv[0] + jac[1][j] * fv[1];
                    }
                }
            }
        }
        if self.load_kg > 0.0 {
            let angles = self.angles(q3);
            let jac = self.links.point_jacobian_with(&angles, 2, 1.0);
            for j in 0..3 {
                e.torque[j] += jac[1][j] * (-self.load_kg * GRAVITY);
            }
        }
        self.external_at = Some((q3, w3, e));
        e
    }

    /// One plant sub-step of this finger under `drive` (fingers do not touch one another,
    /// so each advances through a tick on its own). Returns whether the finger's state
    /// changed: a sub-step is a function of that state and the drive alone, so once one
    /// changes nothing, every later one under the same drive changes nothing either.
    fn substep(&mut self, drive: &Drive, c: &Step) -> bool {
        let before = (self.theta, self.omega, self.current, self.force);
        let ext = self.external();
        let s = self;
        s.force = ext.force;
        for j in 0..s.finger.joints() {
            let u = drive.duty[j].clamp(-1.0, 1.0);
            // Implicit Euler on the armature current.
            s.current[j] =
                (s.current[j] + c.h_over_l * (u * c.supply_v - c.ke * s.omega[j])) * c.current_keep;
            let drive = c.kt * s.current[j] + ext.torque[j] - c.spring * s.theta[j];
            let moving = s.omega[j].abs() > 1e-6;
            let net = if !moving && drive.abs() <= c.coulomb_nm {
                // Static friction holds the joint.
                s.omega[j] = 0.0;
                continue;
            } else {
                let dir = if moving {
                    s.omega[j].signum()
                } else {
                    drive.signum()
                };
                drive - c.viscous * s.omega[j] - c.coulomb_nm * dir
            };
            let before = s.omega[j];
            s.omega[j] += net * c.h_over_j;
            if moving && before.signum() != s.omega[j].signum() && (drive.abs() <= c.coulomb_nm) {
                // Friction stops the joint rather than reversing it.
                s.omega[j] = 0.0;
            }
            s.theta[j] += s.omega[j] * c.h;
            if s.theta[j] < 0.0 {
                s.theta[j] = 0.0;
                s.omega[j] = s.omega[j].max(0.0);
            } else if s.theta[j] > s.limits[j] {
                s.theta[j] = s.limits[j];
                s.omega[j] = s.omega[j].min(0.0);
            }
        }
        ext.anchors_moved
            || !same_bits(&s.theta, &before.0)
            || !same_bits(&s.omega, &before.1)
            || !same_bits(&s.current, &before.2)
            || !same_bits(&s.force, &before.3)
    }

    /// This finger's sensor frame: 10-bit potentiometers and noisy tactile sensors.
    fn sense(&mut self, noise: f64) -> FingerSensors {
        let mut out = FingerSensors::default();
        for j in 0..4 {
            let lim = self.limits[j];
            out.joints[j] = if lim > 0.0 {
                (self.theta[j] / lim * 1023.0).round() / 1023.0 * lim
            } else {
                0.0
            };
        }
        for seg in 0..3 {
            let f = self.force[seg];
            let v = if f > 0.0 {
                f + noise * self.rng.normal()
            } else {
                0.0
            };
            out.tactile[seg] = v.max(0.0);
        }
        out
    }

    /// One control tick of `dt` under `drive`: the sub-steps, until one changes nothing.
    fn actuate(&mut self, drive: &Drive, p: &SimParams, dt: f64) {
        let n = p.substeps.max(1);
        let step = Step::new(p, dt / n as f64);
        for _ in 0..n {
            if !self.substep(drive, &step) {
                break;
            }
        }
        self.peak_tip_n = self.peak_tip_n.max(self.force[2]);
    }
}

/// What the world does to a finger at one posture and speed ([`SimFinger::external`]).
#[derive(Clone, Copy, Debug, Default)]
struct External {
    /// Joint torques from contacts and load, N·m.
    torque: [f64; 4],
    /// Normal contact force per segment, N.
    force: [f64; 3],
    /// Whether computing them moved a friction anchor (so they cannot be reused).
    anchors_moved: bool,
}

/// Equal bit for bit (so `-0.0` and `0.0` differ, as they can in what follows them).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

impl SimHand {
    /// The five fingers apart, each with its own noise, to run side by side through the
    /// ticks between two commands ([`crate::control::Master::run_apart`]); the hand's clock
    /// is then moved on by [`Self::advance_clock`].
    pub fn fingers_apart(&mut self) -> [SimFingerPlant<'_>; 5] {
        let p = &self.p;
        self.fingers
            .each_mut()
            .map(|finger| SimFingerPlant { finger, p })
    }

    /// Moves the clock on by `n` ticks of `dt`, as `n` calls of `actuate` would.
    pub fn advance_clock(&mut self, n: u64, dt: f64) {
        for _ in 0..n {
            self.time_s += dt;
        }
    }
}

impl Plant for SimHand {
    fn sense(&mut self) -> [FingerSensors; 5] {
        let noise = self.p.sensor_noise_n;
        let mut out = [FingerSensors::default(); 5];
        for (o, s) in out.iter_mut().zip(&mut self.fingers) {
            *o = s.sense(noise);
        }
        out
    }

    fn actuate(&mut self, drives: &[Drive; 5], dt: f64) {
        for s in &mut self.fingers {
            s.actuate(&drives[s.finger.index()], &self.p, dt);
        }
        self.time_s += dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One tick integrated plainly: every sub-step run, nothing reused. Returns how many
    /// sub-steps changed nothing (those the shortcut skips from).
    fn actuate_plainly(h: &mut SimHand, drives: &[Drive; 5], dt: f64) -> usize {
        let n = h.p.substeps.max(1);
        let step = Step::new(&h.p, dt / n as f64);
        let mut unchanged = 0;
        for s in &mut h.fingers {
            for _ in 0..n {
                s.external_at = None;
                s.angles_at = None;
                unchanged += usize::from(!s.substep(&drives[s.finger.index()], &step));
            }
        }
        h.time_s += dt;
        unchanged
    }

    fn state_bits(h: &SimHand) -> Vec<u64> {
        let mut v = Vec::new();
        for s in &h.fingers {
            let all = s
                .theta
                .iter()
                .chain(&s.omega)
                .chain(&s.current)
                .chain(&s.force);
            let anchors = s.anchors.iter().flatten().flatten().flatten();
            v.extend(all.chain(anchors).map(|x| x.to_bits()));
            v.extend(s.anchors.iter().flatten().map(|a| u64::from(a.is_some())));
        }
        v
    }

    #[test]
    fn the_integration_shortcuts_change_no_bit() {
        // Contacts that stick and slip, a load, joints held by static friction, joint limits,
        // drives that change every tick and drives that stay: skipping a tick's remaining
        // sub-steps and reusing contact forces must give the plain integration's state bit
        // for bit.
        let g = HandGeometry::default();
        let mut fast = SimHand::new(SimParams::default(), &g);
        let q = [0.3, 0.6, 0.4];
        fast.add_contact(
            Finger::Index,
            Contact::touching(&g.links[1], q, 0.02, 1000.0),
        );
        fast.add_contact(
            Finger::Middle,
            Contact::blocking(&g.links[2], q, 1, 0.015, 800.0),
        );
        fast.set_load(Finger::Ring, 0.2);
        let mut plain = fast.clone();
        let (mut unchanged, mut pressed, mut blocked, mut at_limit) = (0, 0.0f64, 0.0f64, false);
        for t in 0..1500 {
            let ts = t as f64 * 1e-3;
            let mut d = [Drive::default(); 5];
            for (k, dk) in d.iter_mut().enumerate() {
                let duty = match t {
                    0..=299 => 0.6,
                    300..=699 => 0.25 + 0.2 * (ts * (20.0 + k as f64)).sin(),
                    700..=999 => 0.05,
                    1000..=1199 => [-1.0, 0.0, 1.0, 0.0, -0.3][k],
                    _ => 0.0,
                };
                dk.duty = [duty; 4];
            }
            fast.actuate(&d, 1e-3);
            unchanged += actuate_plainly(&mut plain, &d, 1e-3);
            assert_eq!(state_bits(&fast), state_bits(&plain), "tick {t}");
            pressed = pressed.max(plain.forces(Finger::Index)[2]);
            blocked = blocked.max(plain.forces(Finger::Middle)[1]);
            let ring = &plain.fingers[Finger::Ring.index()];
            at_limit |= ring.theta[0] == ring.limits[0];
        }
        // The scenario reached what it is meant to exercise.
        assert!(pressed > 0.5, "index fingertip force {pressed}");
        assert!(blocked > 0.1, "middle segment force {blocked}");
        assert!(at_limit, "ring MCP never reached its limit");
        assert!(unchanged > 1000, "{unchanged} sub-steps at a fixed point");
    }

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
