//! The folder order of `src/` is the pipeline: a module imports only from its own stage or
//! from earlier ones, and no two library files import each other in a loop. The stages, in
//! order, are listed in [`STAGES`] (and in docs/architecture.md). Unit tests (`#[cfg(test)]`
//! modules) and the binary (`main.rs`, `cli/`) are not part of the graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules of the library, earliest stage first.
const STAGES: [&str; 12] = [
    "error",
    "io",
    "geometry",
    "constraints",
    "nullspace",
    "lp",
    "sample",
    "analysis",
    "run",
    "studies",
    "export",
    "plot",
];

/// Most lines a file in `src/` may have.
const MAX_LINES: usize = 700;

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Module path of a library file: `src/nullspace/wheels.rs` -> ["nullspace", "wheels"].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).expect("under src");
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// The library code of a file: comments and unit-test modules removed.
fn code(text: &str) -> String {
    let cut = text.find("#[cfg(test)]").unwrap_or(text.len());
    text[..cut]
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every `crate::a::b::…` path in `code`, as its segments.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let tail = &rest[i + 7..];
        let end = tail
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(tail.len());
        let segs: Vec<String> = tail[..end]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        if !segs.is_empty() {
            out.push(segs);
        }
        rest = &tail[end..];
    }
    out
}

struct Graph {
    edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
}

fn graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rs_files(&src, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> = files
        .iter()
        .filter(|f| {
            let m = module_of(&src, f);
            !m.is_empty() && m[0] != "main" && m[0] != "cli"
        })
        .map(|f| (module_of(&src, f), f.clone()))
        .collect();
    let mut edges = BTreeMap::new();
    for (m, f) in &modules {
        let text = std::fs::read_to_string(f).expect("read");
        let mut to = BTreeSet::new();
        for p in crate_paths(&code(&text)) {
            // The longest prefix that is a module file; `crate::Result` etc. is lib.rs.
            let target = (1..=p.len())
                .rev()
                .map(|k| p[..k].to_vec())
                .find(|k| modules.contains_key(k));
            if let Some(t) = target {
                if &t != m {
                    to.insert(t);
                }
            }
        }
        edges.insert(m.clone(), to);
    }
    Graph { edges }
}

fn stage(m: &[String]) -> usize {
    STAGES
        .iter()
        .position(|s| *s == m[0])
        .unwrap_or_else(|| panic!("module {} is in no stage: add it to STAGES", m.join("::")))
}

#[test]
fn modules_import_only_from_their_own_or_earlier_stages() {
    let g = graph();
    let mut upward = Vec::new();
    for (m, to) in &g.edges {
        for t in to {
            if stage(t) > stage(m) {
                upward.push(format!("{} imports {}", m.join("::"), t.join("::")));
            }
        }
    }
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

/// A cycle of the directed graph `edges`, if any (depth-first search with colours).
fn find_cycle(edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    fn visit<'a>(
        edges: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        m: &'a Vec<String>,
        colour: &mut BTreeMap<&'a Vec<String>, u8>,
        path: &mut Vec<&'a Vec<String>>,
    ) -> Option<Vec<String>> {
        colour.insert(m, 1);
        path.push(m);
        for t in edges.get(m).into_iter().flatten() {
            match colour.get(t).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|p| *p == t).unwrap_or(0);
                    let mut c: Vec<String> = path[start..].iter().map(|p| p.join("::")).collect();
                    c.push(t.join("::"));
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(edges, t, colour, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        colour.insert(m, 2);
        None
    }
    let mut colour = BTreeMap::new();
    for m in edges.keys() {
        if colour.get(m).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(edges, m, &mut colour, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_two_library_files_import_each_other_in_a_loop() {
    if let Some(c) = find_cycle(&graph().edges) {
        panic!("import loop: {}", c.join(" -> "));
    }
}

#[test]
fn the_checks_see_an_upward_import_and_a_loop() {
    // The parser finds paths in code and ignores comments and unit tests.
    let text = "use crate::run::Setup;\n// crate::plot::x\nfn f() { crate::io::write_atomic(p, b) }\n#[cfg(test)]\nmod tests { use crate::studies; }";
    let p = crate_paths(&code(text));
    assert_eq!(
        p,
        vec![
            vec!["run".to_string(), "Setup".into()],
            vec!["io".into(), "write_atomic".into()]
        ]
    );
    assert!(stage(&["run".into()]) > stage(&["geometry".into()]));
    // The cycle search finds a loop of three and accepts a chain.
    let m = |s: &str| vec![s.to_string()];
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    edges.insert(m("a"), [m("b")].into());
    edges.insert(m("b"), [m("c")].into());
    edges.insert(m("c"), BTreeSet::new());
    assert!(find_cycle(&edges).is_none());
    edges.insert(m("c"), [m("a")].into());
    assert_eq!(find_cycle(&edges).map(|c| c.len()), Some(4));
}

#[test]
fn no_file_in_src_is_longer_than_the_limit() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rs_files(&src, &mut files);
    let mut long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).expect("read").lines().count();
            (n > MAX_LINES).then(|| format!("{} has {n} lines", f.display()))
        })
        .collect();
    long.sort();
    assert!(
        long.is_empty(),
        "files over {MAX_LINES} lines:\n{}",
        long.join("\n")
    );
}
