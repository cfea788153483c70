//! The host decoder, through the model crate's public interface with a model trained here:
//! live pushing equals whole windows to the bit (with a filter and adaptation), a clipped
//! window is flagged by both paths, and a version-1 model file reads as the same model.

use std::path::Path;

use myograsp::model::decoder::Flaw;
use myograsp::model::{Adaptation, Decoder, Model};

#[test]
fn pushed_samples_are_decided_as_their_windows_are_with_filter_and_adaptation() {
    let data = myograsp::emgsim::demo_dataset(2).unwrap();
    let mut cfg = myograsp::config::Config {
        grid: myograsp::train::GridConfig::point(3.0, -5.0, 2),
        ..Default::default()
    };
    cfg.signal.bandpass_hz = Some([20.0, 200.0]);
    let model = myograsp::train::train(&data, &cfg, &Default::default()).unwrap();
    let mut live = Decoder::plan_default(&model, Adaptation::Unsupervised).unwrap();
    let mut batch = Decoder::plan_default(&model, Adaptation::Unsupervised).unwrap();
    let mut filtered = data.clone();
    myograsp::signal::filter::apply(&mut filtered, &model.signal.filters()).unwrap();
    let mut n = 0;
    for (t, ft) in data.trials.iter().zip(&filtered.trials).take(12) {
        live.new_segment();
        let mut pushed = Vec::new();
        for frame in t.samples.rows() {
            let frame = frame.to_vec();
            if let Some(d) = live.push(&t.subject, &frame).unwrap() {
                pushed.push(d);
            }
        }
        let windows: Vec<_> = model.windowing.windows(ft.samples.view()).collect();
        assert_eq!(pushed.len(), windows.len(), "one decision per window");
        for (p, (_, w)) in pushed.iter().zip(windows) {
            let b = batch.decide_window(&t.subject, w).unwrap();
            assert_eq!(p.decision.map(|d| d.class), b.decision.map(|d| d.class));
            assert_eq!(
                p.decision.map(|d| d.confidence.to_bits()),
                b.decision.map(|d| d.confidence.to_bits()),
                "the same bits"
            );
            assert_eq!(p.grasp, b.grasp);
            n += 1;
        }
    }
    assert!(n >= 90, "{n} windows");
    let e = live
        .push(&data.trials[0].subject, &[0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame of 1 samples for 2 channels"), "{e}");
}

#[test]
fn a_clipped_window_is_flagged_by_both_paths() {
    let data = myograsp::emgsim::demo_dataset(2).unwrap();
    let cfg = myograsp::config::Config {
        grid: myograsp::train::GridConfig::point(3.0, -5.0, 2),
        ..Default::default()
    };
    let model = myograsp::train::train(&data, &cfg, &Default::default()).unwrap();
    let mut d = Decoder::plan_default(&model, Adaptation::None).unwrap();
    let t = &data.trials[0];
    let len = model.windowing.len;
    let clean = t.samples.slice(ndarray::s![..len, ..]).to_owned();
    let (_, clipped) = d.decide(&t.subject, clean.view()).unwrap();
    assert!(!clipped);
    assert_eq!(
        d.decide_window(&t.subject, clean.view())
            .unwrap()
            .conditioned
            .flaw,
        None
    );
    // Channel 0 held at its peak for a fifth of the window: a saturated amplifier.
    let mut sat = clean.clone();
    let peak = sat.column(0).iter().fold(0.0f64, |m, v| m.max(v.abs()));
    sat.slice_mut(ndarray::s![10..10 + len / 5, 0]).fill(peak);
    let (_, clipped) = d.decide(&t.subject, sat.view()).unwrap();
    assert!(clipped);
    let w = d.decide_window(&t.subject, sat.view()).unwrap();
    assert_eq!(w.conditioned.flaw, Some(Flaw::Clipped));
    assert_eq!(w.decision, None, "a stream does not decide it");
}

/// A version-1 file: the sections the model needs inside one `config` with every other.
fn as_version_1(m: &Model) -> serde_json::Value {
    let mut v = serde_json::to_value(m).unwrap();
    let o = v.as_object_mut().unwrap();
    let signal = o.remove("signal").unwrap();
    let features = o.remove("features").unwrap();
    let model = o.remove("preprocess").unwrap();
    let solver = o.remove("solver").unwrap();
    o.insert("version".into(), 1.into());
    o.insert(
        "config".into(),
        serde_json::json!({
            "io": {}, "signal": signal, "features": features, "model": model,
            "grid": {"preset": "libsvm", "eps": solver["eps"], "seed": solver["seed"]},
            "stream": {"majority_vote": 3}, "hand": {"labels": {}}
        }),
    );
    v
}

#[test]
fn a_version_1_file_reads_as_the_same_model() {
    let data = myograsp::emgsim::demo_dataset(3).unwrap();
    let cfg = myograsp::config::Config {
        grid: myograsp::train::GridConfig::point(3.0, -5.0, 2),
        ..Default::default()
    };
    let m = myograsp::train::train(&data, &cfg, &Default::default()).unwrap();
    let v1 = as_version_1(&m).to_string();
    let read = Model::from_json(&v1, Path::new("old.json")).unwrap();
    assert_eq!(read, m);
    let mut broken = as_version_1(&m);
    broken.as_object_mut().unwrap().remove("config");
    let e = Model::from_json(&broken.to_string(), Path::new("old.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("old.json") && e.contains("`config`"), "{e}");
}

/// A decoder spec adapts as the model's host decoder does: it tracks features unless the
/// model was refitted with labels, and a spec written before `track_features` existed
/// reads as tracking.
#[test]
fn a_spec_tracks_features_unless_the_model_was_refitted_with_labels() {
    use myograsp::model::adapt::{AdaptationKind, AdaptationRecord};
    use myograsp::model::{HandConfig, SmoothingConfig};
    let data = myograsp::emgsim::demo_dataset(2).unwrap();
    let cfg = myograsp::config::Config {
        grid: myograsp::train::GridConfig::point(3.0, -5.0, 2),
        ..Default::default()
    };
    let model = myograsp::train::train(&data, &cfg, &Default::default()).unwrap();
    let subject = model.calibrations[0].subject.clone();
    let spec = |m: &Model| {
        m.decoder_spec(
            Some(&subject),
            &HandConfig::default(),
            &SmoothingConfig::default(),
            true,
        )
        .unwrap()
    };
    assert!(spec(&model).track_features);
    let mut older = serde_json::to_value(spec(&model)).unwrap();
    older.as_object_mut().unwrap().remove("track_features");
    let older: myograsp_core::spec::DecoderSpec = serde_json::from_value(older).unwrap();
    assert!(older.track_features);
    let mut refitted = model.clone();
    refitted.adaptation = Some(AdaptationRecord {
        kind: AdaptationKind::Labelled,
        repetitions: 1,
        labelled_windows: 10,
        stored_accuracy_on_labelled: 0.5,
        kept_training_windows: 0,
        sessions: vec!["s.csv".into()],
    });
    assert!(!refitted.tracks_features_when_adapting());
    assert!(!spec(&refitted).track_features);
}
