//! `quadmc sensitivity` end to end on real campaigns: the same bits on any thread count and
//! kernel, resume, groups, failures and undefined metrics said rather than conditioned away, bad
//! settings refused before anything flies, and the campaign report picking the study up.

use std::path::{Path, PathBuf};

use crate::support::{bundled, frame, quadmc, run_campaign, smoke};
use quadmc::results::columns;

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("sensitivity")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    dir
}

/// `quadmc sensitivity <campaign> --samples 8 --bootstrap 100 --out <out> <extra>`.
fn study(campaign: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    quadmc()
        .arg("sensitivity")
        .arg(campaign)
        .args(["--samples", "8", "--bootstrap", "100", "--out"])
        .arg(out)
        .args(extra)
        .assert()
}

#[test]
fn the_same_bits_on_any_thread_count_and_kernel_and_after_a_resume() {
    let one = tmp("threads1");
    study(&smoke(), &one, &["--threads", "1"]).success();
    let two = tmp("threads2-scalar");
    study(&smoke(), &two, &["--threads", "2", "--kernel", "scalar"]).success();
    for file in ["sensitivity_points.parquet", "sensitivity_indices.parquet"] {
        assert!(
            frame(&one.join(file)).equals_missing(&frame(&two.join(file))),
            "{file} differs between 1 thread (batched kernel) and 2 threads (scalar)"
        );
    }
    // Every flight is in the points file: N (d + 2) points per controller.
    let points = frame(&one.join("sensitivity_points.parquet"));
    assert_eq!(points.height(), 8 * (6 + 2) * 2);
    // A chunk lost (an interrupted study) is flown again by --resume; the others are kept.
    std::fs::remove_file(one.join("sobol_chunks").join("chunk-000001.parquet")).unwrap();
    let resumed = study(&smoke(), &one, &["--resume", "--threads", "2"]).success();
    let text = String::from_utf8(resumed.get_output().stdout.clone()).unwrap();
    assert!(text.contains("chunks kept from before"), "{text}");
    assert_eq!(
        std::fs::read(one.join("sensitivity_points.parquet")).unwrap(),
        std::fs::read(two.join("sensitivity_points.parquet")).unwrap(),
        "a resumed study writes the same bytes"
    );
    // Chunks of another design are refused, not mixed in.
    let other = study(&smoke(), &one, &["--resume", "--seed", "99"]).code(2);
    let err = String::from_utf8(other.get_output().stderr.clone()).unwrap();
    assert!(
        err.contains("quadmc_sobol_seed") && err.contains("without --resume"),
        "{err}"
    );
}

#[test]
fn failures_and_metrics_undefined_on_diverged_flights_are_said_not_conditioned() {
    // payload_robustness: mrac_paper (Gamma 500) diverges on most vehicles, the LQR on none, and
    // there is no motor fault (the metrics after a fault are undefined on every flight).
    let out = tmp("payload");
    study(
        Path::new(&bundled("payload_robustness.toml")),
        &out,
        &[
            "--set",
            r#"sensitivity.groups.payload=["payload.mass","payload.x","payload.y","payload.z"]"#,
            "--set",
            r#"sensitivity.groups.drag=["k_f_u","k_f_v","k_f_w","k_m_p","k_m_q","k_m_r"]"#,
        ],
    )
    .success();
    let df = frame(&out.join("sensitivity_indices.parquet"));
    let controller = columns::strs(&df, "controller").unwrap();
    let response = columns::strs(&df, "response").unwrap();
    let input = columns::strs(&df, "input").unwrap();
    let status = columns::opt_strs(&df, "status").unwrap();
    let s1 = columns::opt_f64s(&df, "s1").unwrap();
    let flights = columns::u64s(&df, "flights", 0).unwrap();
    assert!(flights.iter().all(|&f| f == 8 * 4), "N (d + 2) flights per controller");
    let row = |c: &str, r: &str, i: &str| {
        (0..df.height())
            .find(|&k| controller[k] == c && response[k] == r && input[k] == i)
            .unwrap_or_else(|| panic!("no row {c} {r} {i}"))
    };
    let points = frame(&out.join("sensitivity_points.parquet"));
    let outcome = columns::strs(&points, "outcome").unwrap();
    let who = columns::strs(&points, "controller").unwrap();
    let diverged = |c: &str| {
        (0..points.height())
            .filter(|&k| who[k] == c && outcome[k] == "diverged")
            .count()
    };
    assert!(diverged("mrac_paper") > 0 && diverged("lqr") == 0);
    for g in ["payload", "drag"] {
        // The margin counts every flight, diverged ones included.
        let k = row("mrac_paper", "margin", g);
        assert!(status[k].is_none() && s1[k].is_some(), "{:?}", status[k]);
        // A metric a diverged flight does not have is not computed on the flights that completed.
        let k = row("mrac_paper", "rmse_z_m", g);
        let why = status[k].as_deref().unwrap_or_default();
        assert!(
            s1[k].is_none() && why.contains("undefined on") && why.contains("margin and failure"),
            "{why}"
        );
        // A response that is the same on every flight has no indices, and says so.
        let k = row("lqr", "failure", g);
        assert!(
            s1[k].is_none()
                && status[k]
                    .as_deref()
                    .unwrap_or_default()
                    .contains("the same on all 16 flights of A and B")
        );
        let k = row("lqr", "rmse_z_m", g);
        assert!(status[k].is_none() && s1[k].is_some());
    }
    // Inputs are the groups: one row per controller, response and group.
    assert!(input.iter().all(|i| i == "payload" || i == "drag"));
}

