//! The core on a microcontroller: `embedded/` (a Cortex-M4F firmware) is built with one UCI
//! subject's decoder spec and five of its trials embedded, boots in QEMU's MPS2 AN386, and
//! prints every decision; they must be the host's decisions on the same samples. It also
//! reports what the firmware used: flash, heap, stack, and instructions per decision.

mod common;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use myograsp::config::Config;
use myograsp::io::Dataset;
use myograsp::model::{HandConfig, SmoothingConfig};
use myograsp::train::{train, GridConfig, TrainOptions};
use myograsp_core::spec::DecoderSpec;

const FEMALE_1: &str = "../shared/datasets/uci-semg-db1/female_1.mat";
const QEMU: &str = "qemu-system-arm";

/// One decision: trial, window, class (`None`: refused), confidence bits, grasp.
type Decided = (u32, u32, Option<(usize, u64)>, usize);

/// Whether `program` runs; under CI=true it must.
fn tool(program: &str, arg: &str) -> bool {
    let ok = Command::new(program)
        .arg(arg)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    common::present(
        ok,
        &format!("`{program}`"),
        "the firmware test",
        ".ci/run installs it",
    )
}

/// Sizes of an ELF32 file's allocated sections: (flash, RAM), flash being what the image
/// loads (code, read-only data, initial values of .data) and RAM what it occupies at run
/// time besides the heap and stack (.data, .bss).
fn elf_sizes(elf: &[u8]) -> (u64, u64) {
    let u16_at = |o: usize| u16::from_le_bytes([elf[o], elf[o + 1]]) as usize;
    let u32_at = |o: usize| u32::from_le_bytes(elf[o..o + 4].try_into().unwrap()) as u64;
    assert_eq!(&elf[..5], b"\x7fELF\x01", "a 32-bit ELF");
    let (shoff, shentsize, shnum) = (u32_at(0x20) as usize, u16_at(0x2e), u16_at(0x30));
    let (mut flash, mut ram) = (0, 0);
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let (kind, flags, addr, size) =
            (u32_at(h + 4), u32_at(h + 8), u32_at(h + 12), u32_at(h + 20));
        if flags & 0x2 == 0 || size == 0 {
            continue; // not SHF_ALLOC
        }
        let in_ram = addr >= 0x2000_0000;
        match (kind, in_ram) {
            (8, _) => ram += size, // NOBITS: .bss, .uninit
            (_, true) => (flash, ram) = (flash + size, ram + size), // .data: loaded, then lives in RAM
            (_, false) => flash += size,
        }
    }
    (flash, ram)
}

/// Builds the firmware with `spec` and `trials` embedded, runs it in QEMU and returns its
/// decisions and its report lines (`name value`).
fn run_firmware(
    dir: &Path,
    spec: &DecoderSpec,
    samples: &[u8],
) -> (
    Vec<Decided>,
    std::collections::HashMap<String, u64>,
    (u64, u64),
) {
    let spec_path = dir.join("spec.json");
    std::fs::write(&spec_path, serde_json::to_vec(spec).unwrap()).unwrap();
    let samples_path = dir.join("samples.bin");
    std::fs::write(&samples_path, samples).unwrap();
    let embedded = Path::new(env!("CARGO_MANIFEST_DIR")).join("embedded");
    let build = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet"])
        .current_dir(&embedded)
        .env("MYOGRASP_SPEC", &spec_path)
        .env("MYOGRASP_SAMPLES", &samples_path)
        .status()
        .expect("cargo build of embedded/");
    assert!(build.success(), "the firmware builds");
    let elf = embedded.join("target/thumbv7em-none-eabihf/release/myograsp-embedded");
    let sizes = elf_sizes(&std::fs::read(&elf).unwrap());
    let mut child = Command::new(QEMU)
        .args([
            "-cpu",
            "cortex-m4",
            "-machine",
            "mps2-an386",
            "-nographic",
            "-monitor",
            "none",
            "-serial",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
            "-icount",
            "shift=0",
            "-kernel",
        ])
        .arg(&elf)
        .stdout(Stdio::piped())
        .spawn()
        .expect("qemu-system-arm");
    let mut out = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).unwrap();
        s
    });
    let deadline = Instant::now() + Duration::from_secs(600);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the firmware did not finish within 600 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let text = reader.join().unwrap();
    assert!(status.success(), "the firmware exits cleanly:\n{text}");
    let mut decided = Vec::new();
    let mut report = std::collections::HashMap::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.as_slice() {
            ["d", trial, window, class, conf, grasp, ticks] => {
                let decision = (*class != "-").then(|| {
                    (
                        class.parse().unwrap(),
                        u64::from_str_radix(conf, 16).unwrap(),
                    )
                });
                decided.push((
                    trial.parse().unwrap(),
                    window.parse().unwrap(),
                    decision,
                    grasp.parse().unwrap(),
                ));
                let t: u64 = ticks.parse().unwrap();
                let e = report.entry("max_ticks".to_string()).or_insert(0);
                *e = (*e).max(t);
                *report.entry("sum_ticks".to_string()).or_insert(0) += t;
            }
            [name, value] => {
                report.insert(name.to_string(), value.parse().unwrap());
            }
            ["step_ticks", steps @ ..] => {
                for pair in steps.chunks(2) {
                    report.insert(format!("{}_ticks", pair[0]), pair[1].parse().unwrap());
                }
            }
            _ => panic!("unexpected firmware output: {line}"),
        }
    }
    (decided, report, sizes)
}

