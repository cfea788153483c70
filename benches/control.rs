//! SHC + LHC planning: one grasp decision turned into the five finger commands (plan from
//! the library with Jᵀ statics, sent through the master), and one 1 kHz control tick of the
//! master with its five finger controllers, threaded and inline. The paper budgets 40 ms
//! for kinematics and dynamics.

use criterion::{criterion_group, criterion_main, Criterion};
use myograsp::control::shc::HandGeometry;
use myograsp::control::{ControllerParams, FingerSensors, GraspLibrary, Master, Planner};
use std::hint::black_box;

fn planning(c: &mut Criterion) {
    let geometry = HandGeometry::default();
    let params = ControllerParams::default();
    let mut planner = Planner::new(GraspLibrary::builtin(), geometry);
    c.bench_function("shc_plan_power", |b| {
        b.iter(|| black_box(planner.plan(black_box("power")).unwrap()))
    });
    let mut master = Master::threaded(&params, &geometry).unwrap();
    let grasps = ["power", "precision"];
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
    let plan = planner.plan("power").unwrap();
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

criterion_group!(benches, planning);
criterion_main!(benches);
