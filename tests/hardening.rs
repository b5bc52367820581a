//! Inputs a new user (or a typo) can give that once escaped the output folder, crashed, or hung:
//! each is now an input error (exit 2) naming the field and the allowed range, before anything
//! is written or allocated. One test per fix, named after it.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use assert_cmd::Command;
use predicates::prelude::*;

fn quadmc() -> Command {
    Command::cargo_bin("quadmc").unwrap()
}

fn smoke() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("campaigns/smoke.toml")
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