/// The host's decisions on the same trials through the same spec.
fn host_decisions(spec: &DecoderSpec, trials: &[&myograsp::io::Trial]) -> Vec<Decided> {
    let (mut decoder, cal) = spec.decoder().unwrap();
    let mut out = Vec::new();
    for (i, t) in trials.iter().enumerate() {
        decoder.new_segment();
        let mut w = 0;
        for frame in t.samples.rows() {
            if let Some(d) = decoder.push(&cal, &frame.to_vec()).unwrap() {
                let decision = d.decision.map(|c| (c.class, c.confidence.to_bits()));
                out.push((i as u32, w, decision, d.grasp.index()));
                w += 1;
            }
        }
    }
    out
}

fn samples_file(trials: &[&myograsp::io::Trial]) -> Vec<u8> {
    let mut b = (trials.len() as u32).to_le_bytes().to_vec();
    for t in trials {
        b.extend((t.samples.nrows() as u32).to_le_bytes());
        for v in t.samples.iter() {
            b.extend(v.to_le_bytes());
        }
    }
    b
}

fn accuracy(d: &[Decided], trials: &[&myograsp::io::Trial], classes: &[String]) -> f64 {
    let right = d
        .iter()
        .filter(|(t, _, c, _)| {
            let label = &trials[*t as usize].label;
            c.is_some_and(|(c, _)| &classes[c] == label)
        })
        .count();
    right as f64 / d.len() as f64
}

/// Trains `cfg` on FEMALE_1, runs one trial of each of five classes through the firmware
/// and the host, checks they decide alike, and prints what the firmware used.
fn firmware_decides_as_the_host(what: &str, cfg: Config) {
    if !common::real_data(FEMALE_1) || !tool(QEMU, "--version") {
        return;
    }
    let data = Dataset::load(Path::new(FEMALE_1), None).unwrap();
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 2),
        ..cfg
    };
    let model = train(&data, &cfg, &TrainOptions::default()).unwrap();
    let spec = model
        .decoder_spec(
            None,
            &HandConfig::default(),
            &SmoothingConfig::default(),
            false,
        )
        .unwrap();
    // One trial of each of five classes (the recording holds 30 of each, in class order).
    let trials: Vec<_> = data.trials.iter().step_by(30).take(5).collect();
    let host = host_decisions(&spec, &trials);
    assert!(host.len() >= 100, "{} windows", host.len());
    let dir = tempfile::tempdir().unwrap();
    let samples = samples_file(&trials);
    let (mcu, report, (flash, ram)) = run_firmware(dir.path(), &spec, &samples);
    assert_eq!(mcu.len(), host.len(), "a decision per window, none lost");
    let same_class = mcu
        .iter()
        .zip(&host)
        .filter(|(m, h)| m.0 == h.0 && m.1 == h.1 && m.2.map(|c| c.0) == h.2.map(|c| c.0))
        .count();
    let same_bits = mcu.iter().zip(&host).filter(|(m, h)| m == h).count();
    assert!(
        same_class as f64 >= 0.995 * host.len() as f64,
        "{same_class} of {} windows decided alike",
        host.len()
    );
    let (acc_mcu, acc_host) = (
        accuracy(&mcu, &trials, &spec.classes),
        accuracy(&host, &trials, &spec.classes),
    );
    assert!(
        (acc_mcu - acc_host).abs() <= 0.001,
        "{acc_mcu} vs {acc_host}"
    );
    let per_tick = 1e6 / report["ticks_per_1m_instructions"] as f64;
    // What build.rs puts in flash for the model: an SVM's compiled arrays (read in place)
    // and the spec; an LDA's spec alone (it is compiled onto the heap).
    let (model_flash, size) = match spec.classifier.svm() {
        Some(svm) => {
            let compiled = svm.compile_in(
                myograsp_core::isa::Isa::PORTABLE,
                myograsp_core::math::Precision::Single,
            );
            (
                4 * (compiled.blocked().values().len()
                    + compiled.sums().index().len()
                    + compiled.sums().coef32().len())
                    + std::mem::size_of_val(compiled.sums().machines())
                    + report["spec_bytes"] as usize,
                format!(
                    "{} support vectors × {}",
                    svm.support_vectors.len() / svm.dim.max(1),
                    svm.dim
                ),
            )
        }
        None => (
            report["spec_bytes"] as usize,
            format!("LDA, {} classes", spec.classes.len()),
        ),
    };
    let model_heap = report["heap_decoder_bytes"];
    let working = report["heap_peak_bytes"] - model_heap
        + report["stack_bytes"]
        + (ram - report["heap_bytes"]);
    let _ = writeln!(
        std::io::stderr(),
        "firmware, {what} ({size}): {} windows, {same_class} same class, \
         {same_bits} same to the bit; accuracy {:.1} % (host {:.1} %); instructions per \
         decision mean {:.0}, max {:.0}; flash {flash} B, of it the model {model_flash} B (the \
         spec {} B) and the test samples {} B; RAM: the decoder {model_heap} B (heap), \
         besides it {working} B (heap \
         {} B more at peak, stack {} B, statics {} B); one window's steps: conditioning \
         {:.0}, features {:.0}, classifier {:.0} instructions",
        host.len(),
        100.0 * acc_mcu,
        100.0 * acc_host,
        report["sum_ticks"] as f64 * per_tick / mcu.len() as f64,
        report["max_ticks"] as f64 * per_tick,
        report["spec_bytes"],
        samples.len(),
        report["heap_peak_bytes"] - model_heap,
        report["stack_bytes"],
        ram - report["heap_bytes"],
        report["conditioning_ticks"] as f64 * per_tick,
        report["features_ticks"] as f64 * per_tick,
        report["classifier_ticks"] as f64 * per_tick,
    );
}

