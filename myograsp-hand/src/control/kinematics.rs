//! Planar finger kinematics (spec B): forward kinematics of the three links, the 3 × 3
//! Jacobian, joint torques for a fingertip force by Jᵀ statics, the human dynamic
//! constraints (θ1/θ2 = 0.5, θ2/θ3 = 1.5) and the flexor tendon length.
//!
//! Angles are radians, lengths metres. The finger lies along +x when extended; flexion is
//! positive and curls it towards +y (the palm side).

use serde::{Deserialize, Serialize};

/// DC1 = θ1/θ2.
pub const DC1: f64 = 0.5;
/// DC2 = θ2/θ3.
pub const DC2: f64 = 1.5;

/// Link lengths of one finger (proximal, middle, distal), metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Links {
    /// Proximal link L1 (MCP → PIP).
    pub l1: f64,
    /// Middle link L2 (PIP → DIP).
    pub l2: f64,
    /// Distal link L3 (DIP → fingertip); the spec leaves it open (20–25 mm).
    pub l3: f64,
}

impl Default for Links {
    /// The spec's L1 = 40 mm, L2 = 30 mm, and L3 = 22 mm (the middle of its open range).
    fn default() -> Self {
        Links {
            l1: 0.040,
            l2: 0.030,
            l3: 0.022,
        }
    }
}

/// The joint angles of a curl along the dynamic constraints from the MCP angle:
/// θ2 = θ1/DC1 = 2θ1, θ3 = θ2/DC2 = 4θ1/3.
pub fn curl(theta1: f64) -> [f64; 3] {
    let t2 = theta1 / DC1;
    [theta1, t2, t2 / DC2]
}

/// The largest MCP angle whose curl keeps every joint within `max` (the joint limits).
pub fn max_curl(max: [f64; 3]) -> f64 {
    let unit = curl(1.0);
    (0..3)
        .map(|j| max[j] / unit[j])
        .fold(f64::INFINITY, f64::min)
}

/// The sines and cosines of the three links' absolute angles (θ1, θ1 + θ2, θ1 + θ2 + θ3),
/// computed once for every point and Jacobian of one posture (the simulated hand needs six of
/// each per finger and substep).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkAngles {
    /// sin of each link's absolute angle.
    pub sin: [f64; 3],
    /// cos of each link's absolute angle.
    pub cos: [f64; 3],
}

impl LinkAngles {
    /// The links' absolute angles at posture `q`: θ1, θ1 + θ2, θ1 + θ2 + θ3.
    pub fn absolute(q: [f64; 3]) -> [f64; 3] {
        [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
    }

    /// The angles of posture `q`.
    pub fn new(q: [f64; 3]) -> Self {
        let a = Self::absolute(q);
        let (s0, c0) = a[0].sin_cos();
        let (s1, c1) = a[1].sin_cos();
        let (s2, c2) = a[2].sin_cos();
        LinkAngles {
            sin: [s0, s1, s2],
            cos: [c0, c1, c2],
        }
    }
}

impl Links {
    /// The end points of the three links: PIP joint, DIP joint and fingertip.
    pub fn points(&self, q: [f64; 3]) -> [[f64; 2]; 3] {
        let a1 = q[0];
        let a2 = a1 + q[1];
        let a3 = a2 + q[2];
        let p1 = [self.l1 * a1.cos(), self.l1 * a1.sin()];
        let p2 = [p1[0] + self.l2 * a2.cos(), p1[1] + self.l2 * a2.sin()];
        let p3 = [p2[0] + self.l3 * a3.cos(), p2[1] + self.l3 * a3.sin()];
        [p1, p2, p3]
    }

    /// Forward kinematics: fingertip (x, y) and orientation α = θ1 + θ2 + θ3.
    pub fn forward(&self, q: [f64; 3]) -> [f64; 3] {
        let tip = self.points(q)[2];
        [tip[0], tip[1], q[0] + q[1] + q[2]]
    }

    /// Jacobian of (x, y, α) with respect to (θ1, θ2, θ3).
    pub fn jacobian(&self, q: [f64; 3]) -> [[f64; 3]; 3] {
        self.point_jacobian(q, 2, 1.0)
    }

    /// The point `frac` of the way along link `link` (0, 1 or 2).
    pub fn point_at(&self, q: [f64; 3], link: usize, frac: f64) -> [f64; 2] {
        self.point_at_with(&LinkAngles::new(q), link, frac)
    }

    /// [`Self::point_at`] from the links' angles computed once ([`LinkAngles`]).
    pub fn point_at_with(&self, a: &LinkAngles, link: usize, frac: f64) -> [f64; 2] {
        let l = [self.l1, self.l2, self.l3];
        let (mut x, mut y) = (0.0, 0.0);
        for k in 0..=link.min(2) {
            let len = if k == link { l[k] * frac } else { l[k] };
            x += len * a.cos[k];
            y += len * a.sin[k];
        }
        [x, y]
    }

    /// Jacobian of (x, y, α) at the point `frac` of the way along link `link` (0, 1 or 2):
    /// joints beyond the link do not move it, so their columns are zero.
    pub fn point_jacobian(&self, q: [f64; 3], link: usize, frac: f64) -> [[f64; 3]; 3] {
        self.point_jacobian_with(&LinkAngles::new(q), link, frac)
    }

