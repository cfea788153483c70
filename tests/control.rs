//! Hand control on the simulated hand: the six paper grasps form in time and hold 3 N,
//! the dynamic constraints hold before contact, the fuzzy controller reaches the thesis's
//! set points under load and wraps round an obstacle, the threaded and inline masters agree,
//! and the emergency stop halts every actuator within one tick.

use myograsp::control::kinematics::curl;
use myograsp::control::shc::HandGeometry;
use myograsp::control::{to_position, ControlMode, Drive, Finger, FingerCommand, Plant};
use myograsp::hand::grasp_report::run_grasp;
use myograsp::hand::protocol::{Command, Reply};
use myograsp::hand::sim::Contact;
use myograsp::hand::system::{HandSetup, HandSystem, ObjectChoice};

const GRASPS: [&str; 6] = ["power", "precision", "hook", "pinch", "palm-up", "oblique"];

#[test]
fn paper_grasps_form_within_250_ms_and_hold_3_n() {
    let setup = HandSetup {
        threaded: false,
        ..HandSetup::default()
    };
    for g in GRASPS {
        let (r, _) = run_grasp(&setup, g, 0.6).unwrap();
        let formed = r.formed_ms.unwrap_or(f64::INFINITY);
        assert!(formed <= 250.0, "{g}: formed at {formed} ms");
        for (id, s) in &r.settle_ms {
            let s = s.unwrap_or(f64::INFINITY);
            assert!(s <= 200.0, "{g} finger {id}: settled {s} ms after contact");
        }
        for (id, f) in &r.force_n {
            if r.settle_ms.contains_key(id) {
                assert!((f - 3.0).abs() <= 0.1, "{g} finger {id}: final force {f}");
            }
        }
        assert!(
            r.max_force_n <= r.limit_n,
            "{g}: max force {} above {}",
            r.max_force_n,
            r.limit_n
        );
        assert!(
            r.steady_state_error_n <= 0.1,
            "{g}: steady-state error {}",
            r.steady_state_error_n
        );
        assert!(
            r.unused_max_deg < 0.5,
            "{g}: an unused finger moved {}°",
            r.unused_max_deg
        );
        assert!(
            r.constraint_error <= 0.05,
            "{g}: constraint error {}",
            r.constraint_error
        );
    }
}

#[test]
fn without_an_object_fingers_reach_the_posture_on_the_constraints() {
    let setup = HandSetup {
        threaded: false,
        object: ObjectChoice::None,
        ..HandSetup::default()
    };
    let (r, tr) = run_grasp(&setup, "hook", 0.8).unwrap();
    assert!(r.constraint_error <= 0.05, "{}", r.constraint_error);
    let q = tr.last().unwrap().joints[Finger::Index.index()];
    let want = curl(34f64.to_radians());
    for j in 0..3 {
        assert!(
            (q[j] - want[j]).abs() < 1f64.to_radians(),
            "joint {j}: {} vs {}",
            q[j].to_degrees(),
            want[j].to_degrees()
        );
    }
}

#[test]
fn threaded_and_inline_masters_give_identical_traces() {
    let a = run_grasp(
        &HandSetup {
            threaded: true,
            ..HandSetup::default()
        },
        "power",
        0.3,
    )
    .unwrap()
    .1;
    let b = run_grasp(
        &HandSetup {
            threaded: false,
            ..HandSetup::default()
        },
        "power",
        0.3,
    )
    .unwrap()
    .1;
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.joints, y.joints);
        assert_eq!(x.force, y.force);
    }
}

