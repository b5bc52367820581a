//! Inputs a new user (or a typo) can give that once escaped the output folder, crashed, or hung:
//! each is now an input error (exit 2) naming the field and the allowed range, before anything
//! is written or allocated. One test per fix, named after it.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::support::{quadmc, smoke};
use predicates::prelude::*;

/// Runs the smoke campaign into `out` with extra arguments; it must succeed.
fn run_smoke(out: &std::path::Path, extra: &[&str]) {
    crate::support::run_campaign(&smoke(), out, extra);
}

/// Runs the smoke campaign with overrides into `reports` under a fresh folder; the folder.
fn rejected_run(sets: &[&str], field: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let reports = dir.path().join("reports");
    let mut args = vec![
        "run".to_string(),
        smoke().to_str().unwrap().to_string(),
        "--reports".into(),
        reports.to_str().unwrap().into(),
        "--quiet".into(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    quadmc()
        .args(&args)
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(field));
    // Nothing written anywhere: not the reports folder, not beside it.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(left.is_empty(), "{sets:?} left {left:?}");
    dir
}

#[test]
fn dot_and_dotdot_campaign_names_cannot_write_outside_the_reports_folder() {
    for name in ["..", ".", ".hidden", "a/b", "", &"x".repeat(101)] {
        rejected_run(&[&format!("campaign.name=\"{name}\"")], "campaign.name");
    }
}

#[test]
fn u64_max_and_huge_sample_counts_are_input_errors_before_any_allocation() {
    for samples in ["18446744073709551615", "1000000000000", "10000001"] {
        rejected_run(&[&format!("campaign.samples={samples}")], "campaign.samples");
    }
    rejected_run(&["campaign.chunk_size=100000000"], "campaign.chunk_size");
    rejected_run(
        &["campaign.design_samples=18446744073709551615"],
        "campaign.design_samples",
    );
}

#[test]
fn extreme_beta_shapes_finish_validation_at_once() {
    // statrs' inverse regularised beta never returned for these: they are outside the shapes
    // accepted, so validation rejects them before evaluating anything (a 20 s watchdog: it is
    // milliseconds).
    for (field, value) in [
        ("alpha", "1e7"),
        ("beta", "1e8"),
        ("alpha", "2147483647.0"),
        ("alpha", "1e-308"),
    ] {
        let start = Instant::now();
        rejected_run(
            &[&format!("uncertainty.gamma_1.{field}={value}")],
            &format!("uncertainty.gamma_1.{field}"),
        );
        assert!(start.elapsed() < Duration::from_secs(20));
    }
}

#[test]
fn thread_counts_beyond_a_few_per_core_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    quadmc()
        .args(["run", smoke().to_str().unwrap(), "--threads", "100000", "--reports"])
        .arg(dir.path())
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--threads 100000: 1 to"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_sweep_of_more_than_a_thousand_combinations_is_rejected_before_designing_any() {
    let values: Vec<String> = (1..=40).map(|i| format!("{}.0", i)).collect();
    let list = format!("[{}]", values.join(", "));
    let start = Instant::now();
    rejected_run(
        &[
            &format!("controller[1].sweep.gamma={list}"),
            &format!("controller[1].sweep.sigma={list}"),
        ],
        "controller[1].sweep",
    );
    assert!(start.elapsed() < Duration::from_secs(20));
}

#[test]
fn a_device_or_huge_file_as_the_campaign_is_refused_after_a_bounded_read() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    std::fs::write(&big, "# padding\n".repeat(500_000)).unwrap();
    for file in [PathBuf::from("/dev/zero"), big] {
        if !file.exists() {
            continue;
        }
        quadmc()
            .args(["run"])
            .arg(&file)
            .arg("--reports")
            .arg(dir.path().join("reports"))
            .timeout(Duration::from_secs(60))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("larger than 4 MiB"));
    }
    assert!(!dir.path().join("reports").exists());
}

