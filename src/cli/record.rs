//! `myograsp record`: a guided recording session from a serial amplifier or standard input to
//! a myograsp CSV that `train` reads (see `docs/recording.md`).

use std::path::PathBuf;

use clap::Args;

use super::record_screen::{self, Key, Screen};
use crate::error::{Error, Result};
use crate::io::RecordingWriter;
use crate::record::{Protocol, RecordReport, Recorder};
use crate::stream::source::{self, Input, SourceEvent};

/// Arguments of `myograsp record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// `serial:<device>[,baud]` (the EMG frame format of docs/streaming.md), an OpenBCI
    /// board (`cyton:<device>[,gain=N][,channels=1-4]`, `cyton-daisy:…`; docs/devices.md)
    /// or `-` (CSV rows on standard input, the recording format).
    #[arg(long)]
    pub input: String,
    /// The cue protocol (TOML: rate, channels, cues, repetitions, timing; see
    /// docs/recording.md).
    #[arg(long)]
    pub protocol: PathBuf,
    /// The session recording to write (myograsp CSV). The MVC block, when the protocol has
    /// one, goes to `<stem>_mvc.csv` beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// The wearer's name written to the file (default: the protocol's `subject`, else the
    /// output's file stem).
    #[arg(long)]
    pub subject: Option<String>,
    /// Replace an existing `--out` (and its MVC file) once the new session has finished.
    #[arg(long)]
    pub force: bool,
    /// Exit non-zero when more than this share of the samples (%) was lost, bridged or held
    /// unusable values.
    #[arg(long, default_value_t = 1.0)]
    pub max_loss_pct: f64,
    /// Start the schedule with the first sample instead of waiting for Enter (the wait shows
    /// the live levels, to check the electrodes; without a terminal the session starts at
    /// once).
    #[arg(long)]
    pub start_now: bool,
}

/// Where a session is written while it runs: `<stem>.partial.csv` beside `final_path`,
/// renamed to it when the session has finished.
fn partial_path(final_path: &std::path::Path) -> PathBuf {
    let stem = final_path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("session");
    final_path.with_file_name(format!("{stem}.partial.csv"))
}

