//! The terminal screen of `myograsp record`: each cue, countdown, gap and redo as a line,
//! and beneath them one status line redrawn in place (on a terminal only): every channel's
//! live level as a bar, elapsed and remaining time, and the phase under way. The keys (Enter
//! to start or resume, `r` + Enter to redo the last repetition, `p` + Enter to pause) are
//! read from the terminal itself, so the samples may come on standard input.

use std::io::{BufRead, Write};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use crate::record::{Block, Cue, PhaseKind};

/// Seconds of signal each level is measured over.
const LEVEL_S: f64 = 0.1;

/// Cells of a level bar.
const BAR: usize = 12;

/// A key the operator pressed (a line typed on the terminal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// Enter alone: start the session.
    Enter,
    /// `r` then Enter: redo the last repetition.
    Redo,
    /// `p` then Enter: pause (Enter resumes, the phase under way starting again).
    Pause,
}

/// The operator's keys, read from the controlling terminal on a thread of its own; `None`
/// when the process has no terminal (a pipe, CI), so nobody could press Enter.
pub fn keys() -> Option<Receiver<Key>> {
    let tty = std::fs::File::open("/dev/tty").ok()?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("record-keys".into())
        .spawn(move || {
            for line in std::io::BufReader::new(tty).lines() {
                let Ok(line) = line else { break };
                let key = match line.trim() {
                    "" => Key::Enter,
                    "r" | "R" => Key::Redo,
                    "p" | "P" => Key::Pause,
                    _ => continue,
                };
                if tx.send(key).is_err() {
                    break;
                }
            }
        })
        .ok()?;
    Some(rx)
}

/// The screen: lines of cues, and a live status line on a terminal.
pub struct Screen<W: Write> {
    out: W,
    live: bool,
    fs: f64,
    phases: usize,
    /// Per channel: sum and sum of squares over the block being measured.
    sums: Vec<(f64, f64)>,
    in_block: usize,
    /// Per channel: the last block's standard deviation and the largest seen (the bar's
    /// full scale).
    levels: Vec<(f64, f64)>,
    drawn: Option<Instant>,
    shown: bool,
}

impl<W: Write> Screen<W> {
    /// A screen writing to `out`; `live` draws the status line (a terminal).
    pub fn new(out: W, live: bool, fs: f64, channels: usize, phases: usize) -> Self {
        Screen {
            out,
            live,
            fs,
            phases,
            sums: vec![(0.0, 0.0); channels],
            in_block: 0,
            levels: vec![(0.0, 0.0); channels],
            drawn: None,
            shown: false,
        }
    }

    /// Prints `text` as a line above the status line.
    pub fn line(&mut self, text: &str) {
        self.clear();
        let _ = writeln!(self.out, "{text}");
        self.shown = false;
    }

    /// Prints a cue (see [`cue_text`]).
    pub fn cue(&mut self, c: Cue<'_>) {
        let text = cue_text(&c, self.fs, self.phases);
        self.line(&text);
    }

    /// Takes samples (`channels` values a frame) into the levels.
    pub fn samples(&mut self, values: &[f64]) {
        let ch = self.sums.len();
        let block = ((LEVEL_S * self.fs) as usize).max(1);
        for frame in values.chunks_exact(ch) {
            for (s, &v) in self.sums.iter_mut().zip(frame) {
                if v.is_finite() {
                    *s = (s.0 + v, s.1 + v * v);
                }
            }
            self.in_block += 1;
            if self.in_block == block {
                let n = block as f64;
                for (l, s) in self.levels.iter_mut().zip(&mut self.sums) {
                    let sd = (s.1 / n - (s.0 / n).powi(2)).max(0.0).sqrt();
                    *l = (sd, l.1.max(sd));
                    *s = (0.0, 0.0);
                }
                self.in_block = 0;
            }
        }
    }

    /// Redraws the status line (at most ten times a second): levels, then `progress`
    /// (schedule position and length in samples) and the phase under way, or `waiting`
    /// (what Enter does now).
    pub fn status(&mut self, progress: Option<((u64, u64), usize)>, waiting: &str) {
        if !self.live
            || self
                .drawn
                .is_some_and(|t| t.elapsed() < Duration::from_millis(100))
        {
            return;
        }
        self.drawn = Some(Instant::now());
        let mut s = String::new();
        for (c, &(level, peak)) in self.levels.iter().enumerate() {
            let filled = if peak > 0.0 {
                ((level / peak) * BAR as f64).round() as usize
            } else {
                0
            };
            s += &format!(
                "ch{} {}{} {} ",
                c + 1,
                "█".repeat(filled.min(BAR)),
                "·".repeat(BAR - filled.min(BAR)),
                short(level)
            );
        }
        match progress {
            Some(((at, total), phase)) => {
                s += &format!(
                    "· {:.0} s elapsed, {:.0} s left · phase {phase}/{}",
                    at as f64 / self.fs,
                    total.saturating_sub(at) as f64 / self.fs,
                    self.phases
                );
            }
            None => s += &format!("· {waiting}"),
        }
        self.clear();
        let _ = write!(self.out, "{s}");
        let _ = self.out.flush();
        self.shown = true;
    }

    fn clear(&mut self) {
        if self.live && self.shown {
            let _ = write!(self.out, "\r\x1b[2K");
        }
    }

    /// Clears the status line before the final report.
    pub fn done(&mut self) {
        self.clear();
        self.shown = false;
        let _ = self.out.flush();
    }
}

/// A level in three significant digits.
fn short(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// One cue as a line: `[2/5] >>> POWER GRIP <<< hold (3.0 s)`; gaps and redos name the
/// 1-based phase number the status line shows.
pub fn cue_text(c: &Cue<'_>, fs: f64, phases: usize) -> String {
    match c {
        Cue::Begin {
            phase,
            next,
            repetitions,
        } => {
            let block = if phase.block == Block::Mvc { "MVC " } else { "" };
            let rep = format!("[{block}{}/{repetitions}]", phase.repetition + 1);
            let secs = format!("{:.1} s", phase.samples as f64 / fs);
            match (phase.kind, next) {
                (PhaseKind::Rest, Some(n)) => format!("{rep} rest ({secs}) · next: {}", n.prompt),
                (PhaseKind::Rest, None) => format!("{rep} rest ({secs})"),
                (PhaseKind::Contraction, _) => {
                    format!("{rep} >>> {} <<< hold ({secs})", phase.prompt.to_uppercase())
                }
            }
        }
        Cue::Countdown { seconds, next } => format!("    {} in {seconds}…", next.prompt),
        Cue::Gap(g) => format!(
            "gap: the source lost {} samples ({:.2} s) in phase {}/{phases} ({}); the schedule moved on by them",
            g.lost,
            g.lost as f64 / fs,
            g.phase_number,
            g.phase
        ),
        Cue::Redo { phase, number } => format!(
            "redo: the last repetition is discarded; again from phase {number}/{phases} ({} {})",
            phase.label,
            phase.repetition + 1
        ),
    }
}
