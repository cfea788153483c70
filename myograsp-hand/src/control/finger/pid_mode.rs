//! The paper's mode: follow the plan's reference with a velocity feedforward and a
//! position correction, slow to the guarded speed before the expected contact, and once the
//! fingertip reads contact hold the target force with the PID spread over the joints by Jᵀ
//! statics.

use super::{FingerController, Phase};
use crate::control::{Drive, FingerSensors};

/// Ticks without a fingertip reading (below half the contact level) after which a holding
/// finger counts its contact as lost (3 ms at 1 kHz: longer than one stale reading, shorter
/// than the force loop needs to wind up).
const CONTACT_LOST_TICKS: u32 = 3;
/// How far a holding finger's distal joints may leave its shape before they are pulled
/// back, rad (4°: the pad settles into the object freely, but cannot wrap round it).
const SHAPE_SLACK: f64 = 4.0 * std::f64::consts::PI / 180.0;

impl FingerController {
    pub(super) fn pid_mode(&mut self, s: &FingerSensors, out: &mut Drive) {
        let Some(plan) = self.plan else { return };
        let n = self.finger.joints();
        let q3 = [s.joints[0], s.joints[1], s.joints[2]];
        if self.phase == Phase::Holding {
            // Contact lost (the object was taken away, or the reading that started the hold
            // belonged to the previous grasp's object): holding on would wind the force loop
            // up and slam the finger closed, so approach again, guarded, from here.
            self.unloaded = if s.tactile[2] < 0.5 * plan.contact_n {
                self.unloaded + 1
            } else {
                0
            };
            if self.unloaded >= CONTACT_LOST_TICKS {
                self.phase = Phase::Guarded;
                self.start = s.joints;
                self.lambda = 0.0;
                self.unloaded = 0;
                self.reapproach = true;
                self.pid.reset();
                return self.pid_mode(s, out);
            }
            self.ramp_n =
                (self.ramp_n + self.p.force_ramp_n_per_s * self.dt).min(plan.goal.force_n);
            let torques = self.pad_torques(q3);
            let peak = torques.iter().fold(0.0f64, |m, t| m.max(t.abs())).max(1e-9);
            // The PID works on the most loaded joint's torque (mN·m) around the statics
            // feedforward; every joint gets the same fraction of its own statics torque.
            let u = self.pid.step(
                self.ramp_n,
                s.tactile[2],
                1000.0 * peak * self.ramp_n,
                self.dt,
            ) / 1000.0;
            // The distal joints also keep the finger's shape at its MCP angle (on the
            // dynamic constraints, or at the grasp's fixed angles): without it the tip rolls
            // round the object while the force is held and the finger wraps it, and the
            // open path then drags the hooked tip through it.
            let shape = if plan.goal.on_constraints {
                crate::control::kinematics::curl(q3[0])
            } else {
                [q3[0], plan.goal.joints[1], plan.goal.joints[2]]
            };
            for j in 0..3 {
                let e = shape[j] - q3[j];
                let hold = self.p.position_gain * e.signum() * (e.abs() - SHAPE_SLACK).max(0.0);
                out.duty[j] = (u * torques[j] / peak / self.p.stall_torque + hold).clamp(-1.0, 1.0);
            }
            if n == 4 {
                out.duty[3] = self.servo(3, plan.goal.joints[3], 0.0, s);
            }
            return;
        }
        if plan.goal.used && plan.goal.contact.is_some() && s.tactile[2] >= plan.contact_n {
            self.phase = Phase::Holding;
            self.pid.reset();
            self.ramp_n = s.tactile[2].min(plan.goal.force_n);
            return self.pid_mode(s, out);
        }
        // Reference: start + λ (target − start), λ advancing at the phase's speed for the
        // joint that moves the most.
        let target = plan.goal.joints;
        let span = (0..n)
            .map(|j| (target[j] - self.start[j]).abs())
            .fold(0.0, f64::max);
        let reference: [f64; 3] =
            std::array::from_fn(|j| self.start[j] + self.lambda * (target[j] - self.start[j]));
        let guarded = self.reapproach
            || match plan.goal.contact {
                Some(c) if plan.goal.used => {
                    let d1 = target[0] - self.start[0];
                    (d1.abs() > 1e-9 && reference[0] >= c - plan.margin)
                        || self.near_contact(reference)
                        || self.near_contact(q3)
                }
                _ => false,
            };
        let speed = if guarded {
            self.guarded_speed()
        } else {
            self.p.approach_speed * self.speed_scale()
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
}
