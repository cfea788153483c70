//! The thesis's mode: every segment runs the fuzzy PD controller to its set point, with
//! integral action, tactile stops latched until the next command, and the guarded speed near
//! the expected object.

use super::{FingerController, Phase};
use crate::control::{to_position, Drive, FingerSensors};

impl FingerController {
    pub(super) fn fuzzy(&mut self, s: &FingerSensors, out: &mut Drive) {
        let n = self.finger.joints();
        let mut limits = self.p.tactile_limits_n;
        // The fingertip stops at the thesis's level or at the grasp's hold force, whichever
        // is lower: a library whose limit is below the thesis's 3 N stop would otherwise be
        // pressed past its limit by a controller that positions instead of regulating force.
        if let Some(p) = &self.plan {
            limits[2] = limits[2].min(p.goal.force_n);
        }
        // Tactile stops (latched until a new command): a segment's sensor stops it and the
        // segments proximal to it (which would otherwise press it into the object: the
        // thesis stops only the segment, and then the MCP crushes what the middle segment
        // touches); the fingertip sensor stops the whole finger, as in the thesis.
        // A stopped joint holds the angle it stopped at: with duty zero the object and the
        // return springs would back-drive the gearbox and the finger would let go.
        for seg in 0..3 {
            if s.tactile[seg] > limits[seg] {
                let upto = if seg == 2 { 3 } else { seg };
                for k in 0..=upto {
                    if !self.tactile_stopped[k] {
                        self.tactile_stopped[k] = true;
                        self.stopped_at[k] = s.joints[k];
                    }
                }
            }
        }
        // Near the object a grasp expects, no joint flexes faster than the guarded speed
        // (the fuzzy rules know positions, not contacts: at full speed the finger's
        // momentum carries the force past the tactile stop on a stiff object).
        // Pressing, a quarter of it: at 1 kHz a stiff object's force rises by about a
        // newton per tick at the guarded speed, too much to stop at the tactile level.
        let governed = self.plan.is_some_and(|p| {
            p.goal.used && self.near_contact([s.joints[0], s.joints[1], s.joints[2]])
        });
        let scale = self.speed_scale();
        let top = if !governed {
            // A plan gentler than the speeds were set for caps the whole approach.
            if scale < 1.0 {
                self.p.approach_speed * scale
            } else {
                f64::INFINITY
            }
        } else if s.tactile[2] > 0.0 {
            0.25 * self.guarded_speed()
        } else {
            self.guarded_speed()
        };
        for j in 0..n {
            if self.tactile_stopped[j] {
                out.duty[j] = self.servo(j, self.stopped_at[j], 0.0, s);
                continue;
            }
            let pos = to_position(s.joints[j], self.limits[j]);
            out.duty[j] = self.segments[j].step(self.setpoints[j], pos, self.dt, &self.p.fuzzy);
            if self.speed[j] > top {
                out.duty[j] = out.duty[j].min(0.0);
            }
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
}
