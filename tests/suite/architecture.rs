//! The module graph of docs/architecture.md, checked on the source itself: no import cycle
//! between the library's files, and every module imports only from its own layer or the layers
//! below (shared < stages in pipeline order < drivers < presentation; a stage's `settings.rs`
//! imports nothing from the crate, so it counts as shared).
//!
//! A reference is any `crate::`/`super::`/`self::` path in code (comments, doc comments,
//! string literals and the `#[cfg(test)]` module at the end of a file are left out). It is
//! resolved to the file that defines the item: the path descends through module files as far
//! as they exist, and an item a module re-exports (`pub use x::Y`) resolves to where `x::Y`
//! resolves. `mod x;` declarations are not dependencies.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path from the crate root (`["lmi", "margin"]`).
type ModPath = Vec<String>;

/// The library's layers, lowest first; a module may import from its own layer and those below.
/// Within the stages the order is the pipeline's (a stage imports earlier stages' types only).
const LAYERS: &[(&str, &[&str])] = &[
    ("shared", &["numerics", "output", "parallel", "poly", "progress", "serialize", "text"]),
    ("stage 0: design file", &["design"]),
    ("stage 0: the model", &["system"]),
    ("stage 1: attractor box", &["attractor"]),
    ("stage 2: Lipschitz bound", &["lipschitz"]),
    ("stage 3: scaling", &["scaling"]),
    ("stage 4: distance to unobservability", &["unobservability"]),
    ("stages 1-4 together", &["analysis"]),
    ("stage 5: LMI", &["lmi"]),
    ("stage 6: digital protocol", &["digital"]),
    ("stage 7: simulator", &["sim"]),
    ("stage 8: known-structure adversary", &["key"]),
    ("driver: beta search", &["beta_search"]),
    ("driver record", &["record"]),
    ("driver: pipeline", &["pipeline"]),
    ("driver: CI gate", &["check"]),
    ("presentation", &["export", "firmware", "junit", "report", "summary", "tables"]),
];

struct Source {
    files: BTreeMap<ModPath, PathBuf>,
    code: BTreeMap<ModPath, String>,
}

