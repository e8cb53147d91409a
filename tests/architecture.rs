//! The invariants ARCHITECTURE.md states that a test can check: which layer may import which,
//! no import cycle among the experiment modules, a library free of the clock, the process
//! environment, global random generators, printing and `anyhow`, file access only in the modules
//! whose job it is, and a code map that names every source file.
//!
//! The checks read the source text (each file up to its `#[cfg(test)]` module, which by the
//! project's layout comes last), so they see exactly what the library compiles.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `src/`, relative to the repository root, sorted.
fn sources() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("read src") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path.strip_prefix(common::root()).expect("under the root").to_owned());
            }
        }
    }
    let mut out = Vec::new();
    walk(&common::root().join("src"), &mut out);
    out.sort();
    assert!(out.len() > 30, "found only {out:?}");
    out
}

/// The library code of a file: its text up to its test module, without comments (so that a
/// doc comment naming `std::fs` or another layer is not an import).
fn library_code(file: &Path) -> String {
    let text = std::fs::read_to_string(common::root().join(file)).expect("read source");
    let mut code = String::new();
    for line in text.lines() {
        if line.starts_with("#[cfg(test)]") {
            break;
        }
        let line = match line.find("//") {
            // A `//` inside a string literal ("http://…") would be cut too; no such literal
            // names a module path, so cutting it only ever hides text, never invents an import.
            Some(at) => &line[..at],
            None => line,
        };
        code.push_str(line);
        code.push('\n');
    }
    code
}

/// The top-level module a library file belongs to (`src/sim/env.rs` → `sim`, `src/num.rs` →
/// `num`); `None` for the binary's files and `lib.rs`.
fn layer(file: &Path) -> Option<String> {
    let rest = file.strip_prefix("src").expect("under src");
    let first = rest.components().next()?.as_os_str().to_string_lossy().into_owned();
    match first.as_str() {
        "main.rs" | "cli.rs" | "lib.rs" => None,
        name => Some(name.trim_end_matches(".rs").to_owned()),
    }
}

