//! Training reports its progress through the `Progress` trait (the CLI draws the bar): every
//! phase begins, advances to its total and ends, in order.

use std::sync::{Arc, Mutex};

use myograsp::config::Config;
use myograsp::emgsim::{simulate, SimConfig};
use myograsp::train::{train, GridConfig, Progress, ProgressSink, TrainOptions};

#[derive(Default)]
struct Log(Mutex<Vec<String>>);

impl Progress for Log {
    fn begin(&self, what: &str, total: u64, unit: &str) {
        self.0
            .lock()
            .unwrap()
            .push(format!("begin {what} {total} {unit}"));
    }
    fn update(&self, done: u64, _note: Option<String>) {
        self.0.lock().unwrap().push(format!("update {done}"));
    }
    fn end(&self) {
        self.0.lock().unwrap().push("end".into());
    }
}

#[test]
fn every_phase_begins_advances_and_ends() {
    let data = simulate(&SimConfig {
        trials_per_class: 3,
        ..Default::default()
    })
    .unwrap();
    let cfg = Config {
        grid: GridConfig::point(3.0, -5.0, 3),
        ..Config::default()
    };
    let log = Arc::new(Log::default());
    let opts = TrainOptions {
        progress: ProgressSink::to(log.clone()),
        ..TrainOptions::default()
    };
    train(&data, &cfg, &opts).unwrap();
    // A point × 3 folds, then the 3-fold evaluation at the chosen point: each phase
    // begins with its total, advances to it, and ends before the next begins.
    let events = log.0.lock().unwrap().clone();
    assert_eq!(
        events.join("; "),
        "begin grid search 3 point×folds; update 1; update 2; update 3; end; \
         begin cross-validation 3 folds; update 1; update 2; update 3; end"
    );
}
