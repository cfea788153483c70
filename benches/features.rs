//! The paper's full 5 × 14 feature matrix for one 125-sample, 2-channel window (250 ms at
//! 500 Hz): conditioning + five 3-level DWTs + seven features per channel and wavelet.
//! Uses a real UCI DB1 window when ../shared is present, the simulator otherwise.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};

mod common;
use myograsp::features::FeatureConfig;
use myograsp::wavelet::{DwtPlan, Wavelet};

fn bench(c: &mut Criterion) {
    let (raw, cal, source) = common::window();
    let cfg = FeatureConfig::default();
    let mut ex = cfg.build(500.0, 125, 2).expect("extractor");
    let mut buf = cal.buffer(125);
    let mut out = vec![0.0; ex.len()];
    c.bench_function(&format!("feature_matrix_5x14 ({source})"), |b| {
        b.iter(|| {
            cal.condition(black_box(raw.view()), buf.view_mut())
                .expect("condition");
            ex.extract(buf.view(), &mut out).expect("extract");
            black_box(&out);
        })
    });
    let mut group = c.benchmark_group("dwt_level3_approximation_125");
    let x: Vec<f64> = buf.row(0).to_vec();
    for name in &cfg.wavelets {
        let mut plan =
            DwtPlan::new(125, Wavelet::by_name(name).expect("wavelet"), 3).expect("plan");
        group.bench_function(name.as_str(), |b| {
            b.iter(|| black_box(plan.approximation(black_box(&x)).expect("dwt")[0]))
        });
    }
    group.finish();
    // The causal filters of `[signal]` over one window's samples (125 frames × 2 channels):
    // a 4th-order Butterworth band-pass (4 sections) and 50/100/150 Hz notches.
    let filters = myograsp::signal::FilterConfig {
        notch_hz: Some(50.0),
        bandpass_hz: Some([20.0, 200.0]),
        ..Default::default()
    };
    let mut state = filters
        .design(500.0)
        .expect("design")
        .expect("set")
        .state(2);
    let mut frames = raw.clone();
    c.bench_function("filter bandpass4 + 3 notches, 125 x 2 samples", |b| {
        b.iter(|| {
            frames.assign(&raw);
            for mut row in frames.rows_mut() {
                state.process(row.as_slice_mut().expect("row-major"));
            }
            black_box(&frames);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
