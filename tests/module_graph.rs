//! No import cycles between the library's modules, nor between the
//! binary's, and no source file over 700 lines.
//!
//! The check reads `src/` (the library: not `main.rs` and `cli/`, which
//! are the binary) and builds the graph of `crate::…`, `super::…` and
//! `self::…` paths of non-test code. Two modules are compared at the level
//! just below their lowest common ancestor: an edge from `ga::island` to
//! `fitness` is an edge `ga → fitness`, one from `transport::iceoryx::worker`
//! to `transport::messages` is `iceoryx → messages` inside `transport`. A
//! path from a module to one of its own ancestors (a child using what its
//! parent defines or re-exports) is containment, not a dependency, and is
//! not counted. Each folder's graph, the crate root's included, must be
//! acyclic.
//!
//! Why not `cargo modules dependencies --lib --acyclic`: cargo-modules 0.28
//! needs rustc 1.98 (this toolchain is 1.95); 0.27 takes 21 minutes to
//! install on the 2-core CI machine, and on this crate it reports
//! item-level "cycles" that are not imports (an error enum and its field
//! `source`; `PerceptionConfig` and its serde default fn, even with
//! `--no-fns --no-types --no-traits`). Tried on 2026-12-16.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Module = Vec<String>;

/// Module path of a source file under `src/`.
fn module_of(rel: &Path) -> Module {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap_or_default();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// The source without comments and without `#[cfg(test)]` items.
fn strip(src: &str) -> String {
    let mut code = String::new();
    for line in src.lines() {
        let line = match line.find("//") {
            Some(i) if !line[..i].contains('"') => &line[..i],
            _ => line,
        };
        code.push_str(line);
        code.push('\n');
    }
    // Drop each `#[cfg(test)]` item: up to its `;` or its matching `}`.
    while let Some(at) = code.find("#[cfg(test)]") {
        let rest = &code[at..];
        let end = match (rest.find(';'), rest.find('{')) {
            (Some(semi), Some(brace)) if semi < brace => at + semi + 1,
            (Some(semi), None) => at + semi + 1,
            (_, Some(brace)) => {
                let mut depth = 0usize;
                let mut end = code.len();
                for (i, ch) in code[at + brace..].char_indices() {
                    match ch {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = at + brace + i + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (None, None) => code.len(),
        };
        code.replace_range(at..end, "");
    }
    code
}

/// Every path the code names, brace groups expanded, as its segments
/// (the first is `crate`, `super` or `self`).
fn paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    for start in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(i) = code[from..].find(start) {
            let at = from + i;
            from = at + start.len();
            let boundary = at == 0 || {
                let c = bytes[at - 1] as char;
                !(c.is_alphanumeric() || c == '_' || c == ':')
            };
            if boundary {
                expand(&code[at..], Vec::new(), &mut out);
            }
        }
    }
    out
}

/// Expands the path at the start of `text` (after `prefix`) into `out`.
fn expand(text: &str, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    let mut segs = prefix;
    let mut rest = text;
    loop {
        let len = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if len == 0 {
            break;
        }
        segs.push(rest[..len].to_string());
        rest = &rest[len..];
        if let Some(r) = rest.strip_prefix("::") {
            rest = r.trim_start();
            if let Some(group) = rest.strip_prefix('{') {
                let mut depth = 1usize;
                let mut item = String::new();
                for ch in group.chars() {
                    match ch {
                        '{' => depth += 1,
                        '}' => depth -= 1,
                        _ => {}
                    }
                    if depth == 0 || (ch == ',' && depth == 1) {
                        let t = item.trim();
                        if !t.is_empty() && t != "self" {
                            expand(t, segs.clone(), out);
                        }
                        item.clear();
                        if depth == 0 {
                            break;
                        }
                    } else {
                        item.push(ch);
                    }
                }
                out.push(segs);
                return;
            }
        } else {
            break;
        }
    }
    out.push(segs);
}

/// The deepest module a path from `here` names.
fn resolve(here: &Module, path: &[String], modules: &BTreeSet<Module>) -> Module {
    let mut segs = path.iter().peekable();
    let mut at: Module = match segs.peek().map(|s| s.as_str()) {
        Some("crate") => {
            segs.next();
            Vec::new()
        }
        _ => here.clone(),
    };
    while let Some(s) = segs.peek() {
        match s.as_str() {
            "super" => {
                at.pop();
            }
            "self" => {}
            _ => break,
        }
        segs.next();
    }
    for s in segs {
        let mut next = at.clone();
        next.push(s.clone());
        if modules.contains(&next) {
            at = next;
        } else {
            break;
        }
    }
    at
}

/// Edges per folder: parent → (child → children it depends on).
type Graphs = BTreeMap<Module, BTreeMap<String, BTreeSet<String>>>;

fn graphs(sources: &BTreeMap<Module, String>) -> Graphs {
    let modules: BTreeSet<Module> = sources.keys().cloned().collect();
    let mut g: Graphs = BTreeMap::new();
    for (m, src) in sources {
        for p in paths(&strip(src)) {
            let target = resolve(m, &p, &modules);
            let common = m.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if common == m.len() || common == target.len() {
                continue; // the same module, or an ancestor or descendant
            }
            g.entry(m[..common].to_vec())
                .or_default()
                .entry(m[common].clone())
                .or_default()
                .insert(target[common].clone());
        }
    }
    g
}

/// The first cycle found, as `a -> b -> … -> a`, per folder.
fn cycles(g: &Graphs) -> Vec<String> {
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            let mut c = stack[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        stack.push(n.to_string());
        for next in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(next, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(n.to_string());
        None
    }
    let mut found = Vec::new();
    for (parent, edges) in g {
        let mut done = BTreeSet::new();
        for n in edges.keys() {
            if let Some(c) = visit(n, edges, &mut Vec::new(), &mut done) {
                let at = if parent.is_empty() {
                    "crate".to_string()
                } else {
                    format!("crate::{}", parent.join("::"))
                };
                found.push(format!("in {at}: {}", c.join(" -> ")));
                break;
            }
        }
    }
    found
}

/// The binary's modules: `main.rs` as its root and `cli/` below it.
fn binary_sources() -> BTreeMap<Module, String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = BTreeMap::new();
    out.insert(
        Vec::new(),
        std::fs::read_to_string(src.join("main.rs")).unwrap(),
    );
    for e in std::fs::read_dir(src.join("cli")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "rs") {
            let rel = p.strip_prefix(&src).unwrap();
            out.insert(module_of(rel), std::fs::read_to_string(&p).unwrap());
        }
    }
    out
}

/// The library's modules (`src/` but the binary), and the transport
/// crate's modules it re-exports at its root (`pub use fuzzy_irl_transport
/// as transport;`, `pub use fuzzy_irl_transport::{fault, …};`), each as a
/// module with no source here: a use of them is an edge, and they use
/// nothing of the library (the crate cannot: it does not depend on it).
fn library_sources() -> BTreeMap<Module, String> {
    let mut out = sources_under(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    for name in transport_reexports(&out[&Vec::new()]) {
        out.insert(vec![name], String::new());
    }
    out
}

/// The names `lib` re-exports from the transport crate.
fn transport_reexports(lib: &str) -> Vec<String> {
    let mut names = Vec::new();
    for line in lib.lines() {
        let line = line.trim();
        if let Some(alias) = line
            .strip_prefix("pub use fuzzy_irl_transport as ")
            .and_then(|r| r.strip_suffix(';'))
        {
            names.push(alias.to_string());
        } else if let Some(group) = line
            .strip_prefix("pub use fuzzy_irl_transport::{")
            .and_then(|r| r.strip_suffix("};"))
        {
            names.extend(group.split(',').map(|n| n.trim().to_string()));
        }
    }
    names
}

/// The modules of the crate whose sources are in `src` (its `lib.rs` the
/// root), without the binary (`main.rs`, `cli/`) and test modules.
fn sources_under(src: &Path) -> BTreeMap<Module, String> {
    let src = src.to_path_buf();
    let mut out = BTreeMap::new();
    let mut dirs = vec![src.clone()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(&src).unwrap().to_path_buf();
            if rel == Path::new("main.rs") || rel.starts_with("cli") {
                continue; // the binary
            }
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let m = module_of(&rel);
                if m.iter().any(|s| s == "tests") {
                    continue; // test modules in their own files
                }
                out.insert(m, std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    out
}

fn tree(files: &[(&str, &str)]) -> BTreeMap<Module, String> {
    files
        .iter()
        .map(|(path, src)| (module_of(Path::new(path)), src.to_string()))
        .collect()
}

#[test]
fn the_checker_finds_cycles_and_ignores_containment_and_tests() {
    let cyclic = tree(&[
        ("lib.rs", "pub mod a; pub mod b;"),
        ("a.rs", "use crate::b::Thing;"),
        ("b/mod.rs", "pub mod inner;"),
        ("b/inner.rs", "use crate::{a::{X, Y}, b::Z};"),
    ]);
    let found = cycles(&graphs(&cyclic));
    assert_eq!(found, vec!["in crate: a -> b -> a".to_string()]);

    let nested = tree(&[
        ("lib.rs", "pub mod t;"),
        ("t/mod.rs", "pub mod x; pub mod y; pub use x::X;"),
        (
            "t/x.rs",
            "use super::y::Y; // crate::t::z is only a comment",
        ),
        ("t/y.rs", "fn f() { let _ = super::x::X::new(); }"),
    ]);
    assert_eq!(
        cycles(&graphs(&nested)),
        vec!["in crate::t: x -> y -> x".to_string()]
    );

    let fine = tree(&[
        ("lib.rs", "pub mod a; pub mod b;"),
        ("a/mod.rs", "mod grid; use grid::G; pub struct F;"),
        ("a/grid.rs", "use crate::a::F; use super::F as G2;"),
        (
            "b.rs",
            "use crate::a::F;\n#[cfg(test)]\nmod tests {\n    use crate::b::X; fn f() { crate::a::F; }\n}\n",
        ),
    ]);
    assert!(cycles(&graphs(&fine)).is_empty());
}

/// The transport crate's modules do not import each other in a circle
/// (that it imports nothing of the library, Cargo keeps: it does not
/// depend on the library).
#[test]
fn the_transport_crate_has_no_import_cycles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sources = sources_under(&root.join("transport/src"));
    assert!(sources.len() > 15, "read only {} modules", sources.len());
    let g = graphs(&sources);
    assert!(g[&Vec::new()]["remote"].contains("messages"), "{g:?}");
    let found = cycles(&g);
    assert!(found.is_empty(), "import cycles: {found:#?}");
    let lib = std::fs::read_to_string(root.join("src/lib.rs")).unwrap();
    assert_eq!(
        transport_reexports(&lib),
        ["transport", "fault", "interrupt", "say", "wire"],
        "the library's root re-exports of the transport crate"
    );
}

#[test]
fn the_library_has_no_import_cycles() {
    let sources = library_sources();
    assert!(sources.len() > 30, "read only {} modules", sources.len());
    let g = graphs(&sources);
    // The graph is not empty: the check sees the real dependencies.
    assert!(g[&Vec::new()]["ga"].contains("fitness"), "{g:?}");
    let found = cycles(&g);
    assert!(found.is_empty(), "import cycles: {found:#?}");
}

/// The binary's subcommand modules (`src/cli/`) do not import each other
/// in a circle either (`coordinator` once used `learn`'s flags and `learn`
/// its worker machinery).
#[test]
fn the_binary_has_no_import_cycles() {
    let sources = binary_sources();
    assert!(sources.len() > 10, "read only {} modules", sources.len());
    let g = graphs(&sources);
    let cli = &g[&vec!["cli".to_string()]];
    assert!(cli["coordinator"].contains("learn"), "{g:?}");
    assert!(cli["learn"].contains("crew"), "{g:?}");
    let found = cycles(&g);
    assert!(found.is_empty(), "import cycles: {found:#?}");
}

/// No source file of the crate, its tests, benches, worker binary or fuzz
/// targets is over 700 lines: a file that grows past that is split by
/// responsibility.
#[test]
fn no_source_file_is_over_700_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut dirs: Vec<std::path::PathBuf> = [
        "src",
        "tests",
        "benches",
        "transport/src",
        "workers",
        "fuzz/src",
        "fuzz/fuzz_targets",
        "examples",
    ]
    .iter()
    .map(|d| root.join(d))
    .collect();
    let mut seen = 0;
    while let Some(d) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                if !p.ends_with("target") {
                    dirs.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                let lines = std::fs::read_to_string(&p).unwrap().lines().count();
                assert!(
                    lines <= 700,
                    "{} has {lines} lines (at most 700)",
                    p.display()
                );
                seen += 1;
            }
        }
    }
    assert!(seen > 80, "only {seen} files read");
}

