//! Shared by the integration tests: a small model trained on simulated sEMG, a
//! pseudo-terminal pair for serial tests, and reading golden JSON arrays. Each test crate
//! uses some of them.

use std::path::{Path, PathBuf};

use myograsp::config::Config;
use myograsp::emgsim::{simulate, SimConfig};
use myograsp::train::{train, GridConfig, TrainOptions};

/// Trains on 3 simulated trials per class at C = 8, γ = 2^−5 (3 folds) and saves the model
/// as `m.json` in `dir`.
#[allow(dead_code)]
pub fn quick_model(dir: &Path) -> PathBuf {
    quick_model_of(dir, "m.json", SimConfig::default()).0
}

/// [`quick_model`] on `sim`'s recording (its rate and channels; 3 trials per class), saved
/// as `name` in `dir`; the path and the model's window geometry.
#[allow(dead_code)]
pub fn quick_model_of(
    dir: &Path,
    name: &str,
    sim: SimConfig,
) -> (PathBuf, myograsp::signal::Windowing) {
    let data = simulate(&SimConfig {
        trials_per_class: 3,
        ..sim
    })
    .expect("simulated data");
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 3),
        ..Config::default()
    };
    let path = dir.join(name);
    let model = train(&data, &cfg, &TrainOptions::default()).expect("training on simulated data");
    model.save(&path).expect("saving the model");
    (path, model.windowing)
}

/// A pseudo-terminal pair for a child process to open as a serial port: the master, and the
/// slave's device path. The slave is let go (`pair()` holds it with an exclusive lock; the
/// terminal lives on while the master is open), and the master is not inherited by children,
/// so closing it here hangs up the link.
#[allow(dead_code)]
pub fn pty_pair() -> (serialport::TTYPort, String) {
    use serialport::SerialPort;
    let (master, slave) = serialport::TTYPort::pair().expect("pty pair");
    let name = slave.name().expect("slave name");
    drop(slave);
    {
        use std::os::fd::AsRawFd;
        let fd = master.as_raw_fd();
        // SAFETY: fcntl on a descriptor this test owns; no memory is passed.
        let ok = unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
        assert_eq!(ok, 0, "FD_CLOEXEC on the pty master");
    }
    (master, name)
}

/// A golden file's JSON array of numbers.
#[allow(dead_code)]
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The samples of a simulated 2-channel session (`trials_per_class` trials of each grasp,
/// back to back) as the f32 values a serial frame carries.
#[allow(dead_code)]
pub fn simulated_rows(trials_per_class: usize) -> Vec<[f32; 2]> {
    let data = simulate(&SimConfig {
        trials_per_class,
        ..Default::default()
    })
    .expect("simulated data");
    data.trials
        .iter()
        .flat_map(|t| {
            t.samples
                .rows()
                .into_iter()
                .map(|r| [r[0] as f32, r[1] as f32])
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Whether the real recordings at `path` (under `../shared/datasets`) are here. When they are
/// not, the test says what is missing and is skipped, except under `CI=true`, where missing
/// data is a failure.
#[allow(dead_code)]
pub fn real_data(path: &str) -> bool {
    present(
        Path::new(path).exists(),
        path,
        "a real-data test",
        "see datasets/README.md",
    )
}

/// Whether a test's prerequisite `what` is `here`; when it is not, the test says so and
/// skips (`kind` names the test, `how` where to get it), except under CI=true, where it
/// fails.
#[allow(dead_code)]
pub fn present(here: bool, what: &str, kind: &str, how: &str) -> bool {
    if here {
        return true;
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{what} is missing: under CI=true {kind} must run ({how})"
    );
    // Written past the test harness's capture, so that a skip is seen in a passing run.
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "skipped: {what} is missing ({kind}; under CI=true this fails)"
    );
    false
}

/// Proptest's configuration for a module of this test binary: `cases` cases (or
/// `PROPTEST_CASES`), its failures kept in `regressions` (its
/// `tests/<module>.proptest-regressions`) and replayed first. Proptest would look for them
/// beside a crate root, which these modules share.
#[allow(dead_code)]
pub fn proptest_config(regressions: &'static str, cases: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        failure_persistence: Some(Box::new(
            proptest::test_runner::FileFailurePersistence::Direct(regressions),
        )),
        ..proptest::test_runner::Config::default()
    }
}

/// An `[io]` section from TOML text (`"[io]\nchannels = [1]"`).
#[allow(dead_code)]
pub fn io_config(toml_text: &str) -> myograsp::io::IoConfig {
    #[derive(serde::Deserialize)]
    struct T {
        io: myograsp::io::IoConfig,
    }
    toml::from_str::<T>(toml_text).unwrap().io
}

/// One UCI DB1 subject (`female_1` …) from `../shared/datasets`, or `None` (the test skips,
/// see [`real_data`]) when the dataset is not there.
#[allow(dead_code)]
pub fn uci_subject(name: &str) -> Option<myograsp::io::Dataset> {
    const UCI: &str = "../shared/datasets/uci-semg-db1";
    if !real_data(UCI) {
        return None;
    }
    let data = myograsp::io::Dataset::load(Path::new(UCI), None).unwrap();
    Some(data.subject(name).unwrap())
}