#[test]
fn the_firmware_decides_uci_windows_as_the_host_does() {
    firmware_decides_as_the_host("paper features", Config::default());
}

/// The same with Hudgins' time-domain set (a smaller front end), for docs/embedded.md.
#[test]
#[ignore = "a second firmware build; figures for docs/embedded.md (cargo test -- --ignored)"]
fn the_firmware_decides_as_the_host_with_a_compact_model() {
    let mut cfg = Config::default();
    cfg.features.set = myograsp::features::FeatureSet::Hudgins;
    cfg.model.reduction = myograsp::model::pca::ReductionKind::None;
    firmware_decides_as_the_host("Hudgins features, no PCA", cfg);
}

/// The same with an LDA on Hudgins' set (docs/configs' LDA back end): the firmware takes the
/// spec whole and compiles the LDA onto its heap.
#[test]
#[ignore = "a third firmware build; figures for docs/embedded.md (cargo test -- --ignored)"]
fn the_firmware_decides_as_the_host_with_an_lda() {
    let mut cfg = Config::default();
    cfg.features.set = myograsp::features::FeatureSet::Hudgins;
    cfg.model.reduction = myograsp::model::pca::ReductionKind::None;
    cfg.classifier.kind = myograsp::model::ClassifierKind::Lda;
    firmware_decides_as_the_host("Hudgins features, LDA", cfg);
}

#[test]
fn export_decoder_writes_a_spec_that_decides_as_the_model_does() {
    let dir = tempfile::tempdir().unwrap();
    let model_path = common::quick_model(dir.path());
    let out = dir.path().join("spec.json");
    let bin = env!("CARGO_BIN_EXE_myograsp");
    let run = |args: &[&std::ffi::OsStr]| Command::new(bin).args(args).output().unwrap();
    let o = run(&[
        "export-decoder".as_ref(),
        "--model".as_ref(),
        model_path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let spec: DecoderSpec = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    // The spec's decoder and the model's decoder decide every window alike, to the bit.
    let model = myograsp::model::Model::load(&model_path).unwrap();
    let data = myograsp::emgsim::simulate(&myograsp::emgsim::SimConfig {
        trials_per_class: 2,
        ..Default::default()
    })
    .unwrap();
    let (mut core, cal) = spec.decoder().unwrap();
    let mut host =
        myograsp::model::Decoder::plan_default(&model, myograsp::model::Adaptation::None).unwrap();
    let mut n = 0;
    for t in &data.trials {
        for (_, w) in model.windowing.windows(t.samples.view()) {
            let a = core.decide_window(&cal, w).unwrap();
            let b = host.decide_window(&t.subject, w).unwrap();
            assert_eq!(a, b);
            n += 1;
        }
    }
    assert!(n >= 96, "{n} windows");
    let o = run(&[
        "export-decoder".as_ref(),
        "--model".as_ref(),
        model_path.as_os_str(),
        "--subject".as_ref(),
        "nobody".as_ref(),
        "--out".as_ref(),
        dir.path().join("x.json").as_os_str(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--subject") && err.contains("nobody"), "{err}");
}
