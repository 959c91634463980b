//! The layers of ARCHITECTURE.md, enforced. Every `use crate::…`, `use super::…`, `crate::…`
//! and `super::…` path outside test code is resolved to the file it names, and
//! - a module imports only from its own module or from layers below its own ([`LAYERS`]);
//! - no files import each other in a circle, except inside the modules of [`CYCLES_ALLOWED`];
//! - no function outside test code is longer than [`MAX_FUNCTION_LINES`] lines, except the
//!   ones of [`LONG_ALLOWED`].
//!
//! The checker is plain text processing (a small lexer that blanks comments and strings, a
//! `use`-tree parser, re-exports followed to the file that defines the name), so that its
//! negative tests can feed it a few invented files.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom first. A module sits in the layer of its longest listed prefix; modules
/// listed together in one layer are independent of each other.
const LAYERS: &[&[&str]] = &[
    &["model", "output"],
    &["cpu"],
    &["scenario"],
    &["cpu::trial"],
    &["param", "stats"],
    &["keys"],
    &["config"],
    &["schema"],
    &["calibration"],
    &["sampler"],
    &["perturb"],
    &["resolve"],
    &["gpu"],
    &["engine"],
    &["table"],
    &["report"],
    &["campaign"],
    &["simulate", "check", "compare"],
    &["claims"],
    &["slurm"],
];

/// Modules whose files may import each other in a circle, and why.
const CYCLES_ALLOWED: &[(&str, &str)] = &[];

const MAX_FUNCTION_LINES: usize = 120;

/// Functions allowed to be longer, and why.
const LONG_ALLOWED: &[(&str, &str, &str)] = &[
    (
        "src/cpu/trial.rs",
        "run_trial",
        "mirrors shaders/trial.wgsl step for step, so that the two read side by side",
    ),
    (
        "src/claims/catalogue.rs",
        "claims",
        "a declarative table: the paper's claims, one literal each",
    ),
];

/// Blanks comments, string and character literals (keeping line breaks), so that braces and
/// paths are only those of the code.
fn blank(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = b.to_vec();
    let mut i = 0;
    let blank_range = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |p| i + p);
            blank_range(&mut out, i, end);
            i = end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (1, i + 2);
            while j < b.len() && depth > 0 {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank_range(&mut out, i, j);
            i = j;
        } else if let Some(end) = raw_string_end(b, i) {
            blank_range(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' && !(i > 0 && is_ident(b[i - 1]) && b[i - 1] != b'b') {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank_range(&mut out, i + 1, j.min(b.len()));
            i = j + 1;
        } else if b[i] == b'\'' {
            i = char_literal_end(b, i).map_or(i + 1, |end| {
                blank_range(&mut out, i, end);
                end
            });
        } else {
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The end of a raw string `r#"…"#` (or `br"…"`) starting at `i`.
fn raw_string_end(b: &[u8], i: usize) -> Option<usize> {
    if i > 0 && is_ident(b[i - 1]) && b[i - 1] != b'b' {
        return None;
    }
    let mut j = i + usize::from(b.get(i) == Some(&b'b'));
    if b.get(j) != Some(&b'r') {
        return None;
    }
    j += 1;
    let hashes = b[j..].iter().take_while(|&&c| c == b'#').count();
    j += hashes;
    if b.get(j) != Some(&b'"') {
        return None;
    }
    let close: Vec<u8> = std::iter::once(b'"')
        .chain(std::iter::repeat_n(b'#', hashes))
        .collect();
    let from = j + 1;
    (from..b.len())
        .find(|&k| b[k..].starts_with(&close))
        .map(|k| k + close.len())
}

/// The end of a character literal at `i` (`'x'`, `'\n'`, `'\u{…}'`); `None` for a lifetime.
fn char_literal_end(b: &[u8], i: usize) -> Option<usize> {
    if b.get(i + 1) == Some(&b'\\') {
        let close = b[i + 2..].iter().position(|&c| c == b'\'')?;
        return Some(i + 2 + close + 1);
    }
    let s = std::str::from_utf8(&b[i + 1..(i + 6).min(b.len())])
        .ok()
        .or_else(|| {
            (2..6)
                .rev()
                .find_map(|n| std::str::from_utf8(&b[i + 1..(i + n).min(b.len())]).ok())
        })?;
    let c = s.chars().next()?;
    let after = i + 1 + c.len_utf8();
    (b.get(after) == Some(&b'\'')).then_some(after + 1)
}

/// Blanks every item that follows `#[cfg(test)]` (a `mod tests { … }`, a test-only function).
fn without_tests(code: &str) -> String {
    let mut out: Vec<u8> = code.as_bytes().to_vec();
    let mut from = 0;
    while let Some(p) = code[from..].find("#[cfg(test)]") {
        let start = from + p;
        let end = item_end(code.as_bytes(), start + "#[cfg(test)]".len());
        for c in &mut out[start..end] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
        from = end;
    }
    String::from_utf8(out).expect("ASCII blanks keep UTF-8")
}

/// The end of the item starting at or after `i`: its closing brace, or its `;` (outside
/// brackets, as in `[u8; 4]`).
fn item_end(b: &[u8], i: usize) -> usize {
    let (mut depth, mut brackets) = (0usize, 0isize);
    for (j, &c) in b.iter().enumerate().skip(i) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return j + 1;
                }
            }
            b'(' | b'[' => brackets += 1,
            b')' | b']' => brackets -= 1,
            b';' if depth == 0 && brackets == 0 => return j + 1,
            _ => {}
        }
    }
    b.len()
}

