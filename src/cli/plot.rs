//! `myograsp plot`: a recording's channels over time with its true labels and, from a
//! stream's `--decisions` JSONL, the class decided for each window beneath.

use std::path::{Path, PathBuf};

use clap::Args;

use super::args::DataArgs;
use super::figures::recording::{recording_svg, Decided};
use crate::error::{Error, Result};

/// Arguments of `myograsp plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recordings (as `features` and `train` read them).
    #[command(flatten)]
    pub input: DataArgs,
    /// A stream's decisions over the same recording (`stream --input <rec> --decisions
    /// d.jsonl`), drawn beneath the true labels.
    #[arg(long)]
    pub decisions: Option<PathBuf>,
    /// Only this subject's trials.
    #[arg(long)]
    pub subject: Option<String>,
    /// Start of the time range drawn, seconds.
    #[arg(long, default_value_t = 0.0)]
    pub start_s: f64,
    /// Length of the time range drawn, seconds (default: to the end).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The SVG to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `myograsp plot`.
pub fn run(a: PlotArgs) -> Result<()> {
    let mut inputs = a.input.inputs();
    inputs.extend(a.decisions.as_deref());
    super::args::refuse_overwrite(&inputs, &[("--out", &a.out)])?;
    if !(a.start_s.is_finite() && a.start_s >= 0.0) {
        return Err(Error::config(
            "--start-s",
            format!("{}: not a time in seconds", a.start_s),
        ));
    }
    if let Some(s) = a.seconds {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::config(
                "--seconds",
                format!("{s}: not a positive duration"),
            ));
        }
    }
    let cfg = a.input.config()?;
    let mut data = a.input.load(&cfg)?;
    if let Some(s) = &a.subject {
        data = data.subject(s)?;
    }
    let decisions = a.decisions.as_deref().map(read_decisions).transpose()?;
    let total: u64 = data.trials.iter().map(|t| t.samples.nrows() as u64).sum();
    if let (Some(ds), Some(path)) = (&decisions, &a.decisions) {
        // A replay numbers samples over the recording's trials back to back: a decision past
        // the last sample belongs to another recording (or to another --subject).
        if let Some(d) = ds.iter().find(|d| d.end_sample >= total) {
            return Err(Error::format(
                path,
                "",
                format!(
                    "a decision at sample {} of a recording of {total} samples: these decisions come from another recording (stream the one plotted, with the same --subject)",
                    d.end_sample
                ),
            ));
        }
        let labelled = data.classes.iter().any(|c| !c.is_empty());
        let decided: Vec<&str> = ds.iter().filter_map(|d| d.class.as_deref()).collect();
        // A model of more classes than the recording holds is fine; one that shares none of
        // them decided another recording.
        if labelled
            && !decided.is_empty()
            && !decided.iter().any(|c| data.classes.iter().any(|x| x == c))
        {
            return Err(Error::format(
                path,
                "",
                format!(
                    "no decided class ({}) is among the recording's classes ({}): these decisions come from another recording or another model's labels",
                    {
                        let mut d = decided.clone();
                        d.sort_unstable();
                        d.dedup();
                        d.join(", ")
                    },
                    data.classes.join(", ")
                ),
            ));
        }
        if let Some(c) = ds
            .iter()
            .filter_map(|d| d.class.as_deref())
            .find(|c| labelled && !data.classes.iter().any(|x| x == c))
        {
            eprintln!(
                "note: decisions name `{c}`, which is not among the recording's classes ({})",
                data.classes.join(", ")
            );
        }
    }
    let subjects = data.subjects();
    let mut title = format!(
        "{} {}: {}",
        if subjects.len() == 1 {
            "subject"
        } else {
            "subjects"
        },
        subjects.join(", "),
        super::figures::file_names(&a.input.data)
    );
    if let (Some(d), Some(p)) = (&decisions, &a.decisions) {
        title.push_str(&format!(
            " · {} decisions from {}",
            d.len(),
            super::figures::file_name(p)
        ));
    }
    recording_svg(
        &a.out,
        &data,
        decisions.as_deref(),
        a.start_s,
        a.seconds,
        &title,
    )?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

/// Reads a `--decisions` JSONL file ([`crate::stream::record::read_decisions`]).
pub fn read_decisions(path: &Path) -> Result<Vec<Decided>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    crate::stream::record::read_decisions(std::io::BufReader::new(f), path)
}