/// Each code-map entry of `docs/ARCHITECTURE.md` (`- **`name`**` or
/// `- **`name/`**`, under "## Code map") and the modules its "Uses …"
/// sentence names: `Uses nothing.` or `Uses `a`, `b` and `c`.`.
fn documented_uses(page: &str) -> BTreeMap<String, Option<BTreeSet<String>>> {
    let map = page
        .split("\n## Code map")
        .nth(1)
        .and_then(|rest| rest.split("\n## ").next())
        .expect("docs/ARCHITECTURE.md has a `## Code map` section");
    let mut out = BTreeMap::new();
    for entry in map.split("\n- **`").skip(1) {
        let name_end = entry
            .find('`')
            .expect("an entry's name ends with a backtick");
        let name = entry[..name_end].trim_end_matches('/').to_string();
        // The entry runs to the next top-level bullet or paragraph.
        let body = entry.split("\n\n").next().unwrap_or(entry);
        let flat = body.split_whitespace().collect::<Vec<_>>().join(" ");
        let Some(uses) = flat.split("Uses ").nth(1) else {
            out.insert(name, None);
            continue;
        };
        let sentence = uses.split('.').next().unwrap_or_default();
        let mut names = BTreeSet::new();
        if !sentence.starts_with("nothing") {
            for (i, part) in sentence.split('`').enumerate() {
                if i % 2 == 1 {
                    names.insert(part.trim_end_matches('/').to_string());
                }
            }
        }
        out.insert(name, Some(names));
    }
    out
}

