//! The layering of `src/` as `docs/architecture.md` documents it: every import of a module goes to
//! its own stage or an earlier one, no files import each other in a cycle, and no command of the
//! command line imports another. The stage order is read from the document's table, so the page
//! and the code cannot drift apart. The checker runs on synthetic trees too, to show that it fails
//! on each kind of violation.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// A stage: its rank in the documented order and its top-level modules.
struct Stage {
    rank: usize,
    name: String,
    modules: Vec<String>,
}

/// The stage table between the `stages: begin` and `stages: end` markers.
fn stages(doc: &str) -> Vec<Stage> {
    let begin = doc.find("<!-- stages: begin -->").expect("stage table start");
    let end = doc.find("<!-- stages: end -->").expect("stage table end");
    doc[begin..end]
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let rank = cells.get(1)?.parse::<usize>().ok()?;
            let modules = cells
                .get(3)?
                .split(',')
                .map(|m| m.trim().trim_matches('`').to_string())
                .collect();
            Some(Stage {
                rank,
                name: cells[2].to_string(),
                modules,
            })
        })
        .collect()
}

/// A source file: its module path (`["campaign", "spec"]` for `campaign/spec/mod.rs`) and text.
struct SourceFile {
    path: String,
    module: Vec<String>,
    text: String,
}

/// The module path of a file under `src/` given as `campaign/spec/mod.rs`.
fn module_of(path: &str) -> Vec<String> {
    let mut parts: Vec<String> = path.trim_end_matches(".rs").split('/').map(String::from).collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts
}

fn source_files(src: &Path) -> Vec<SourceFile> {
    let mut out = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let rel = p.strip_prefix(src).unwrap().to_str().unwrap().replace('\\', "/");
                // The binary uses the library through its public paths (`quadmc::`), not `crate::`.
                if rel != "main.rs" {
                    out.push(SourceFile {
                        module: module_of(&rel),
                        path: rel,
                        text: std::fs::read_to_string(&p).unwrap(),
                    });
                }
            }
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    out
}

/// The module paths a file refers to, in every form a path can take in code (comments and string
/// literals aside): `crate::a::b`; `super::a` (at file level one module up from the file's, inside
/// an inline module such as `mod tests` one module less, so `use super::*` in a test module is the
/// file itself); `self::a`; and a bare `a::b` where `a` is a child module of the file's module (a
/// `mod.rs`'s `use child::X` or `child::f()`). `children` lists the tree's modules.
fn references(file: &SourceFile, modules: &BTreeSet<Vec<String>>) -> Vec<Vec<String>> {
    let children: Vec<String> = modules
        .iter()
        .filter(|m| m.len() == file.module.len() + 1 && m.starts_with(&file.module))
        .map(|m| m[m.len() - 1].clone())
        .collect();
    let mut refs = Vec::new();
    // Brace depth, and the depths at which inline modules opened.
    let (mut depth, mut inline): (usize, Vec<usize>) = (0, Vec::new());
    for code in statements(&code_of(&file.text)) {
        let code = code.as_str();
        let trimmed = code.trim_start();
        let opens_module = inline_module(trimmed);
        for (i, _) in code.match_indices("::") {
            let before = &code[..i];
            let word: String = before
                .chars()
                .rev()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect::<String>()
                .chars()
                .rev()
                .collect();
            if word.is_empty() {
                continue;
            }
            let start = i - word.len();
            // Part of a longer path (`a::b::c` is read at `a`), or a name ending in the word.
            if code[..start].ends_with("::")
                || code[..start]
                    .chars()
                    .last()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_')
            {
                continue;
            }
            let tail = &code[i + 2..];
            match word.as_str() {
                "crate" => refs.extend(paths(tail)),
                "super" => {
                    let mut up: usize = 1;
                    let mut rest = tail;
                    while let Some(t) = rest.strip_prefix("super::") {
                        (rest, up) = (t, up + 1);
                    }
                    // Inside an inline module, the first `super` is the file's own module.
                    let Some(up) = up.checked_sub(inline.len()).filter(|u| *u > 0) else {
                        continue;
                    };
                    let base = &file.module[..file.module.len().saturating_sub(up)];
                    refs.extend(paths(rest).into_iter().map(|p| [base.to_vec(), p].concat()));
                }
                "self" if inline.is_empty() => {
                    refs.extend(paths(tail).into_iter().map(|p| [file.module.clone(), p].concat()));
                }
                w if inline.is_empty() && children.iter().any(|c| c == w) => {
                    let base = [file.module.clone(), vec![word.clone()]].concat();
                    refs.extend(paths(tail).into_iter().map(|p| [base.clone(), p].concat()));
                }
                _ => {}
            }
        }
        for c in code.chars() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if inline.last() == Some(&depth) {
                        inline.pop();
                    }
                }
                _ => {}
            }
        }
        if opens_module {
            // The module's own brace was counted above.
            inline.push(depth - 1);
        }
    }
    refs
}

