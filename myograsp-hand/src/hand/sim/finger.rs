//! One simulated finger: its joints' motor and tendon dynamics integrated in sub-steps, the
//! contact, friction and load torques at its posture, and its tactile sensors.

use super::params::{Contact, SimParams, SENSOR_AT};
use crate::control::kinematics::{LinkAngles, Links};
use crate::control::{Drive, Finger, FingerSensors};
use crate::rng::Rng;

/// Pad friction coefficient (rubber on a firm object).
pub const FRICTION_MU: f64 = 0.8;
const FRICTION_STIFFNESS: f64 = 5000.0;
const FRICTION_DAMPING: f64 = 5.0;

#[derive(Clone, Debug)]
pub(super) struct SimFinger {
    pub(super) finger: Finger,
    pub(super) links: Links,
    pub(super) limits: [f64; 4],
    pub(super) theta: [f64; 4],
    pub(super) omega: [f64; 4],
    pub(super) current: [f64; 4],
    pub(super) contacts: Vec<Contact>,
    /// Per contact and sensor point: where the point stuck to the surface (friction).
    pub(super) anchors: Vec<[Option<[f64; 2]>; 3]>,
    pub(super) load_kg: f64,
    pub(super) force: [f64; 3],
    /// The largest fingertip force at the end of a tick so far, N.
    pub(super) peak_tip_n: f64,
    /// The finger's own tactile noise (so that fingers can run apart, in any order).
    pub(super) rng: Rng,
    /// The links' angles, at the absolute angles `angles_at` (see [`SimFinger::angles`]).
    pub(super) angles: LinkAngles,
    pub(super) angles_at: Option<[f64; 3]>,
    /// The last [`External`] and the posture and speed it was computed at.
    pub(super) external_at: Option<([f64; 3], [f64; 3], External)>,
}

const GRAVITY: f64 = 9.81;

/// The motor and joint constants of one sub-step of length `h`, computed once per tick.
#[derive(Clone, Copy, Debug)]
pub(super) struct Step {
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
    pub(super) fn new(p: &SimParams, h: f64) -> Self {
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
    pub(super) fn substep(&mut self, drive: &Drive, c: &Step) -> bool {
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
    pub(super) fn sense(&mut self, noise: f64) -> FingerSensors {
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
    pub(super) fn actuate(&mut self, drive: &Drive, p: &SimParams, dt: f64) {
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
pub(super) struct External {
    /// Joint torques from contacts and load, N·m.
    torque: [f64; 4],
    /// Normal contact force per segment, N.
    pub(super) force: [f64; 3],
    /// Whether computing them moved a friction anchor (so they cannot be reused).
    anchors_moved: bool,
}

/// Equal bit for bit (so `-0.0` and `0.0` differ, as they can in what follows them).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}
