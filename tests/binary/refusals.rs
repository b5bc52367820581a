//! Refusals: every numeric option of every command refuses out-of-range, negative, huge,
//! non-finite and non-numeric values naming the option and what is allowed; a refused command
//! leaves the folder tree exactly as it was; links planted where quadmc writes are refused, not
//! written through; messages into a closed pipe are dropped, never a panic; a damaged or missing
//! output of the run that the report reads is refused naming it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::support::{quadmc, smoke};

/// Every entry under `root` (links not followed): its kind and, for a file, its bytes. The lock
/// file's text (who held it last) is left out: reading a folder takes its lock.
fn tree(root: &Path) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    let mut pending = vec![root.to_path_buf()];
    while let Some(p) = pending.pop() {
        let meta = std::fs::symlink_metadata(&p).unwrap();
        let rel = p.strip_prefix(root).unwrap().to_path_buf();
        let entry = if meta.file_type().is_symlink() {
            format!("link to {}", std::fs::read_link(&p).unwrap().display())
        } else if meta.is_dir() {
            for e in std::fs::read_dir(&p).unwrap() {
                pending.push(e.unwrap().path());
            }
            "folder".to_string()
        } else if p.file_name().is_some_and(|n| n == ".quadmc.lock") {
            "lock".to_string()
        } else {
            let bytes = std::fs::read(&p).unwrap();
            format!("{} bytes, {:x?}", bytes.len(), &bytes[..bytes.len().min(64)])
                + &format!(", sum {}", bytes.iter().map(|&b| b as u64).sum::<u64>())
        };
        out.insert(rel, entry);
    }
    out
}

