//! The command line through the real binary: help, the simulate command's outputs, exit codes.

use crate::support::quadmc;
use predicates::prelude::*;

const SMALL: &str = r#"
[campaign]
name = "cli_small"

[scenario]
duration_s = 3.0
commands = [{ t_s = 0.0 }, { t_s = 1.0, z_m = 0.5, phi_deg = 5.0 }]
faults = [{ t_s = 2.0, motor = 1, gamma = 0.7 }]

[[controller]]
name = "lqr"
type = "lqr"

[[controller]]
name = "mrac"
type = "mrac"
gamma = 0.1
"#;

#[test]
fn help_lists_the_subcommands() {
    quadmc()
        .arg("--help")
        .assert()
        .success()
        .stdout(predicate::str::contains("simulate"));
    quadmc()
        .args(["simulate", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("--set"));
}

#[test]
fn simulate_writes_parquet_tables_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("c.toml");
    std::fs::write(&file, SMALL).unwrap();
    let reports = dir.path().join("reports");
    quadmc()
        .args([
            "simulate",
            file.to_str().unwrap(),
            "--reports",
            reports.to_str().unwrap(),
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("mrac").and(predicate::str::contains("completed")));
    let out = reports.join("cli_small").join("simulate");
    for f in [
        "timeseries.parquet",
        "metrics.parquet",
        "metrics.md",
        "fig_tracking.png",
        "fig_rmse.png",
        "fig_pwm.png",
        "fig_adaptation.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // Read back with polars: one row per recorded point and controller, metadata present.
    let ts = quadmc::results::parquet::read(&out.join("timeseries.parquet")).unwrap();
    assert_eq!(ts.height(), 2 * 301);
    let md = quadmc::results::parquet::read_metadata(&out.join("metrics.parquet")).unwrap();
    assert!(md.iter().any(|(k, v)| k == "quadmc_campaign_name" && v == "cli_small"));
    let metrics = quadmc::results::parquet::read(&out.join("metrics.parquet")).unwrap();
    let rmse = metrics.column("rmse_phi_deg").unwrap().f64().unwrap().get(0).unwrap();
    assert!(rmse > 0.0 && rmse < 5.0);
    let gamma = ts.column("gamma_1").unwrap().f64().unwrap();
    assert_eq!(gamma.get(0), Some(1.0));
    assert_eq!(gamma.get(300), Some(0.7));
}

#[test]
fn an_invalid_campaign_exits_2_naming_the_field_before_simulating() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, SMALL.replace("[scenario]", "[plant]\nmass = -2.0\n\n[scenario]")).unwrap();
    quadmc()
        .args([
            "simulate",
            file.to_str().unwrap(),
            "--reports",
            dir.path().join("r").to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("plant.mass = -2").and(predicate::str::contains("kg")));
    assert!(
        !dir.path().join("r").exists(),
        "nothing written for an invalid campaign"
    );
    quadmc()
        .args(["simulate", "does-not-exist.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot read"));
    quadmc()
        .args(["simulate", file.to_str().unwrap(), "--set", "nonsense"])
        .assert()
        .code(2);
}

/// `--kernel avx2` and `--kernel avx512` fly that kernel where the CPU has it (the manifest names
/// it) and are an input error, before anything is written, where it does not.
#[test]
fn a_named_vector_kernel_runs_where_the_cpu_has_it_and_is_refused_where_not() {
    let dir = tempfile::tempdir().unwrap();
    let avx2 = std::is_x86_feature_detected!("avx2");
    let avx512 = avx2 && std::is_x86_feature_detected!("avx512f");
    for (kernel, has) in [("avx2", avx2), ("avx512", avx512)] {
        let out = dir.path().join(kernel);
        let run = quadmc()
            .args(["run", &crate::support::bundled("smoke.toml"), "-q", "--kernel", kernel])
            .args(["--set", "campaign.samples=8", "--out", out.to_str().unwrap()])
            .assert();
        if has {
            run.success();
            let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
            assert!(
                manifest.contains(&format!("\"kernel\": \"batched-{kernel}\"")),
                "{manifest}"
            );
        } else {
            run.code(2).stderr(predicate::str::contains(format!(
                "--kernel: this CPU cannot run the {kernel} kernel"
            )));
            assert!(!out.exists(), "nothing written for a kernel this CPU lacks");
        }
    }
}