/// Whether a line opens an inline module (`mod tests {`, `pub(crate) mod x {`, `#[cfg(test)] mod
/// tests {`).
fn inline_module(code: &str) -> bool {
    let mut rest = code.trim_start();
    while rest.starts_with("#[") {
        let Some(end) = rest.find(']') else {
            return false;
        };
        rest = rest[end + 1..].trim_start();
    }
    if let Some(r) = rest.strip_prefix("pub") {
        rest = r.trim_start();
        if rest.starts_with('(') {
            let Some(end) = rest.find(')') else {
                return false;
            };
            rest = rest[end + 1..].trim_start();
        }
    }
    rest.strip_prefix("mod ").is_some_and(|r| r.trim_end().ends_with('{'))
}

/// A file's code: comments (`//`, `/* */`) and string, raw-string and character literals blanked
/// (newlines kept, so lines stay lines), so neither a doc link nor a message that names a path
/// counts as one.
fn code_of(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            i += 2;
            while i < chars.len() && !(chars[i] == '*' && chars.get(i + 1) == Some(&'/')) {
                out.push(blank(chars[i]));
                i += 1;
            }
            i += 2;
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !prev_is_ident(&chars, i) {
            // r"..." or r#"..."#: the closing quote followed by as many #.
            let mut j = i + 1;
            let mut hashes = 0;
            while chars.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if chars.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            out.push('"');
            j += 1;
            while j < chars.len() && !(chars[j] == '"' && (0..hashes).all(|h| chars.get(j + 1 + h) == Some(&'#'))) {
                out.push(blank(chars[j]));
                j += 1;
            }
            out.push('"');
            i = j + 1 + hashes;
        } else if c == '"' {
            out.push('"');
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < chars.len() {
                    out.push(blank(chars[i]));
                }
                i += 1;
            }
            out.push('"');
            i += 1;
        } else if c == '\''
            && (chars.get(i + 2) == Some(&'\'')
                || (next == Some('\\') && chars[i + 1..].iter().take(12).any(|&c| c == '\'')))
        {
            // A character literal ('{', '\'', '\u{7f}'), not a lifetime ('a).
            let end = chars[i + 2..]
                .iter()
                .position(|&c| c == '\'')
                .map_or(chars.len(), |p| i + 2 + p + 1);
            out.push_str(&" ".repeat(end - i));
            i = end;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(chars: &[char], i: usize) -> bool {
    i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_')
}

/// The code's lines, with each `use` item that spans lines (`use a::{\n b,\n c\n};`) joined into
/// one, so its group is read whole.
fn statements(code: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut open = false;
    for line in code.lines() {
        if open {
            let last = out.last_mut().expect("an open use item");
            last.push(' ');
            last.push_str(line.trim());
        } else {
            out.push(line.to_string());
        }
        let t = out.last().map(|l| l.trim_start().to_string()).unwrap_or_default();
        open = (t.starts_with("use ") || t.starts_with("pub use ") || t.starts_with("pub(crate) use "))
            && !t.trim_end().ends_with(';');
    }
    out
}

/// The paths a path's tail names: `a::b::C` one, `a::{b, c::D}` one per item of the group
/// (nested groups too).
fn paths(tail: &str) -> Vec<Vec<String>> {
    let head = segments(tail);
    let rest = tail.split("::").skip(head.len()).collect::<Vec<_>>().join("::");
    let rest = rest.trim_start();
    let Some(group) = rest.strip_prefix('{') else {
        return vec![head];
    };
    // The group's items, split at top-level commas.
    let (mut items, mut depth, mut item) = (Vec::new(), 0usize, String::new());
    for c in group.chars() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => break,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(std::mem::take(&mut item));
                continue;
            }
            _ => {}
        }
        item.push(c);
    }
    items.push(item);
    items
        .iter()
        .map(|i| i.trim())
        .filter(|i| !i.is_empty() && *i != "self")
        .flat_map(|i| paths(i).into_iter().map(|p| [head.clone(), p].concat()))
        .chain(std::iter::once(head.clone()))
        .collect()
}

