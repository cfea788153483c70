//! The layout as tests. Layers need none: they are crates, and an import that points up a
//! layer does not compile. What the compiler allows and these check: no cycle between the
//! files of one crate, and no file over 500 lines of code besides its test module.
//!
//! Both read the source text. A file's code is what is left once comments and
//! `#[cfg(test)]` items are taken out; a path is `crate::…`, `super::…`, `self::…`, or in a
//! `mod.rs` or `lib.rs` a child's name (`registry::…`), resolved to the deepest module that
//! is a file. `mod x;` and `pub use x::…` in a parent declare and re-export its child: they
//! are not a use of it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The crates whose files are checked (`src/` is the `myograsp` edge).
const CRATES: &[&str] = &[
    "myograsp-core/src",
    "myograsp-error/src",
    "myograsp-io/src",
    "myograsp-hand/src",
    "myograsp-model/src",
    "myograsp-train/src",
    "myograsp-stream/src",
    "src",
];

/// Files that are data, not code: the wavelets' filter coefficients, generated from
/// PyWavelets.
const GENERATED: &[&str] = &["myograsp-core/src/wavelet/tables.rs"];

/// Most lines of code a file may hold besides its test module.
const MAX_LINES: usize = 500;

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under its crate's `src/` (`train/smo/mod.rs` → `train::smo`).
fn module_of(rel: &Path) -> Vec<String> {
    let mut m: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(m.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        m.pop();
    }
    m
}

