//! What several subcommands share: the data arguments, `--adapt`'s parser, the check that
//! no output overwrites an input, and the signal handler that ends a live session safely.

use std::path::PathBuf;

use clap::Args;

use crate::config::Config;
use crate::error::Result;
use crate::io::Dataset;
use crate::stream::StopFlag;

/// A flag that SIGINT and SIGTERM raise (with their number) instead of killing the process,
/// so a live session ends as if its source had: the hand gets its safe state, every
/// decision and sample so far is written, and the summary says who stopped it.
pub(crate) fn stop_on_signals() -> Result<StopFlag> {
    let flag = StopFlag::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, flag.cell(), sig as usize)
            .map_err(|e| crate::error::Error::source("installing the signal handlers", e))?;
    }
    Ok(flag)
}

/// The recordings and configuration a command reads (`--data`, `--fs`, `--config`).
#[derive(Debug, Args)]
pub struct DataArgs {
    /// A .mat file (UCI or continuous NinaPro/UniBo layout), a .csv recording, an EDF+/BDF+
    /// file, or a directory of them; repeat to join several (e.g. the days of one wearer).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Sampling rate in Hz for files that do not state it (MAT-files; default 500).
    #[arg(long)]
    pub fs: Option<f64>,
    /// TOML configuration (see docs/configuration.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl DataArgs {
    /// The input files (recordings and configuration), for [`refuse_overwrite`].
    pub fn inputs(&self) -> Vec<&std::path::Path> {
        let mut v: Vec<&std::path::Path> = self.data.iter().map(PathBuf::as_path).collect();
        v.extend(self.config.as_deref());
        v
    }

    /// The configuration (defaults without `--config`).
    pub fn config(&self) -> Result<Config> {
        Config::load_or_default(self.config.as_deref())
    }

    /// The recordings, at `--fs`, else the configuration's rate, else the files' own.
    pub fn load(&self, cfg: &Config) -> Result<Dataset> {
        Dataset::load_all(&self.data, self.fs.or(cfg.signal.fs_hz), &cfg.io)
    }
}

/// Parses `--adapt` (`none`, `unsupervised`, `labelled:<k>`) for clap.
pub fn parse_adaptation(s: &str) -> std::result::Result<crate::model::Adaptation, String> {
    s.parse().map_err(|e: myograsp_core::Error| e.to_string())
}

/// Refuses an output path that names one of the inputs (a recording, model or configuration
/// would be overwritten). Paths are compared as the files they name, so `./a.csv` and
/// `a.csv` are the same.
pub fn refuse_overwrite(
    inputs: &[&std::path::Path],
    outputs: &[(&str, &std::path::Path)],
) -> Result<()> {
    fn resolve(p: &std::path::Path) -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    }
    let ins: Vec<PathBuf> = inputs.iter().filter_map(|p| resolve(p)).collect();
    // Two outputs naming one file would interleave (`--decisions X --hand file:X`).
    let outs: Vec<(&str, Option<PathBuf>)> =
        outputs.iter().map(|(f, p)| (*f, resolve(p))).collect();
    for (i, (flag, o)) in outs.iter().enumerate() {
        if let Some((other, _)) = outs[..i].iter().find(|(_, p)| p.is_some() && p == o) {
            return Err(crate::Error::config(
                *flag,
                format!(
                    "{} is also the file of {other}; give each output its own file",
                    outputs[i].1.display()
                ),
            ));
        }
    }
    for (flag, out) in outputs {
        if let Some(o) = resolve(out) {
            // An input directory holds recordings: an output inside it is refused too.
            if ins
                .iter()
                .any(|i| *i == o || (i.is_dir() && o.starts_with(i)))
            {
                return Err(crate::Error::config(
                    *flag,
                    format!(
                        "{} is one of this command's inputs (or inside one); name another file",
                        out.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}
