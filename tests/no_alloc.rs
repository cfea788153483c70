//! The per-window hot path allocates nothing: a counting global allocator watches
//! conditioning and feature extraction after the plans are built.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use myograsp::features::{FeatureConfig, FeatureSet};
use myograsp::signal::Calibration;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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
    for set in [FeatureSet::Paper, FeatureSet::Hudgins] {
        let cfg = FeatureConfig {
            set,
            ..FeatureConfig::default()
        };
        let mut ex = cfg.build(125, 2).unwrap();
        let mut buf = cal.buffer(125);
        let mut out = vec![0.0; ex.len()];
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for w in 0..10 {
            let view = raw.slice(ndarray::s![w * 125..(w + 1) * 125, ..]);
            cal.condition(view, buf.view_mut()).unwrap();
            ex.extract(buf.view(), &mut out).unwrap();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{set:?}: {} allocations in 10 windows",
            after - before
        );
        assert!(out.iter().all(|v| v.is_finite()) && out[0] > 0.0);
    }
}
