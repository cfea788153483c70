//! What several subcommands share: the data arguments, `--adapt`'s parser, the check that
//! no output overwrites an input, and the signal handler that ends a live session safely.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::config::Config;
use crate::error::{Error, Result};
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
        let fs = self.fs.or(cfg.signal.fs_hz);
        Dataset::load_all(&self.data, fs, &cfg.io).map_err(|e| match (&e, self.fs, fs) {
            // A rate the user set that a file contradicts: say where it was set.
            (Error::Rate { .. }, Some(f), _) => Error::source(format!("--fs {f}"), e),
            (Error::Rate { .. }, None, Some(f)) => {
                Error::source(format!("[signal] fs_hz = {f} of --config"), e)
            }
            _ => e,
        })
    }
}

/// Parses `--adapt` (`none`, `unsupervised`, `labelled:<k>`, `labelled:<k>+unsupervised`)
/// for clap.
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

/// The first 16 hex digits of a file's SHA-256: enough to tell two model or recording files
/// apart in a report or summary.
pub fn sha256_short(path: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h).map_err(|e| Error::io(path, e))?;
    Ok(h.finalize()[..8]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Input recordings named for a report: each file with its checksum, a directory by its
/// path, `-` as standard input, anything else (a live source) as given.
pub fn describe_inputs(paths: &[PathBuf]) -> Result<Vec<String>> {
    paths
        .iter()
        .map(|p| {
            if p.as_os_str() == "-" {
                Ok("standard input".to_string())
            } else if p.is_dir() {
                Ok(format!("{} (directory)", p.display()))
            } else if p.is_file() {
                Ok(format!("{} (sha256 {})", p.display(), sha256_short(p)?))
            } else {
                // A live source (`serial:…`, `openbci:…`) or a path the command reports.
                Ok(p.display().to_string())
            }
        })
        .collect()
}