#[test]
fn two_concurrent_runs_into_one_folder_cannot_mix_and_a_killed_runs_lock_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shared");
    let bin = assert_cmd::cargo::cargo_bin("quadmc");
    let long_run = |resume: bool| {
        let mut c = std::process::Command::new(&bin);
        c.args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(["--threads", "1", "--set", "campaign.samples=480"]);
        if resume {
            c.arg("--resume");
        }
        c
    };
    let mut first = long_run(false)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first run holds the folder and has written a chunk.
    let lock = out.join(".quadmc.lock");
    let deadline = Instant::now() + Duration::from_secs(60);
    while !(std::fs::read_to_string(&lock).is_ok_and(|h| h.contains(&format!("pid {}", first.id())))
        && out.join("chunks/samples/chunk-000000.parquet").exists())
    {
        assert!(Instant::now() < deadline, "the first run never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    // A second run (another campaign) into the same folder is refused, naming the holder.
    let motor = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("campaigns/motor_faults.toml");
    quadmc()
        .args([
            "run",
            motor.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is in use by another quadmc"))
        .stderr(predicate::str::contains(format!("pid {}", first.id())));
    // So is `report` while it writes.
    quadmc()
        .args(["report", out.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is in use by another quadmc"));
    // kill -9: the kernel releases the lock; --resume takes the stale lock file over and finishes.
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(lock.exists());
    let status = long_run(true).stdout(std::process::Stdio::null()).status().unwrap();
    assert_eq!(status.code(), Some(0));
    let samples = quadmc::results::parquet::read(&out.join("samples.parquet")).unwrap();
    assert_eq!(samples.height(), 480 * 2, "only the smoke campaign's rows");
}

#[test]
fn resume_removes_the_temporary_files_of_an_interrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let run = |extra: &[&str]| run_smoke(&out, extra);
    run(&[]);
    // What a kill -9 during atomic writes leaves: hidden temporary files beside the outputs.
    let leftovers = [
        out.join(".samples.parquet.Ab12Cd.tmp"),
        out.join("chunks/samples/.chunk-000002.parquet.Xy34Zw.tmp"),
        out.join("plots/.rmse.png.Qr56St.tmp"),
    ];
    for f in &leftovers {
        std::fs::write(f, b"partial").unwrap();
    }
    run(&["--resume"]);
    for f in &leftovers {
        assert!(!f.exists(), "{} is left", f.display());
    }
    assert!(out.join("samples.parquet").exists());
}

#[test]
fn corrupt_or_truncated_folder_inputs_to_report_and_check_are_input_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    run_smoke(&good, &[]);
    for file in ["manifest.json", "summary.parquet", "samples.parquet", "campaign.toml"] {
        let bad = dir.path().join(format!("bad-{file}"));
        std::fs::create_dir_all(bad.join("plots")).unwrap();
        for entry in std::fs::read_dir(&good).unwrap() {
            let p = entry.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, bad.join(p.file_name().unwrap())).unwrap();
            }
        }
        // Truncated, as a full disk or an interrupted copy leaves it.
        let text = std::fs::read(good.join(file)).unwrap();
        std::fs::write(bad.join(file), &text[..text.len() / 3]).unwrap();
        for command in ["report", "check"] {
            let out = quadmc()
                .args([command, bad.to_str().unwrap(), "--quiet"])
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{command} with a truncated {file}: {stderr}"
            );
            assert!(stderr.contains(file), "{command} with a truncated {file}: {stderr}");
            // Each reason once.
            let first_line = stderr.lines().next().unwrap_or("");
            let halves = first_line.split(": ").collect::<Vec<_>>();
            let mut seen = std::collections::HashSet::new();
            assert!(
                halves.iter().filter(|h| h.len() > 10).all(|h| seen.insert(*h)),
                "repeated: {first_line}"
            );
        }
    }
}

#[test]
fn a_junit_path_in_a_missing_folder_is_an_input_error_before_any_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let junit = dir.path().join("missing/dir/x.xml");
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--check",
            "--out",
            out.to_str().unwrap(),
            "--junit",
        ])
        .arg(&junit)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does not exist"));
    assert!(!out.exists() && !dir.path().join("missing").exists());
}

#[test]
fn tables_off_a_terminal_are_plain_ascii() {
    // Captured output is not a terminal: CI logs get ASCII borders, not box drawing.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let stdout = quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--check",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap()
        .stdout;
    let stdout = String::from_utf8(stdout).unwrap();
    assert!(stdout.contains("+----") && stdout.contains("| check"), "{stdout}");
    let box_drawing = ['│', '┆', '─', '┌', '╞'];
    assert!(!stdout.chars().any(|c| box_drawing.contains(&c)), "{stdout}");
}