/// The path segments at the start of `a::b::{C, D}` or `a::b::C;`: `["a", "b", "C"]`.
fn segments(tail: &str) -> Vec<String> {
    tail.split("::")
        .map(|s| {
            s.chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect::<String>()
        })
        .take_while(|s| !s.is_empty())
        .collect()
}

/// The longest prefix of `path` that is a module of the tree.
fn resolve(path: &[String], modules: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| modules.contains(p))
}

/// Every violation of the documented layering in a tree of files.
fn violations(files: &[SourceFile], stages: &[Stage]) -> Vec<String> {
    let stage_of: BTreeMap<&str, &Stage> = stages
        .iter()
        .flat_map(|s| s.modules.iter().map(move |m| (m.as_str(), s)))
        .collect();
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
    let mut problems = Vec::new();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for f in files.iter().filter(|f| !f.module.is_empty()) {
        let Some(mine) = stage_of.get(f.module[0].as_str()) else {
            problems.push(format!(
                "src/{}: module `{}` is in no stage of docs/architecture.md",
                f.path, f.module[0]
            ));
            continue;
        };
        for target in references(f, &modules).iter().filter_map(|r| resolve(r, &modules)) {
            if target == f.module || target.is_empty() {
                continue;
            }
            if let Some(theirs) = stage_of.get(target[0].as_str())
                && theirs.rank > mine.rank
            {
                problems.push(format!(
                    "src/{} (stage {} {}) imports crate::{} (stage {} {}), a later stage",
                    f.path,
                    mine.rank,
                    mine.name,
                    target.join("::"),
                    theirs.rank,
                    theirs.name
                ));
            }
            if f.module[0] == "cli" && target[0] == "cli" && is_command(&f.module) && is_command(&target) {
                problems.push(format!(
                    "src/{} imports the command crate::{}: commands never import each other",
                    f.path,
                    target.join("::")
                ));
            }
            edges.entry(f.module.clone()).or_default().insert(target);
        }
    }
    problems.extend(cycles(&edges).into_iter().map(|c| {
        format!(
            "import cycle: {}",
            c.iter().map(|m| m.join("::")).collect::<Vec<_>>().join(" -> ")
        )
    }));
    problems
}

/// A subcommand's file: `cli::<command>` but the files commands share (arguments, errors,
/// output).
fn is_command(module: &[String]) -> bool {
    module.len() == 2 && !["args", "error", "output"].contains(&module[1].as_str())
}

/// The cycles of a directed graph: its strongly connected components of more than one node.
fn cycles(edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<Vec<String>>> {
    // Kosaraju: order by finish time, then collect components on the reversed graph.
    let nodes: BTreeSet<&Vec<String>> = edges.keys().chain(edges.values().flatten()).collect();
    let mut order = Vec::new();
    let mut seen = BTreeSet::new();
    for &n in &nodes {
        visit(n, edges, &mut seen, &mut order);
    }
    let mut reversed: BTreeMap<&Vec<String>, Vec<&Vec<String>>> = BTreeMap::new();
    for (from, tos) in edges {
        for to in tos {
            reversed.entry(to).or_default().push(from);
        }
    }
    let mut assigned = BTreeSet::new();
    let mut out = Vec::new();
    for &n in order.iter().rev() {
        if assigned.contains(n) {
            continue;
        }
        let mut component = Vec::new();
        let mut stack = vec![n];
        assigned.insert(n);
        while let Some(m) = stack.pop() {
            component.push(m.clone());
            for &prev in reversed.get(m).map(|v| v.as_slice()).unwrap_or(&[]) {
                if assigned.insert(prev) {
                    stack.push(prev);
                }
            }
        }
        if component.len() > 1 {
            component.sort();
            out.push(component);
        }
    }
    out
}

fn visit<'a>(
    n: &'a Vec<String>,
    edges: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    seen: &mut BTreeSet<&'a Vec<String>>,
    order: &mut Vec<&'a Vec<String>>,
) {
    if !seen.insert(n) {
        return;
    }
    for m in edges.get(n).into_iter().flatten() {
        visit(m, edges, seen, order);
    }
    order.push(n);
}

fn documented_stages() -> Vec<Stage> {
    stages(include_str!("../../docs/architecture.md"))
}

fn real_tree() -> Vec<SourceFile> {
    source_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"))
}

