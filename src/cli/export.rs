//! `myograsp export-decoder`: one subject's decoder as data (the core's `DecoderSpec`, JSON),
//! for a controller that runs `myograsp-core` (docs/embedded.md).

use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::model::Model;

/// Arguments of `myograsp export-decoder`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The wearer's model.
    #[arg(long)]
    pub model: PathBuf,
    /// Whose calibration (for a model of several subjects).
    #[arg(long)]
    pub subject: Option<String>,
    /// TOML whose `[hand]` labels (class → grasp) and `[stream]` smoothing the decoder takes.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Adapt unsupervised to the wearer's session on the controller.
    #[arg(long)]
    pub adapt_unsupervised: bool,
    /// Where to write the decoder spec (JSON).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `myograsp export-decoder`.
pub fn run(a: ExportArgs) -> Result<()> {
    let mut ins = vec![a.model.as_path()];
    ins.extend(a.config.as_deref());
    super::args::refuse_overwrite(&ins, &[("--out", &a.out)])?;
    let model = Model::load(&a.model)?;
    let cfg = crate::config::Config::load_or_default(a.config.as_deref())?;
    let spec = model.decoder_spec(
        a.subject.as_deref(),
        &cfg.hand,
        &cfg.stream.smoothing(),
        a.adapt_unsupervised,
    )?;
    // The spec must build here as it will there.
    spec.decoder()?;
    let text = serde_json::to_string(&spec)
        .map_err(|e| Error::source(format!("writing {}", a.out.display()), e))?;
    std::fs::write(&a.out, &text).map_err(|e| Error::io(&a.out, e))?;
    let back_end = match spec.classifier.svm() {
        Some(svm) => format!(
            "{} support vectors × {}",
            svm.support_vectors.len() / svm.dim.max(1),
            svm.dim
        ),
        None => format!("LDA of {} inputs", spec.classifier.preprocess.output_len()),
    };
    outln!(
        "{}: decoder of `{}` for myograsp-core: {} classes, {} channels at {} Hz, {back_end}, {} bytes",
        a.out.display(),
        model
            .calibration_for(a.subject.as_deref())
            .map_or("?", |c| c.subject.as_str()),
        spec.classes.len(),
        spec.channels,
        spec.fs_hz,
        text.len()
    );
    Ok(())
}