#[test]
fn shell_completions_cover_every_command() {
    for (shell, marker) in [
        ("bash", "complete -F _quadmc"),
        ("zsh", "#compdef quadmc"),
        ("fish", "complete -c quadmc"),
    ] {
        let out = quadmc().args(["completions", shell]).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{shell}");
        let script = String::from_utf8(out.stdout).unwrap();
        assert!(script.contains(marker), "{shell}: {script}");
        for command in [
            "run", "rerun", "merge", "simulate", "report", "check", "validate", "plan",
        ] {
            assert!(script.contains(command), "{shell} lacks {command}");
        }
        assert!(script.contains("until-decided"), "{shell} lacks the run options");
    }
    quadmc().args(["completions", "nushell"]).assert().code(2);
}

#[test]
fn parse_errors_inside_controller_and_uncertainty_tables_name_the_field_path_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(smoke()).unwrap();
    // (edit of the smoke campaign, the path and line:column the error must give)
    let cases = [
        (
            "gamma = 0.1",
            "gamma = [0.1]",
            "c.toml:29:9: controller[1].gamma: invalid type: sequence",
        ),
        (
            "type = \"mrac\"",
            "type = \"pid\"",
            "c.toml:28:8: controller[1].type: unknown variant `pid`",
        ),
        (
            "low = -0.03, high = 0.03 }",
            "low = -0.03 }",
            "c.toml:16:7: uncertainty.x_g.high: missing field `high`",
        ),
        (
            "alpha = 8.0",
            "alpha = \"8\"",
            "c.toml:19:36: uncertainty.gamma_1.alpha: invalid type: string",
        ),
        (
            "samples = 64",
            "samples = -5",
            "c.toml:9:11: campaign.samples: invalid value: integer `-5`",
        ),
    ];
    for (from, to, want) in cases {
        assert!(text.contains(from));
        let file = dir.path().join("c.toml");
        std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
        quadmc()
            .current_dir(dir.path())
            .args(["validate", "c.toml"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(want));
    }
    // The same through --set: the override is named.
    quadmc()
        .args([
            "validate",
            smoke().to_str().unwrap(),
            "--set",
            "controller[1].gamma=[1]",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "controller[1].gamma: --set controller[1].gamma=[1]: invalid type: sequence",
        ));
}

#[test]
fn corrupt_shard_inputs_to_merge_are_input_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let shard = |k: u32| {
        let out = dir.path().join(format!("s{k}"));
        run_smoke(&out, &["--shard", &format!("{k}/2")]);
        out
    };
    let (s0, s1) = (shard(0), shard(1));
    let copy = |name: &str| {
        let to = dir.path().join(name);
        for sub in ["chunks/samples", "chunks/envelopes"] {
            std::fs::create_dir_all(to.join(sub)).unwrap();
        }
        for sub in ["", "chunks/samples", "chunks/envelopes"] {
            for entry in std::fs::read_dir(s0.join(sub)).unwrap() {
                let p = entry.unwrap().path();
                if p.is_file() {
                    std::fs::copy(&p, to.join(sub).join(p.file_name().unwrap())).unwrap();
                }
            }
        }
        to
    };
    let truncate = |p: &std::path::Path| {
        let bytes = std::fs::read(p).unwrap();
        std::fs::write(p, &bytes[..bytes.len() / 3]).unwrap();
    };
    let chunk = copy("bad-chunk");
    truncate(&chunk.join("chunks/samples/chunk-000000.parquet"));
    let manifest = copy("bad-manifest");
    truncate(&manifest.join("manifest.json"));
    let campaign = copy("bad-campaign");
    truncate(&campaign.join("campaign.toml"));
    for (bad, file) in [
        (&chunk, "chunk-000000.parquet"),
        (&manifest, "manifest.json"),
        (&campaign, "campaign.toml"),
    ] {
        let out = dir.path().join("merged");
        quadmc()
            .args(["merge", bad.to_str().unwrap(), s1.to_str().unwrap(), "--out"])
            .arg(&out)
            .arg("--quiet")
            .assert()
            .code(2)
            .stderr(predicate::str::contains(file));
        assert!(!out.join("samples.parquet").exists());
    }
}

