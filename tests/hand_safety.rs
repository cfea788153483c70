//! The hand never squeezes harder than it is told: over random sequences of decisions
//! (any of the six grasps or rest, held for 1–400 ms, so grasps change mid-motion and
//! mid-hold), random objects and fingertip loads, and either controller, no fingertip force
//! in simulation passes the grasp's limit (4 N); and an emergency stop raised at any moment
//! zeroes every duty at the next tick.

use crate::common;

use myograsp::control::finger::FUZZY_MIN_LIMIT_N;
use myograsp::control::{ControlMode, Drive, Finger, GraspLibrary, Plant};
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
    system_with(
        mode,
        radius_mm,
        stiffness,
        load_g,
        seed,
        GraspLibrary::builtin(),
    )
}

/// The built-in library with every grasp's hold force and limit set to `force_n` and `limit_n`.
fn library(force_n: f64, limit_n: f64) -> GraspLibrary {
    let text = include_str!("../docs/configs/grasps.toml")
        .replace("force_n = 3.0 ", &format!("force_n = {force_n} "))
        .replace("limit_n = 4.0 ", &format!("limit_n = {limit_n} "));
    let lib = GraspLibrary::from_toml(&text, "test library").unwrap();
    assert_eq!(lib.lowest_limit().unwrap().0, limit_n);
    lib
}

fn system_with(
    mode: ControlMode,
    radius_mm: f64,
    stiffness: f64,
    load_g: f64,
    seed: u64,
    library: GraspLibrary,
) -> HandSystem {
    let mut setup = HandSetup {
        library,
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
    #![proptest_config(common::proptest_config("tests/hand_safety.proptest-regressions", 48))]

    #[test]
    fn no_fingertip_force_passes_the_limit(
        mode in mode(),
        decisions in prop::collection::vec((0usize..7, 1u64..400), 1..24),
        // The whole range `--object` accepts (MIN_OBJECT_RADIUS_MM to 500 mm).
        radius_mm in myograsp::hand::system::MIN_OBJECT_RADIUS_MM..500.0,
        stiffness in myograsp::hand::system::MIN_OBJECT_STIFFNESS
            ..=myograsp::hand::system::MAX_OBJECT_STIFFNESS,
        load_g in 0.0f64..400.0,
        seed in any::<u64>(),
    ) {
        let mut h = system(mode, radius_mm, stiffness, load_g, seed);
        let (peak, at) = peak_force(&mut h, &decisions);
        prop_assert!(peak <= 4.0, "{peak:.2} N at {at}");
    }

    /// A library's own limit holds too: any limit the controller accepts (the PID controller
    /// any, the fuzzy controller from FUZZY_MIN_LIMIT_N), with a hold force half of it.
    #[test]
    fn no_fingertip_force_passes_a_librarys_lower_limit(
        mode in mode(),
        share in 0.0f64..=1.0,
        decisions in prop::collection::vec((0usize..7, 1u64..400), 1..16),
        // The whole range `--object` accepts (MIN_OBJECT_RADIUS_MM to 500 mm).
        radius_mm in myograsp::hand::system::MIN_OBJECT_RADIUS_MM..500.0,
        stiffness in myograsp::hand::system::MIN_OBJECT_STIFFNESS
            ..=myograsp::hand::system::MAX_OBJECT_STIFFNESS,
        load_g in 0.0f64..400.0,
        seed in any::<u64>(),
    ) {
        let lowest = match mode {
            ControlMode::Pid => 0.6,
            ControlMode::Fuzzy => FUZZY_MIN_LIMIT_N,
        };
        let limit = lowest + share * (4.0 - lowest);
        let lib = library(0.5 * limit, limit);
        let mut h = system_with(mode, radius_mm, stiffness, load_g, seed, lib);
        let (peak, at) = peak_force(&mut h, &decisions);
        prop_assert!(peak <= limit, "{peak:.2} N against a {limit:.2} N limit at {at}");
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

/// The fuzzy controller refuses a library whose limit it cannot hold, naming the grasp and
/// finger; the PID controller takes it and holds it (the property test above).
#[test]
fn the_fuzzy_controller_refuses_a_limit_it_cannot_hold() {
    let lib = library(1.0, 2.0);
    let mut setup = HandSetup {
        library: lib.clone(),
        threaded: false,
        ..HandSetup::default()
    };
    setup.control.mode = ControlMode::Fuzzy;
    let err = HandSystem::new(setup.clone()).err().unwrap().to_string();
    assert!(
        err.contains("grasp power, finger a") && err.contains("limit_n 2 N"),
        "{err}"
    );
    setup.control.mode = ControlMode::Pid;
    assert!(HandSystem::new(setup).is_ok());
    let lib = library(1.5, FUZZY_MIN_LIMIT_N);
    let mut setup = HandSetup {
        library: lib,
        threaded: false,
        ..HandSetup::default()
    };
    setup.control.mode = ControlMode::Fuzzy;
    assert!(HandSystem::new(setup).is_ok());
}
