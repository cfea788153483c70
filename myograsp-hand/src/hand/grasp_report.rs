//! How one grasp forms on the simulated hand (`myograsp sim`): [`run_grasp`] runs it from an
//! open hand on the whole [`HandSystem`] and measures contact, settling, force and the
//! dynamic constraints into a [`GraspReport`].

use serde::Serialize;

use super::system::{HandSetup, HandSystem, ObjectChoice, TraceRow};
use crate::control::{ControlMode, Finger};
use crate::error::Result;

/// How one grasp formed on the simulated hand (`myograsp sim --json`).
#[derive(Clone, Debug, Serialize)]
pub struct GraspReport {
    /// Grasp.
    pub grasp: String,
    /// Controller.
    pub controller: ControlMode,
    /// Load at each fingertip, g.
    pub load_g: f64,
    /// Command → every used finger holding its force within tolerance (to the end of the
    /// run), ms; `null` if that never happened.
    pub formed_ms: Option<f64>,
    /// Per finger id: first fingertip contact, ms.
    pub contact_ms: std::collections::BTreeMap<char, Option<f64>>,
    /// Per finger id: contact → holding within tolerance to the end of the run, ms.
    pub settle_ms: std::collections::BTreeMap<char, Option<f64>>,
    /// Per finger id: fingertip force at the end, N.
    pub force_n: std::collections::BTreeMap<char, f64>,
    /// Per finger id that grips: the fingertip force set point, N.
    pub target_n: std::collections::BTreeMap<char, f64>,
    /// The largest fingertip force of any finger at any tick, N.
    pub max_force_n: f64,
    /// The grasp's force limit, N.
    pub limit_n: f64,
    /// Mean |force − target| over the last 50 ms, worst finger, N.
    pub steady_state_error_n: f64,
    /// Largest relative deviation from θ1/θ2 = 0.5 or θ2/θ3 = 1.5 before contact (MCP
    /// above 3°), any used finger on the constraints.
    pub constraint_error: f64,
    /// Largest joint angle of an unused finger, degrees.
    pub unused_max_deg: f64,
    /// Command → every used joint within 0.5° of its final angle to the end of the run
    /// (the hand has stopped moving), ms; `null` if it never stopped. The fuzzy position
    /// controller's "formed": it stops at contact or at the set point and regulates no force.
    pub still_ms: Option<f64>,
    /// Simulated duration, ms.
    pub duration_ms: f64,
    /// What became of the object at the end of the run.
    pub outcome: Outcome,
}

/// What became of the object: the words `sim` prints and its plot's title carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every gripping finger still presses on the object at the end.
    Held,
    /// The gripping fingers touched the object, but at the end none presses on it.
    Dropped,
    /// Some gripping finger still presses, another does not.
    Slipping,
    /// No gripping finger ever touched the object.
    NoContact,
    /// There was no object (`--object none`): the fingers closed on air.
    NoObject,
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Outcome::Held => "held",
            Outcome::Dropped => "dropped",
            Outcome::Slipping => "slipping",
            Outcome::NoContact => "no contact",
            Outcome::NoObject => "no object",
        })
    }
}