#[test]
fn fingers_run_apart_give_the_tick_by_tick_hand_bit_for_bit() {
    // Without a recording the hand's ticks between two commands run finger by finger, side
    // by side; with one they run tick by tick for the whole hand. Grasp changes (objects
    // placed and taken away), an emergency stop and its release, and a fuzzy task must
    // leave both in the same state.
    let setup = HandSetup {
        threaded: false,
        ..HandSetup::default()
    };
    let mut apart = HandSystem::new(setup.clone()).unwrap();
    let mut ticked = HandSystem::new(setup).unwrap();
    ticked.record();
    let script: [(Option<Command>, u64); 9] = [
        (Some(Command::Grasp("power".into())), 250),
        (None, 180),
        (Some(Command::Grasp("pinch".into())), 250),
        (Some(Command::EmergencyStop), 120),
        (Some(Command::RunAll), 250),
        (Some(Command::Grasp("rest".into())), 300),
        (Some(Command::Task("GB".into())), 400),
        (Some(Command::Grasp("hook".into())), 250),
        (Some(Command::Grasp("precision".into())), 333),
    ];
    for (cmd, ticks) in script {
        if let Some(c) = &cmd {
            assert_eq!(apart.execute(c), ticked.execute(c), "{c:?}");
        }
        apart.run_ticks(ticks).unwrap();
        ticked.run_ticks(ticks).unwrap();
        let (a, t) = (apart.plant(), ticked.plant());
        assert_eq!(a.time_s().to_bits(), t.time_s().to_bits());
        for f in Finger::ALL {
            assert_eq!(a.joints(f), t.joints(f), "{f:?} joints after {cmd:?}");
            assert_eq!(a.forces(f), t.forces(f), "{f:?} forces after {cmd:?}");
        }
        assert_eq!(apart.status(None).unwrap(), ticked.status(None).unwrap());
    }
    assert_eq!(apart.master().ticks(), ticked.master().ticks());
    assert_eq!(
        apart.plant().peak_tip_force(),
        ticked.plant().peak_tip_force()
    );
    // The run held objects: the comparison covered contacts, not just open fingers.
    assert!(ticked.plant().peak_tip_force() > 2.5);
    let peak = ticked
        .trace()
        .iter()
        .flat_map(|r| r.force)
        .fold(0.0, f64::max);
    assert_eq!(peak, ticked.plant().peak_tip_force());
}

fn fuzzy_setup(load_g: f64) -> HandSetup {
    let mut s = HandSetup {
        threaded: false,
        object: ObjectChoice::None,
        load_kg: load_g / 1000.0,
        ..HandSetup::default()
    };
    s.control.mode = ControlMode::Fuzzy;
    s
}

#[test]
fn fuzzy_reaches_every_task_set_point_within_2_percent_under_load() {
    for load in [0.0, 100.0, 200.0, 300.0, 400.0] {
        for task in ["WO", "GB", "PP", "TP", "KP"] {
            let mut h = HandSystem::new(fuzzy_setup(load)).unwrap();
            assert!(matches!(
                h.execute(&Command::Task(task.into())),
                Reply::Ok(_)
            ));
            h.run_for(4.0).unwrap();
            let sp = h.setup().library.task(task).unwrap().setpoints;
            for f in Finger::ALL {
                let q = h.plant().joints(f);
                let lim = f.limits();
                for j in 0..f.joints() {
                    let pos = to_position(q[j], lim[j]);
                    let want = sp[f.index()][j] as f64;
                    assert!(
                        (pos - want).abs() <= 0.02 * 1023.0,
                        "{task} {load} g finger {} joint {j}: {pos:.0} vs {want}",
                        f.id()
                    );
                }
            }
        }
    }
}

