//! The superior layer: a grasp decision becomes a [`GraspPlan`] (per-finger targets, force
//! targets and the Jᵀ statics for them), with defined behaviour for every sequence of
//! decisions:
//! - a new grasp: a new plan; fingers retarget from wherever they are (mid-motion included),
//!   so changing grasp never waits for the previous one to finish;
//! - the same grasp again: [`PlanChange::Same`], nothing is sent, the fingers keep holding;
//! - `rest` or `open`: the open plan, every finger back to 0 with no force.

use super::finger::FingerPlan;
use super::grasps::{FingerGoal, GraspLibrary};
use super::kinematics::{curl, Links};
use super::Finger;
use crate::error::{Error, Result};

/// Per-finger link lengths (the thumb may differ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandGeometry {
    /// In [`Finger::ALL`] order.
    pub links: [Links; 5],
}

impl Default for HandGeometry {
    /// Every finger L1 = 40, L2 = 30, L3 = 22 mm; the thumb 35, 30, 22 mm.
    fn default() -> Self {
        let f = Links::default();
        let thumb = Links { l1: 0.035, ..f };
        HandGeometry {
            links: [f, f, f, f, thumb],
        }
    }
}

/// What a plan forms: the open hand, or a grasp of the library (its index there). Names
/// become targets once, at the edge ([`Planner::target`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanTarget {
    /// Every finger open, no force (`rest` and `open`).
    Open,
    /// The library's grasp at this index.
    Grasp(usize),
}

impl PlanTarget {
    /// The target a grasp name stands for in `library`: `rest` and `open` open the hand; any
    /// other name must be a grasp of the library.
    pub fn of(name: &str, library: &GraspLibrary) -> Result<PlanTarget> {
        if name == "rest" || name == "open" {
            return Ok(PlanTarget::Open);
        }
        library
            .grasps
            .iter()
            .position(|g| g.name == name)
            .map(PlanTarget::Grasp)
            .ok_or_else(|| {
                Error::config(
                    "grasp",
                    format!(
                        "`{name}` is not in the grasp library (it has {}, open)",
                        library.names()
                    ),
                )
            })
    }
}

/// A grasp turned into per-finger commands.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspPlan {
    /// What it forms.
    pub target: PlanTarget,
    /// Its name, for reports (`open` for the open plan).
    pub grasp: String,
    /// Per finger, in [`Finger::ALL`] order.
    pub fingers: [FingerPlan; 5],
}

/// What a decision changes.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanChange {
    /// A plan to send.
    New(Box<GraspPlan>),
    /// The grasp already commanded: nothing to send.
    Same,
}

/// Decision → plan.
#[derive(Clone, Debug)]
pub struct Planner {
    library: GraspLibrary,
    geometry: HandGeometry,
    current: Option<PlanTarget>,
}

impl Planner {
    /// A planner over a library and hand geometry.
    pub fn new(library: GraspLibrary, geometry: HandGeometry) -> Self {
        Planner {
            library,
            geometry,
            current: None,
        }
    }

    /// The library.
    pub fn library(&self) -> &GraspLibrary {
        &self.library
    }

    /// The name of the grasp last planned.
    pub fn current(&self) -> Option<&str> {
        self.current.map(|t| self.name(t))
    }

    /// A target's name (`open` for the open hand).
    pub fn name(&self, target: PlanTarget) -> &str {
        match target {
            PlanTarget::Open => "open",
            PlanTarget::Grasp(i) => self.library.grasps.get(i).map_or("?", |g| g.name.as_str()),
        }
    }

    /// Forgets the current grasp, so the next decision plans again (after a stop or reset).
    pub fn forget(&mut self) {
        self.current = None;
    }

    /// The target a grasp name stands for: `rest` and `open` open the hand; any other name
    /// must be a grasp of the library.
    pub fn target(&self, name: &str) -> Result<PlanTarget> {
        PlanTarget::of(name, &self.library)
    }

    /// The plan for a decision, or [`PlanChange::Same`] when it is the grasp already planned.
    pub fn decide(&mut self, target: PlanTarget) -> Result<PlanChange> {
        if self.current == Some(target) {
            return Ok(PlanChange::Same);
        }
        let plan = self.plan(target)?;
        self.current = Some(target);
        Ok(PlanChange::New(Box::new(plan)))
    }