/// A tmpfs of `kib` KiB mounted for the test's lifetime (needs root on Linux).
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: &std::path::Path, kib: u32) -> Option<Self> {
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(dir)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| SmallDisk(dir.to_path_buf()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_is_exit_3_naming_the_file_and_the_os_reason() {
    let dir = tempfile::tempdir().unwrap();
    let Some(disk) = SmallDisk::mount(dir.path(), 200) else {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root on Linux)");
        return;
    };
    let out = disk.0.join("r");
    quadmc()
        .args(["run", smoke().to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .code(3)
        .stderr(predicate::str::is_match(r"r/[a-z_/\-0-9]+\.parquet: No space left on device").unwrap());
}

#[test]
fn quiet_and_verbose_set_the_log_level_and_a_closed_stdout_is_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let run = |flags: &[&str]| {
        let o = quadmc()
            .args(["run", smoke().to_str().unwrap(), "--out"])
            .arg(&out)
            .args(flags)
            .output()
            .unwrap();
        assert!(o.status.success(), "{flags:?}");
        (
            String::from_utf8(o.stdout).unwrap(),
            String::from_utf8(o.stderr).unwrap(),
        )
    };
    let (stdout, stderr) = run(&["-q"]);
    assert!(stdout.is_empty() && stderr.is_empty(), "-q: {stdout}{stderr}");
    let (stdout, stderr) = run(&[]);
    assert!(stdout.contains("wrote ") && !stderr.contains("debug:"), "{stderr}");
    let (stdout, stderr) = run(&["-v"]);
    assert!(stdout.contains("wrote "));
    assert!(stderr.contains("debug: chunk 0: samples 0..16 flown in"), "{stderr}");
    assert!(stderr.contains("samples.parquet (128 rows from 4 files)"), "{stderr}");
    let (_, stderr) = run(&["-vv", "--set", "controller[1].gamma=500"]);
    assert!(stderr.contains("trace: sample 0 mrac: diverged at"), "{stderr}");
    // `quadmc check ... | head -0`: the reader went away; the command still finishes its work.
    for args in [
        vec!["check", out.to_str().unwrap()],
        vec!["validate", smoke().to_str().unwrap()],
    ] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_quadmc"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(matches!(o.status.code(), Some(0 | 1)), "{args:?}: {stderr}");
    }
}

/// `quadmc <args>` under an 8 GiB address-space limit: its exit code, stderr and wall time.
fn under_8_gib(args: &[&str]) -> (Option<i32>, String, Duration) {
    let bin = assert_cmd::cargo::cargo_bin("quadmc");
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!("ulimit -v 8388608; exec '{}' {}", bin.display(), quoted.join(" "));
    let t = Instant::now();
    let out = std::process::Command::new("sh").args(["-c", &script]).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t.elapsed(),
    )
}

