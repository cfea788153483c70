//! Entry points for the fuzz targets (`fuzz/`, cargo-fuzz) and for their corpus replay in
//! the ordinary tests (`tests/fuzz_corpus.rs`): every parser of outside bytes, given any
//! bytes. Each returns normally for every input (an `Err` is a correct answer to bad bytes)
//! and panics only when an invariant the parser promises is broken, so that the fuzzer
//! reports it: a decoded frame of the wrong width, a command that does not survive its own
//! encoding, a loaded model or configuration that its own checks would reject.

use std::path::Path;

/// The parsers, by the fuzz target's name.
pub const TARGETS: [&str; 11] = [
    "mat",
    "csv",
    "edf",
    "frame",
    "protocol",
    "model",
    "config",
    "grasps",
    "cues",
    "decisions",
    "filters",
];

/// Runs the target `name` on `bytes`. Unknown names return `false`.
pub fn run(name: &str, bytes: &[u8]) -> bool {
    match name {
        "mat" => mat(bytes),
        "csv" => csv(bytes),
        "edf" => edf(bytes),
        "frame" => frame(bytes),
        "protocol" => protocol(bytes),
        "model" => model(bytes),
        "config" => config(bytes),
        "grasps" => grasps(bytes),
        "cues" => cues(bytes),
        "decisions" => decisions(bytes),
        "filters" => filters(bytes),
        _ => return false,
    }
    true
}

/// The MATLAB v5 reader: arrays it returns have the element count their shape says.
pub fn mat(bytes: &[u8]) {
    if let Ok((arrays, _names)) = crate::io::mat::parse_mat(bytes, Path::new("fuzz.mat")) {
        for a in &arrays {
            if let Some((r, c)) = a.shape2() {
                for row in 0..r.min(4) {
                    for col in 0..c.min(4) {
                        let _ = a.at(row, col);
                    }
                }
            }
        }
    }
}

/// The CSV recording reader, sample by sample until the end or the first error.
pub fn csv(bytes: &[u8]) {
    let path = Path::new("fuzz.csv");
    let Ok(mut r) = crate::io::csv_recording::CsvRecordingReader::new(bytes, path) else {
        return;
    };
    let channels = r.channel_names().len();
    while let Ok(Some(s)) = r.next_sample() {
        assert_eq!(s.values.len(), channels, "a sample of the wrong width");
        assert!(
            s.values.iter().all(|v| v.is_finite()),
            "a non-finite sample from the strict reader"
        );
    }
}

/// The EDF+/BDF+ reader (which reads files: the bytes go through a temporary file, named
/// `.edf` or `.bdf` by the first byte). Trials it returns have the dataset's channel count
/// and at least one sample.
pub fn edf(bytes: &[u8]) {
    let ext = if bytes.first().is_some_and(|b| b % 2 == 1) {
        "bdf"
    } else {
        "edf"
    };
    let path = std::env::temp_dir().join(format!(
        "myograsp-fuzz-{}-{:?}.{ext}",
        std::process::id(),
        std::thread::current().id()
    ));
    if std::fs::write(&path, bytes).is_err() {
        return;
    }
    if let Ok(d) = crate::io::edf::load(&path, None, &crate::io::IoConfig::default()) {
        for t in &d.trials {
            assert_eq!(t.samples.ncols(), d.channels, "a trial of the wrong width");
            assert!(t.samples.nrows() > 0, "an empty trial");
        }
    }
    let _ = std::fs::remove_file(&path);
}

/// Values by their bits (a NaN equals itself).
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The serial EMG frame decoder, fed in two pieces (a split anywhere must not matter).
pub fn frame(bytes: &[u8]) {
    let split = bytes.first().map_or(0, |&b| b as usize % (bytes.len() + 1));
    let mut whole = Vec::new();
    let mut d = crate::stream::frame::FrameDecoder::new(2);
    d.push(
        bytes,
        |crate::stream::frame::Decoded::Frame { counter, values }| {
            assert_eq!(values.len(), 2);
            whole.push((counter, bits(values)));
        },
    );
    let mut pieces = Vec::new();
    let mut d2 = crate::stream::frame::FrameDecoder::new(2);
    for part in [&bytes[..split], &bytes[split..]] {
        d2.push(
            part,
            |crate::stream::frame::Decoded::Frame { counter, values }| {
                pieces.push((counter, bits(values)))
            },
        );
    }
    assert_eq!(
        whole, pieces,
        "the frames depend on how the bytes were split"
    );
}

/// The hand protocol: line splitting, then parsing; an accepted command encodes to a line
/// that parses back to the same command.
pub fn protocol(bytes: &[u8]) {
    use crate::hand::protocol::{parse, Line, LineSplitter, Reply};
    let mut lines = Vec::new();
    LineSplitter::default().push(bytes, &mut lines);
    for l in lines {
        if let Line::Text(t) = l {
            if t.len() > crate::hand::protocol::MAX_LINE + 1 {
                panic!("a line longer than the limit got through");
            }
            if let Ok(cmd) = parse(&t) {
                let again = parse(cmd.encode().as_bytes());
                assert_eq!(
                    again.as_ref(),
                    Ok(&cmd),
                    "`{}` does not round-trip",
                    cmd.encode()
                );
            }
            if let Ok(s) = std::str::from_utf8(&t) {
                let _ = Reply::parse(s);
            }
        }
    }
}

/// The model-file loader: a model it accepts passes its own validation again.
pub fn model(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    if let Ok(m) = crate::model::Model::from_json(text, Path::new("fuzz.json")) {
        m.validate()
            .expect("a loaded model fails its own validation");
    }
}

/// The TOML configuration loader.
pub fn config(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let _ = crate::config::Config::parse(text, Path::new("fuzz.toml"));
}

/// The grasp-library loader (TOML).
pub fn grasps(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let _ = crate::control::GraspLibrary::from_toml(text, "fuzz.toml");
}

/// The recording protocol (`record --protocol`): a protocol that passes its checks
/// schedules a bounded session whose phases are each as long as the protocol says.
pub fn cues(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let Ok(p) = toml::from_str::<crate::record::Protocol>(text) else {
        return;
    };
    if p.check().is_ok() {
        let phases = p.schedule();
        assert!(phases.len() <= 2 * 10_000 + 40, "{} phases", phases.len());
        assert!(phases.iter().all(|ph| ph.samples > 0));
    }
}

/// A stream's decisions file, as `plot --decisions` reads it: what it returns is in
/// increasing sample order.
pub fn decisions(bytes: &[u8]) {
    if let Ok(d) = crate::stream::record::read_decisions(bytes, Path::new("fuzz.jsonl")) {
        assert!(
            d.windows(2).all(|w| w[0].end_sample < w[1].end_sample),
            "decisions out of order"
        );
    }
}

/// The filters of a `[signal]` section: whatever a checked configuration designs runs on
/// a signal without panicking, and a finite input gives a finite output.
pub fn filters(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let Ok(cfg) = crate::config::Config::parse(text, Path::new("fuzz.toml")) else {
        return;
    };
    let fs = cfg.signal.fs_hz.unwrap_or(500.0);
    let Ok(Some(design)) = cfg.signal.filters().design(fs) else {
        return;
    };
    let mut state = design.state(2);
    let mut frame = [0.0f64; 2];
    for i in 0..256 {
        frame = [(i as f64 * 0.37).sin(), if i == 0 { 1.0 } else { 0.0 }];
        state.process(&mut frame);
    }
    assert!(
        frame.iter().all(|v| v.is_finite()),
        "a filter diverged: {frame:?}"
    );
}
