//! A controller that fails more never looks better: on a campaign where one controller diverges in
//! almost every run while the few runs it completes track better than the baseline (the trap a
//! conditional statistic falls into), every number, table, verdict and check of the tool still
//! ranks it below the baseline.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::support::quadmc;
use polars::prelude::*;
use quadmc::results::parquet;
use quadmc::results::summary::{RateEvent, Scope, Summary};
use quadmc::simulation::metrics::Metric;

const FRAGILE: &str = "mrac_paper";
const BASELINE: &str = "lqr";

fn campaign() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/payload_robustness.toml"
    ))
}

fn summary(dir: &Path) -> Summary {
    Summary::from_frame(&parquet::read(&dir.join("summary.parquet")).unwrap()).unwrap()
}

/// The campaign's folder and its terminal output, run once for the tests of this file.
fn fragile_run() -> &'static (PathBuf, String) {
    static RUN: OnceLock<(PathBuf, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("failure_aware");
        let _ = std::fs::remove_dir_all(&out);
        let run = quadmc()
            .args([
                "run",
                campaign().to_str().unwrap(),
                "--set",
                "campaign.samples=600",
                "--out",
            ])
            .arg(&out)
            .assert()
            .code(0);
        (out, String::from_utf8(run.get_output().stdout.clone()).unwrap())
    })
}

#[test]
fn a_controller_that_diverges_more_is_never_ranked_above_the_baseline() {
    let tmp = tempfile::tempdir().unwrap();
    let (run_dir, stdout) = fragile_run();
    // The checks below rewrite the check files: work on a copy.
    let out = tmp.path().join("p");
    copy_dir(run_dir, &out);
    let s = summary(&out);

    // The trap exists: conditional on completion, the fragile controller looks better.
    let rate = |c: &str| s.rate(c, RateEvent::Divergence).unwrap().estimate;
    assert!(
        rate(FRAGILE) > 0.9 && rate(BASELINE) < 0.01,
        "{} vs {}",
        rate(FRAGILE),
        rate(BASELINE)
    );
    let conditional = s.paired(FRAGILE, Metric::RmseZ, Scope::CompletedOnly).unwrap();
    assert!(conditional.n >= 3, "some completed runs: {conditional:?}");
    assert!(
        conditional.fraction_better.unwrap() > 0.5 && conditional.median.unwrap() < 0.0,
        "the completed runs track better than the baseline: {conditional:?}"
    );
    let p50 = |c: &str, scope: Scope| s.distribution(c, Metric::RmseZ, scope).unwrap().stats.p50.unwrap();
    assert!(p50(FRAGILE, Scope::CompletedOnly) < p50(BASELINE, Scope::CompletedOnly));

    // Every default statistic ranks it below: quantiles, paired shares and median differences.
    for (m, _, _) in Metric::RMSE {
        let stats = |c: &str| s.distribution(c, m, Scope::DivergedAsWorst).unwrap().stats;
        let (f, b) = (stats(FRAGILE), stats(BASELINE));
        for (q, fq, bq) in [("p25", f.p25, b.p25), ("p50", f.p50, b.p50), ("p95", f.p95, b.p95)] {
            assert!(fq.unwrap() >= bq.unwrap(), "{m} {q}: {fq:?} < {bq:?}");
        }
        let p = s.paired(FRAGILE, m, Scope::DivergedAsWorst).unwrap();
        assert!(p.ci_high < 0.5 && p.median.unwrap() > 0.0, "{m}: {p:?}");
        let d = s.distribution(FRAGILE, m, Scope::CompletedOnly).unwrap();
        assert!(
            d.diverged > 500,
            "the conditional row says how many runs it leaves out: {d:?}"
        );
    }

    // The verdict, on the terminal and in the report, calls it worse everywhere.
    let headline = format!("{FRAGILE} against {BASELINE}: tracks z, φ, θ, ψ worse; diverges more often");
    assert!(stdout.contains(&headline), "{stdout}");
    assert!(!stdout.contains(&format!("{FRAGILE} tracks z better")), "{stdout}");
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains(&headline), "verdict in the report");
    // The first summary table is the failure-aware one; the conditional one is labelled.
    let first_table = &html[html.find("<section id=\"summary\">").unwrap()..];
    let first_table = &first_table[..first_table.find("</table>").unwrap()];
    let fragile_row = &first_table[first_table.find(&format!("<code>{FRAGILE}</code>")).unwrap()..];
    let fragile_row = &fragile_row[..fragile_row.find("</tr>").unwrap()];
    assert!(fragile_row.contains("∞ &#x2f; ∞"), "{fragile_row}");
    assert!(html.contains("Conditional on completion"));

    // Checks count its diverged runs too: the conditional form of the same check would pass.
    let checks = tmp.path().join("checks.toml");
    std::fs::write(
        &checks,
        format!(
            "[[check]]\nname = \"beats\"\nkind = \"paired\"\ncontroller = \"{FRAGILE}\"\nmetric = \"rmse_z_m\"\ntest = \"median_difference\"\nmax = 0.0\n\n\
             [[check]]\nname = \"beats, completed only\"\nkind = \"paired\"\ncontroller = \"{FRAGILE}\"\nmetric = \"rmse_z_m\"\ntest = \"median_difference\"\nmax = 0.0\ndiverged = \"exclude\"\n\n\
             [[check]]\nname = \"p50\"\nkind = \"quantile\"\ncontroller = \"{FRAGILE}\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = 0.3\n"
        ),
    )
    .unwrap();
    quadmc()
        .args(["check", out.to_str().unwrap(), "--thresholds", checks.to_str().unwrap()])
        .assert()
        .code(1);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checks.json")).unwrap()).unwrap();
    let verdict = |name: &str| {
        json["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("{name} in {json}"))["verdict"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(verdict("beats"), "fail");
    assert_eq!(verdict("p50"), "fail");
    assert_ne!(
        verdict("beats, completed only"),
        "fail",
        "the conditional form is fooled"
    );

    // A regression check of the fragile controller against this very run does not regress.
    let regression = tmp.path().join("regression.toml");
    std::fs::write(
        &regression,
        format!(
            "[[check]]\nkind = \"regression\"\ncontroller = \"{FRAGILE}\"\nmetric = \"rmse_z_m\"\nstatistic = \"p95\"\nmax_increase = 0.05\n\n\
             [[check]]\nkind = \"regression\"\ncontroller = \"{FRAGILE}\"\nmetric = \"divergence_rate\"\nmax_increase = 0.01\n"
        ),
    )
    .unwrap();
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            regression.to_str().unwrap(),
            "--reference",
        ])
        .arg(out.join("summary.parquet"))
        .assert()
        .code(0);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// NaN values of a float column (nulls are not NaN).