fn file(path: &str, text: &str) -> SourceFile {
    SourceFile {
        module: module_of(path),
        path: path.into(),
        text: text.into(),
    }
}

#[test]
fn src_follows_the_documented_stage_order_without_cycles() {
    let stages = documented_stages();
    assert!(stages.len() >= 10, "the stage table was read: {} stages", stages.len());
    let files = real_tree();
    let problems = violations(&files, &stages);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // The imports were read: the campaign run imports the runner, the summary the samples table.
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
    let imports_of = |path: &str| -> BTreeSet<String> {
        let f = files.iter().find(|f| f.path == path).unwrap();
        references(f, &modules)
            .iter()
            .filter_map(|r| resolve(r, &modules))
            .map(|m| m.join("::"))
            .collect()
    };
    assert!(imports_of("pipeline/run.rs").contains("runner"));
    assert!(imports_of("results/summary.rs").contains("results::table"));
    // Every top-level module declared by lib.rs is in the table, and the table names no module
    // that does not exist.
    let lib = files.iter().find(|f| f.path == "lib.rs").unwrap();
    let declared: BTreeSet<String> = lib
        .text
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect();
    let documented: BTreeSet<String> = stages.iter().flat_map(|s| s.modules.clone()).collect();
    assert_eq!(declared, documented);
}

#[test]
fn the_checker_fails_on_an_import_against_the_order() {
    let stages = documented_stages();
    // The real tree with one back-import added to the vehicle parameters.
    let mut files = real_tree();
    let vehicle = files.iter_mut().find(|f| f.path == "model/vehicle.rs").unwrap();
    vehicle.text.push_str("\nuse crate::report::plot::color;\n");
    let problems = violations(&files, &stages);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].contains("src/model/vehicle.rs (stage 2 model) imports crate::report::plot (stage 10 report)"),
        "{}",
        problems[0]
    );
    // Inline paths count too, and a file-level `super::` import is resolved like `crate::`.
    let files = vec![
        file("lib.rs", "pub mod model;\npub mod checks;\n"),
        file("model/mod.rs", "pub mod plant;\n"),
        file("model/plant.rs", "fn f() { crate::checks::judge(); }\n"),
        file("checks/mod.rs", "pub mod quantile;\n"),
        file("checks/quantile.rs", "use super::super::model::plant;\n"),
    ];
    let problems = violations(&files, &stages);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("src/model/plant.rs"), "{}", problems[0]);
    // Comments and doc links are not imports.
    let files = vec![file(
        "model/plant.rs",
        "//! See [`crate::report`].\n/// [`crate::cli`]\nfn f() {}\n",
    )];
    assert!(violations(&files, &stages).is_empty());
}

#[test]
fn the_checker_fails_on_a_cycle_and_on_commands_importing_commands() {
    let stages = documented_stages();
    let files = vec![
        file(
            "campaign/mod.rs",
            "pub mod sampling;\nuse crate::campaign::scenario::from_spec;\n",
        ),
        file("campaign/scenario.rs", "use super::Campaign;\n"),
    ];
    let problems = violations(&files, &stages);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].contains("import cycle: campaign -> campaign::scenario"),
        "{}",
        problems[0]
    );
    // The campaign <-> sampling cycle of the old layout is an import against the order.
    let files = vec![
        file("campaign/mod.rs", "use crate::sampling::SamplingMethod;\n"),
        file("sampling.rs", "use crate::campaign::Campaign;\n"),
    ];
    let problems = violations(&files, &stages);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("src/campaign/mod.rs (stage 5 campaign) imports crate::sampling")),
        "{problems:?}"
    );
    assert!(problems.iter().any(|p| p.contains("import cycle")), "{problems:?}");
    // merge importing run, as the old commands did.
    let files = vec![
        file("cli/mod.rs", "pub mod merge;\npub mod run;\n"),
        file("cli/run.rs", "use super::args::RunArgs;\n"),
        file("cli/args.rs", ""),
        file(
            "cli/merge.rs",
            "use super::run::finalize;\nuse super::args::MergeArgs;\n",
        ),
    ];
    let problems = violations(&files, &stages);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].contains("src/cli/merge.rs imports the command crate::cli::run"),
        "{}",
        problems[0]
    );
    // A module in no stage is reported.
    let files = vec![file("extra.rs", "")];
    assert!(violations(&files, &stages)[0].contains("in no stage"));
}