#[test]
fn bad_settings_and_groups_are_refused_before_anything_flies() {
    for (extra, want) in [
        (vec!["--samples", "1000"], "--samples 1000: a power of two"),
        (vec!["--bootstrap", "5"], "--bootstrap 5"),
        (
            vec!["--set", r#"sensitivity.groups.a=["mass","nothing"]"#],
            "sensitivity.groups.a[1] = \"nothing\": a sampled coordinate: one of mass, x_g",
        ),
        (
            vec![
                "--set",
                r#"sensitivity.groups.a=["mass"]"#,
                "--set",
                r#"sensitivity.groups.b=["mass"]"#,
            ],
            "sensitivity.groups.b[0] = \"mass\": already in group a",
        ),
        (
            vec!["--set", "sensitivity.groups.a=[]"],
            "sensitivity.groups.a = []: a group lists at least one",
        ),
    ] {
        let out = tmp("refused");
        let a = quadmc()
            .arg("sensitivity")
            .arg(smoke())
            .args(["--quiet", "--out"])
            .arg(&out)
            .args(&extra)
            .assert()
            .code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(want), "{extra:?}: {err}");
        assert!(!out.exists(), "{extra:?}: a refusal creates nothing");
    }
}

#[test]
fn validate_names_the_inputs_the_groups_make() {
    let out = quadmc()
        .arg("validate")
        .arg(smoke())
        .args(["--set", r#"sensitivity.groups.fault=["gamma_1","fault_time"]"#])
        .assert()
        .success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(
        text.contains("sensitivity inputs: fault (gamma_1 + fault_time), mass, x_g, y_g, k_f_w"),
        "{text}"
    );
}

#[test]
fn the_campaign_report_shows_the_study() {
    let reports = tmp("reports");
    let campaign_dir = reports.join("smoke");
    run_campaign(&smoke(), &campaign_dir, &["--set", "campaign.samples=16"]);
    // Into the campaign's folder: the study's groups do not change the model, so it belongs.
    quadmc()
        .arg("sensitivity")
        .arg(smoke())
        .args(["--samples", "8", "--bootstrap", "100", "--quiet", "--reports"])
        .arg(&reports)
        .args([
            "--set",
            "campaign.samples=16",
            "--set",
            r#"sensitivity.groups.fault=["gamma_1","fault_time"]"#,
        ])
        .assert()
        .success();
    assert!(campaign_dir.join("sobol").join("sensitivity_indices.parquet").is_file());
    let html = std::fs::read_to_string(campaign_dir.join("index.html")).unwrap();
    assert!(
        html.contains("Variance-based (Sobol') indices"),
        "the report picks the study up"
    );
    assert!(
        html.contains("<code>mrac</code>") && html.contains("fault: ST"),
        "per controller, the group's indices"
    );
}