/// Runs `grasp` for `seconds` from an open hand and measures it.
pub fn run_grasp(
    setup: &HandSetup,
    grasp: &str,
    seconds: f64,
) -> Result<(GraspReport, Vec<TraceRow>)> {
    let mut sys = HandSystem::new(setup.clone())?;
    sys.record();
    sys.grasp(grasp)?;
    sys.run_for(seconds)?;
    let plan = sys.planner.plan(sys.planner.target(grasp)?)?;
    let trace = sys.trace.take().unwrap_or_default();
    let tol = setup.library.defaults.tolerance_n;
    let contact_n = setup.library.defaults.contact_n;
    let mut contact_ms = std::collections::BTreeMap::new();
    let mut settle_ms = std::collections::BTreeMap::new();
    let mut force_n = std::collections::BTreeMap::new();
    let mut target_n = std::collections::BTreeMap::new();
    let (mut max_force, mut sse, mut cerr, mut unused_max, mut limit) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut formed: Option<f64> = Some(0.0);
    // Per gripping finger: whether it ever touched, and whether it presses at the end.
    let mut grips: Vec<(bool, bool)> = Vec::new();
    let tail = trace.len().saturating_sub(50);
    for f in Finger::ALL {
        let k = f.index();
        let goal = plan.fingers[k].goal;
        let fo: Vec<f64> = trace.iter().map(|r| r.force[k]).collect();
        max_force = max_force.max(fo.iter().cloned().fold(0.0, f64::max));
        force_n.insert(f.id(), fo.last().copied().unwrap_or(0.0));
        if !goal.used {
            for r in &trace {
                for j in 0..f.joints() {
                    unused_max = unused_max.max(r.joints[k][j].to_degrees());
                }
            }
            continue;
        }
        let first = trace.iter().position(|r| r.force[k] >= contact_n);
        contact_ms.insert(f.id(), first.map(|i| trace[i].t * 1000.0));
        if goal.contact.is_some() {
            target_n.insert(f.id(), goal.force_n);
        }
        if goal.on_constraints {
            for r in &trace[..first.unwrap_or(trace.len())] {
                let q = r.joints[k];
                if q[0] > 3f64.to_radians() {
                    let e1 = ((q[0] / q[1]) / 0.5 - 1.0).abs();
                    let e2 = ((q[1] / q[2]) / 1.5 - 1.0).abs();
                    cerr = cerr.max(e1).max(e2);
                }
            }
        }
        if goal.contact.is_none() {
            continue;
        }
        grips.push((first.is_some(), fo.last().is_some_and(|&x| x >= contact_n)));
        limit = limit.max(goal.limit_n);
        // Holding within tolerance from index `since` to the end.
        let since = fo
            .iter()
            .rposition(|&x| (x - goal.force_n).abs() > tol)
            .map(|i| i + 1)
            .unwrap_or(0);
        let held = since < fo.len();
        let t_since = if held {
            Some(trace[since].t * 1000.0)
        } else {
            None
        };
        settle_ms.insert(
            f.id(),
            match (first, t_since) {
                (Some(i), Some(t)) => Some(t - trace[i].t * 1000.0),
                _ => None,
            },
        );
        formed = match (formed, t_since) {
            (Some(a), Some(b)) => Some(a.max(b)),
            _ => None,
        };
        if tail < fo.len() {
            let e = fo[tail..]
                .iter()
                .map(|x| (x - goal.force_n).abs())
                .sum::<f64>()
                / (fo.len() - tail) as f64;
            sse = sse.max(e);
        }
    }
    // The last tick at which any used joint was more than 0.5° from its final angle.
    let still_ms = trace.last().map(|last| {
        let moving = trace.iter().rposition(|r| {
            Finger::ALL.iter().any(|f| {
                let k = f.index();
                plan.fingers[k].goal.used
                    && (0..f.joints())
                        .any(|j| (r.joints[k][j] - last.joints[k][j]).abs() > 0.5f64.to_radians())
            })
        });
        moving.map_or(0.0, |i| trace[(i + 1).min(trace.len() - 1)].t * 1000.0)
    });
    let outcome = if matches!(setup.object, ObjectChoice::None) {
        Outcome::NoObject
    } else if !grips.iter().any(|g| g.0) {
        Outcome::NoContact
    } else if grips.iter().all(|g| g.1) {
        Outcome::Held
    } else if grips.iter().any(|g| g.1) {
        Outcome::Slipping
    } else {
        Outcome::Dropped
    };
    let report = GraspReport {
        outcome,
        still_ms,
        grasp: grasp.to_string(),
        controller: setup.control.mode,
        load_g: setup.load_kg * 1000.0,
        formed_ms: formed,
        contact_ms,
        settle_ms,
        force_n,
        target_n,
        max_force_n: max_force,
        limit_n: limit,
        steady_state_error_n: sse,
        constraint_error: cerr,
        unused_max_deg: unused_max,
        duration_ms: seconds * 1000.0,
    };
    Ok((report, trace))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(mode: ControlMode, object: &str, load_g: f64, grasp: &str) -> Outcome {
        let mut setup = HandSetup::from_options(mode, object, None).unwrap();
        setup.load_kg = load_g / 1000.0;
        run_grasp(&setup, grasp, 0.6).unwrap().0.outcome
    }

    #[test]
    fn the_outcome_says_held_dropped_or_no_object() {
        assert_eq!(
            outcome(ControlMode::Pid, "standard", 0.0, "power"),
            Outcome::Held
        );
        // The fuzzy position controller regulates no force: under 200 g the two fingertips
        // of a precision grip let go (both end at 0 N).
        assert_eq!(
            outcome(ControlMode::Fuzzy, "standard", 200.0, "precision"),
            Outcome::Dropped
        );
        assert_eq!(
            outcome(ControlMode::Pid, "none", 0.0, "power"),
            Outcome::NoObject
        );
    }
}