/// A source file: its module path (`campaign::summary`) and its code, blanked.
struct File {
    path: String,
    module: Vec<String>,
    code: String,
    /// Declared under `#[cfg(test)]` by its parent: test code as a whole.
    test_only: bool,
}

fn module_of(path: &str) -> Vec<String> {
    let rel = path.strip_prefix("src/").unwrap_or(path);
    let rel = rel.strip_suffix(".rs").unwrap_or(rel);
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

fn files_of(sources: &[(String, String)]) -> Vec<File> {
    let mut files: Vec<File> = sources
        .iter()
        .filter(|(p, _)| p != "src/main.rs")
        .map(|(p, text)| File {
            path: p.clone(),
            module: module_of(p),
            code: blank(text),
            test_only: false,
        })
        .collect();
    let test_modules: BTreeSet<Vec<String>> = files
        .iter()
        .flat_map(|f| {
            test_declared(&f.code)
                .into_iter()
                .map(|m| [f.module.clone(), vec![m]].concat())
                .collect::<Vec<_>>()
        })
        .collect();
    for f in &mut files {
        f.test_only = test_modules.iter().any(|m| f.module.starts_with(m));
    }
    files
}

/// The child modules that `code` declares under `#[cfg(test)]` (`#[cfg(test)] mod tests;`).
fn test_declared(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(p) = code[from..].find("#[cfg(test)]") {
        let rest = code[from + p + 12..].trim_start();
        let rest = rest.strip_prefix("pub(crate) ").unwrap_or(rest);
        if let Some(decl) = rest.strip_prefix("mod ") {
            let name: String = decl
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if decl[name.len()..].trim_start().starts_with(';') {
                out.push(name);
            }
        }
        from += p + 12;
    }
    out
}

/// A path one file names, at a line.
struct Import {
    line: usize,
    /// Absolute from the crate root.
    path: Vec<String>,
    /// A `pub use`: a module root's re-exports of its own files are its facade, not a
    /// dependency of the root on them.
    reexport: bool,
}

/// Expands a `use` tree (`crate::{a::b, c::{d, e}}`) into its paths.
fn expand_tree(tree: &str) -> Vec<Vec<String>> {
    let mut tight = tree.split_whitespace().collect::<Vec<_>>().join(" ");
    for sep in ["::", "{", "}", ","] {
        tight = tight
            .replace(&format!(" {sep}"), sep)
            .replace(&format!("{sep} "), sep);
    }
    let mut out = Vec::new();
    expand_into(&tight, &mut Vec::new(), &mut out);
    out
}

fn expand_into(tree: &str, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    if let Some(open) = tree.find('{') {
        let head: Vec<String> = tree[..open]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let n = prefix.len();
        prefix.extend(head);
        for part in split_top(inner) {
            expand_into(part, prefix, out);
        }
        prefix.truncate(n);
    } else {
        let name = tree.split(" as ").next().unwrap_or(tree);
        let mut path = prefix.clone();
        path.extend(
            name.split("::")
                .filter(|s| !s.is_empty() && *s != "*")
                .map(str::to_string),
        );
        if path.last().is_some_and(|s| s == "self") {
            path.pop();
        }
        out.push(path);
    }
}

/// `a, b::{c, d}, e` split at its top-level commas.
fn split_top(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut parts) = (0, 0, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&s[start..]);
    parts.into_iter().filter(|p| !p.is_empty()).collect()
}

