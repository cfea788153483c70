//! `myograsp record`'s screen in a real terminal (a tmux pane, captured as text): it waits
//! for Enter while showing live levels, then shows elapsed and remaining time and the phase,
//! redoes the last repetition on `r` + Enter, and reports a gap when it happens with the
//! phase number the status line shows; `p` + Enter pauses and Enter resumes.

use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use myograsp::stream::frame::encode;

use crate::common;

const BIN: &str = env!("CARGO_BIN_EXE_myograsp");

/// 2 repetitions × 2 cues × (1 s rest + 0.5 s hold) at 500 Hz: 8 phases, 6 s.
const PROTOCOL: &str = r#"
fs_hz = 500.0
channels = 2
subject = "w02"
repetitions = 2
contraction_s = 0.5
rest_s = 1.0
countdown_s = 1

[[cues]]
label = "cyl"
prompt = "power grip"

[[cues]]
label = "tip"
prompt = "tip pinch"
"#;

struct Tmux {
    socket: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let o = Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    fn screen(&self) -> String {
        self.run(&["capture-pane", "-p", "-t", "rec", "-S", "-200"])
    }

    /// Waits until the pane shows `what` (or fails with what it shows).
    fn wait_for(&self, what: &str, seconds: u64) -> String {
        let deadline = Instant::now() + Duration::from_secs(seconds);
        loop {
            let s = self.screen();
            if s.contains(what) {
                return s;
            }
            assert!(Instant::now() < deadline, "no `{what}` on the screen:\n{s}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Tmux {
    /// Waits until the status line (the pane's last non-empty line) shows `what`.
    fn wait_for_status(&self, what: &str, seconds: u64) {
        let deadline = Instant::now() + Duration::from_secs(seconds);
        loop {
            let s = self.screen();
            let status = s.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
            if status.contains(what) {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "no `{what}` on the status line:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .arg("kill-server")
            .output();
    }
}

#[test]
fn the_record_screen_waits_for_enter_shows_levels_and_time_redoes_and_reports_gaps() {
    let here = Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !common::present(
        here,
        "tmux",
        "the record screen test",
        "apt-get install tmux",
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let protocol = dir.path().join("cues.toml");
    std::fs::write(&protocol, PROTOCOL).unwrap();
    let out = dir.path().join("session.csv");
    let (mut master, slave) = common::pty_pair();

    // Frames at the protocol's pace from a thread: a 200 Hz sine on both channels, louder on
    // channel 1; once `gap` is raised, 50 counter values are skipped (0.1 s lost).
    let gap = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let feeder = {
        let (gap, stop) = (gap.clone(), stop.clone());
        std::thread::spawn(move || {
            let start = Instant::now();
            let mut counter: u16 = 0;
            let mut sent = 0u64;
            let mut gapped = false;
            while !stop.load(Ordering::Relaxed) {
                let due = (start.elapsed().as_secs_f64() * 500.0) as u64;
                let mut bytes = Vec::new();
                while sent < due {
                    if gap.load(Ordering::Relaxed) && !gapped {
                        gapped = true;
                        counter = counter.wrapping_add(50);
                    }
                    let t = sent as f32 / 500.0;
                    let s = (2.0 * std::f32::consts::PI * 200.0 * t).sin();
                    encode(counter, &[0.5 * s, 0.1 * s], &mut bytes);
                    counter = counter.wrapping_add(1);
                    sent += 1;
                }
                // Until `record` opens the slave, writes fail (EIO) and the frames go nowhere:
                // before Enter nothing is recorded anyway.
                let _ = master.write_all(&bytes);
                std::thread::sleep(Duration::from_millis(10));
            }
        })
    };

    let tmux = Tmux {
        socket: format!("myograsp-record-{}", std::process::id()),
    };
    let cmd = format!(
        "{BIN} record --input serial:{slave} --protocol {} --out {} --max-loss-pct 5; echo EXIT=$?; sleep 60",
        protocol.display(),
        out.display()
    );
    tmux.run(&[
        "new-session",
        "-d",
        "-s",
        "rec",
        "-x",
        "200",
        "-y",
        "50",
        &cmd,
    ]);

    // Before Enter: live levels, the prompt, and no cue.
    let s = tmux.wait_for("press Enter to start", 10);
    assert!(s.contains("check the electrodes"), "{s}");
    let s = tmux.wait_for("ch1 █", 5);
    assert!(
        !s.contains(">>>"),
        "the schedule started before Enter:\n{s}"
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(!tmux.screen().contains(">>>"));

    // Enter starts the schedule: elapsed, remaining and the phase under way.
    tmux.run(&["send-keys", "-t", "rec", "Enter"]);
    tmux.wait_for("[1/2] rest (1.0 s) · next: power grip", 5);
    tmux.wait_for_status("phase 1/8", 5);
    let s = tmux.screen();
    assert!(s.contains("s elapsed") && s.contains("s left"), "{s}");

    // In the rest after the first contraction, `r` + Enter takes that repetition back.
    tmux.wait_for_status("phase 3/8", 5);
    tmux.run(&["send-keys", "-t", "rec", "r", "Enter"]);
    tmux.wait_for(
        "redo: the last repetition is discarded; again from phase 1/8 (rest 1)",
        5,
    );

    // `p` + Enter pauses (nothing recorded), Enter resumes with the phase under way again.
    tmux.wait_for_status("phase 2/8", 5);
    tmux.run(&["send-keys", "-t", "rec", "p", "Enter"]);
    tmux.wait_for("paused: press Enter to resume", 5);
    std::thread::sleep(Duration::from_millis(400));
    tmux.run(&["send-keys", "-t", "rec", "Enter"]);
    tmux.wait_for("resumed: the phase under way starts again", 5);

    // A gap is said when it happens, with the phase number the status line shows.
    tmux.wait_for_status("phase 3/8", 5);
    gap.store(true, Ordering::Relaxed);
    let s = tmux.wait_for("gap: the source lost 50 samples (0.10 s) in phase", 5);
    let said = s
        .lines()
        .find(|l| l.starts_with("gap:"))
        .and_then(|l| l.split("in phase ").nth(1))
        .and_then(|r| r.split('/').next())
        .and_then(|n| n.parse::<usize>().ok())
        .unwrap();
    assert!((3..=8).contains(&said), "{s}");

    let s = tmux.wait_for("EXIT=", 20);
    stop.store(true, Ordering::Relaxed);
    feeder.join().unwrap();
    assert!(s.contains("EXIT=0"), "{s}");
    assert!(s.contains("1 repetition(s) were redone"), "{s}");
    assert!(
        s.contains(&format!("in phase {said}/8")),
        "the summary names the gap's phase as the screen did:\n{s}"
    );
    // The file holds the schedule once (3000 samples) less the 50 lost.
    let rows = std::fs::read_to_string(Path::new(&out))
        .unwrap()
        .lines()
        .skip_while(|l| l.starts_with('#'))
        .skip(1)
        .count();
    assert_eq!(rows, 3000 - 50);
}
