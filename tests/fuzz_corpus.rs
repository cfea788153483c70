//! Replays the fuzz corpus as ordinary tests: every file under `fuzz/seeds/<target>/` (the
//! seed corpus, written by `write_seed_corpus`), `fuzz/regressions/<target>/` (inputs that
//! once crashed a target; both committed) and the corpus a local fuzzing run grew, not
//! committed (`fuzz/corpus/<target>/` from cargo-fuzz, `fuzz/afl/out/<target>/default/queue/`
//! from AFL++)
//! goes through the same entry point the fuzzer calls (`myograsp::fuzzing`). A crash found
//! by `scripts/fuzz.sh` is copied into `fuzz/regressions/` and stays a test.

use std::path::{Path, PathBuf};

use myograsp::fuzzing::{run, TARGETS};

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

#[test]
fn every_corpus_input_is_handled_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    for t in TARGETS {
        let mut n = 0;
        let dirs = ["seeds", "corpus", "regressions"]
            .map(|kind| root.join(kind).join(t))
            .into_iter()
            .chain([root.join("afl/out").join(t).join("default/queue")]);
        for dir in dirs {
            for f in files(&dir) {
                let bytes = std::fs::read(&f).unwrap();
                let r = std::panic::catch_unwind(|| run(t, &bytes));
                assert!(matches!(r, Ok(true)), "{t}: {} panicked", f.display());
                n += 1;
            }
        }
        assert!(n >= 3, "target {t}: only {n} corpus inputs");
    }
}