/// The forms of a path the checker reads: an inline `super::` in an item (today's args <->
/// estimate loop of the old command line), a `mod.rs`'s bare `child::` path, `self::`; and what it
/// leaves alone: a test module's `use super::*`, paths in comments and in string literals.
#[test]
fn the_checker_sees_inline_super_and_child_paths_and_nothing_in_strings() {
    let stages = documented_stages();
    // The cycle of the old command line: the arguments named a command's clap struct inline.
    let files = vec![
        file("cli/mod.rs", "pub mod args;\npub mod estimate;\n"),
        file(
            "cli/args.rs",
            "pub enum Command {\n    /// Estimate.\n    Estimate(super::estimate::EstimateArgs),\n}\n",
        ),
        file(
            "cli/estimate.rs",
            "use super::args::CampaignArgs;\npub struct EstimateArgs;\n",
        ),
    ];
    let problems = violations(&files, &stages);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("import cycle: cli::args -> cli::estimate")),
        "{problems:?}"
    );
    // A mod.rs that uses a child which uses the mod.rs back.
    let files = vec![
        file(
            "checks/mod.rs",
            "pub mod parse;\nuse parse::Controllers;\npub enum Check {}\n",
        ),
        file(
            "checks/parse.rs",
            "pub struct Controllers;\nfn f() -> Option<super::Check> { None }\n",
        ),
    ];
    let problems = violations(&files, &stages);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("import cycle: checks -> checks::parse")),
        "{problems:?}"
    );
    let files = vec![
        file("checks/mod.rs", "pub mod parse;\nfn f() { self::parse::g(); }\n"),
        file("checks/parse.rs", "pub fn g() {}\nfn h() { crate::checks::k(); }\n"),
    ];
    assert!(
        violations(&files, &stages).iter().any(|p| p.contains("import cycle")),
        "self:: is read"
    );
    // What is no import: a test module's `use super::*` (the file itself), and paths in comments
    // and strings.
    let files = vec![
        file("model/mod.rs", "pub mod plant;\n"),
        file(
            "model/plant.rs",
            "pub fn f() {}\n#[cfg(test)]\nmod tests {\n    use super::*;\n    use super::super::plant;\n}\nconst S: &str = \"crate::report::x and super::super::cli\"; // crate::cli\nconst C: char = '{';\n",
        ),
        file("model/vehicle.rs", "fn v() { let c = '}'; super::plant::f(); }\n"),
    ];
    let problems = violations(&files, &stages);
    assert!(problems.is_empty(), "{problems:?}");
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
    let refs = references(&files[2], &modules);
    assert_eq!(refs, vec![vec!["model".to_string(), "plant".into(), "f".into()]]);
    // Groups, also over several lines, are read item by item; raw strings, block comments and a
    // one-line `#[cfg(test)] mod tests {` hide nothing and add nothing.
    let files = vec![
        file("results/mod.rs", "pub mod envelopes;\npub mod parquet;\n"),
        file(
            "results/envelopes.rs",
            "use super::{\n    files,\n    parquet::{self, write},\n};\n",
        ),
        file(
            "results/parquet.rs",
            "/* crate::report */ const R: &str = r#\"crate::cli \"quoted\"\"#;\n#[cfg(test)] mod tests { use super::*; }\nfn g() { crate::results::envelopes::h(); }\n",
        ),
    ];
    let problems = violations(&files, &stages);
    assert_eq!(
        problems,
        vec!["import cycle: results::envelopes -> results::parquet".to_string()],
        "{problems:?}"
    );
}

/// Every `pub mod` a file declares is named in that file's `//!` header, so the header is a true
/// table of contents of the module.
#[test]
fn every_public_module_is_named_in_its_parents_header() {
    let mut missing = Vec::new();
    for f in real_tree() {
        let header: String = f
            .text
            .lines()
            .take_while(|l| l.starts_with("//!") || l.trim().is_empty())
            .collect::<Vec<_>>()
            .join("\n");
        for line in f.text.lines() {
            let Some(name) = line
                .trim_start()
                .strip_prefix("pub mod ")
                .or_else(|| line.trim_start().strip_prefix("pub(crate) mod "))
                .and_then(|r| r.strip_suffix(';'))
            else {
                continue;
            };
            let named = header.match_indices(name).any(|(i, _)| {
                let before = header[..i].chars().last();
                let after = header[i + name.len()..].chars().next();
                !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
                    && !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
            });
            if !named {
                missing.push(format!(
                    "src/{}: `pub mod {name}` is not named in its //! header",
                    f.path
                ));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}