/// What a user can set that would exhaust memory is refused before anything is allocated, with
/// the setting to change: a traced flight of 10^7 recorded steps (what `simulate`, `rerun` and a
/// run's worst samples hold in memory), and more trace samples than fit; a list that names one
/// sample 20 000 times traces it once.
#[test]
fn settings_that_would_exhaust_memory_are_refused_at_once_with_the_setting_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let scenario1 = crate::support::bundled("paper_scenario1.toml");
    let (code, stderr, took) = under_8_gib(&[
        "simulate",
        &scenario1,
        "--set",
        "scenario.duration_s=10000",
        "--set",
        "scenario.record_every=1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("scenario.record_every = 1") && stderr.contains("record every 11th point"),
        "{stderr}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(!out.exists(), "nothing is created");
    let many = dir.path().join("many.toml");
    let list = |n: u64| (0..n).map(|i| i.to_string()).collect::<Vec<_>>().join(",");
    let text = |list: String| {
        format!(
            "[campaign]\nname = \"tr\"\nsamples = 20000\ntrace_samples = [{list}]\n[uncertainty]\nmass = {{ dist = \"uniform\", low = 1.8, high = 2.0 }}\n[[controller]]\nname = \"lqr\"\ntype = \"lqr\"\n"
        )
    };
    std::fs::write(&many, text(list(5000))).unwrap();
    let (code, stderr, took) = under_8_gib(&["validate", many.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("campaign.trace_samples = 5000 samples"), "{stderr}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    std::fs::write(&many, text(vec!["0"; 20_000].join(","))).unwrap();
    let (code, stderr, _) = under_8_gib(&["validate", many.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{stderr}");
    let c = quadmc::campaign::Campaign::load(&many).unwrap();
    assert_eq!(c.trace_samples(), [0]);
}

/// A non-empty folder quadmc did not write (no lock file) is refused before anything is created;
/// forced, quadmc writes its outputs there and deletes nothing it did not write, also on a second
/// run; an output folder that was quadmc's is written again as before.
#[test]
fn a_folder_quadmc_does_not_own_is_refused_unless_forced_and_its_files_are_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let site = dir.path().join("site");
    std::fs::create_dir(&site).unwrap();
    std::fs::write(site.join("about.html"), "a website").unwrap();
    std::fs::write(site.join("checks.md"), "not quadmc's").unwrap();
    let small = ["--set", "campaign.samples=16"];
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            site.to_str().unwrap(),
            "--quiet",
        ])
        .args(small)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("holds no quadmc output"));
    let mut names: Vec<_> = std::fs::read_dir(&site)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names, ["about.html", "checks.md"], "a refusal creates nothing");
    for _ in 0..2 {
        run_smoke(&site, &[small[0], small[1], "--force"]);
        assert_eq!(std::fs::read_to_string(site.join("about.html")).unwrap(), "a website");
        assert_eq!(std::fs::read_to_string(site.join("checks.md")).unwrap(), "not quadmc's");
        assert!(site.join("samples.parquet").is_file());
    }
    // Its own folder: written again without being forced, stale derived outputs replaced.
    let own = dir.path().join("own");
    run_smoke(&own, &[small[0], small[1], "--check"]);
    assert!(own.join("checks.json").is_file());
    run_smoke(&own, &[small[0], small[1]]);
    assert!(
        !own.join("checks.json").exists(),
        "a run without checks leaves no earlier verdicts"
    );
}

/// `check` and `report` refuse a folder whose campaign.toml was edited after the run (the report
/// would offer reruns of other vehicles than its rows), and both take the folder's lock before
/// reading: a folder another quadmc holds is "in use", not "incomplete"; a refused `report`
/// creates nothing.
#[test]
fn a_tampered_campaign_and_a_folder_in_use_are_refused_before_anything_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    run_smoke(&out, &["--set", "campaign.samples=16"]);
    let held = quadmc::results::lock::FolderLock::acquire(&out).unwrap();
    for command in ["check", "report"] {
        quadmc()
            .args([command, out.to_str().unwrap()])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("in use by another quadmc"));
    }
    drop(held);
    let toml = out.join("campaign.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, text.replace("seed = 7", "seed = 8")).unwrap();
    for command in ["check", "report"] {
        quadmc()
            .args([command, out.to_str().unwrap()])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("campaign.seed = 8").and(predicate::str::contains("written with 7")));
    }
    // A model value changed after the run (same seed and name) is told by the run's fingerprint.
    std::fs::write(&toml, text.replace("gamma = 0.1", "gamma = 0.2")).unwrap();
    quadmc()
        .args(["check", out.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("describes another model"));
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    quadmc().args(["report", empty.to_str().unwrap()]).assert().code(2);
    assert_eq!(
        std::fs::read_dir(&empty).unwrap().count(),
        0,
        "a refused report creates nothing"
    );
}

/// A search budget beyond what its kept points fit in is refused at once, with the option
/// named; a shard folder another quadmc holds is refused by `merge` before it reads it.
#[test]
fn a_search_budget_beyond_memory_and_a_shard_in_use_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let rare = crate::support::bundled("rare_failures.toml");
    let out = dir.path().join("s");
    let (code, stderr, took) = under_8_gib(&[
        "search",
        &rare,
        "--controller",
        "mrac",
        "--budget",
        "10000000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--budget 10000000: at most 1000000"), "{stderr}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(!out.exists());
    let shard = dir.path().join("shard-0");
    run_smoke(&shard, &["--set", "campaign.samples=32", "--shard", "0/2"]);
    let held = quadmc::results::lock::FolderLock::acquire(&shard).unwrap();
    quadmc()
        .args(["merge", shard.to_str().unwrap(), "--out"])
        .arg(dir.path().join("merged"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("in use by another quadmc"));
    drop(held);
    assert!(!dir.path().join("merged").exists(), "a refused merge creates nothing");
}