/// Writes the seed corpus (`cargo test --profile checked --test integration fuzz_corpus -- --ignored`): small
/// valid inputs of every format, made by myograsp's own writers, plus a few broken ones.
#[test]
#[ignore = "writes fuzz/seeds; run by hand when a format changes"]
fn write_seed_corpus() {
    use myograsp::io::mat::{write_mat, MatArray};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds");
    let put = |t: &str, name: &str, bytes: &[u8]| {
        let d = root.join(t);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), bytes).unwrap();
    };
    // MAT: a UCI-like file (two channels of two grasps, 3 trials × 20 samples), cut copies.
    let arrays: Vec<MatArray> = ["cyl_ch1", "cyl_ch2", "tip_ch1", "tip_ch2"]
        .iter()
        .enumerate()
        .map(|(k, n)| MatArray {
            name: n.to_string(),
            dims: vec![3, 20],
            data: (0..60)
                .map(|i| ((i * 7 + k * 13) % 17) as f64 / 17.0 - 0.5)
                .collect(),
        })
        .collect();
    let mat = write_mat(&arrays);
    put("mat", "uci_like.mat", &mat);
    put("mat", "cut_header.mat", &mat[..100.min(mat.len())]);
    put("mat", "cut_array.mat", &mat[..mat.len() / 2]);
    put("mat", "one_array.mat", &write_mat(&arrays[..1]));

    // CSV: a simulated recording, a short one by hand, broken ones.
    let data = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 1,
        trial_s: 0.1,
        ..Default::default()
    })
    .unwrap();
    let mut csv = Vec::new();
    let names: Vec<String> = (1..=data.channels).map(|c| format!("ch{c}")).collect();
    myograsp::io::csv_recording::write_recording(
        &mut csv,
        data.fs,
        "sim01",
        &names,
        &data.trials[..2],
    )
    .unwrap();
    put("csv", "simulated.csv", &csv);
    put("csv", "cut.csv", &csv[..csv.len() / 3]);

    // EDF: the pyedflib fixtures (tests/fixtures/gen_edf.py), whole and cut.
    let edf = std::fs::read("tests/fixtures/edf/session.edf").unwrap();
    put("edf", "session.edf", &edf);
    put(
        "edf",
        "session_bdf",
        &std::fs::read("tests/fixtures/edf/session.bdf").unwrap(),
    );
    put("edf", "cut.edf", &edf[..2000]);
    put(
        "csv",
        "by_hand.csv",
        b"# myograsp recording v1\n# fs_hz: 500\nch1,ch2,label,trial\n0.1,0.2,cyl,0\n0.3,-0.1,cyl,0\n",
    );
    put(
        "csv",
        "nan.csv",
        b"# fs_hz: 500\nch1,ch2,label\n0.1,nan,cyl\n",
    );
    put(
        "csv",
        "ragged.csv",
        b"# fs_hz: 500\nch1,ch2,label\n0.1,cyl\n1,2,3,4\n",
    );

    // Frames: a clean run, a cut frame, garbage and a bad checksum.
    let mut frames = Vec::new();
    for i in 0..6u16 {
        myograsp::stream::frame::encode(i, &[i as f32 * 0.1, -0.2], &mut frames);
    }
    put("frame", "six.bin", &frames);
    let mut broken = vec![0x00, 0xA5, 0x13];
    broken.extend_from_slice(&frames[..frames.len() / 2 + 3]);
    broken.extend_from_slice(&frames[5..]);
    put("frame", "broken.bin", &broken);
    let mut nan = Vec::new();
    myograsp::stream::frame::encode(9, &[f32::NAN, 1.0], &mut nan);
    put("frame", "nan.bin", &nan);

    // Protocol: every command once, answers, garbage.
    put(
        "protocol",
        "commands.txt",
        b">>HPGBZ\r\n>>HGpowerZ\n>>HTd100,200,300Z\n>>HTe1,2,3,4Z\n>>HFd2.5Z\n>>HQZ\n>>HQaZ\n>>HEZ\n>>HCOF\n>>HCaF\n>>HCON\n>>HCbN\n>>HCRT\n>>HCRE\n>>HCcR\n?\n",
    );
    put(
        "protocol",
        "answers.txt",
        b"<<OK >>HGpowerZ\n<<ST t=1 grasp=power\n<<ERR no\n",
    );
    put(
        "protocol",
        "garbage.txt",
        b">>HG\xffZ\n>>HT\n>>HFd-1Z\n>>HTd9999,1,1Z\n\x00\x01\n",
    );

    // Model: a small model (Hudgins features, no reduction, one grid point).
    let cfg = myograsp::config::Config::parse(
        "[features]\nset = \"hudgins\"\n[model]\nreduction = \"none\"\n[grid]\npreset = \"custom\"\nlog2_c = [3.0]\nlog2_gamma = [-3.0]\nfolds = 2\neval_folds = 2\n",
        Path::new("seed.toml"),
    )
    .unwrap();
    let train_data = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 2,
        ..Default::default()
    })
    .unwrap();
    let model = myograsp::train::train(&train_data, &cfg, &Default::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.json");
    model.save(&p).unwrap();
    let json = std::fs::read(&p).unwrap();
    put("model", "small.json", &json);
    put("model", "cut.json", &json[..json.len() / 2]);
    put(
        "model",
        "wrong_version.json",
        &String::from_utf8_lossy(&json)
            .replacen("\"version\":1", "\"version\":9", 1)
            .into_bytes(),
    );

    // Configurations and the grasp library: the shipped files, and broken ones.
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/configs");
    for f in ["paper.toml", "recommended.toml", "recommended-500ms.toml"] {
        put("config", f, &std::fs::read(docs.join(f)).unwrap());
    }
    put("config", "unknown_key.toml", b"[grid]\nbogus = 1\n");
    put(
        "grasps",
        "grasps.toml",
        &std::fs::read(docs.join("grasps.toml")).unwrap(),
    );
    put(
        "grasps",
        "bad_finger.toml",
        b"[[grasps]]\nname = \"x\"\n[grasps.fingers]\nz = { curl_deg = 10.0 }\n",
    );
    put(
        "grasps",
        "too_curled.toml",
        b"[[grasps]]\nname = \"x\"\n[grasps.fingers]\na = { curl_deg = 80.0 }\n",
    );
}
