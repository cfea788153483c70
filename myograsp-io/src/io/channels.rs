//! Channel selection (`[io] channels`): which of a recording's channels become the
//! dataset's, by label or by 1-based index, in the order given.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// One chosen channel: its label in the file (`"EMG1"`) or its 1-based position (`3`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ChannelRef {
    /// 1-based position among the file's signals.
    Index(usize),
    /// The label the file gives it (trimmed; case matters).
    Label(String),
}

impl std::fmt::Display for ChannelRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChannelRef::Index(i) => write!(f, "{i}"),
            ChannelRef::Label(l) => write!(f, "`{l}`"),
        }
    }
}

/// The 0-based positions in `labels` of `chosen`, in its order. Errors (naming `path`)
/// for an unknown label, an index out of range or a channel chosen twice.
pub fn resolve(chosen: &[ChannelRef], labels: &[String], path: &Path) -> Result<Vec<usize>> {
    if chosen.is_empty() {
        return Err(Error::config(
            "io.channels",
            "empty: choose at least one channel",
        ));
    }
    let mut out = Vec::with_capacity(chosen.len());
    for c in chosen {
        let i = match c {
            ChannelRef::Index(i) if (1..=labels.len()).contains(i) => i - 1,
            ChannelRef::Index(i) => {
                return Err(Error::format(
                    path,
                    "",
                    format!(
                        "[io] channels names channel {i}, but the file has {} (1 to {})",
                        labels.len(),
                        labels.len()
                    ),
                ))
            }
            ChannelRef::Label(l) => labels.iter().position(|x| x == l.trim()).ok_or_else(|| {
                Error::format(
                    path,
                    "",
                    format!(
                        "[io] channels names `{l}`, which the file lacks; its channels are {}",
                        labels
                            .iter()
                            .map(|x| format!("`{x}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?,
        };
        if out.contains(&i) {
            return Err(Error::config(
                "io.channels",
                format!("{c} is the channel `{}`, chosen twice", labels[i]),
            ));
        }
        out.push(i);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_resolve_by_label_and_index_and_refuse_what_is_not_there() {
        let labels: Vec<String> = ["EMG1", "EMG2", "Accel"].map(String::from).to_vec();
        let p = Path::new("r.edf");
        let got = resolve(
            &[ChannelRef::Label("EMG2".into()), ChannelRef::Index(1)],
            &labels,
            p,
        )
        .unwrap();
        assert_eq!(got, [1, 0]);
        let e = resolve(&[ChannelRef::Label("EMG9".into())], &labels, p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.edf") && e.contains("`EMG9`") && e.contains("`Accel`"),
            "{e}"
        );
        assert!(resolve(&[ChannelRef::Index(4)], &labels, p).is_err());
        assert!(resolve(&[ChannelRef::Index(0)], &labels, p).is_err());
        assert!(resolve(
            &[ChannelRef::Index(2), ChannelRef::Label("EMG2".into())],
            &labels,
            p
        )
        .is_err());
        // TOML writes both kinds in one list.
        #[derive(Deserialize)]
        struct T {
            channels: Vec<ChannelRef>,
        }
        let t: T = toml::from_str(r#"channels = ["EMG1", 3]"#).unwrap();
        assert_eq!(
            t.channels,
            [ChannelRef::Label("EMG1".into()), ChannelRef::Index(3)]
        );
    }
}
