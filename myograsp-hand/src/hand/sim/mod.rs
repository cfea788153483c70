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

mod finger;
mod params;

pub use finger::FRICTION_MU;
pub use params::{Contact, SimParams, SENSOR_AT};

use crate::control::kinematics::LinkAngles;
use crate::control::lhc::FingerPlant;
use crate::control::shc::HandGeometry;
use crate::control::{Drive, Finger, FingerSensors, Plant};
use crate::rng::Rng;
use finger::SimFinger;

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
    use finger::Step;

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