/// Makes a path absolute: `crate::`, `super::`, `self::` or a child module's name first.
fn absolute(
    module: &[String],
    path: &[String],
    children: &BTreeSet<String>,
) -> Option<Vec<String>> {
    let first = path.first()?;
    match first.as_str() {
        "crate" => Some(path[1..].to_vec()),
        "self" => Some([module, &path[1..]].concat()),
        "super" => {
            let mut base = module.to_vec();
            let mut rest = path;
            while rest.first().is_some_and(|s| s == "super") {
                base.pop()?;
                rest = &rest[1..];
            }
            Some([base.as_slice(), rest].concat())
        }
        name if children.contains(name) => Some([module, path].concat()),
        _ => None,
    }
}

/// Every path a file names outside test code: its `use` trees and the `crate::`/`super::`
/// paths written inline, made absolute; and the names it re-exports (`pub use`).
fn imports(f: &File, children: &BTreeSet<String>) -> (Vec<Import>, Vec<(String, Vec<String>)>) {
    let code = without_tests(&f.code);
    let line_of = |offset: usize| code[..offset].matches('\n').count() + 1;
    let (mut out, mut reexports) = (Vec::new(), Vec::new());
    let mut in_use = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while let Some(p) = code[i..].find("use ") {
        let at = i + p;
        i = at + 4;
        if at > 0 && is_ident(bytes[at - 1]) {
            continue;
        }
        let Some(end) = code[at..].find(';') else {
            break;
        };
        let tree = &code[at + 4..at + end];
        let public = code[..at].trim_end().ends_with("pub") || code[..at].trim_end().ends_with(')');
        for path in expand_tree(tree) {
            if let Some(abs) = absolute(&f.module, &path, children) {
                if public && let Some(name) = path.last() {
                    reexports.push((name.clone(), abs.clone()));
                }
                out.push(Import {
                    line: line_of(at),
                    path: abs,
                    reexport: public,
                });
            }
        }
        in_use.push(at..at + end);
    }
    for prefix in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(p) = code[from..].find(prefix) {
            let at = from + p;
            from = at + prefix.len();
            if in_use.iter().any(|r| r.contains(&at))
                || (at > 0 && (is_ident(bytes[at - 1]) || bytes[at - 1] == b':'))
            {
                continue;
            }
            let path: Vec<String> = code[at..]
                .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .next()
                .unwrap_or("")
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            if let Some(abs) = absolute(&f.module, &path, children) {
                out.push(Import {
                    line: line_of(at),
                    path: abs,
                    reexport: false,
                });
            }
        }
    }
    (out, reexports)
}

/// The checked crate: its files, their imports resolved to files.
struct Crate {
    files: Vec<File>,
    /// Per file, (line, file imported).
    edges: Vec<Vec<(usize, usize)>>,
}

