//! The per-window hot path allocates nothing: a counting global allocator watches
//! conditioning and feature extraction, and a whole decision (features, scaler, PCA, SVM,
//! smoothing), after the plans are built.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use myograsp::features::{FeatureConfig, FeatureSet};
use myograsp::signal::Calibration;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Allocations of this thread only: the tests run in parallel.
    static MINE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn mine() -> usize {
    MINE.with(|m| m.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        let _ = MINE.try_with(|m| m.set(m.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn conditioning_and_features_do_not_allocate_per_window() {
    let raw = myograsp::emgsim::burst(500.0, 1250, &[0.5, 0.3], 0.01, 0.14, 3);
    let cal = Calibration {
        offset: vec![0.14; 2],
        mvc: vec![0.9, 0.7],
    };
    let every_libemg: Vec<String> = myograsp::features::registry::LIBEMG_FEATURES
        .iter()
        .map(|s| s.to_string())
        .collect();
    for set in [
        FeatureSet::Paper,
        FeatureSet::Hudgins,
        FeatureSet::Libemg,
        FeatureSet::Eeg,
    ] {
        let cfg = FeatureConfig {
            set,
            names: if set == FeatureSet::Libemg {
                every_libemg.clone()
            } else {
                Vec::new()
            },
            ..FeatureConfig::default()
        };
        let mut ex = cfg.build(500.0, 125, 2).unwrap();
        let mut buf = cal.buffer(125);
        let mut out = vec![0.0; ex.len()];
        let before = mine();
        for w in 0..10 {
            let view = raw.slice(ndarray::s![w * 125..(w + 1) * 125, ..]);
            cal.condition(view, buf.view_mut()).unwrap();
            ex.extract(buf.view(), &mut out).unwrap();
        }
        let after = mine();
        assert_eq!(
            after - before,
            0,
            "{set:?}: {} allocations in 10 windows",
            after - before
        );
        assert!(
            out.iter().all(|v| v.is_finite()) && out[0] != 0.0,
            "{set:?}"
        );
    }
}

#[test]
fn a_whole_decision_does_not_allocate_per_window() {
    // The decoder's every step: conditioning and its check → features → scaler → PCA →
    // SVM → confidence → smoothing → grasp (the steps the stream's stages run), on a model
    // trained on simulated data.
    use myograsp::config::Config;
    use myograsp::model::{Adaptation, Decoder};
    use myograsp::train::{train, GridConfig, TrainOptions};
    let data = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 3,
        ..Default::default()
    })
    .unwrap();
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 2),
        ..Config::default()
    };
    let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
    // Unsupervised adaptation is the costliest path: tracking, coupling, confidence.
    let mut p = Decoder::plan_default(&model, Adaptation::Unsupervised).unwrap();
    let trial = &data.trials[4];
    let window = |w: usize| trial.samples.slice(ndarray::s![w * 125..(w + 1) * 125, ..]);
    // The first decision resolves the subject's calibration (once per subject, not per
    // window): it is made on another trial of the same subject.
    let other = &data.trials[3];
    assert_eq!(other.subject, trial.subject);
    p.decide_window(&other.subject, other.samples.slice(ndarray::s![..125, ..]))
        .unwrap();
    let mut classes = Vec::with_capacity(20);
    let before = mine();
    for w in 0..8 {
        let d = p.decide_window(&trial.subject, window(w)).unwrap();
        classes.push(d.decision.expect("a clean window is decided").class);
    }
    let after = mine();
    assert_eq!(
        after - before,
        0,
        "{} allocations in 8 decisions",
        after - before
    );
    // The decisions are real: most windows of the trial get its class.
    let want = model
        .classes
        .iter()
        .position(|c| *c == trial.label)
        .unwrap();
    assert!(
        classes.iter().filter(|&&c| c == want).count() >= 5,
        "{classes:?}"
    );
}
