//! Modules in a layered order (docs/ARCHITECTURE.md): within each crate of the binary's stack no
//! two modules use each other, directly or around a loop, so each crate's modules can be read
//! lowest first. Found by reading the sources' `crate::` paths (unit tests left out: a test may
//! reach anywhere).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const CRATES: [&str; 5] = ["files", "apps", "engine", "adapters", "scenarios"];

/// Module name of a source file: `grasp` for `src/grasp.rs`, `cmd::run` for `src/cmd/run.rs`,
/// `cmd` for `src/cmd/mod.rs`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .filter(|p| p != "mod")
        .collect();
    parts.join("::")
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The modules a source file names through `crate::…` (and `super::…` in a submodule).
fn references(text: &str, me: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap();
    let parent = me.rsplit_once("::").map(|(p, _)| p.to_string());
    let mut paths: Vec<String> = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + 7..];
        let end = rest
            .find(|c: char| {
                !(c.is_alphanumeric()
                    || c == '_'
                    || c == ':'
                    || c == '{'
                    || c == ','
                    || c == ' '
                    || c == '\n')
            })
            .unwrap_or(rest.len());
        let seg = &rest[..end];
        // `crate::{a, b::c}` lists several paths
        if let Some(list) = seg.strip_prefix('{') {
            paths.extend(list.split(',').map(|p| p.trim().to_string()));
        } else {
            paths.push(seg.split([' ', '\n', ',']).next().unwrap().to_string());
        }
    }
    if let Some(p) = &parent {
        let mut rest = code;
        while let Some(i) = rest.find("super::") {
            rest = &rest[i + 7..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            paths.push(format!("{p}::{name}"));
        }
    }
    let mut found = BTreeSet::new();
    for path in paths {
        let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
        // the longest prefix that is a module
        for n in (1..=segs.len()).rev() {
            let m = segs[..n].join("::");
            if modules.contains(&m) {
                if m != me {
                    found.insert(m);
                }
                break;
            }
        }
    }
    found
}

/// A cycle in `graph`, if there is one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for d in graph.get(n).into_iter().flatten() {
            match state.get(d.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|s| s == d).unwrap();
                    let mut c = stack[at..].to_vec();
                    c.push(d.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(d, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

fn module_graph(krate: &str) -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(krate)
        .join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let named: Vec<(String, String)> = files
        .iter()
        .map(|f| (module_of(&src, f), std::fs::read_to_string(f).unwrap()))
        .filter(|(m, _)| m != "lib" && m != "main" && !m.starts_with("bin"))
        .collect();
    let modules: BTreeSet<String> = named.iter().map(|(m, _)| m.clone()).collect();
    named
        .iter()
        .map(|(m, text)| {
            let mut refs = references(text, m, &modules);
            // a parent module's declarations of its children are not uses
            refs.retain(|r| !r.starts_with(&format!("{m}::")));
            (m.clone(), refs)
        })
        .collect()
}

#[test]
fn no_module_cycles_in_the_binary_stack() {
    for krate in CRATES {
        let graph = module_graph(krate);
        assert!(graph.len() > 1, "{krate}: no modules found");
        if let Some(c) = cycle(&graph) {
            panic!(
                "`{krate}`: modules use each other around a loop: {}",
                c.join(" -> ")
            );
        }
    }
}

/// The check can fail: a loop written into a graph is found.
#[test]
fn a_module_cycle_is_found() {
    let modules: BTreeSet<String> = ["a", "b", "cmd", "cmd::x"].map(String::from).into();
    let refs_a = references("use crate::{b, cmd::x::Thing};", "a", &modules);
    assert_eq!(refs_a, ["b", "cmd::x"].map(String::from).into());
    let refs_x = references(
        "use super::helper; fn f() { crate::a::g() }",
        "cmd::x",
        &modules,
    );
    assert_eq!(refs_x, ["a", "cmd"].map(String::from).into());
    let graph: BTreeMap<String, BTreeSet<String>> = [
        ("a".to_string(), refs_a),
        ("b".to_string(), ["a".to_string()].into()),
        ("cmd::x".to_string(), refs_x),
    ]
    .into();
    let c = cycle(&graph).expect("a -> b -> a");
    assert_eq!(c.first(), c.last());
}