    /// The plan for a target, without changing the current grasp.
    pub fn plan(&self, target: PlanTarget) -> Result<GraspPlan> {
        let d = &self.library.defaults;
        let goals: [FingerGoal; 5] = match target {
            PlanTarget::Open => [FingerGoal::open(d.force_n, d.limit_n); 5],
            PlanTarget::Grasp(i) => {
                self.library
                    .grasps
                    .get(i)
                    .ok_or_else(|| {
                        Error::config(
                            "grasp",
                            format!(
                                "grasp {i} is not in the grasp library (it has {})",
                                self.library.grasps.len()
                            ),
                        )
                    })?
                    .fingers
            }
        };
        let fingers = std::array::from_fn(|k| {
            let goal = goals[k];
            let links = self.geometry.links[k];
            // Jᵀ statics at the expected contact posture: the torques that press the pad with
            // the target force there.
            let torques = match goal.contact {
                Some(c) if goal.on_constraints => links.pad_torques(curl(c), goal.force_n),
                _ => links.pad_torques(
                    [goal.joints[0], goal.joints[1], goal.joints[2]],
                    goal.force_n,
                ),
            };
            FingerPlan {
                goal,
                contact_n: d.contact_n,
                tolerance_n: d.tolerance_n,
                margin: d.approach_margin_deg.to_radians(),
                torques: if goal.used { torques } else { [0.0; 3] },
            }
        });
        Ok(GraspPlan {
            target,
            grasp: self.name(target).to_string(),
            fingers,
        })
    }

    /// The set points of a thesis task (`>>HP<code>Z`).
    pub fn task(&self, code: &str) -> Result<[[u16; 4]; 5]> {
        self.library.task(code).map(|t| t.setpoints).ok_or_else(|| {
            let codes: Vec<&str> = self.library.tasks.iter().map(|t| t.code.as_str()).collect();
            Error::config(
                "task",
                format!("`{code}` is not a task (tasks: {})", codes.join(", ")),
            )
        })
    }

    /// Link lengths of a finger.
    pub fn links(&self, f: Finger) -> Links {
        self.geometry.links[f.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_decisions_send_nothing_and_rest_opens() {
        let mut p = Planner::new(GraspLibrary::builtin(), HandGeometry::default());
        let PlanChange::New(a) = p.decide(p.target("power").unwrap()).unwrap() else {
            panic!()
        };
        assert!(a.fingers.iter().all(|f| f.goal.used));
        assert_eq!(
            p.decide(p.target("power").unwrap()).unwrap(),
            PlanChange::Same
        );
        let PlanChange::New(b) = p.decide(p.target("precision").unwrap()).unwrap() else {
            panic!()
        };
        assert!(!b.fingers[Finger::Little.index()].goal.used);
        let PlanChange::New(o) = p.decide(p.target("rest").unwrap()).unwrap() else {
            panic!()
        };
        assert_eq!(o.grasp, "open");
        assert!(o
            .fingers
            .iter()
            .all(|f| !f.goal.used && f.goal.joints == [0.0; 4]));
        assert_eq!(
            p.decide(p.target("open").unwrap()).unwrap(),
            PlanChange::Same
        );
        let e = p.target("juggle").unwrap_err().to_string();
        assert!(e.contains("juggle") && e.contains("power"), "{e}");
        // A failed decision leaves the current grasp alone.
        assert_eq!(p.current(), Some("open"));
    }

    #[test]
    fn plan_torques_are_the_statics_of_the_target_force() {
        let p = Planner::new(GraspLibrary::builtin(), HandGeometry::default());
        let plan = p.plan(p.target("power").unwrap()).unwrap();
        let f = &plan.fingers[Finger::Index.index()];
        // Pressing on the pad flexes every joint, the MCP (longest lever) the most.
        assert!(f.torques.iter().all(|&t| t > 0.0), "{:?}", f.torques);
        assert!(f.torques[0] > f.torques[1] && f.torques[1] > f.torques[2]);
        assert!(
            f.torques[0] < 0.41,
            "3 N must be within the motors' stall torque"
        );
    }
}
