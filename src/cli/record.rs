//! `myograsp record`: a guided recording session from a serial amplifier or standard input to
//! a myograsp CSV that `train` reads (see `docs/recording.md`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::io::RecordingWriter;
use crate::record::{Block, Cue, PhaseKind, Protocol, RecordReport, Recorder};
use crate::stream::source::{self, Input, SourceEvent};

/// Arguments of `myograsp record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// `serial:<device>[,baud]` (the EMG frame format of docs/streaming.md) or `-` (CSV rows on
    /// standard input, the recording format).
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
}

/// Runs `myograsp record`.
pub fn run(a: RecordArgs) -> Result<()> {
    let protocol = Protocol::load(&a.protocol)?;
    let input = Input::parse(&a.input)?;
    if let Input::Replay(p) = &input {
        return Err(Error::config(
            "--input",
            format!(
                "`{}`: record reads a live source (`serial:<device>` or `-`); a recorded file is already a recording",
                p.display()
            ),
        ));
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
    super::refuse_overwrite(&[a.protocol.as_path()], &outputs)?;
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
    let session = open(&a.out)?;
    let mvc = mvc_path.as_deref().map(open).transpose()?;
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
    let mut err = std::io::stderr();
    let fs = protocol.fs_hz;
    let mut say = |c: Cue<'_>| show(&mut err, c, fs);
    recorder.start(&mut say);
    let mut emit = |ev: SourceEvent| -> Result<()> {
        if recorder.push(ev, &mut say)? {
            Ok(())
        } else {
            Err(Error::Stopped)
        }
    };
    let ended = match &input {
        Input::Serial { path, baud } => {
            source::serial(path, *baud, protocol.channels, &subject, &mut emit)
        }
        Input::Stdin => source::csv_stream(
            std::io::stdin().lock(),
            protocol.channels,
            protocol.fs_hz,
            &subject,
            &mut emit,
        ),
        Input::Replay(_) => unreachable!("refused above"),
    };
    let frames = match ended {
        Ok(stats) => stats.frames,
        Err(Error::Stopped) => None,
        Err(e) => {
            // What was recorded so far is on disk; say so with the error.
            let report = recorder.finish()?;
            eprintln!("{}", summary(&report, &a.out, mvc_path.as_deref()));
            return Err(e);
        }
    };
    let report = recorder.finish()?;
    eprintln!("{}", summary(&report, &a.out, mvc_path.as_deref()));
    if let Some(f) = frames {
        if f.bad_checksum + f.bad_channels > 0 {
            eprintln!(
                "note: {} frames failed their checksum and {} had the wrong channel count (dropped by the decoder)",
                f.bad_checksum, f.bad_channels
            );
        }
    }
    if !report.complete() {
        return Err(Error::data(
            "record",
            format!(
                "the source ended after {} of {} phases; the recorded phases are in {}",
                report.phases_done,
                report.phases,
                a.out.display()
            ),
        ));
    }
    Ok(())
}

/// One cue line on the terminal.
fn show(out: &mut impl Write, c: Cue<'_>, fs: f64) {
    let _ = match c {
        Cue::Begin {
            phase,
            next,
            repetitions,
        } => {
            let block = if phase.block == Block::Mvc {
                "MVC "
            } else {
                ""
            };
            let rep = format!("[{block}{}/{repetitions}]", phase.repetition + 1);
            let secs = Seconds(phase.samples as f64 / fs);
            match (phase.kind, next) {
                (PhaseKind::Rest, Some(n)) => {
                    writeln!(out, "{rep} rest ({}) · next: {}", secs, n.prompt)
                }
                (PhaseKind::Rest, None) => writeln!(out, "{rep} rest ({})", secs),
                (PhaseKind::Contraction, _) => writeln!(
                    out,
                    "{rep} >>> {} <<< hold ({})",
                    phase.prompt.to_uppercase(),
                    secs
                ),
            }
        }
        Cue::Countdown { seconds, next } => writeln!(out, "    {} in {seconds}…", next.prompt),
    };
}

/// A phase length, shown in seconds.
struct Seconds(f64);

impl std::fmt::Display for Seconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.1} s", self.0)
    }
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
                "\n  {} samples at schedule sample {} ({})",
                g.lost, g.at_sample, g.phase
            );
        }
    } else {
        s += "\nno samples lost";
    }
    if r.after_end > 0 {
        s += &format!(
            "\n{} samples arrived after the last phase and were not written",
            r.after_end
        );
    }
    s
}