fn module_path(rel: &Path) -> ModPath {
    let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file");
    match last.as_str() {
        "lib.rs" | "mod.rs" => {}
        name => parts.push(name.trim_end_matches(".rs").to_string()),
    }
    parts
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("readable src") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments, string and char literals, and its trailing
/// `#[cfg(test)]` module.
fn code_only(text: &str) -> String {
    // The test module: `#[cfg(test)]` on the line before a `mod` declaration.
    let text = match text.match_indices("#[cfg(test)]\n").find(|(i, m)| {
        let next = text[i + m.len()..].lines().next().unwrap_or("");
        next.trim_start().starts_with("mod ") || next.contains(" mod ")
    }) {
        Some((i, _)) => &text[..i],
        None => text,
    };
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'r' && (b.get(i + 1) == Some(&b'#') || b.get(i + 1) == Some(&b'"')) && !ident(b, i) {
            // A raw string r"..." or r#"..."#.
            let mut hashes = 0;
            let mut j = i + 1;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            j += 1;
            let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
            while j < b.len() && !b[j..].starts_with(&close) {
                j += 1;
            }
            i = j + close.len();
            out.push_str("\"\"");
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            i += 3;
        } else if b[i] == b'\'' && b.get(i + 1) == Some(&b'\\') {
            i += 2;
            while i < b.len() && b[i] != b'\'' {
                i += 1;
            }
            i += 1;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Whether the byte before `i` continues an identifier.
fn ident(b: &[u8], i: usize) -> bool {
    i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')
}

fn load() -> Source {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    walk(&root, &mut paths);
    let mut files = BTreeMap::new();
    let mut code = BTreeMap::new();
    for p in paths {
        let rel = p.strip_prefix(&root).expect("under src").to_path_buf();
        // The binary (main.rs and the CLI) is a separate crate over the library.
        if rel == Path::new("main.rs") || rel.starts_with("cli") {
            continue;
        }
        let m = module_path(&rel);
        code.insert(m.clone(), code_only(&std::fs::read_to_string(&p).expect("readable")));
        files.insert(m, rel);
    }
    Source { files, code }
}

/// Every `use` tree of a file, flattened into (path, exported name, is `pub`).
fn uses(code: &str) -> Vec<(Vec<String>, String, bool)> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = find_keyword(rest, "use") {
        let before = rest[..i].trim_end();
        let is_pub = before.ends_with("pub") || before.ends_with(')') && before.contains("pub(");
        let body_start = i + 3;
        let Some(end) = rest[body_start..].find(';') else { break };
        // One space between words, none around the punctuation of a use tree.
        let mut body = rest[body_start..body_start + end].split_whitespace().collect::<Vec<_>>().join(" ");
        for punct in ["::", "{", "}", ","] {
            body = body.replace(&format!(" {punct}"), punct).replace(&format!("{punct} "), punct);
        }
        flatten(&body, &mut Vec::new(), &mut out, is_pub);
        rest = &rest[body_start + end + 1..];
    }
    out
}

fn find_keyword(s: &str, kw: &str) -> Option<usize> {
    let b = s.as_bytes();
    let mut from = 0;
    while let Some(k) = s[from..].find(kw) {
        let i = from + k;
        let after = b.get(i + kw.len()).copied().unwrap_or(b' ');
        if !ident(b, i) && after.is_ascii_whitespace() {
            return Some(i);
        }
        from = i + kw.len();
    }
    None
}

/// Splits `a::b::{c, d::{e as f}}` into paths.
fn flatten(body: &str, prefix: &mut Vec<String>, out: &mut Vec<(Vec<String>, String, bool)>, is_pub: bool) {
    let body = body.trim_start_matches("::");
    if let Some(open) = body.find('{') {
        let head: Vec<String> = body[..open].split("::").filter(|s| !s.is_empty()).map(String::from).collect();
        let inner = &body[open + 1..body.rfind('}').expect("balanced use tree")];
        let n = prefix.len();
        prefix.extend(head);
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    flatten(&inner[start..k], prefix, out, is_pub);
                    start = k + 1;
                }
                _ => {}
            }
        }
        flatten(&inner[start..], prefix, out, is_pub);
        prefix.truncate(n);
        return;
    }
    if body.is_empty() {
        return;
    }
    let (path, alias) = match body.split_once(" as ") {
        Some((p, a)) => (p, Some(a)),
        None => (body, None),
    };
    let mut full = prefix.clone();
    full.extend(path.split("::").filter(|s| !s.is_empty()).map(String::from));
    let name = alias.map_or_else(|| full.last().cloned().unwrap_or_default(), String::from);
    out.push((full, name, is_pub));
}

/// Every `crate::`, `super::` or `self::` path written in code outside `use` statements.
fn inline_paths(code: &str) -> Vec<Vec<String>> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for start in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(k) = code[from..].find(start) {
            let i = from + k;
            from = i + start.len();
            if ident(b, i) {
                continue;
            }
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b[j] == b'_' || b[j] == b':') {
                j += 1;
            }
            // The head of a use group (`super::{a, b}`): `uses` reads the group itself.
            if b.get(j) == Some(&b'{') {
                continue;
            }
            out.push(code[i..j].split("::").filter(|s| !s.is_empty()).map(String::from).collect());
        }
    }
    out
}

impl Source {
    /// The module a path written in module `m` starts from, and the rest of the path.
    fn anchor(&self, m: &ModPath, path: &[String]) -> Option<(ModPath, Vec<String>)> {
        let mut base = m.clone();
        let mut k = 0;
        match path.first().map(String::as_str) {
            Some("crate") => {
                base.clear();
                k = 1;
            }
            Some("self") => k = 1,
            Some("super") => {
                while path.get(k).map(String::as_str) == Some("super") {
                    base.pop()?;
                    k += 1;
                }
            }
            // A path relative to this module: one of its child modules.
            Some(first) => {
                let mut child = m.clone();
                child.push(first.to_string());
                if !self.files.contains_key(&child) {
                    return None;
                }
            }
            None => return None,
        }
        Some((base, path[k..].to_vec()))
    }