impl Crate {
    fn new(sources: &[(String, String)]) -> Crate {
        let files = files_of(sources);
        let by_module: BTreeMap<Vec<String>, usize> = files
            .iter()
            .enumerate()
            .map(|(i, f)| (f.module.clone(), i))
            .collect();
        let children = |m: &[String]| -> BTreeSet<String> {
            files
                .iter()
                .filter(|f| f.module.len() == m.len() + 1 && f.module.starts_with(m))
                .map(|f| f.module[m.len()].clone())
                .collect()
        };
        let parsed: Vec<_> = files
            .iter()
            .map(|f| imports(f, &children(&f.module)))
            .collect();
        let mut reexported: BTreeMap<(usize, String), Vec<String>> = BTreeMap::new();
        for (i, (_, re)) in parsed.iter().enumerate() {
            for (name, target) in re {
                reexported.insert((i, name.clone()), target.clone());
            }
        }
        let resolve = |path: &[String]| -> Option<usize> {
            let mut path = path.to_vec();
            for _ in 0..8 {
                let n = (0..=path.len())
                    .rev()
                    .find(|&n| by_module.contains_key(&path[..n]))?;
                let file = by_module[&path[..n]];
                match path
                    .get(n)
                    .and_then(|name| reexported.get(&(file, name.clone())))
                {
                    Some(target) if *target != path => {
                        path = [target.as_slice(), &path[n + 1..]].concat()
                    }
                    _ => return Some(file),
                }
            }
            None
        };
        let edges = parsed
            .iter()
            .enumerate()
            .map(|(i, (imports, _))| {
                let mut e: Vec<(usize, usize)> = imports
                    .iter()
                    .filter(|_| !files[i].test_only)
                    .filter_map(|im| {
                        let t = resolve(&im.path)?;
                        let facade = im.reexport && files[t].module.starts_with(&files[i].module);
                        (!facade).then_some((im.line, t))
                    })
                    .filter(|&(_, t)| t != i)
                    .collect();
                e.sort();
                e.dedup();
                e
            })
            .collect();
        Crate { files, edges }
    }
}

/// The layer of a module and the entry that placed it there.
fn layer_of(module: &[String]) -> Option<(usize, String)> {
    let name = module.join("::");
    LAYERS
        .iter()
        .enumerate()
        .flat_map(|(l, entries)| entries.iter().map(move |e| (l, *e)))
        .filter(|(_, e)| name == *e || name.starts_with(&format!("{e}::")))
        .max_by_key(|(_, e)| e.len())
        .map(|(l, e)| (l, e.to_string()))
}

/// Imports against the layer order: `file:line: a imports b (layer …)`.
fn layer_violations(c: &Crate) -> Vec<String> {
    let mut out = Vec::new();
    for (i, f) in c.files.iter().enumerate() {
        if f.module.is_empty() {
            continue;
        }
        let Some((la, ea)) = layer_of(&f.module) else {
            out.push(format!(
                "{}: module `{}` is in no layer",
                f.path,
                f.module.join("::")
            ));
            continue;
        };
        for &(line, t) in &c.edges[i] {
            let g = &c.files[t];
            let Some((lb, eb)) = layer_of(&g.module) else {
                continue;
            };
            let same_module = ea == eb;
            if !same_module && lb >= la {
                out.push(format!(
                    "{}:{line}: `{}` (layer {la}, {ea}) imports `{}` (layer {lb}, {eb}): only layers below may be imported",
                    f.path,
                    f.module.join("::"),
                    g.module.join("::"),
                ));
            }
        }
    }
    out
}

/// Circles of files (strongly connected components of more than one file), outside the
/// modules allowed to have them.
fn file_cycles(c: &Crate) -> Vec<String> {
    let n = c.files.len();
    let reach = |from: usize| -> BTreeSet<usize> {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(v) = stack.pop() {
            for &(_, w) in &c.edges[v] {
                if seen.insert(w) {
                    stack.push(w);
                }
            }
        }
        seen
    };
    let reached: Vec<BTreeSet<usize>> = (0..n).map(reach).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for v in 0..n {
        if done.contains(&v) || !reached[v].contains(&v) {
            continue;
        }
        let scc: Vec<usize> = (0..n)
            .filter(|&w| reached[v].contains(&w) && reached[w].contains(&v))
            .collect();
        done.extend(scc.iter().copied());
        let allowed = CYCLES_ALLOWED.iter().any(|(m, _)| {
            scc.iter().all(|&w| {
                let name = c.files[w].module.join("::");
                name == *m || name.starts_with(&format!("{m}::"))
            })
        });
        if !allowed {
            let names: Vec<&str> = scc.iter().map(|&w| c.files[w].path.as_str()).collect();
            out.push(format!(
                "files import each other in a circle: {}",
                names.join(", ")
            ));
        }
    }
    out
}

