//! The hand never squeezes harder than it is told: over random sequences of decisions
//! (any of the six grasps or rest, held for 1–400 ms, so grasps change mid-motion and
//! mid-hold), random objects and fingertip loads, and either controller, no fingertip force
//! in simulation passes the grasp's limit (4 N); and an emergency stop raised at any moment
//! zeroes every duty at the next tick.

use myograsp::control::{ControlMode, Drive, Finger, Plant};
use myograsp::hand::protocol::Command;
use myograsp::hand::sim::SimParams;
use myograsp::hand::system::{HandSetup, HandSystem, ObjectChoice};
use proptest::prelude::*;

const DECISIONS: [&str; 7] = [
    "power",
    "precision",
    "hook",
    "pinch",
    "palm-up",
    "oblique",
    "rest",
];

fn system(mode: ControlMode, radius_mm: f64, stiffness: f64, load_g: f64, seed: u64) -> HandSystem {
    let mut setup = HandSetup {
        threaded: false,
        object: ObjectChoice::Standard {
            radius: radius_mm / 1000.0,
            stiffness,
        },
        load_kg: load_g / 1000.0,
        sim: SimParams {
            seed,
            ..SimParams::default()
        },
        ..HandSetup::default()
    };
    setup.control.mode = mode;
    HandSystem::new(setup).unwrap()
}

/// Runs the decisions, each for its duration (ms), and returns the largest fingertip force
/// with where it happened.
fn peak_force(h: &mut HandSystem, decisions: &[(usize, u64)]) -> (f64, String) {
    let mut peak = (0.0, String::new());
    for (k, &(g, ms)) in decisions.iter().enumerate() {
        h.grasp(DECISIONS[g]).unwrap();
        for _ in 0..ms {
            h.run_ticks(1).unwrap();
            for f in Finger::ALL {
                let fz = h.plant().forces(f)[2];
                if fz > peak.0 {
                    peak = (
                        fz,
                        format!("decision {k} ({}), finger {}", DECISIONS[g], f.id()),
                    );
                }
            }
        }
    }
    peak
}

fn mode() -> impl Strategy<Value = ControlMode> {
    prop_oneof![Just(ControlMode::Pid), Just(ControlMode::Fuzzy)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn no_fingertip_force_passes_the_limit(
        mode in mode(),
        decisions in prop::collection::vec((0usize..7, 1u64..400), 1..24),
        radius_mm in 8.0f64..40.0,
        // The whole range `--object` accepts (MAX_OBJECT_STIFFNESS).
        stiffness in 300.0f64..=myograsp::hand::system::MAX_OBJECT_STIFFNESS,
        load_g in 0.0f64..400.0,
        seed in any::<u64>(),
    ) {
        let mut h = system(mode, radius_mm, stiffness, load_g, seed);
        let (peak, at) = peak_force(&mut h, &decisions);
        prop_assert!(peak <= 4.0, "{peak:.2} N at {at}");
    }

    #[test]
    fn an_emergency_stop_at_any_moment_halts_every_actuator_at_the_next_tick(
        mode in mode(),
        decisions in prop::collection::vec((0usize..7, 1u64..300), 1..8),
        seed in any::<u64>(),
    ) {
        let mut h = system(mode, 20.0, 1000.0, 0.0, seed);
        peak_force(&mut h, &decisions);
        h.execute(&Command::EmergencyStop);
        let sensors = h.plant_mut().sense();
        prop_assert_eq!(h.master().tick(&sensors).unwrap(), [Drive::default(); 5]);
        // A new decision during the stop moves nothing either.
        h.grasp("power").unwrap();
        let sensors = h.plant_mut().sense();
        prop_assert_eq!(h.master().tick(&sensors).unwrap(), [Drive::default(); 5]);
    }
}

/// The recorded case that found the opening defect: the demo session's 360 decisions.
#[test]
fn the_demo_sessions_decisions_stay_below_the_limit() {
    let text = include_str!("fixtures/demo_decisions.txt");
    let decisions: Vec<(usize, u64)> = text
        .split_whitespace()
        .map(|g| (DECISIONS.iter().position(|d| *d == g).unwrap(), 250))
        .collect();
    assert_eq!(decisions.len(), 360);
    for mode in [ControlMode::Pid, ControlMode::Fuzzy] {
        let mut h = system(mode, 20.0, 1000.0, 0.0, 7);
        let (peak, at) = peak_force(&mut h, &decisions);
        assert!(peak <= 4.0, "{mode:?}: {peak:.2} N at {at}");
        // The session does meet objects (the bound is not met by closing on air).
        assert!(
            peak >= 2.8,
            "{mode:?}: the largest force was only {peak:.2} N"
        );
    }
}