/// `text` without comments and without `#[cfg(test)]` items (a block to its closing brace
/// at the same indentation, or a one-line item).
fn code_of(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        if trimmed == "#[cfg(test)]" {
            let indent = &line[..line.len() - trimmed.len()];
            let Some(item) = lines.next() else { break };
            if item.trim_end().ends_with('{') {
                let close = format!("{indent}}}");
                for l in lines.by_ref() {
                    if l.trim_end() == close {
                        break;
                    }
                }
            }
            continue;
        }
        if trimmed.starts_with("//") {
            continue;
        }
        let code = line.split(" // ").next().unwrap_or(line);
        out.push_str(code);
        out.push('\n');
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every path in `code` that starts at `crate`, `super`, `self`, or one of `children`, as
/// its segments (a `{…}` group contributes each of its first names).
fn paths(code: &str, children: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        if !is_ident(bytes[i]) || (i > 0 && (is_ident(bytes[i - 1]) || bytes[i - 1] == ':')) {
            i += 1;
            continue;
        }
        let start = i;
        while i < bytes.len() && is_ident(bytes[i]) {
            i += 1;
        }
        let first: String = bytes[start..i].iter().collect();
        let rooted = matches!(first.as_str(), "crate" | "super" | "self");
        if !(rooted || children.contains(&first)) {
            continue;
        }
        let mut segs = vec![first];
        let mut groups = Vec::new();
        while i + 1 < bytes.len() && bytes[i] == ':' && bytes[i + 1] == ':' {
            i += 2;
            if i < bytes.len() && bytes[i] == '{' {
                let end = bytes[i..]
                    .iter()
                    .position(|&c| c == '}')
                    .map_or(bytes.len(), |e| i + e);
                let group: String = bytes[i + 1..end].iter().collect();
                for name in group.split(',') {
                    let name: String = name.trim().chars().take_while(|&c| is_ident(c)).collect();
                    if !name.is_empty() && name != "self" {
                        groups.push(name);
                    }
                }
                i = end;
                break;
            }
            let s = i;
            while i < bytes.len() && is_ident(bytes[i]) {
                i += 1;
            }
            if s == i {
                break;
            }
            segs.push(bytes[s..i].iter().collect());
        }
        if segs.len() > 1 || !groups.is_empty() {
            if groups.is_empty() {
                out.push(segs);
            } else {
                for g in groups {
                    let mut p = segs.clone();
                    p.push(g);
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Which files each file of the crate at `src` uses, by module path.
fn file_graph(src: &Path) -> BTreeMap<Vec<String>, Vec<Vec<String>>> {
    let mut files = Vec::new();
    rs_files(src, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> = files
        .iter()
        .map(|p| (module_of(p.strip_prefix(src).unwrap()), p.clone()))
        .collect();
    let mut graph = BTreeMap::new();
    for (m, p) in &modules {
        let text = std::fs::read_to_string(p).unwrap();
        let code = code_of(&text);
        let is_dir_module = matches!(
            p.file_stem().and_then(|s| s.to_str()),
            Some("mod" | "lib" | "main")
        );
        let children: Vec<String> = if is_dir_module {
            modules
                .keys()
                .filter(|k| k.len() == m.len() + 1 && k.starts_with(m))
                .map(|k| k.last().unwrap().clone())
                .collect()
        } else {
            Vec::new()
        };
        // A parent declaring or re-exporting a child does not use it.
        let code = code
            .lines()
            .filter(|l| !declares_child(l, &children))
            .collect::<Vec<_>>()
            .join("\n");
        let mut uses = Vec::new();
        for path in paths(&code, &children) {
            let mut at: Vec<String> = match path[0].as_str() {
                "crate" => Vec::new(),
                "super" | "self" => {
                    // In a non-directory file, `self` is the file and `super` its parent.
                    let mut at = m.clone();
                    let mut rest = &path[..];
                    while let Some(first) = rest.first() {
                        match first.as_str() {
                            "super" => {
                                at.pop();
                            }
                            "self" => {}
                            _ => break,
                        }
                        rest = &rest[1..];
                    }
                    at.extend(rest.iter().cloned());
                    resolve(&modules, at, m, &mut uses);
                    continue;
                }
                _ => m.clone(),
            };
            let skip = usize::from(path[0] == "crate");
            at.extend(path[skip..].iter().cloned());
            resolve(&modules, at, m, &mut uses);
        }
        uses.sort();
        uses.dedup();
        graph.insert(m.clone(), uses);
    }
    graph
}

/// `mod x;`, or a re-export of a child (`pub use child::…`, `pub use self::child::…`).
fn declares_child(line: &str, children: &[String]) -> bool {
    let l = line.trim_start();
    let vis = ["pub(crate) ", "pub(super) ", "pub "]
        .iter()
        .find_map(|v| l.strip_prefix(v));
    let l = vis.unwrap_or(l);
    if l.starts_with("mod ") {
        return true;
    }
    let Some(path) = vis.and_then(|l| l.strip_prefix("use ")) else {
        return false;
    };
    let path = path.strip_prefix("self::").unwrap_or(path);
    children.iter().any(|c| path.starts_with(&format!("{c}::")))
}

/// Records the deepest file among the prefixes of `path`, unless it is `from` itself or a
/// directory module's root (the crate root: `crate::error` is a re-exported crate).
fn resolve(
    modules: &BTreeMap<Vec<String>, PathBuf>,
    mut path: Vec<String>,
    from: &[String],
    uses: &mut Vec<Vec<String>>,
) {
    while !path.is_empty() && !modules.contains_key(&path) {
        path.pop();
    }
    if !path.is_empty() && path != from {
        uses.push(path);
    }
}

/// The strongly connected components of more than one file (Tarjan).
fn cycles(graph: &BTreeMap<Vec<String>, Vec<Vec<String>>>) -> Vec<Vec<String>> {
    struct State<'g> {
        graph: &'g BTreeMap<Vec<String>, Vec<Vec<String>>>,
        index: BTreeMap<&'g [String], usize>,
        low: BTreeMap<&'g [String], usize>,
        stack: Vec<&'g [String]>,
        found: Vec<Vec<String>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g [String]) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        for w in s.graph.get(v).into_iter().flatten() {
            let w: &'g [String] = w;
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.stack.contains(&w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                comp.push(w.join("::"));
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.found.push(comp);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_slice()) {
            visit(&mut s, v);
        }
    }
    s.found
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_two_files_of_a_crate_use_each_other() {
    let mut found = Vec::new();
    let mut edges = 0;
    for krate in CRATES {
        let graph = file_graph(&root().join(krate));
        edges += graph.values().map(Vec::len).sum::<usize>();
        for c in cycles(&graph) {
            found.push(format!("{krate}: {}", c.join(" ↔ ")));
        }
    }
    assert!(found.is_empty(), "file cycles:\n{}", found.join("\n"));
    // The graph is read at all: the crates' files name each other hundreds of times.
    assert!(edges > 200, "{edges} uses between files");
}

#[test]
fn the_checker_sees_a_cycle_through_a_parent_and_skips_only_test_items() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("a")).unwrap();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\n").unwrap();
    // A parent that uses its child, and the child that uses what the parent defines.
    std::fs::write(
        src.join("a/mod.rs"),
        "mod c;\npub use c::C;\npub struct P;\nfn f() { c::g(); }\n",
    )
    .unwrap();
    std::fs::write(src.join("a/c.rs"), "use super::P;\npub fn g() {}\n").unwrap();
    // A use through `crate::` after a test item counts; the test item's does not.
    std::fs::write(
        src.join("b.rs"),
        "#[cfg(test)]\nmod tests {\n    use crate::a::c::g;\n}\npub fn h() { crate::a::c::g(); }\n",
    )
    .unwrap();
    let graph = file_graph(src);
    assert_eq!(
        cycles(&graph),
        vec![vec!["a".to_string(), "a::c".to_string()]]
    );
    assert_eq!(
        graph[&vec!["b".to_string()]],
        vec![vec!["a".to_string(), "c".to_string()]]
    );
}

#[test]
fn no_file_holds_more_than_500_lines_of_code_besides_its_tests() {
    let mut long = Vec::new();
    for krate in CRATES {
        let mut files = Vec::new();
        rs_files(&root().join(krate), &mut files);
        for p in files {
            let rel = p
                .strip_prefix(root())
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if GENERATED.contains(&rel.as_str()) {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let lines = text
                .lines()
                .take_while(|l| l.trim_end() != "#[cfg(test)]")
                .count();
            if lines > MAX_LINES {
                long.push(format!("{rel}: {lines}"));
            }
        }
    }
    assert!(
        long.is_empty(),
        "over {MAX_LINES} lines:\n{}",
        long.join("\n")
    );
}
