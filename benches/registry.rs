//! Each registry feature alone (LibEMG's 50 and EEG band power) on one conditioned 125-sample
//! channel (250 ms at 500 Hz; a real UCI DB1 window when ../shared is present): the time per
//! feature per channel, including the work it shares with others when computed together
//! (differences, the FFT, the DWT), so each figure is the feature's cost on its own.
//!
//! `cargo bench --bench registry`; `-- MAV` for one.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

mod common;
use myograsp::features::registry::{LibemgParams, RegistryFeatures, EEG_FEATURES, LIBEMG_FEATURES};

/// Channel 1 of a raw 125-sample window, conditioned by `cal`.
fn channel_1(raw: &ndarray::Array2<f64>, cal: &myograsp::signal::Calibration) -> Vec<f64> {
    let mut buf = cal.buffer(125);
    cal.condition(raw.view(), buf.view_mut())
        .expect("condition");
    buf.row(0).to_vec()
}

/// The registry planned for the one feature `name` on 125-sample windows of `channels`.
fn one_feature(name: &str, channels: usize) -> RegistryFeatures {
    RegistryFeatures::new(
        "libemg",
        &[name.to_string()],
        &LibemgParams::default(),
        500.0,
        125,
        channels,
    )
    .expect("plan")
}

fn bench(c: &mut Criterion) {
    let (raw, cal, _) = common::window();
    let x = channel_1(&raw, &cal);
    let mut group = c.benchmark_group("registry feature, 125 samples x 1 channel");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(30);
    for name in LIBEMG_FEATURES.iter().chain(EEG_FEATURES.iter()) {
        // The phasor features compare channel pairs: timed on two channels, per channel.
        let channels = if name.ends_with("PHASOR") { 2 } else { 1 };
        let data: Vec<f64> = (0..channels).flat_map(|_| x.iter().copied()).collect();
        let mut ex = one_feature(name, channels);
        let mut out = vec![0.0; ex.len()];
        group.bench_function(*name, |b| {
            b.iter(|| {
                ex.extract_rows(black_box(&data), &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
    // Groups computed together share their work: the time per feature per channel is the
    // group's time over its feature count.
    let mut groups = c.benchmark_group("registry group, 125 samples x 1 channel");
    groups
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(30);
    for g in ["HTD", "TDPSD", "LS4", "TDAR", "MSWT", "EEG"] {
        let names: Vec<String> = myograsp::features::registry::group(g)
            .expect("group")
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut ex =
            RegistryFeatures::new("libemg", &names, &LibemgParams::default(), 500.0, 125, 1)
                .expect("plan");
        let mut out = vec![0.0; ex.len()];
        groups.bench_function(format!("{g} ({} features)", names.len()), |b| {
            b.iter(|| {
                ex.extract_rows(black_box(&x), &mut out);
                black_box(&out);
            })
        });
    }
    groups.finish();
    // Features that branch on the data, on 460 different windows in turn (channel 1): the
    // time per window a stream sees, where the CPU cannot learn one window's branches.
    let (raw, cal, _) = common::windows(460);
    let stream: Vec<Vec<f64>> = raw.iter().map(|w| channel_1(w, &cal)).collect();
    let mut distinct = c.benchmark_group("registry feature, 460 different windows in turn");
    distinct
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(30);
    for name in ["SAMPEN", "MDF", "FUZZYEN"] {
        let mut ex = one_feature(name, 1);
        let mut out = vec![0.0; ex.len()];
        let mut next = 0usize;
        distinct.bench_function(name, |b| {
            b.iter(|| {
                ex.extract_rows(black_box(&stream[next]), &mut out);
                next = (next + 1) % stream.len();
                black_box(&out);
            })
        });
    }
    distinct.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