#[test]
fn the_uses_reader_takes_names_and_nothing() {
    let page = "# A\n\n## Code map\n\nIntro.\n\n- **`a/`**: holds x. Uses `b`, `c/` and\n  `d`. More.\n- **`b`**: y. Uses nothing.\n\n## Next\n- **`z`**: Uses `q`.\n";
    let got = documented_uses(page);
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(
        got["a"],
        Some(["b", "c", "d"].iter().map(|s| s.to_string()).collect())
    );
    assert_eq!(got["b"], Some(BTreeSet::new()));
}

/// The code map of `docs/ARCHITECTURE.md` is true: every top-level module
/// of the library has an entry, and the modules its "Uses" sentence names
/// are exactly those its code imports (non-test code, as the cycle check
/// reads it). `src/lib.rs`'s crate-layout comment names every module too.
#[test]
fn the_architecture_page_says_what_each_module_uses() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).unwrap();
    let documented = documented_uses(&page);
    let sources = library_sources();
    let g = graphs(&sources);
    let top: BTreeSet<String> = sources.keys().filter_map(|m| m.first().cloned()).collect();
    let empty = BTreeSet::new();
    let mut wrong = Vec::new();
    for m in &top {
        let real = g.get(&Vec::new()).and_then(|e| e.get(m)).unwrap_or(&empty);
        match documented.get(m) {
            None => wrong.push(format!("`{m}` has no code-map entry (it uses {real:?})")),
            Some(None) => wrong.push(format!(
                "`{m}`'s entry has no `Uses …` sentence (it uses {real:?})"
            )),
            Some(Some(d)) if d != real => wrong.push(format!(
                "`{m}`: the page says it uses {d:?}, the code uses {real:?}"
            )),
            Some(_) => {}
        }
    }
    for d in documented.keys() {
        // `cli/` is the binary's, whose modules import the library by name.
        if !top.contains(d) && d != "cli" {
            wrong.push(format!("the page has an entry `{d}`, which is no module"));
        }
    }
    assert!(
        wrong.is_empty(),
        "docs/ARCHITECTURE.md:\n{}",
        wrong.join("\n")
    );

    let lib = std::fs::read_to_string(root.join("src/lib.rs")).unwrap();
    let layout = lib
        .split("//! ## Crate layout")
        .nth(1)
        .expect("src/lib.rs has a `## Crate layout` section");
    let missing: Vec<&String> = top
        .iter()
        .filter(|m| !layout.contains(&format!("[`{m}`]")))
        .collect();
    assert!(
        missing.is_empty(),
        "src/lib.rs's crate layout misses {missing:?}"
    );
}