    /// [`Self::point_jacobian`] from the links' angles computed once ([`LinkAngles`]).
    pub fn point_jacobian_with(&self, a: &LinkAngles, link: usize, frac: f64) -> [[f64; 3]; 3] {
        let l = [self.l1, self.l2, self.l3];
        let mut jac = [[0.0; 3]; 3];
        for j in 0..=link.min(2) {
            // Column j: Σ over links k ≥ j up to `link` of the link's rotation.
            let (mut dx, mut dy) = (0.0, 0.0);
            for k in j..=link.min(2) {
                let len = if k == link { l[k] * frac } else { l[k] };
                dx -= len * a.sin[k];
                dy += len * a.cos[k];
            }
            jac[0][j] = dx;
            jac[1][j] = dy;
            jac[2][j] = 1.0;
        }
        jac
    }

    /// Joint torques τ = Jᵀ·W holding the fingertip wrench W = (Fx, Fy, M) that the finger
    /// applies to the world (N, N, N·m).
    pub fn torques(&self, q: [f64; 3], wrench: [f64; 3]) -> [f64; 3] {
        transpose_times(&self.jacobian(q), wrench)
    }

    /// The unit normal of the distal pad (the direction the fingertip presses in).
    pub fn pad_normal(&self, q: [f64; 3]) -> [f64; 2] {
        let a = q[0] + q[1] + q[2];
        [-a.sin(), a.cos()]
    }

    /// Joint torques for pressing with `force` newtons along the pad normal.
    pub fn pad_torques(&self, q: [f64; 3], force: f64) -> [f64; 3] {
        let n = self.pad_normal(q);
        self.torques(q, [force * n[0], force * n[1], 0.0])
    }

    /// Flexor tendon length pulled from the extended posture for an MCP angle on the
    /// constraint curl (spec B): lm = (L1 + L2 + L3) − (L1 cos θ1 + L2 cos 2θ1 + L3 cos(4θ1/3)).
    pub fn tendon_pull(&self, theta1: f64) -> f64 {
        let q = curl(theta1);
        (self.l1 + self.l2 + self.l3)
            - (self.l1 * q[0].cos() + self.l2 * q[1].cos() + self.l3 * q[2].cos())
    }

    /// The motor run time δt for a tendon pull: lm = π·d·N·δt, with the pulley diameter `d`
    /// (m) and the motor speed `rpm`.
    pub fn tendon_time(&self, theta1: f64, pulley_d: f64, rpm: f64) -> f64 {
        self.tendon_pull(theta1) / (std::f64::consts::PI * pulley_d * rpm / 60.0)
    }
}

/// Jᵀ·v for a 3 × 3 matrix.
pub fn transpose_times(jac: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    let mut t = [0.0; 3];
    for j in 0..3 {
        t[j] = jac[0][j] * v[0] + jac[1][j] * v[1] + jac[2][j] * v[2];
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curl_keeps_the_constraints() {
        let q = curl(0.3);
        assert!((q[0] / q[1] - DC1).abs() < 1e-12);
        assert!((q[1] / q[2] - DC2).abs() < 1e-12);
        // PIP (70°) limits the curl: θ1 = 35°.
        let m = max_curl([90f64.to_radians(), 70f64.to_radians(), 110f64.to_radians()]);
        assert!((m.to_degrees() - 35.0).abs() < 1e-9);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let f = Links::default();
        let q = [0.3, 0.5, 0.2];
        let jac = f.jacobian(q);
        let h = 1e-7;
        for j in 0..3 {
            let mut qp = q;
            qp[j] += h;
            let (a, b) = (f.forward(qp), f.forward(q));
            for r in 0..3 {
                let d = (a[r] - b[r]) / h;
                assert!(
                    (d - jac[r][j]).abs() < 1e-6,
                    "J[{r}][{j}] {d} vs {}",
                    jac[r][j]
                );
            }
        }
    }

    #[test]
    fn statics_are_virtual_work() {
        // τ·δq = W·δx for a small motion.
        let f = Links::default();
        let q = [0.2, 0.4, 0.3];
        let w = [1.0, 3.0, 0.0];
        let tau = f.torques(q, w);
        let dq = [1e-6, -2e-6, 3e-6];
        let qp = [q[0] + dq[0], q[1] + dq[1], q[2] + dq[2]];
        let (a, b) = (f.forward(qp), f.forward(q));
        let work_x = w[0] * (a[0] - b[0]) + w[1] * (a[1] - b[1]);
        let work_q: f64 = (0..3).map(|j| tau[j] * dq[j]).sum();
        assert!((work_x - work_q).abs() < 1e-10);
    }

    #[test]
    fn tendon_length_is_zero_extended_and_grows() {
        let f = Links::default();
        assert!(f.tendon_pull(0.0).abs() < 1e-15);
        assert!(f.tendon_pull(0.3) > f.tendon_pull(0.2));
        // d = 10 mm, 250 rpm → 0.131 m/s; a 35° curl pulls about 35 mm: about 0.27 s.
        let t = f.tendon_time(35f64.to_radians(), 0.010, 250.0);
        assert!((0.2..0.3).contains(&t), "{t}");
    }
}
