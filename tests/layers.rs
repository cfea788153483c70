//! The architecture as a test: every top-level module imports only modules of a lower layer
//! (docs/architecture.md draws the same table). Test modules and comments are not counted:
//! a test may train a model to check a file format.

use std::collections::BTreeMap;
use std::path::Path;

/// Layer of each top-level module; a module may use only modules of a strictly lower layer.
/// `rng`, `isa` and `wavelet` are the core's, re-exported (the core cannot import the host at
/// all: that does not compile).
const LAYERS: &[(&str, u32)] = &[
    ("error", 0),
    ("rng", 0),
    ("isa", 0),
    ("io", 1),
    ("metrics", 1),
    ("control", 1),
    ("signal", 2),
    ("wavelet", 2),
    ("emgsim", 2),
    ("features", 3),
    ("model", 4),
    ("hand", 5),
    ("stream", 6),
    ("train", 7),
    ("record", 7),
    ("config", 8),
    ("fuzzing", 9),
    ("cli", 9),
];

fn layer(m: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == m).map(|&(_, l)| l)
}

/// The `crate::<module>` names used by the non-test, non-comment code of `text`.
fn uses(text: &str) -> Vec<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = Vec::new();
    for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let name: String = rest[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.push(name);
            rest = &rest[i + 7..];
        }
    }
    out
}

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_module_imports_a_layer_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let mut seen: BTreeMap<String, u32> = BTreeMap::new();
    let mut wrong = Vec::new();
    for p in all {
        let rel = p.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if top == "lib" || top == "main" {
            continue;
        }
        let own = layer(&top).unwrap_or_else(|| panic!("{top} has no layer in LAYERS"));
        *seen.entry(top.clone()).or_default() += 1;
        for used in uses(&std::fs::read_to_string(&p).unwrap()) {
            if used == top || used == "Error" || used == "Result" {
                continue;
            }
            let l = layer(&used).unwrap_or_else(|| panic!("{}: crate::{used}", rel.display()));
            if l >= own {
                wrong.push(format!(
                    "{} ({top}, layer {own}) uses {used} (layer {l})",
                    rel.display()
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The table covers the modules that exist, so a new module needs a place in it.
    assert!(seen.len() >= 15, "{seen:?}");
}