/// Functions longer than [`MAX_FUNCTION_LINES`] outside test code: `file:line: name (n lines)`.
fn long_functions(c: &Crate) -> Vec<String> {
    let mut out = Vec::new();
    for f in c.files.iter().filter(|f| !f.test_only) {
        let code = without_tests(&f.code);
        let b = code.as_bytes();
        let mut from = 0;
        while let Some(p) = code[from..].find("fn ") {
            let at = from + p;
            from = at + 3;
            if at > 0 && is_ident(b[at - 1]) {
                continue;
            }
            let name: String = code[at + 3..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let end = item_end(b, at);
            if b[..end].last() != Some(&b'}') {
                continue;
            }
            let lines = code[at..end].matches('\n').count() + 1;
            let allowed = LONG_ALLOWED
                .iter()
                .any(|(p, n, _)| *p == f.path && *n == name);
            if lines > MAX_FUNCTION_LINES && !allowed {
                let line = code[..at].matches('\n').count() + 1;
                out.push(format!(
                    "{}:{line}: fn {name} is {lines} lines (at most {MAX_FUNCTION_LINES})",
                    f.path
                ));
            }
        }
    }
    out
}

fn crate_sources() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut dirs = vec![root.join("src")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn imports_follow_the_layers() {
    let c = Crate::new(&crate_sources());
    let v = layer_violations(&c);
    assert!(
        v.is_empty(),
        "{} imports against the layers:\n{}",
        v.len(),
        v.join("\n")
    );
}

#[test]
fn no_files_import_each_other_in_a_circle() {
    let c = Crate::new(&crate_sources());
    let v = file_cycles(&c);
    assert!(v.is_empty(), "{}", v.join("\n"));
}

#[test]
fn no_function_is_longer_than_a_reader_can_hold() {
    let c = Crate::new(&crate_sources());
    let v = long_functions(&c);
    assert!(v.is_empty(), "{}", v.join("\n"));
}

/// The checker sees the whole crate: every module file is in some layer, and it finds the
/// imports it should in a file of the real crate.
#[test]
fn the_checker_reads_the_real_crate() {
    let c = Crate::new(&crate_sources());
    assert!(c.files.len() > 50, "{} files", c.files.len());
    let engine = c
        .files
        .iter()
        .position(|f| f.path == "src/engine.rs")
        .unwrap();
    let targets: BTreeSet<&str> = c.edges[engine]
        .iter()
        .map(|&(_, t)| c.files[t].path.as_str())
        .collect();
    assert!(targets.contains("src/cpu/trial.rs"), "{targets:?}");
    assert!(targets.contains("src/gpu/runner.rs"), "{targets:?}");
}

/// ARCHITECTURE.md lists the layers in the order the checker enforces: every module of
/// [`LAYERS`] in its table, in the same order.
#[test]
fn the_architecture_page_lists_the_layers_in_order() {
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .unwrap();
    let table: Vec<&str> = page.lines().filter(|l| l.starts_with("| ")).collect();
    let listed: Vec<String> = table
        .iter()
        .flat_map(|row| {
            let modules = row.split('|').nth(2).unwrap_or("");
            modules
                .split('`')
                .skip(1)
                .step_by(2)
                .filter(|m| !m.ends_with(".rs"))
                .map(str::to_string)
                .collect::<Vec<_>>()
        })
        .collect();
    let layers: Vec<String> = LAYERS
        .iter()
        .flat_map(|l| l.iter().map(|m| m.to_string()))
        .collect();
    assert_eq!(listed, layers, "ARCHITECTURE.md's table and LAYERS differ");
}

fn fake(files: &[(&str, &str)]) -> Crate {
    let sources: Vec<(String, String)> = files
        .iter()
        .map(|(p, t)| (p.to_string(), t.to_string()))
        .collect();
    Crate::new(&sources)
}

/// An upward import, in each of the forms the checker reads, is caught with its file, line
/// and both modules; the same import downward passes.
#[test]
fn an_upward_import_is_caught() {
    let forms = [
        "use crate::campaign::Report;\n",
        "use crate::{model::Law, campaign::{Report, run}};\n",
        "fn f() -> crate::campaign::Report { todo!() }\n",
        "pub use crate::campaign as c;\n",
    ];
    for form in forms {
        let c = fake(&[
            (
                "src/lib.rs",
                "pub mod campaign;\npub mod config;\npub mod model;\n",
            ),
            ("src/model.rs", "pub enum Law {}\n"),
            ("src/config.rs", &format!("//! Settings.\n\n{form}")),
            (
                "src/campaign/mod.rs",
                "pub struct Report;\npub fn run() {}\nuse crate::config::X;\n",
            ),
        ]);
        let v = layer_violations(&c);
        assert_eq!(v.len(), 1, "{form}: {v:?}");
        assert!(v[0].starts_with("src/config.rs:3:"), "{v:?}");
        assert!(
            v[0].contains("`config`") && v[0].contains("`campaign`"),
            "{v:?}"
        );
    }
    let ok = fake(&[
        ("src/campaign/mod.rs", "use crate::config::Settings;\n"),
        ("src/config.rs", "pub struct Settings;\n"),
    ]);
    assert!(layer_violations(&ok).is_empty());
}

/// A `super::` path and a re-export are followed to the file that defines the name; test code
/// is not read.
#[test]
fn super_paths_reexports_and_tests() {
    let c = fake(&[
        ("src/table/mod.rs", "mod sink;\npub use sink::Sink;\n"),
        ("src/table/sink.rs", "use super::Sink;\n"),
        (
            "src/stats/mod.rs",
            "#[cfg(test)]\nmod tests {\n    use crate::campaign::X;\n}\n",
        ),
        ("src/campaign/mod.rs", ""),
    ]);
    assert!(
        layer_violations(&c).is_empty(),
        "{:?}",
        layer_violations(&c)
    );
    assert!(file_cycles(&c).is_empty(), "{:?}", file_cycles(&c));
    let up = fake(&[
        (
            "src/stats/mod.rs",
            "fn f() { let s = \"crate::campaign::X\"; super::campaign::run(); }\n",
        ),
        ("src/campaign/mod.rs", "pub fn run() {}\n"),
    ]);
    let v = layer_violations(&up);
    assert_eq!(v.len(), 1, "{v:?}");
}

/// Two files of one module that import each other are a circle; inside a module allowed to
/// have one it is not reported.
#[test]
fn a_circle_of_files_is_caught() {
    let c = fake(&[
        ("src/campaign/mod.rs", "mod a;\nmod b;\n"),
        ("src/campaign/a.rs", "use super::b::B;\npub struct A;\n"),
        ("src/campaign/b.rs", "use super::a::A;\npub struct B;\n"),
    ]);
    let v = file_cycles(&c);
    assert_eq!(v.len(), 1, "{v:?}");
    assert!(v[0].contains("src/campaign/a.rs") && v[0].contains("src/campaign/b.rs"));
}

/// A long function is caught with its line; test code and the allowed ones are not.
#[test]
fn a_long_function_is_caught() {
    let body = "    let x = 1;\n".repeat(MAX_FUNCTION_LINES);
    let text = format!(
        "pub fn short() {{}}\n\npub fn long() {{\n{body}}}\n\n#[cfg(test)]\nmod tests {{\n    fn long_test() {{\n{body}    }}\n}}\n"
    );
    let c = fake(&[("src/stats/mod.rs", &text)]);
    let v = long_functions(&c);
    assert_eq!(v.len(), 1, "{v:?}");
    assert!(v[0].starts_with("src/stats/mod.rs:3: fn long is"), "{v:?}");
    let allowed = fake(&[("src/cpu/trial.rs", &text.replace("fn long", "fn run_trial"))]);
    assert!(long_functions(&allowed).is_empty());
}

/// Braces and paths inside strings, raw strings, characters and comments are not code.
#[test]
fn literals_and_comments_are_blanked() {
    let code = blank(
        "let a = \"{ crate::x }\"; let b = r#\"}\"#; let c = '{'; // crate::y {\nlet d: &'static str = \"\\\"\";\n/* { */ fn f() {}\n",
    );
    assert!(!code.contains("crate::"), "{code}");
    assert_eq!(code.matches('{').count(), 1, "{code}");
    assert_eq!(code.matches('\n').count(), 3);
    assert!(code.contains("'static"));
}