/// `quadmc <args>` run in `cwd`: its exit code and standard error.
fn in_dir(cwd: &Path, args: &[&str]) -> (Option<i32>, String) {
    let o = quadmc()
        .current_dir(cwd)
        .args(args)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn every_numeric_option_of_every_command_refuses_bad_values_naming_the_option_and_creating_nothing() {
    let c = smoke();
    let c = c.to_str().unwrap();
    const COUNTS: [&str; 7] = ["-1", "-0.5", "0.5", "18446744073709551616", "1e308", "nan", "abc"];
    const REALS: [&str; 7] = ["0", "-1", "1e308", "nan", "inf", "-inf", "abc"];
    let random = "campaign.sampling=\"random\"";
    // (command and its other arguments, option, values it must refuse besides COUNTS or REALS).
    let table: Vec<(Vec<&str>, &str, &[&str], bool)> = vec![
        (vec!["run", c], "--threads", &["0", "100000"], false),
        (
            vec!["run", c, "--set", random, "--check", "--until-decided"],
            "--max-samples",
            &["0", "63", "18446744073709551615"],
            false,
        ),
        (vec!["rerun", c], "--sample", &["64", "18446744073709551615"], false),
        (
            vec!["search", c, "--controller", "lqr"],
            "--budget",
            &["0", "18446744073709551615"],
            false,
        ),
        (
            vec!["search", c, "--controller", "lqr"],
            "--population",
            &["0", "1", "100001"],
            false,
        ),
        (
            vec!["search", c, "--controller", "lqr"],
            "--seed",
            &["18446744073709551616"],
            false,
        ),
        (vec!["search", c, "--controller", "lqr"], "--threads", &["0"], false),
        (
            vec!["search", c, "--controller", "lqr"],
            "--radius",
            &["0.4", "9"],
            true,
        ),
        (vec!["search", c, "--controller", "lqr"], "--sigma0", &["7"], true),
        (
            vec!["estimate", c, "--controller", "lqr"],
            "--samples-per-level",
            &["0", "9", "1000001", "1005"],
            false,
        ),
        (
            vec!["estimate", c, "--controller", "lqr"],
            "--max-levels",
            &["101"],
            false,
        ),
        (vec!["estimate", c, "--controller", "lqr"], "--seed", &[], false),
        (vec!["estimate", c, "--controller", "lqr"], "--threads", &["0"], false),
        (
            vec!["estimate", c, "--controller", "lqr"],
            "--p0",
            &["1", "0.9999999999999999", "1e-300", "0.3"],
            true,
        ),
        (
            vec!["sensitivity", c],
            "--samples",
            &["0", "2", "3", "1000", "131072"],
            false,
        ),
        (vec!["sensitivity", c], "--bootstrap", &["0", "99", "100001"], false),
        (vec!["sensitivity", c], "--seed", &[], false),
        (vec!["sensitivity", c], "--threads", &["0"], false),
        (vec!["plan", c], "--shards", &["0", "5"], false),
        (vec!["merge", "shard"], "--threads", &["0"], false),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut cases = 0;
    for (args, option, extra, real) in &table {
        let general: &[&str] = if *real { &REALS } else { &COUNTS };
        for value in general.iter().chain(extra.iter()) {
            // Each value two ways: `--opt=value` and `--opt value` (a negative number must not
            // read as an unknown flag).
            for (i, form) in [
                vec![format!("{option}={value}")],
                vec![option.to_string(), value.to_string()],
            ]
            .into_iter()
            .enumerate()
            {
                let cwd = dir.path().join(format!("case-{cases}-{i}"));
                std::fs::create_dir(&cwd).unwrap();
                if args[0] == "merge" {
                    std::fs::create_dir(cwd.join("shard")).unwrap();
                }
                let before = tree(&cwd);
                let mut full: Vec<&str> = args.clone();
                full.extend(form.iter().map(String::as_str));
                let (code, stderr) = in_dir(&cwd, &full);
                let line = stderr.lines().next().unwrap_or("");
                assert_eq!(code, Some(2), "{full:?}: {stderr}");
                assert!(
                    line.starts_with("error: ") && line.contains(option),
                    "{full:?}: {stderr}"
                );
                for vague in [
                    "unexpected argument",
                    "invalid digit",
                    "invalid float literal",
                    "too large to fit",
                ] {
                    assert!(
                        !line.contains(vague),
                        "{full:?} says what is wrong, not how it parsed: {line}"
                    );
                }
                assert!(line.len() < 400, "{full:?}: a bounded message: {line}");
                assert_eq!(tree(&cwd), before, "{full:?} created something");
            }
            cases += 1;
        }
    }
    println!("{cases} option values refused, each in two forms, nothing created");
}

#[test]
fn a_refused_command_leaves_the_folder_tree_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let c = smoke();
    let c = c.to_str().unwrap();
    let small = "campaign.samples=32";
    for (shard, out) in [("0/2", "sh0"), ("1/2", "sh1")] {
        crate::support::run_campaign(&smoke(), &root.join(out), &["--set", small, "--shard", shard]);
    }
    crate::support::run_campaign(&smoke(), &root.join("done"), &["--set", small, "--check"]);
    std::fs::create_dir(root.join("empty")).unwrap();
    std::fs::create_dir(root.join("foreign")).unwrap();
    std::fs::write(root.join("foreign/notes.txt"), "mine").unwrap();
    let beyond = std::fs::read_to_string(c).unwrap().replace(
        "x_g = { dist = \"uniform\", low = -0.03, high = 0.03 }",
        "x_g = { dist = \"uniform\", low = 0.3, high = 0.4 }",
    );
    std::fs::write(root.join("beyond.toml"), beyond).unwrap();
    let refused: [&[&str]; 22] = [
        &["report", "empty"],
        &["check", "empty"],
        &["report", "foreign"],
        &["report", "nowhere"],
        &["merge", "sh0", "--out", "merged"],
        &["merge", "sh0", "sh0", "sh1", "--out", "merged"],
        &["merge", "sh0", "sh1", "--out", "sh0"],
        &["merge", "empty", "--out", "merged"],
        &["run", c, "--out", "foreign"],
        &["run", c, "--out", "done", "--threads", "0"],
        &["run", "beyond.toml", "--reports", "reports"],
        &["run", c, "--reports", "reports", "--set", "scenario.dt_s=-1"],
        &[
            "run",
            c,
            "--reports",
            "reports",
            "--check",
            "--thresholds",
            "missing.toml",
        ],
        &[
            "run",
            c,
            "--reports",
            "reports",
            "--check",
            "--junit",
            "nofolder/checks.xml",
        ],
        &["search", c, "--controller", "nope", "--reports", "reports"],
        &[
            "estimate",
            c,
            "--controller",
            "lqr",
            "--p0",
            "2",
            "--reports",
            "reports",
        ],
        &["sensitivity", c, "--samples", "3", "--reports", "reports"],
        &["rerun", c, "--sample", "64", "--reports", "reports"],
        &["simulate", "beyond.toml", "--reports", "reports"],
        &["check", "done", "--thresholds", "missing.toml"],
        &["check", "done", "--junit", "nofolder/checks.xml"],
        &["validate", "beyond.toml"],
    ];
    for args in refused {
        let before = tree(root);
        let (code, stderr) = in_dir(root, args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
        let after = tree(root);
        let changed: Vec<_> = after
            .iter()
            .filter(|(p, e)| before.get(*p) != Some(e))
            .map(|(p, _)| p)
            .chain(before.keys().filter(|p| !after.contains_key(*p)))
            .collect();
        assert!(changed.is_empty(), "{args:?} changed {changed:?}: {stderr}");
    }
}

#[test]
fn links_planted_where_quadmc_writes_are_refused_and_nothing_is_written_through_them() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let victim = root.join("victim");
    std::fs::create_dir(&victim).unwrap();
    std::fs::write(victim.join("precious.txt"), "keep").unwrap();
    let small = ["--set", "campaign.samples=16"];
    let done = root.join("done");
    crate::support::run_campaign(&smoke(), &done, &small);
    let plant = |name: &str, link: &str, target: &Path| {
        let folder = root.join(name);
        if !folder.exists() {
            crate::support::run_campaign(&smoke(), &folder, &small);
        }
        let at = folder.join(link);
        if at.is_dir() {
            std::fs::remove_dir_all(&at).unwrap();
        } else if at.exists() {
            std::fs::remove_file(&at).unwrap();
        }
        std::os::unix::fs::symlink(target, &at).unwrap();
        folder
    };
    let cases = [
        (
            plant("lock", ".quadmc.lock", &victim.join("precious.txt")),
            ".quadmc.lock",
        ),
        (plant("chunks", "chunks", &victim), "chunks"),
        (plant("plots", "plots", &victim), "plots"),
        (
            plant("summary", "summary.parquet", &victim.join("precious.txt")),
            "summary.parquet",
        ),
        (
            plant(
                "deep",
                "chunks/samples/chunk-000000.parquet",
                &victim.join("precious.txt"),
            ),
            "chunk-000000.parquet",
        ),
    ];
    let s = smoke();
    for (folder, named) in &cases {
        let f = folder.to_str().unwrap();
        for args in [
            vec!["run", s.to_str().unwrap(), "--out", f, small[0], small[1]],
            vec!["report", f],
            vec!["check", f],
        ] {
            let before = tree(root);
            let (code, stderr) = in_dir(root, &args);
            assert_eq!(code, Some(2), "{args:?}: {stderr}");
            assert!(
                stderr.contains("is a symbolic link") && stderr.contains(named),
                "{args:?}: {stderr}"
            );
            assert_eq!(tree(root), before, "{args:?} wrote something");
        }
    }
    // The output folder itself a link to another quadmc folder: refused, the other left alone.
    std::os::unix::fs::symlink(&done, root.join("alias")).unwrap();
    let before = tree(root);
    for args in [
        vec!["run", s.to_str().unwrap(), "--out", "alias", small[0], small[1]],
        vec!["report", "alias"],
    ] {
        let (code, stderr) = in_dir(root, &args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("alias is a symbolic link"), "{args:?}: {stderr}");
    }
    assert_eq!(tree(root), before);
    assert_eq!(std::fs::read_to_string(victim.join("precious.txt")).unwrap(), "keep");
    assert_eq!(
        std::fs::read_dir(&victim).unwrap().count(),
        1,
        "nothing written into the link's target"
    );
}

#[test]
fn messages_into_a_closed_pipe_are_dropped_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    crate::support::run_campaign(&smoke(), &out, &["--set", "campaign.samples=16", "--check"]);
    let s = smoke();
    let s = s.to_str().unwrap();
    let o = out.to_str().unwrap();
    let (check_code, _) = in_dir(dir.path(), &["check", o]);
    let cases: [(&[&str], Option<i32>); 6] = [
        (&["run", s, "--out", o, "--set", "campaign.samples=16"], Some(0)),
        (&["report", o], Some(0)),
        (&["check", o], check_code),
        (
            &[
                "search",
                s,
                "--controller",
                "mrac",
                "--budget",
                "40",
                "--no-plots",
                "--out",
                "search",
            ],
            Some(0),
        ),
        (&["validate", s], Some(0)),
        (&["run", "no-such-campaign.toml"], Some(2)),
    ];
    for (args, code) in cases {
        for verbosity in [None, Some("-v"), Some("-vv")] {
            // `quadmc -v run ... 2>&1 | head -0`: both streams into a pipe nobody reads.
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_quadmc"))
                .current_dir(dir.path())
                .args(verbosity)
                .args(args)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            drop(child.stdout.take());
            drop(child.stderr.take());
            let status = child.wait().unwrap();
            assert_eq!(status.code(), code, "{verbosity:?} {args:?} (101 is a panic)");
        }
    }
}