fn nan_count(df: &DataFrame, name: &str) -> usize {
    let c = df.column(name).unwrap().cast(&DataType::Float64).unwrap();
    c.f64().unwrap().iter().flatten().filter(|v| v.is_nan()).count()
}

#[test]
fn values_that_do_not_apply_are_nulls_never_nan() {
    let (out, _) = fragile_run();
    let samples = parquet::read(&out.join("samples.parquet")).unwrap();
    let outcome = samples.column("outcome").unwrap().cast(&DataType::String).unwrap();
    let diverged = outcome.str().unwrap().iter().filter(|o| *o == Some("diverged")).count();
    assert!(diverged > 500, "{diverged}");
    // A diverged run never reached the final window; this campaign has no motor fault.
    assert_eq!(samples.column("final_window_error_max").unwrap().null_count(), diverged);
    assert_eq!(
        samples.column("rmse_post_fault_z_m").unwrap().null_count(),
        samples.height()
    );
    assert_eq!(
        samples.column("rmse_z_m").unwrap().null_count(),
        0,
        "over the flown part"
    );
    let summary = parquet::read(&out.join("summary.parquet")).unwrap();
    for frame in [&samples, &summary] {
        for c in frame.columns() {
            if c.dtype().is_float() {
                assert_eq!(nan_count(frame, c.name()), 0, "NaN in {}", c.name());
            }
        }
    }
    // In the summary: a mean of +inf has no standard deviation, and a McNemar row no quantiles.
    let mean = summary.column("mean").unwrap().f64().unwrap().clone();
    let std = summary.column("std").unwrap().f64().unwrap().clone();
    let (mut n_inf, mut std_null) = (0, 0);
    for (m, sd) in mean.iter().zip(std.iter()) {
        if m == Some(f64::INFINITY) {
            n_inf += 1;
            std_null += sd.is_none() as usize;
        }
    }
    assert!(
        n_inf > 0 && std_null == n_inf,
        "{n_inf} infinite means, {std_null} null std"
    );
    let metric = summary.column("metric").unwrap().str().unwrap().clone();
    let p50 = summary.column("p50").unwrap().f64().unwrap().clone();
    let mcnemar: Vec<Option<f64>> = metric
        .iter()
        .zip(p50.iter())
        .filter(|(m, _)| *m == Some("divergence_rate"))
        .map(|(_, v)| v)
        .collect();
    assert!(
        !mcnemar.is_empty() && mcnemar.iter().all(Option::is_none),
        "{mcnemar:?}"
    );
}
