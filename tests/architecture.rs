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

/// The module paths a file refers to: every `crate::a::b` in code (comments aside) and every
/// file-level `use super::...` (indented `super::` lines belong to inline modules such as tests).
fn references(file: &SourceFile) -> Vec<Vec<String>> {
    let mut refs = Vec::new();
    for line in file.text.lines() {
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        let code = code.split(" //").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let preceded = rest[..i].chars().last();
            let tail = &rest[i + "crate::".len()..];
            rest = tail;
            if preceded.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            refs.push(segments(tail));
        }
        if let Some(mut tail) = line
            .strip_prefix("use super::")
            .or(line.strip_prefix("pub use super::"))
        {
            // `super` of a file's module, and once more for each further `super::`.
            let mut up = 1;
            while let Some(t) = tail.strip_prefix("super::") {
                (tail, up) = (t, up + 1);
            }
            let mut path = file.module[..file.module.len().saturating_sub(up)].to_vec();
            path.extend(segments(tail));
            refs.push(path);
        }
    }
    refs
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
        for target in references(f).iter().filter_map(|r| resolve(r, &modules)) {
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
    stages(include_str!("../docs/architecture.md"))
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
        references(f)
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