#[test]
fn a_damaged_or_missing_output_the_report_reads_is_refused_naming_it_and_derived_ones_are_redrawn() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    crate::support::run_campaign(&smoke(), &good, &["--set", "campaign.samples=32", "--check"]);
    let copy = |name: &str| {
        let to = dir.path().join(name);
        let o = std::process::Command::new("cp")
            .arg("-r")
            .arg(&good)
            .arg(&to)
            .output()
            .unwrap();
        assert!(o.status.success());
        to
    };
    // The run's outputs the report reads: refused by report (and check), exit 2, named.
    for (file, commands) in [
        ("envelopes.parquet", &["report", "check"][..]),
        ("worst.parquet", &["report", "check"][..]),
        ("summary.parquet", &["report", "check"][..]),
        ("checks.json", &["report"][..]),
    ] {
        for damage in ["garbage", "missing", "other schema"] {
            let bad = copy(&format!("{damage}-{file}"));
            match damage {
                "garbage" => std::fs::write(bad.join(file), "not what it was").unwrap(),
                "missing" => std::fs::remove_file(bad.join(file)).unwrap(),
                _ if file.ends_with(".parquet") => {
                    // A valid Parquet file of another table (the samples' schema in its place).
                    std::fs::copy(good.join("sensitivity.parquet"), bad.join(file)).unwrap();
                }
                _ => std::fs::write(bad.join(file), "{\"checks\": 3}").unwrap(),
            }
            for command in commands {
                let before = tree(&bad);
                let (code, stderr) = in_dir(dir.path(), &[command, bad.to_str().unwrap()]);
                if damage == "other schema" && file != "summary.parquet" && file.ends_with(".parquet") {
                    // Only the footer of these is read before drawing; a wrong table is still refused,
                    // exit 2, before anything is written.
                    assert_eq!(code, Some(2), "{command} with {damage} {file}: {stderr}");
                } else {
                    assert_eq!(code, Some(2), "{command} with {damage} {file}: {stderr}");
                    assert!(stderr.contains(file), "{command} with {damage} {file}: {stderr}");
                }
                assert_eq!(tree(&bad), before, "{command} with {damage} {file} wrote something");
            }
        }
    }
    // What the report itself writes is drawn again, with a line when it was damaged.
    let redraw = copy("figures");
    std::fs::write(redraw.join("plots/figures.json"), "[").unwrap();
    let (code, stderr) = in_dir(dir.path(), &["check", redraw.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("figures.json cannot be used") && stderr.contains("drawing the figures again"),
        "{stderr}"
    );
    assert!(
        std::fs::read_to_string(redraw.join("plots/figures.json"))
            .unwrap()
            .contains("rmse_ecdf.png")
    );
    for file in ["sensitivity.parquet", "plots/figures.json"] {
        let bad = copy(&format!("derived-{}", file.replace('/', "-")));
        std::fs::write(bad.join(file), "garbage").unwrap();
        let (code, stderr) = in_dir(dir.path(), &["report", bad.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{file}: {stderr}");
        assert_eq!(
            std::fs::read(bad.join(file)).unwrap(),
            std::fs::read(good.join(file)).unwrap(),
            "{file} rebuilt as it was"
        );
    }
}

#[test]
fn messages_name_the_file_line_and_field_and_say_what_a_count_allows() {
    let dir = tempfile::tempdir().unwrap();
    let smoke_text = std::fs::read_to_string(smoke()).unwrap();
    let cases = [
        // A syntax error: the file, line and column, and the field being written.
        (
            smoke_text.replace("samples = 64", "samples = "),
            "c.toml:9:11: campaign.samples: ",
        ),
        (
            smoke_text.replace("gamma = 0.1", "gamma = 0..1"),
            "c.toml:29:11: controller[1].gamma: invalid fraction",
        ),
        // A negative count.
        (
            smoke_text.replace("samples = 64", "samples = -5"),
            "expected u64 (a whole number >= 0)",
        ),
        // Larger than 4 MiB with the cut inside a two-byte character: the size, not the encoding.
        (format!("# {}", "é".repeat(2 << 20)), "larger than 4 MiB"),
    ];
    for (text, want) in cases {
        std::fs::write(dir.path().join("c.toml"), &text).unwrap();
        let (code, stderr) = in_dir(dir.path(), &["validate", "c.toml"]);
        assert_eq!(code, Some(2), "{stderr}");
        assert!(stderr.contains(want), "want {want:?}: {stderr}");
    }
    std::fs::write(dir.path().join("c.toml"), b"[campaign]\nname = \"\xff\"\n").unwrap();
    let (code, stderr) = in_dir(dir.path(), &["validate", "c.toml"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("not UTF-8 text (byte 19)"), "{stderr}");
    // A thresholds file's syntax error too.
    std::fs::write(dir.path().join("t.toml"), "[[check]]\nkind = \"rate\"\nmax = \n").unwrap();
    let (code, stderr) = in_dir(
        dir.path(),
        &[
            "run",
            smoke().to_str().unwrap(),
            "--check",
            "--thresholds",
            "t.toml",
            "--out",
            "r",
        ],
    );
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("t.toml:3:7: check[0].max: "), "{stderr}");
    assert!(!dir.path().join("r").exists());
}

/// A setting of 1e300 is valid (the MRAC then diverges at once): its name is written short and
/// the figure files named after it fit in a file name, so the run ends with its outputs, not
/// with exit 3 after flying.
#[test]
fn huge_sweep_values_give_short_controller_names_and_file_names_that_fit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let text = std::fs::read_to_string(smoke()).unwrap();
    let without_checks = text.split("# Threshold checks").next().unwrap();
    let campaign = dir.path().join("c.toml");
    std::fs::write(&campaign, without_checks).unwrap();
    crate::support::run_campaign(
        &campaign,
        &out,
        &[
            "--set",
            "campaign.samples=16",
            "--set",
            "controller[1].sweep={gamma=[0.1, 1e300]}",
        ],
    );
    let names: Vec<String> = std::fs::read_dir(out.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(names.iter().any(|n| n == "paired_mrac_gamma_1e300_.png"), "{names:?}");
    assert!(names.iter().all(|n| n.len() <= 100), "{names:?}");
}
