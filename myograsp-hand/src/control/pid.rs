//! A PID controller on fingertip force (spec B): gains in documented units, derivative on
//! the low-pass-filtered measurement (no kick when the set point changes, and sensor noise
//! is not amplified by the 1 kHz difference), conditional-integration anti-windup, and the
//! output clamped to the motor's range.

use serde::{Deserialize, Serialize};

/// PID gains and limits. The error is in newtons and the output is a joint torque in
/// mN·m (on the finger's most loaded joint; the finger controller spreads it over the
/// others by Jᵀ statics): Kp in mN·m/N, Ki in mN·m/(N·s), and Kd in mN·m per newton of
/// change per control tick (the embedded form, Kd·(`y[n] − y[n−1]`); at 1 kHz that is
/// 0.01 mN·m·s/N). docs/control.md has the measurements behind this reading of the
/// paper's unstated units: as percent of duty, Kp = 200 limit-cycles on a stiff contact;
/// with Kd = 10 mN·m·s/N the loop is overdamped and settles in 190–245 ms, not 200.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    /// Proportional gain, mN·m/N (the paper's 200).
    pub kp: f64,
    /// Integral gain, mN·m/(N·s) (the paper's 100).
    pub ki: f64,
    /// Derivative gain, mN·m per N of change per tick (the paper's 10).
    pub kd: f64,
    /// Time constant of the derivative's low-pass filter, s.
    pub derivative_filter_s: f64,
    /// Output range, ± mN·m (the motor's stall torque).
    pub output_limit: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains {
            kp: 200.0,
            ki: 100.0,
            kd: 10.0,
            derivative_filter_s: 0.004,
            output_limit: 410.0,
        }
    }
}

/// The controller's state.
#[derive(Clone, Debug)]
pub struct Pid {
    gains: PidGains,
    integral: f64,
    filtered: Option<f64>,
}

impl Pid {
    /// A controller at rest.
    pub fn new(gains: PidGains) -> Self {
        Pid {
            gains,
            integral: 0.0,
            filtered: None,
        }
    }

    /// Forgets the integral and the derivative history.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.filtered = None;
    }

    /// One step: `bias` (a feedforward, mN·m) plus the PID of `target − measured`,
    /// clamped to ± `output_limit`. The integral only grows while that does not push the
    /// output further into saturation.
    pub fn step(&mut self, target: f64, measured: f64, bias: f64, dt: f64) -> f64 {
        let g = &self.gains;
        let e = target - measured;
        let prev = self.filtered.unwrap_or(measured);
        let a = dt / (g.derivative_filter_s + dt);
        let filtered = prev + a * (measured - prev);
        // Per-tick change: the embedded form u = … − Kd·(y[n] − y[n−1]).
        let rate = filtered - prev;
        self.filtered = Some(filtered);
        let unclamped = bias + g.kp * e + g.ki * (self.integral + e * dt) - g.kd * rate;
        let lim = g.output_limit;
        let saturated_up = unclamped > lim && e > 0.0;
        let saturated_down = unclamped < -lim && e < 0.0;
        if !(saturated_up || saturated_down) {
            self.integral += e * dt;
        }
        (bias + g.kp * e + g.ki * self.integral - g.kd * rate).clamp(-lim, lim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_is_clamped_and_the_integral_does_not_wind_up() {
        let mut p = Pid::new(PidGains::default());
        for _ in 0..10_000 {
            let u = p.step(3.0, 0.0, 0.0, 1e-3);
            assert!(u <= 410.0);
        }
        // Saturated for 10 s with a 3 N error: without anti-windup the integral would be 30 N·s.
        assert!(p.integral < 0.01, "{}", p.integral);
        // The error reverses: the output leaves saturation at once.
        let u = p.step(3.0, 3.5, 0.0, 1e-3);
        assert!(u < 0.0, "{u}");
    }

    #[test]
    fn integral_removes_a_constant_disturbance() {
        // Plant: force = 0.01 N per mN·m minus a 0.5 N disturbance, first order (10 ms).
        let mut p = Pid::new(PidGains::default());
        let mut f = 0.0;
        for _ in 0..30_000 {
            let u = p.step(3.0, f, 0.0, 1e-3);
            let target = 0.01 * u - 0.5;
            f += (target - f) * 0.1;
        }
        assert!((f - 3.0).abs() < 1e-3, "{f}");
    }
}