/// Cuts the recording at `path` after its header and `rows` samples (the finished phases).
fn keep_rows(path: &std::path::Path, rows: u64) -> Result<()> {
    let text = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut at = 0usize;
    let mut header_done = false;
    let mut kept = 0u64;
    while at < text.len() {
        let end = text[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(text.len(), |i| at + i + 1);
        let line = &text[at..end];
        if !header_done {
            header_done = !line.starts_with(b"#");
        } else if kept == rows {
            break;
        } else {
            kept += 1;
        }
        at = end;
    }
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    f.set_len(at as u64).map_err(|e| Error::io(path, e))
}

/// Runs `myograsp record`.
pub fn run(a: RecordArgs) -> Result<()> {
    let protocol = Protocol::load(&a.protocol)?;
    let input = Input::parse(&a.input)?;
    if let Input::Replay(p) = &input {
        return Err(Error::config(
            "--input",
            format!(
                "`{}`: record reads a live source (`serial:<device>`, `cyton:<device>` or `-`); a recorded file is already a recording",
                p.display()
            ),
        ));
    }
    if let Input::Cyton(board) = &input {
        board.check_fits("the protocol", protocol.fs_hz, protocol.channels)?;
    }
    let subject = a
        .subject
        .clone()
        .or_else(|| protocol.subject.clone())
        .or_else(|| {
            a.out
                .file_stem()
                .and_then(|s| s.to_str())
                .map(str::to_string)
        })
        .unwrap_or_else(|| "subject".into());
    let mvc_path = protocol.mvc.as_ref().map(|_| {
        let stem = a
            .out
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("session");
        a.out.with_file_name(format!("{stem}_mvc.csv"))
    });
    let mut outputs = vec![("--out", a.out.as_path())];
    if let Some(m) = &mvc_path {
        outputs.push(("--out (MVC block)", m.as_path()));
    }
    super::args::refuse_overwrite(&[a.protocol.as_path()], &outputs)?;
    if !a.force {
        for (flag, p) in &outputs {
            if p.exists() {
                return Err(Error::config(
                    *flag,
                    format!(
                        "{} exists; give another file, or --force to replace it once the new session has finished",
                        p.display()
                    ),
                ));
            }
        }
    }
    if !(0.0..=100.0).contains(&a.max_loss_pct) {
        return Err(Error::config("--max-loss-pct", "must be within 0..=100"));
    }
    // Written under another name while it runs: an existing session is never replaced by
    // one that failed, and a file of the final name is always a finished session.
    let session_partial = partial_path(&a.out);
    let mvc_partial = mvc_path.as_deref().map(partial_path);
    let names: Vec<String> = (1..=protocol.channels).map(|c| format!("ch{c}")).collect();
    let meta = [("protocol", a.protocol.display().to_string())];
    let open = |p: &std::path::Path| -> Result<RecordingWriter<std::io::BufWriter<std::fs::File>>> {
        let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
        RecordingWriter::new(
            std::io::BufWriter::new(f),
            protocol.fs_hz,
            &subject,
            &names,
            &meta,
        )
        .map_err(|e| Error::io(p, e))
    };
    let session = open(&session_partial)?;
    let mvc = mvc_partial.as_deref().map(open).transpose()?;
    let phases = protocol.schedule();
    let total: usize = phases.iter().map(|p| p.samples).sum();
    eprintln!(
        "recording {subject}: {} cues × {} repetitions ({:.1} s hold, {:.1} s rest), {} Hz, {} channels, {:.0} s in all → {}",
        protocol.cues.len(),
        protocol.repetitions,
        protocol.contraction_s,
        protocol.rest_s,
        protocol.fs_hz,
        protocol.channels,
        total as f64 / protocol.fs_hz,
        a.out.display()
    );
    let mut recorder = Recorder::new(&protocol, &phases, session, mvc)?;
    let live_screen = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut screen = Screen::new(
        std::io::stderr(),
        live_screen,
        protocol.fs_hz,
        protocol.channels,
        phases.len(),
    );
    let keys = if a.start_now {
        None
    } else {
        record_screen::keys()
    };
    let mut started = keys.is_none();
    let mut paused = false;
    if started {
        if !a.start_now {
            screen.line("no terminal to press Enter on: the session starts with the first sample");
        }
        recorder.start(&mut |c| screen.cue(c));
    } else {
        screen.line(
            "the levels below are live: check the electrodes, then press Enter to start \
             (r + Enter redoes the last repetition, p + Enter pauses; Ctrl-C stops, keeping \
             the finished phases)",
        );
    }
    let mut emit = |ev: SourceEvent| -> Result<()> {
        while let Some(k) = keys.as_ref().and_then(|k| k.try_recv().ok()) {
            match k {
                Key::Enter if !started => {
                    started = true;
                    recorder.start(&mut |c| screen.cue(c));
                }
                Key::Enter if paused => {
                    paused = false;
                    screen.line("resumed: the phase under way starts again");
                    recorder.restart_phase(&mut |c| screen.cue(c));
                }
                Key::Pause if started && !paused => {
                    paused = true;
                    screen.line(
                        "paused: samples are not recorded; Enter resumes, the phase under way starting again",
                    );
                }
                // The guard makes the redo; the arm says when there was none to make.
                Key::Redo if started && !recorder.redo(&mut |c| screen.cue(c)) => {
                    screen.line("redo: nothing to redo");
                }
                _ => {}
            }
        }
        if let SourceEvent::Samples(v) = &ev {
            screen.samples(v);
        }
        if !started || paused {
            // Before Enter, and while paused, the samples are shown, not recorded.
            screen.status(
                None,
                if paused {
                    "paused: press Enter to resume"
                } else {
                    "press Enter to start"
                },
            );
            return Ok(());
        }
        let more = recorder.push(ev, &mut |c| screen.cue(c))?;
        screen.status(Some((recorder.progress(), recorder.phase_number())), "");
        if more {
            Ok(())
        } else {
            Err(Error::Stopped)
        }
    };
    let watch = source::Watch {
        stop: vec![super::args::stop_on_signals()?],
        silence: Some(std::time::Duration::from_millis(
            crate::stream::settings::DEFAULT_SOURCE_TIMEOUT_MS,
        )),
    };
    let live = source::LiveOptions::default();
    let ended = match &input {
        Input::Serial { path, baud } => crate::stream::live::serial(
            path,
            *baud,
            protocol.channels,
            &subject,
            &live,
            &watch,
            &mut emit,
        ),
        Input::Stdin => source::stdin_stream(
            protocol.channels,
            protocol.fs_hz,
            &subject,
            &watch,
            &mut emit,
        ),
        Input::Cyton(board) => {
            crate::stream::cyton::board::stream(board, &subject, &live, &watch, &mut emit)
        }
        Input::Replay(_) => unreachable!("refused above"),
    };
    screen.done();
    let report = recorder.finish()?;
    let (stats, failure) = match ended {
        Ok(stats) => (Some(stats), None),
        Err(Error::Stopped) => (None, None),
        Err(e) => (None, Some(e)),
    };
    if let Some(f) = stats.as_ref().and_then(|s| s.frames.as_ref()) {
        if f.bad_checksum + f.bad_channels > 0 {
            eprintln!(
                "note: {} frames failed their checksum and {} had a bad channel count (dropped by the decoder)",
                f.bad_checksum, f.bad_channels
            );
        }
    }
    if let Some(p) = stats.as_ref().and_then(|s| s.packets.as_ref()) {
        if p.bad_footer + p.unpaired > 0 {
            eprintln!(
                "note: {} packets had a bad footer and {} Daisy halves had no other half (dropped by the reader)",
                p.bad_footer, p.unpaired
            );
        }
    }
    if let Some(q) = stats.as_ref().and_then(|s| s.sequence.as_ref()) {
        if q.duplicates + q.late + q.restarts > 0 {
            eprintln!(
                "note: {} repeated and {} late frames dropped, {} counter restarts",
                q.duplicates, q.late, q.restarts
            );
        }
    }
    let finals: Vec<(PathBuf, PathBuf)> = std::iter::once((session_partial, a.out.clone()))
        .chain(mvc_partial.into_iter().zip(mvc_path.clone()))
        .collect();
    if !report.complete() || failure.is_some() {
        // Cut short: the finished phases are kept, under the partial names.
        keep_rows(&finals[0].0, report.session_committed)?;
        if let Some((p, _)) = finals.get(1) {
            keep_rows(p, report.mvc_committed)?;
        }
        eprintln!(
            "{}",
            summary(&report, &finals[0].0, finals.get(1).map(|f| f.0.as_path()))
        );
        let kept = format!(
            "{} of {} phases finished; they are kept in {} (the unfinished phase is not){}",
            report.phases_done,
            report.phases,
            finals[0].0.display(),
            if a.out.exists() {
                format!(", and {} is untouched", a.out.display())
            } else {
                String::new()
            }
        );
        return Err(match (failure, stats.map(|s| s.ended)) {
            (Some(e), _) => Error::data("record", format!("{e}; {kept}")),
            (None, Some(source::SourceEnd::Interrupted(signal))) => Error::Interrupted {
                signal,
                message: kept,
            },
            (None, Some(end)) => Error::data("record", format!("the source ended ({end}); {kept}")),
            (None, None) => Error::data("record", kept),
        });
    }
    for (partial, done) in &finals {
        std::fs::rename(partial, done).map_err(|e| Error::io(done, e))?;
    }
    eprintln!("{}", summary(&report, &a.out, mvc_path.as_deref()));
    let share = 100.0 * report.degraded_share();
    if share > a.max_loss_pct {
        return Err(Error::data(
            "record",
            format!(
                "{share:.2} % of the samples were lost, bridged or unusable, more than --max-loss-pct {} %: check the electrodes and the link before training on {}",
                a.max_loss_pct,
                a.out.display()
            ),
        ));
    }
    Ok(())
}

fn summary(r: &RecordReport, out: &std::path::Path, mvc: Option<&std::path::Path>) -> String {
    let mut s = format!(
        "recorded {} of {} phases: {} samples → {}",
        r.phases_done,
        r.phases,
        r.session_samples,
        out.display()
    );
    if let Some(m) = mvc {
        s += &format!(
            "; {} MVC samples → {} (use it as [signal] mvc_recording)",
            r.mvc_samples,
            m.display()
        );
    }
    let lost: u64 = r.gaps.iter().map(|g| g.lost).sum();
    if lost > 0 {
        s += &format!(
            "\nthe source lost {lost} samples in {} gaps (the schedule moved on by them, so labels stay with the cues):",
            r.gaps.len()
        );
        for g in &r.gaps {
            s += &format!(
                "\n  {} samples at schedule sample {}, in phase {}/{} ({})",
                g.lost, g.at_sample, g.phase_number, r.phases, g.phase
            );
        }
    } else {
        s += "\nno samples lost";
    }
    if r.redone > 0 {
        s += &format!("\n{} repetition(s) were redone", r.redone);
    }
    if r.bridged > 0 {
        s += &format!(
            "\n{} samples were interpolated across short gaps of the source",
            r.bridged
        );
    }
    if r.replaced > 0 {
        s += &format!(
            "\n{} samples held a NaN or out-of-range value, written as the channel's last usable value",
            r.replaced
        );
    }
    if r.after_end > 0 {
        s += &format!(
            "\n{} samples arrived after the last phase and were not written",
            r.after_end
        );
    }
    s
}