#[test]
fn fuzzy_tactile_stop_halts_the_blocked_segment_and_the_rest_wrap_round() {
    let mut h = HandSystem::new(fuzzy_setup(0.0)).unwrap();
    let g = HandGeometry::default();
    // An obstacle in the path of the index's middle segment, met at MCP ≈ 15°.
    let q = [15f64.to_radians(), 0.3, 0.2];
    h.plant_mut().add_contact(
        Finger::Index,
        Contact::blocking(&g.links[3], q, 1, 0.01, 2000.0),
    );
    h.execute(&Command::Task("GB".into()));
    h.run_for(4.0).unwrap();
    let st = h.master().status().unwrap();
    let d = &st[Finger::Index.index()];
    let lim = Finger::Index.limits();
    let pos: Vec<f64> = (0..3).map(|j| to_position(d.joints[j], lim[j])).collect();
    // The middle segment met the obstacle: it and the MCP behind it stopped short of their
    // set points at the tactile limit …
    assert_eq!(&d.tactile_stopped[..3], &[true, true, false], "{pos:?}");
    assert!(pos[1] < 400.0 - 20.0, "blocked segment at {pos:?}");
    let f = h.plant().forces(Finger::Index);
    assert!(f[1] <= 1.5, "the obstacle is pressed with {} N", f[1]);
    // … the distal segment wrapped round it to its set point, and the other fingers are
    // unaffected.
    assert!(
        (pos[2] - 400.0).abs() <= 20.0,
        "distal segment at {}",
        pos[2]
    );
    let m = h.plant().joints(Finger::Middle);
    assert!((to_position(m[0], lim[0]) - 400.0).abs() <= 20.0);
}

#[test]
fn emergency_stop_zeroes_every_duty_within_one_tick() {
    let mut h = HandSystem::new(HandSetup::default()).unwrap();
    h.grasp("power").unwrap();
    h.run_for(0.05).unwrap();
    let plant_sensors = h.plant_mut().sense();
    h.execute(&Command::EmergencyStop);
    let d = h.master().tick(&plant_sensors).unwrap();
    assert_eq!(d, [Drive::default(); 5]);
    // Released, the plan resumes.
    h.execute(&Command::RunAll);
    let d = h.master().tick(&plant_sensors).unwrap();
    assert!(d.iter().any(|x| x.duty.iter().any(|&v| v != 0.0)));
    // A stop of one finger zeroes that finger only.
    h.master().send(Finger::Ring, FingerCommand::Stop).unwrap();
    let d = h.master().tick(&plant_sensors).unwrap();
    assert_eq!(d[Finger::Ring.index()], Drive::default());
}

#[test]
fn changing_grasp_mid_motion_and_opening_are_defined() {
    let mut h = HandSystem::new(HandSetup {
        threaded: false,
        ..HandSetup::default()
    })
    .unwrap();
    h.grasp("power").unwrap();
    h.run_for(0.05).unwrap();
    assert!(!h.grasp("power").unwrap(), "a repeated grasp sends nothing");
    assert!(h.grasp("precision").unwrap());
    h.run_for(0.5).unwrap();
    // Fingers the precision grasp does not use went back open.
    assert!(h.plant().joints(Finger::Little)[0] < 1f64.to_radians());
    assert!((h.plant().forces(Finger::Index)[2] - 3.0).abs() < 0.15);
    assert!(h.grasp("rest").unwrap());
    h.run_for(0.5).unwrap();
    for f in Finger::ALL {
        assert!(
            h.plant().forces(f)[2] < 0.05,
            "finger {} still presses",
            f.id()
        );
        assert!(h.plant().joints(f)[0] < 1f64.to_radians());
    }
}

#[test]
fn a_grasp_name_the_library_accepts_is_one_the_protocol_carries() {
    use myograsp::control::grasps::{GraspLibrary, BUILTIN_TOML, MAX_GRASP_NAME};
    let with_name =
        |name: &str| BUILTIN_TOML.replace("name = \"hook\"", &format!("name = \"{name}\""));
    let longest = "g".repeat(MAX_GRASP_NAME);
    let lib = GraspLibrary::from_toml(&with_name(&longest), "lib").unwrap();
    assert!(lib.grasp_names().contains(&longest));
    let line = Command::Grasp(longest.clone()).encode();
    assert_eq!(
        myograsp::hand::protocol::parse(line.as_bytes()).unwrap(),
        Command::Grasp(longest)
    );
    let e = GraspLibrary::from_toml(&with_name(&"g".repeat(MAX_GRASP_NAME + 1)), "lib")
        .unwrap_err()
        .to_string();
    assert!(e.contains("1–32 letters"), "{e}");
}