    /// The file that defines what `path` (written in module `m`) names.
    fn resolve(&self, m: &ModPath, path: &[String], depth: usize) -> Option<ModPath> {
        let (mut at, rest) = self.anchor(m, path)?;
        let mut rest = rest.as_slice();
        while let Some(seg) = rest.first() {
            let mut next = at.clone();
            next.push(seg.clone());
            if !self.files.contains_key(&next) {
                break;
            }
            at = next;
            rest = &rest[1..];
        }
        // An item the module re-exports resolves to where it comes from.
        if let (Some(item), true) = (rest.first(), depth < 8)
            && let Some(code) = self.code.get(&at)
        {
            for (p, name, is_pub) in uses(code) {
                if is_pub && &name == item && p.last().map(String::as_str) != Some("*") {
                    return self.resolve(&at, &p, depth + 1).or(Some(at));
                }
            }
        }
        Some(at)
    }

    /// The dependency edges: file -> files it refers to.
    fn edges(&self) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
        let mut g: BTreeMap<ModPath, BTreeSet<ModPath>> = BTreeMap::new();
        for (m, code) in &self.code {
            let mut paths: Vec<Vec<String>> = uses(code).into_iter().map(|(p, _, _)| p).collect();
            paths.extend(inline_paths(code));
            let entry = g.entry(m.clone()).or_default();
            for p in paths {
                if let Some(to) = self.resolve(m, &p, 0)
                    && &to != m
                    && self.files.contains_key(&to)
                {
                    entry.insert(to);
                }
            }
        }
        g
    }
}

fn show(m: &ModPath) -> String {
    if m.is_empty() { "crate".into() } else { m.join("::") }
}