/// The other top-level modules a piece of code names as `crate::<module>`.
fn imports(code: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for (at, _) in code.match_indices("crate::") {
        // `qavoid::crate::` never occurs; a preceding identifier character would make this
        // part of a longer name (`mycrate::`), which no module uses.
        let name: String = code[at + "crate::".len()..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        found.insert(name);
    }
    found
}

/// The layers, lowest first, and what each may import. A layer imports only layers below it.
const ALLOWED: &[(&str, &[&str])] = &[
    ("lane", &[]),
    ("num", &["lane"]),
    ("seed", &[]),
    ("atomic", &[]),
    ("lock", &[]),
    ("stats", &["num"]),
    ("sim", &["num", "lane", "seed"]),
    ("agent", &["num", "lane", "seed", "sim"]),
    ("work", &["atomic"]),
    ("experiment", &["num", "lane", "seed", "sim", "agent", "stats", "work"]),
    // output writes what summaries hold: it computes no statistic (no `stats`), runs nothing.
    ("output", &["num", "lane", "seed", "sim", "agent", "experiment", "work", "atomic"]),
];

#[test]
fn each_layer_imports_only_the_layers_below_it() {
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED.iter().copied().collect();
    let mut checked = BTreeSet::new();
    for file in sources() {
        let Some(layer) = layer(&file) else { continue };
        let may = allowed.get(layer.as_str()).unwrap_or_else(|| {
            panic!("{}: top-level module `{layer}` is not in ARCHITECTURE's layer list", file.display())
        });
        for import in imports(&library_code(&file)) {
            assert!(
                import == layer || may.contains(&import.as_str()),
                "{} (layer `{layer}`) imports crate::{import}; `{layer}` may import only {may:?}",
                file.display()
            );
        }
        checked.insert(layer);
    }
    let every: BTreeSet<String> = ALLOWED.iter().map(|(l, _)| (*l).to_owned()).collect();
    assert_eq!(checked, every, "a layer has no file, or the list is stale");
}

#[test]
fn the_agents_see_the_simulator_only_through_percepts_and_geometry() {
    const SEEN: &[&str] =
        &["crate::sim::env::Percepts", "crate::sim::env::SeenMover", "crate::sim::geometry::"];
    for file in sources() {
        if !file.starts_with("src/agent") {
            continue;
        }
        let code = library_code(&file);
        for (at, _) in code.match_indices("crate::sim::") {
            let rest = &code[at..];
            assert!(
                SEEN.iter().any(|s| rest.starts_with(s)),
                "{} reaches into the simulator: {}",
                file.display(),
                rest.lines().next().unwrap_or_default()
            );
        }
    }
}

#[test]
fn the_layer_check_would_catch_a_forbidden_import() {
    // The checker itself can fail: the statistics reached from output, the agents from sim.
    assert!(imports("use crate::stats::bootstrap_ci;\nlet x = 1;").contains("stats"));
    assert!(imports("fn f() { crate::agent::explore::greedy(&q) }").contains("agent"));
    assert!(imports("// use crate::stats::x;").contains("stats"), "raw text still sees it");
    let file = PathBuf::from("src/output/figures.rs");
    assert_eq!(layer(&file).as_deref(), Some("output"));
    assert_eq!(layer(Path::new("src/num.rs")).as_deref(), Some("num"));
    assert_eq!(layer(Path::new("src/main.rs")), None);
}

/// Within `experiment/`, which module imports which (`super::x` or `crate::experiment::x`).
fn experiment_graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut graph = BTreeMap::new();
    for file in sources() {
        if !file.starts_with("src/experiment") {
            continue;
        }
        let name = file.file_stem().expect("a name").to_string_lossy().into_owned();
        if name == "mod" {
            continue;
        }
        let code = library_code(&file);
        let mut uses = BTreeSet::new();
        for prefix in ["super::", "crate::experiment::"] {
            for (at, _) in code.match_indices(prefix) {
                let other: String = code[at + prefix.len()..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !other.is_empty() && other != name {
                    uses.insert(other);
                }
            }
        }
        graph.insert(name, uses);
    }
    graph
}

/// A cycle in `graph`, if any (depth-first search).
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|n| n == node) {
            let mut c = path[at..].to_vec();
            c.push(node.to_owned());
            return Some(c);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn the_experiment_modules_import_each_other_without_a_cycle() {
    let graph = experiment_graph();
    assert!(graph.len() >= 8, "{graph:?}");
    assert!(graph["run"].contains("log") && graph["qmap"].contains("log"), "{graph:?}");
    assert_eq!(cycle(&graph), None, "an import cycle among the experiment modules");
    // And the search finds one where there is one (qmap ↔ run, as it once was).
    let mut with = graph.clone();
    with.get_mut("qmap").expect("qmap").insert("run".into());
    with.get_mut("run").expect("run").insert("qmap".into());
    assert!(cycle(&with).is_some());
}

/// Names the library must not use outside tests, and why.
const FORBIDDEN: &[(&str, &str)] = &[
    ("anyhow", "the library returns typed errors (anyhow is for main.rs)"),
    ("std::env", "the library reads no environment variable or argument"),
    ("Instant", "the library reads no clock"),
    ("SystemTime", "the library reads no clock"),
    ("thread_rng", "every random draw comes from a seeded stream"),
    ("rand::rng(", "every random draw comes from a seeded stream"),
    ("rand::random", "every random draw comes from a seeded stream"),
    ("println!", "the library prints nothing (main.rs prints)"),
    ("eprintln!", "the library prints nothing (main.rs prints)"),
    ("current_exe", "the binary passes its own path in"),
    ("current_dir", "the binary passes its working folder in"),
];

#[test]
fn the_library_reads_no_clock_environment_or_global_generator_and_prints_nothing() {
    for file in sources() {
        if layer(&file).is_none() && !file.ends_with("lib.rs") {
            continue;
        }
        let code = library_code(&file);
        for (name, why) in FORBIDDEN {
            assert!(!code.contains(name), "{} uses `{name}`: {why}", file.display());
        }
    }
}

/// The library files that may touch the file system, and the ones that may start a process.
const FILE_IO: &[&str] = &[
    "src/atomic.rs",
    "src/lock.rs",
    "src/experiment/catalog.rs",
    "src/experiment/spec.rs",
    "src/work/store.rs",
    "src/work/slurm.rs",
];
const PROCESSES: &[&str] = &["src/output/mod.rs", "src/work/slurm.rs"];

#[test]
fn only_the_io_modules_touch_files_or_start_processes() {
    for file in sources() {
        if layer(&file).is_none() {
            continue;
        }
        let code = library_code(&file);
        let path = file.to_string_lossy().replace('\\', "/");
        let io = FILE_IO.contains(&path.as_str()) || path.starts_with("src/output/");
        for name in ["std::fs", "fs::", "File::", "OpenOptions"] {
            assert!(io || !code.contains(name), "{path} uses `{name}` but is not an I/O module");
        }
        let spawns = code.contains("process::Command") || code.contains("Command::new(\"");
        assert!(!spawns || PROCESSES.contains(&path.as_str()), "{path} starts a process");
    }
    // sim and agent are pure: not even output's folder rules apply to them.
    for file in sources() {
        let path = file.to_string_lossy().replace('\\', "/");
        if path.starts_with("src/sim/") || path.starts_with("src/agent/") {
            let code = library_code(&file);
            assert!(!code.contains("std::io") && !code.contains("std::process"), "{path} does I/O");
        }
    }
}

#[test]
fn architecture_md_names_every_source_file_and_no_missing_one() {
    let doc = std::fs::read_to_string(common::root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let files = sources();
    let name_of = |f: &Path| f.file_name().expect("a name").to_string_lossy().into_owned();
    for file in &files {
        let rel = file.strip_prefix("src").expect("under src");
        let name = name_of(file);
        let full = rel.to_string_lossy().replace('\\', "/");
        // A file is named by its path (`src/output/plot/heat.rs`, `output/plot/heat.rs`), or by
        // its name in backticks (`heat.rs`) in its folder's section, where the name is unique.
        // A name several folders share (`mod.rs`) must appear under its folder's heading.
        let unique = files.iter().filter(|f| name_of(f) == name).count() == 1;
        let named = doc.contains(&format!("`{full}`"))
            || doc.contains(&format!("`src/{full}`"))
            || (unique && doc.contains(&format!("`{name}`")))
            || in_section(&doc, rel.parent().expect("a folder"), &name);
        assert!(named, "ARCHITECTURE.md does not name src/{full}");
    }
    // Every `something.rs` it names exists.
    let known: BTreeSet<String> = files
        .iter()
        .flat_map(|f| {
            let rel = f.strip_prefix("src").expect("under src");
            [
                rel.file_name().expect("a name").to_string_lossy().into_owned(),
                rel.to_string_lossy().replace('\\', "/"),
                f.to_string_lossy().replace('\\', "/"),
            ]
        })
        .collect();
    for (at, _) in doc.match_indices(".rs`") {
        let start = doc[..at].rfind('`').expect("an opening backtick") + 1;
        let named = format!("{}.rs", &doc[start..at]);
        let outside_src =
            named.starts_with("tests/") || named.starts_with("benches/") || named.starts_with("examples/");
        assert!(
            outside_src || known.contains(&named),
            "ARCHITECTURE.md names `{named}`, which is not a file under src/"
        );
        if outside_src {
            assert!(
                common::root().join(&named).is_file(),
                "ARCHITECTURE.md names `{named}`, which does not exist"
            );
        }
    }
}

/// `name` appears in backticks in the section headed by `folder`'s path (`### \`src/work/\``).
fn in_section(doc: &str, folder: &Path, name: &str) -> bool {
    let heading = format!("### `src/{}/`", folder.to_string_lossy().replace('\\', "/"));
    let Some(at) = doc.find(&heading) else { return false };
    let section = &doc[at + heading.len()..];
    let section = &section[..section.find("\n### ").unwrap_or(section.len())];
    section.contains(&format!("`{name}`"))
}
