//! SHC + LHC planning: one grasp decision turned into the five finger commands (plan from
//! the library with Jᵀ statics, sent through the master), and one 1 kHz control tick of the
//! master with its five finger controllers, threaded and inline. The paper budgets 40 ms
//! for kinematics and dynamics. And the simulated hand (`--hand sim`): one decision's 250
//! ticks of controllers and plant, grasps alternating, with the fingers run apart side by
//! side and tick by tick.

use criterion::{criterion_group, criterion_main, Criterion};
use myograsp::control::shc::HandGeometry;
use myograsp::control::{ControllerParams, FingerSensors, GraspLibrary, Master, Planner};
use std::hint::black_box;

fn planning(c: &mut Criterion) {
    let geometry = HandGeometry::default();
    let params = ControllerParams::default();
    let mut planner = Planner::new(GraspLibrary::builtin(), geometry);
    c.bench_function("shc_plan_power", |b| {
        let power = planner.target("power").unwrap();
        b.iter(|| black_box(planner.plan(black_box(power)).unwrap()))
    });
    let mut master = Master::threaded(&params, &geometry).unwrap();
    let grasps = ["power", "precision"].map(|g| planner.target(g).unwrap());
    let mut k = 0;
    c.bench_function("decision_to_finger_commands_threaded", |b| {
        b.iter(|| {
            k ^= 1;
            if let myograsp::control::PlanChange::New(p) = planner.decide(grasps[k]).unwrap() {
                master.apply(&p).unwrap();
            }
            // One tick so the commands have been taken up by the finger threads.
            black_box(master.tick(&[FingerSensors::default(); 5]).unwrap())
        })
    });
    let mut inline = Master::inline(&params, &geometry);
    let plan = planner.plan(planner.target("power").unwrap()).unwrap();
    inline.apply(&plan).unwrap();
    c.bench_function("control_tick_inline", |b| {
        b.iter(|| {
            black_box(
                inline
                    .tick(black_box(&[FingerSensors::default(); 5]))
                    .unwrap(),
            )
        })
    });
    master.apply(&plan).unwrap();
    c.bench_function("control_tick_threaded", |b| {
        b.iter(|| {
            black_box(
                master
                    .tick(black_box(&[FingerSensors::default(); 5]))
                    .unwrap(),
            )
        })
    });
}

fn simulated_hand(c: &mut Criterion) {
    use myograsp::hand::system::{HandSetup, HandSystem};
    for (name, apart) in [
        ("sim_hand_250_ticks_apart", true),
        ("sim_hand_250_ticks_tick_by_tick", false),
    ] {
        let mut hand = HandSystem::new(HandSetup {
            threaded: false,
            ..HandSetup::default()
        })
        .unwrap();
        let grasps = ["power", "precision", "power", "hook"];
        let mut k = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                // A new grasp every fourth decision, as a wearer's stream changes.
                k += 1;
                if k % 4 == 0 {
                    hand.grasp(grasps[(k / 4) % grasps.len()]).unwrap();
                }
                if apart {
                    hand.run_ticks(250).unwrap();
                } else {
                    for _ in 0..250 {
                        hand.run_ticks(1).unwrap();
                    }
                }
                black_box(hand.plant().time_s())
            })
        });
    }
}

criterion_group!(benches, planning, simulated_hand);
criterion_main!(benches);