/// A cycle in `g`, if there is one.
fn find_cycle(g: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Option<Vec<ModPath>> {
    fn visit(
        n: &ModPath,
        g: &BTreeMap<ModPath, BTreeSet<ModPath>>,
        state: &mut BTreeMap<ModPath, u8>,
        stack: &mut Vec<ModPath>,
    ) -> Option<Vec<ModPath>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for to in g.get(n).into_iter().flatten() {
            match state.get(to).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|x| x == to).expect("on the stack");
                    let mut c = stack[i..].to_vec();
                    c.push(to.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(to, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n).copied().unwrap_or(0) == 0
            && let Some(c) = visit(n, g, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

/// The layer of a module: its top-level module's, except that a stage's `settings` file is
/// shared (it imports nothing from the crate).
fn layer(m: &ModPath) -> Option<usize> {
    if m.is_empty() {
        return Some(LAYERS.len());
    }
    if m.last().is_some_and(|s| s == "settings") {
        return Some(0);
    }
    LAYERS.iter().position(|(_, mods)| mods.contains(&m[0].as_str()))
}

/// The strongly connected components of `g` with more than one file (each holds a cycle).
fn tangles(g: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    // Two reachability passes are enough at this size: a and b share a component iff each
    // reaches the other.
    let reach = |from: &ModPath| {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.clone()];
        while let Some(n) = todo.pop() {
            for t in g.get(&n).into_iter().flatten() {
                if seen.insert(t.clone()) {
                    todo.push(t.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<ModPath, BTreeSet<ModPath>> = g.keys().map(|k| (k.clone(), reach(k))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for k in g.keys() {
        if done.contains(k) || !reaches[k].contains(k) {
            continue;
        }
        let comp: Vec<ModPath> =
            reaches[k].iter().filter(|o| reaches.get(*o).is_some_and(|r| r.contains(k))).cloned().collect();
        done.extend(comp.iter().cloned());
        out.push(comp);
    }
    out
}

#[test]
fn the_library_has_no_import_cycle() {
    let src = load();
    let g = src.edges();
    if let Some(c) = find_cycle(&g) {
        let files: Vec<String> = c.iter().map(|m| format!("{} ({})", show(m), src.files[m].display())).collect();
        let all: Vec<String> = tangles(&g).iter().map(|t| t.iter().map(show).collect::<Vec<_>>().join(", ")).collect();
        panic!("import cycle:\n  {}\nall files on cycles:\n  {}", files.join("\n  -> "), all.join("\n  "));
    }
}

#[test]
fn modules_import_only_from_their_own_layer_or_below() {
    let src = load();
    let mut bad = Vec::new();
    for (m, tos) in src.edges() {
        let Some(lm) = layer(&m) else {
            bad.push(format!("{}: not in any layer of docs/architecture.md", show(&m)));
            continue;
        };
        for to in tos {
            let lt = layer(&to).unwrap_or(usize::MAX);
            if lt > lm {
                bad.push(format!(
                    "{} ({}) imports {} ({})",
                    show(&m),
                    LAYERS[lm.min(LAYERS.len() - 1)].0,
                    show(&to),
                    LAYERS.get(lt).map_or("?", |l| l.0)
                ));
            }
        }
        if m.last().is_some_and(|s| s == "settings") && !src.edges()[&m].is_empty() {
            bad.push(format!("{} must import nothing from the crate", show(&m)));
        }
    }
    assert!(bad.is_empty(), "layering violations:\n  {}", bad.join("\n  "));
}

#[test]
fn the_checker_finds_a_cycle_and_resolves_re_exports() {
    // A hand-made graph with a cycle, and one without.
    let p = |s: &str| s.split("::").map(String::from).collect::<ModPath>();
    let mut g = BTreeMap::new();
    g.insert(p("a"), BTreeSet::from([p("b")]));
    g.insert(p("b"), BTreeSet::from([p("c")]));
    g.insert(p("c"), BTreeSet::from([p("a")]));
    assert_eq!(find_cycle(&g).map(|c| c.len()), Some(4));
    g.insert(p("c"), BTreeSet::new());
    assert!(find_cycle(&g).is_none());
    // The real tree: lmi::Synthesis is re-exported by lmi/mod.rs from lmi/synthesis.rs.
    let src = load();
    assert_eq!(src.resolve(&p("summary"), &p("crate::lmi::Synthesis"), 0), Some(p("lmi::synthesis")));
    assert_eq!(
        src.resolve(&p("lmi::margin::full"), &p("super::minimize::rescaled_min"), 0),
        Some(p("lmi::margin::minimize"))
    );
    // The graph is the real one: known dependencies are there, with their direction.
    let g = src.edges();
    assert!(g[&p("pipeline::continuous")].contains(&p("lmi::synthesis")));
    assert!(g[&p("lmi::margin::full")].contains(&p("lmi::margin::candidate")));
    assert!(!g[&p("sim")].iter().any(|m| m[0] == "pipeline" || m[0] == "record"));
    // A stage's settings file is shared; presentation sits above the drivers.
    assert_eq!(layer(&p("lmi::settings")), Some(0));
    assert!(layer(&p("design")) < layer(&p("lmi")) && layer(&p("pipeline")) < layer(&p("report")));
    // Comments, strings and the test module are not code.
    let code = code_only("use a::b; // crate::x::y\nlet s = \"crate::z\";\n#[cfg(test)]\nmod tests { use crate::w; }");
    assert!(!code.contains("crate::"), "{code}");
    // Use trees are flattened, with aliases and nesting.
    let u = uses("use crate::a::{b, c::{d as e, f}};\npub use g::H;");
    assert_eq!(u.len(), 4);
    assert!(u.contains(&(p("crate::a::c::d"), "e".into(), false)) && u.contains(&(p("g::H"), "H".into(), true)));
}
