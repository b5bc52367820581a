//! Threshold checks: every kind passing, failing and inconclusive on constructed data, the exact
//! bounds they use, and exit codes and outputs through the real binary.

use std::path::PathBuf;

use crate::support::{quadmc, smoke};
use predicates::prelude::*;
use quadmc::campaign::spec::check::{CheckSpec, ThresholdsFile};
use quadmc::checks::parse::judge_specs;
use quadmc::checks::result::{CheckResult, Verdict};
use quadmc::results::summary::Summary;
use quadmc::results::table::SampleTable;
use quadmc::simulation::metrics::Metric;
use quadmc::simulation::metrics::{DivergenceReason, Outcome};

/// A constructed table: controllers "lqr" and "mrac", `n` samples, with the given per-sample
/// outcome (0 completed, 1 diverged) and rmse_z_m values.
fn table(lqr: &[(u8, f64)], mrac: &[(u8, f64)]) -> SampleTable {
    let n = lqr.len();
    let (mut sample, mut controller, mut outcome, mut value, mut bounded) = (vec![], vec![], vec![], vec![], vec![]);
    for s in 0..n {
        for (c, rows) in [lqr, mrac].iter().enumerate() {
            sample.push(s as u32);
            controller.push(c as u32);
            outcome.push(if rows[s].0 == 0 {
                Outcome::Completed
            } else {
                Outcome::Diverged {
                    reason: DivergenceReason::AttitudeLimit,
                    t_s: 1.0,
                }
            });
            value.push(rows[s].1);
            bounded.push(rows[s].0 == 0);
        }
    }
    SampleTable {
        controllers: vec!["lqr".into(), "mrac".into()],
        n_samples: n,
        sample,
        controller,
        outcome,
        fault: vec![false; bounded.len()],
        margin: vec![f64::NAN; bounded.len()],
        bounded,
        metrics: vec![(Metric::RmseZ, value)],
        parameters: vec![],
    }
}

/// A check of the MRAC as a thresholds file writes it: `fields` besides `controller`.
fn spec(fields: &str) -> CheckSpec {
    let text = format!("[[check]]\ncontroller = \"mrac\"\n{fields}\n");
    toml::from_str::<ThresholdsFile>(&text)
        .unwrap_or_else(|e| panic!("{text}: {e}"))
        .checks
        .remove(0)
}

fn verdict(c: &CheckSpec, t: &SampleTable) -> (Verdict, CheckResult) {
    let r = evaluate(std::slice::from_ref(c), t, &Summary::default()).remove(0);
    (r.verdict, r)
}

/// Judges checks on a table (the library's judge, against the baseline lqr and a reference
/// summary for regression checks).
fn evaluate(checks: &[CheckSpec], t: &SampleTable, reference: &Summary) -> Vec<CheckResult> {
    judge_specs(checks, t, 0, reference).unwrap()
}

/// Values 1..=n scaled to (0, 1].
fn uniform(n: usize) -> Vec<(u8, f64)> {
    (1..=n).map(|i| (0, i as f64 / n as f64)).collect()
}

#[test]
fn quantile_checks_pass_fail_and_are_inconclusive_on_order_statistic_bounds() {
    let t = table(&uniform(100), &uniform(100));
    let c = |max: f64, diverged: &str| {
        spec(&format!(
            "kind = \"quantile\"\nmetric = \"rmse_z_m\"\nquantile = 0.95\nmax = {max:?}\ndiverged = \"{diverged}\""
        ))
    };
    // 95% one-sided bounds of the p95 of 100 values: X_(91) and X_(99) (binomial quantiles).
    let (v, r) = verdict(&c(2.0, "worst"), &t);
    assert_eq!(v, Verdict::Pass);
    assert_eq!((r.low, r.high), (0.91, 0.99));
    assert_eq!(verdict(&c(0.5, "worst"), &t).0, Verdict::Fail);
    assert_eq!(verdict(&c(0.95, "worst"), &t).0, Verdict::Inconclusive);
    // Diverged runs count as +inf: with 10 of 100 diverged the p95 bound is infinite.
    let mut m = uniform(100);
    for x in m.iter_mut().take(10) {
        x.0 = 1;
    }
    let t = table(&uniform(100), &m);
    let (v, r) = verdict(&c(2.0, "worst"), &t);
    assert_eq!(v, Verdict::Fail, "{r:?}");
    assert_eq!(verdict(&c(2.0, "exclude"), &t).0, Verdict::Pass);
    // Too few runs to bound p95 from above: inconclusive, and the message says how many.
    let t = table(&uniform(20), &uniform(20));
    let (v, r) = verdict(&c(2.0, "worst"), &t);
    assert_eq!(v, Verdict::Inconclusive);
    assert!(r.message.contains("at least 59 runs"), "{}", r.message);
}

#[test]
fn rate_checks_use_clopper_pearson_bounds_and_say_how_many_samples_decide() {
    let c = spec("kind = \"rate\"\nmetric = \"divergence_rate\"\nmax = 0.01");
    // The short spelling of earlier versions still reads, as the same check.
    let legacy = spec("kind = \"rate\"\nmetric = \"divergence\"\nmax = 0.01");
    let ok = table(&uniform(299), &uniform(299));
    let (a, b) = (verdict(&legacy, &ok), verdict(&c, &ok));
    assert_eq!((a.0, &a.1.metric, &a.1.message), (b.0, &b.1.metric, &b.1.message));
    assert_eq!(
        verdict(&c, &ok).0,
        Verdict::Pass,
        "zero of 299 bounds the rate below 1%"
    );
    let fewer = table(&uniform(298), &uniform(298));
    let (v, r) = verdict(&c, &fewer);
    assert_eq!(v, Verdict::Inconclusive);
    assert_eq!(r.samples_needed, Some(299));
    assert!(r.message.contains("zero divergences in 299 runs"), "{}", r.message);
    let mut bad = uniform(100);
    for x in bad.iter_mut().take(10) {
        x.0 = 1;
    }
    assert_eq!(verdict(&c, &table(&uniform(100), &bad)).0, Verdict::Fail);
    // bounded rate at least 0.95
    let c = spec("kind = \"rate\"\nmetric = \"bounded_rate\"\nmin = 0.95");
    assert_eq!(verdict(&c, &ok).0, Verdict::Pass);
    assert_eq!(verdict(&c, &table(&uniform(100), &bad)).0, Verdict::Fail);
    // 99 of 100: the one-sided lower bound 0.953 clears 0.95; 96 of 100 straddles it.
    let mut one_bad = uniform(100);
    one_bad[0].0 = 1;
    assert_eq!(verdict(&c, &table(&uniform(100), &one_bad)).0, Verdict::Pass);
    let mut few_bad = uniform(100);
    for x in few_bad.iter_mut().take(4) {
        x.0 = 1;
    }
    assert_eq!(verdict(&c, &table(&uniform(100), &few_bad)).0, Verdict::Inconclusive);
}

#[test]
fn paired_checks_on_fraction_better_median_difference_and_mcnemar() {
    let base = uniform(100);
    let better: Vec<(u8, f64)> = base.iter().map(|(o, v)| (*o, v - 0.01)).collect();
    let t = table(&base, &better);
    let c = spec("kind = \"paired\"\nmetric = \"rmse_z_m\"\ntest = \"fraction_better\"\nmin = 0.9");
    assert_eq!(verdict(&c, &t).0, Verdict::Pass);
    let mixed: Vec<(u8, f64)> = base
        .iter()
        .enumerate()
        .map(|(i, (o, v))| (*o, if i % 10 == 0 { v + 0.01 } else { v - 0.01 }))
        .collect();
    assert_eq!(
        verdict(&c, &table(&base, &mixed)).0,
        Verdict::Inconclusive,
        "90 of 100: the interval straddles 0.9"
    );
    let worse: Vec<(u8, f64)> = base.iter().map(|(o, v)| (*o, v + 0.01)).collect();
    assert_eq!(verdict(&c, &table(&base, &worse)).0, Verdict::Fail);

    let c = spec("kind = \"paired\"\nmetric = \"rmse_z_m\"\ntest = \"median_difference\"\nmax = 0.0");
    assert_eq!(verdict(&c, &t).0, Verdict::Pass);
    assert_eq!(verdict(&c, &table(&base, &worse)).0, Verdict::Fail);
    let half: Vec<(u8, f64)> = base
        .iter()
        .enumerate()
        .map(|(i, (o, v))| (*o, if i % 2 == 0 { v + 0.01 } else { v - 0.01 }))
        .collect();
    assert_eq!(verdict(&c, &table(&base, &half)).0, Verdict::Inconclusive);

    // Paired divergence: the rate difference (controller - baseline) at most `max`.
    let mcnemar = |metric: &str, max: f64| {
        spec(&format!(
            "kind = \"paired\"\nmetric = \"{metric}\"\ntest = \"mcnemar\"\nmax = {max:?}"
        ))
    };
    let c = mcnemar("divergence_rate", 0.0);
    // mrac diverges in 12 samples where lqr does not: significantly worse
    let mut m = uniform(100);
    for x in m.iter_mut().take(12) {
        x.0 = 1;
    }
    let (v, r) = verdict(&c, &table(&base, &m));
    assert_eq!(v, Verdict::Fail, "{r:?}");
    assert!((r.estimate - 0.12).abs() < 1e-15);
    assert!(
        r.message.contains("McNemar p = 4.88e-4"),
        "two-sided exact p = 2 * 2^-12: {}",
        r.message
    );
    // 2 against 0: worse, but the difference is not resolved by 100 pairs
    let mut m2 = uniform(100);
    m2[0].0 = 1;
    m2[1].0 = 1;
    assert_eq!(verdict(&c, &table(&base, &m2)).0, Verdict::Inconclusive);
    // No discordant pairs in 100: the difference is at most 3.6% (the discordant count's bound),
    // which clears a 5% margin but not a zero one.
    let (v, r) = verdict(&c, &table(&base, &base));
    assert_eq!(v, Verdict::Inconclusive, "{r:?}");
    assert!((r.high - (1.0 - 0.025f64.powf(0.01))).abs() < 1e-12, "{}", r.high);
    assert_eq!(
        verdict(&mcnemar("divergence_rate", 0.05), &table(&base, &base)).0,
        Verdict::Pass
    );

    // metric = "bounded_rate": the event is ending unbounded, not diverging. 12 runs where only mrac
    // diverged fail as before; bounded flags alone (all completed) decide it too.
    let mut t = table(&base, &base);
    for s in 0..12 {
        t.bounded[2 * s + 1] = false; // row 2s + 1 is mrac's run of sample s
    }
    let (v, r) = verdict(&mcnemar("bounded_rate", 0.0), &t);
    assert_eq!(v, Verdict::Fail, "{r:?}");
    assert!(r.message.contains("unbounded"), "{}", r.message);
    assert_eq!(
        verdict(&mcnemar("divergence_rate", 0.0), &t).0,
        Verdict::Inconclusive,
        "no divergence at all: the bounded flags must not leak into a divergence test"
    );
}

#[test]
fn regression_checks_compare_against_a_reference_summary() {
    use quadmc::results::summary::{DistributionRow, RateEvent, RateRow, Scope, Stats, SummaryRow};
    // A reference with the p95 of mrac's rmse_z_m = 0.95 (in both scopes) and a divergence rate of 0.
    let reference = Summary {
        rows: vec![
            SummaryRow::Distribution(DistributionRow {
                controller: "mrac".into(),
                metric: Metric::RmseZ,
                scope: Scope::DivergedAsWorst,
                n: 100,
                diverged: 0,
                stats: Stats {
                    p95: Some(0.95),
                    ..Stats::default()
                },
            }),
            SummaryRow::Distribution(DistributionRow {
                controller: "mrac".into(),
                metric: Metric::RmseZ,
                scope: Scope::CompletedOnly,
                n: 100,
                diverged: 0,
                stats: Stats {
                    p95: Some(0.95),
                    ..Stats::default()
                },
            }),
            SummaryRow::Rate(RateRow {
                controller: "mrac".into(),
                event: RateEvent::Divergence,
                n: 100,
                diverged: 0,
                successes: 0,
                estimate: 0.0,
                ci_low: 0.0,
                ci_high: 0.0,
            }),
        ],
    };
    let p95 = |max_increase: f64, diverged: &str| {
        spec(&format!(
            "kind = \"regression\"\nmetric = \"rmse_z_m\"\nstatistic = \"p95\"\nmax_increase = {max_increase:?}\ndiverged = \"{diverged}\""
        ))
    };
    let judge = |c: &CheckSpec, t: &SampleTable| evaluate(std::slice::from_ref(c), t, &reference).remove(0);
    let t = table(&uniform(100), &uniform(100));
    // bound 0.9975: the upper bound 0.99 is below
    let r = judge(&p95(0.05, "worst"), &t);
    assert_eq!(r.verdict, Verdict::Pass, "{r:?}");
    // bound 0.855: the lower bound 0.91 is above
    assert_eq!(judge(&p95(-0.1, "worst"), &t).verdict, Verdict::Fail);
    // bound 0.95 inside [0.91, 0.99]
    assert_eq!(judge(&p95(0.0, "worst"), &t).verdict, Verdict::Inconclusive);
    let c = spec("kind = \"regression\"\nmetric = \"divergence_rate\"\nmax_increase = 0.02");
    let ok = table(&uniform(299), &uniform(299));
    assert_eq!(judge(&c, &ok).verdict, Verdict::Pass);

    // Diverged runs count as +inf, as in a quantile check: 40 of 100 diverged cannot pass a p95
    // regression however good the 60 that completed are.
    let mostly_diverged: Vec<(u8, f64)> = (0..100)
        .map(|i| if i < 40 { (1, f64::NAN) } else { (0, i as f64 / 100.0) })
        .collect();
    let t = table(&uniform(100), &mostly_diverged);
    let r = judge(&p95(0.05, "worst"), &t);
    assert_eq!(r.verdict, Verdict::Fail, "{r:?}");
    let r = judge(&p95(0.05, "exclude"), &t);
    assert_eq!(r.verdict, Verdict::Pass, "excluded on request: {r:?}");

    // A reference whose p95 is infinite (more than 5% of its runs diverged) admits anything: the
    // check is inconclusive and names the check to use, whether the runs now diverge more or less.
    let mut infinite = reference.clone();
    for row in &mut infinite.rows {
        if let SummaryRow::Distribution(d) = row {
            d.stats.p95 = Some(f64::INFINITY);
        }
    }
    let judge_inf = |c: &CheckSpec, t: &SampleTable| evaluate(std::slice::from_ref(c), t, &infinite).remove(0);
    let nearly_all: Vec<(u8, f64)> = (0..100)
        .map(|i| if i < 98 { (1, f64::NAN) } else { (0, 0.5) })
        .collect();
    for t in [
        table(&uniform(100), &mostly_diverged),
        table(&uniform(100), &nearly_all),
        table(&uniform(100), &uniform(100)),
    ] {
        let r = judge_inf(&p95(0.05, "worst"), &t);
        assert_eq!(r.verdict, Verdict::Inconclusive, "{r:?}");
        assert!(r.message.contains("divergence_rate"), "{}", r.message);
    }
}

/// Each kind's own fields are required, another kind's are refused, and bounds that can never
/// fail (or never pass) are input errors naming the field.
#[test]
fn checks_are_parsed_with_their_field_paths() {
    use quadmc::checks::parse::{CheckError, Controllers, validate};
    let names = vec!["lqr".to_string(), "mrac".to_string()];
    let controllers = Controllers {
        names: &names,
        baseline: 0,
    };
    let parse_error = |fields: &str| -> String {
        let text = format!("[[check]]\ncontroller = \"mrac\"\n{fields}\n");
        toml::from_str::<ThresholdsFile>(&text).unwrap_err().to_string()
    };
    assert!(parse_error("kind = \"quantile\"\nmetric = \"rmse_z_m\"\nmax = 1.0").contains("missing field `quantile`"));
    assert!(
        parse_error("kind = \"rate\"\nmetric = \"divergence_rate\"\nmax = 0.1\ntest = \"mcnemar\"")
            .contains("unknown field `test`")
    );
    for (fields, path) in [
        (
            "kind = \"quantile\"\nmetric = \"rmse_z_m\"\nquantile = 1.5\nmax = 1.0",
            "check[0].quantile",
        ),
        (
            "kind = \"quantile\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = nan",
            "check[0].max",
        ),
        (
            "kind = \"quantile\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = inf",
            "check[0].max",
        ),
        (
            "kind = \"quantile\"\nmetric = \"divergence_rate\"\nquantile = 0.5\nmax = 1.0",
            "check[0].metric",
        ),
        (
            "kind = \"rate\"\nmetric = \"divergence_rate\"\nmin = 0.9",
            "check[0].max",
        ),
        (
            "kind = \"rate\"\nmetric = \"divergence_rate\"\nmax = 0.1\nmin = 0.2",
            "check[0].min",
        ),
        (
            "kind = \"rate\"\nmetric = \"divergence_rate\"\nmax = 0.1\ndiverged = \"exclude\"",
            "check[0].diverged",
        ),
        ("kind = \"paired\"\nmetric = \"rmse_z_m\"\nmax = 0.0", "check[0].min"),
        (
            "kind = \"paired\"\nmetric = \"rmse_z_m\"\nmin = 0.5\nbaseline = \"mrac\"",
            "check[0].baseline",
        ),
        (
            "kind = \"paired\"\nmetric = \"rmse_z_m\"\ntest = \"mcnemar\"\nmax = 0.1",
            "check[0].metric",
        ),
        (
            "kind = \"regression\"\nmetric = \"rmse_z_m\"\nstatistic = \"p42\"\nmax_increase = 0.1",
            "check[0].statistic",
        ),
        (
            "kind = \"rate\"\nmetric = \"divergence_rate\"\nmax = 0.1\nconfidence = 0.4",
            "check[0].confidence",
        ),
    ] {
        match validate(&[spec(fields)], controllers) {
            Err(CheckError::Invalid { path: p, .. }) => assert_eq!(p, path, "{fields}"),
            other => panic!("{fields}: {other:?}"),
        }
    }
    let c = |controller: &str| {
        let text = format!(
            "[[check]]\ncontroller = \"{controller}\"\nkind = \"rate\"\nmetric = \"bounded_rate\"\nmin = 0.9\n"
        );
        toml::from_str::<ThresholdsFile>(&text).unwrap().checks
    };
    assert!(validate(&c("mrac"), controllers).is_ok());
    assert!(matches!(
        validate(&c("pid"), controllers),
        Err(CheckError::Invalid { path, .. }) if path == "check[0].controller"
    ));
}

#[test]
fn exit_codes_and_outputs_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    // run --check with the campaign's own checks: all pass
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--check",
        ])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("6 checks: 6 passed"));
    let junit = std::fs::read_to_string(out.join("checks.junit.xml")).unwrap();
    assert!(
        junit.contains("tests=\"6\"") && junit.contains("failures=\"0\""),
        "{junit}"
    );
    assert!(
        std::fs::read_to_string(out.join("checks.md"))
            .unwrap()
            .contains("| `mrac: divergence rate <= 0.1`")
    );
    assert!(
        std::fs::read_to_string(out.join("index.html"))
            .unwrap()
            .contains("Threshold checks")
    );

    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let failing = write(
        "fail.toml",
        "[[check]]\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = 0.1\n",
    );
    let md = dir.path().join("summary.md");
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            failing.to_str().unwrap(),
            "--markdown",
            md.to_str().unwrap(),
        ])
        .env("GITHUB_STEP_SUMMARY", dir.path().join("step.md"))
        .assert()
        .code(1)
        .stdout(predicate::str::contains("fail"));
    assert!(std::fs::read_to_string(&md).unwrap().contains("❌ fail"));
    assert!(
        std::fs::read_to_string(dir.path().join("step.md"))
            .unwrap()
            .contains("quadmc checks")
    );
    let junit = std::fs::read_to_string(out.join("checks.junit.xml")).unwrap();
    assert!(junit.contains("<failure") && junit.contains("estimate"), "{junit}");

    // inconclusive: passes unless told to fail
    let inconclusive = write(
        "inc.toml",
        "[[check]]\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.01\n",
    );
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            inconclusive.to_str().unwrap(),
        ])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("inconclusive").and(predicate::str::contains("299 runs")));
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            inconclusive.to_str().unwrap(),
            "--fail-on-inconclusive",
        ])
        .assert()
        .code(1);

    // unknown metric or controller: input errors
    let unknown = write(
        "unk.toml",
        "[[check]]\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_q\"\nquantile = 0.5\nmax = 1.0\n",
    );
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            unknown.to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("check[0].metric"));
    let unknown = write(
        "unk2.toml",
        "[[check]]\nkind = \"rate\"\ncontroller = \"pid\"\nmetric = \"divergence_rate\"\nmax = 0.1\n",
    );
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            unknown.to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("check[0].controller"));
    // a regression check against this run's own summary passes
    let regression = write(
        "reg.toml",
        "[[check]]\nkind = \"regression\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nstatistic = \"p50\"\nmax_increase = 0.05\n",
    );
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            regression.to_str().unwrap(),
            "--reference",
            out.join("summary.parquet").to_str().unwrap(),
        ])
        .assert()
        .code(0);
    // ... but a reference without the statistic (here samples.parquet, not a summary) is an input
    // error, never an inconclusive pass
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            regression.to_str().unwrap(),
            "--reference",
            out.join("samples.parquet").to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("has no p50 of rmse_z_m"));
    // a rate bound that cannot fail, and a paired check against itself, are input errors
    for (name, text, field) in [
        (
            "trivial.toml",
            "[[check]]\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 1.0\n",
            "check[0].max",
        ),
        (
            "self.toml",
            "[[check]]\nkind = \"paired\"\ncontroller = \"lqr\"\nmetric = \"rmse_z_m\"\nmin = 0.5\n",
            "check[0].baseline",
        ),
    ] {
        let path = write(name, text);
        quadmc()
            .args(["check", out.to_str().unwrap(), "--thresholds", path.to_str().unwrap()])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(field));
    }
}

#[test]
fn until_decided_adds_chunks_of_a_bigger_campaign_until_every_check_is_decided() {
    let dir = tempfile::tempdir().unwrap();
    // Zero divergences bound the rate below 10% after 29 runs for one look, after 48 for bounds
    // that hold at every look (the confidence sequence): with chunks of 16, three chunks decide.
    let thresholds = dir.path().join("t.toml");
    std::fs::write(
        &thresholds,
        "[[check]]\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.1\n",
    )
    .unwrap();
    let out = dir.path().join("u");
    let campaign = smoke();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            campaign.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--check",
            "--until-decided",
            "--max-samples",
            "64",
            "--thresholds",
            thresholds.to_str().unwrap(),
            "--set",
            "campaign.samples=16",
        ];
        args.extend_from_slice(extra);
        quadmc().args(args).assert()
    };
    // The smoke campaign is a Latin hypercube: its first samples are not independent draws.
    run(&[])
        .code(2)
        .stderr(predicate::str::contains("campaign.sampling = \"latin_hypercube\""))
        .stderr(predicate::str::contains("allowed: \"random\""));
    assert!(!out.exists(), "nothing is flown before the input is rejected");
    run(&["--set", "campaign.sampling=random"])
        .code(0)
        .stdout(predicate::str::contains(
            "every check decided after 48 of at most 64 samples",
        ));
    let c = quadmc::campaign::Campaign::load(&out.join("campaign.toml")).unwrap();
    assert_eq!((c.samples(), c.design_samples()), (48, 64));
    let judged: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("checks.json")).unwrap()).unwrap();
    let check = &judged["checks"][0];
    assert_eq!(check["bounds"], "confidence_sequence", "{check}");
    assert_eq!(
        (check["verdict"].as_str(), check["n"].as_u64()),
        (Some("pass"), Some(48))
    );
    assert!(check["message"].as_str().unwrap().contains("anytime-valid"), "{check}");
    // Judged again later, the folder's checks keep the bounds of the looks it took.
    quadmc()
        .args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            thresholds.to_str().unwrap(),
            "--quiet",
        ])
        .assert()
        .code(0);
    let again: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("checks.json")).unwrap()).unwrap();
    assert_eq!(again["checks"][0]["bounds"], "confidence_sequence");
    assert_eq!(again["checks"][0]["high"], check["high"]);
    // The 48 samples are the first 48 of the 64-sample campaign, bit for bit.
    let full = dir.path().join("full");
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            full.to_str().unwrap(),
            "--quiet",
            "--set",
            "campaign.sampling=random",
        ])
        .assert()
        .success();
    let a = quadmc::results::parquet::read(&out.join("samples.parquet")).unwrap();
    let b = quadmc::results::parquet::read(&full.join("samples.parquet"))
        .unwrap()
        .head(Some(96));
    assert!(a.equals_missing(&b));
    // One look at a fixed size judges with the exact bounds.
    let fixed: serde_json::Value = {
        quadmc()
            .args([
                "check",
                full.to_str().unwrap(),
                "--thresholds",
                thresholds.to_str().unwrap(),
                "--quiet",
            ])
            .assert()
            .code(0);
        serde_json::from_slice(&std::fs::read(full.join("checks.json")).unwrap()).unwrap()
    };
    assert_eq!(fixed["checks"][0]["bounds"], "clopper_pearson");
}

/// `xmllint`, or None when it is not installed (CI installs it and sets QUADMC_REQUIRE_XMLLINT).
fn xmllint() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join("xmllint"))
            .find(|p| p.is_file())
    });
    if found.is_none() && std::env::var_os("QUADMC_REQUIRE_XMLLINT").is_some() {
        panic!("QUADMC_REQUIRE_XMLLINT is set but xmllint is not installed");
    }
    found
}

fn junit_schema() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/junit/junit.xsd"))
}

/// The Jenkins xUnit plugin's JUnit schema, where a copy sits beside the checkout.
fn jenkins_schema() -> Option<PathBuf> {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/junit-10.xsd"));
    path.is_file().then_some(path)
}

/// xmllint's verdict on `xml` against a schema: Ok, or its complaint.
fn valid_against(xmllint: &std::path::Path, schema: &std::path::Path, xml: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("junit.xml");
    std::fs::write(&file, xml).unwrap();
    let out = std::process::Command::new(xmllint)
        .arg("--noout")
        .arg("--schema")
        .arg(schema)
        .arg(&file)
        .output()
        .unwrap();
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

/// xmllint's verdict on `xml` against the project's JUnit schema.
fn schema_valid(xmllint: &std::path::Path, xml: &str) -> Result<(), String> {
    valid_against(xmllint, &junit_schema(), xml)
}

/// Count of `<tag` openings in `xml`, for agreement with the count attributes.
fn count_elements(xml: &str, tag: &str) -> usize {
    xml.matches(&format!("<{tag}>")).count() + xml.matches(&format!("<{tag} ")).count()
}

/// The value of attribute `name` on the first `<tag ` element.
fn attribute(xml: &str, tag: &str, name: &str) -> Option<usize> {
    let start = xml.find(&format!("<{tag} "))?;
    let element = &xml[start..start + xml[start..].find('>')?];
    let at = element.find(&format!(" {name}=\""))? + name.len() + 3;
    element[at..].split('"').next()?.parse().ok()
}

#[test]
fn junit_is_schema_valid_and_hostile_check_names_stay_text() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    quadmc()
        .args(["run", smoke().to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"])
        .assert()
        .code(0);
    // One check passes, one fails, one is inconclusive; their names carry markup, quotes, a
    // pipe, backticks and non-ASCII text.
    let hostile = [
        r#"<b>bold</b> & "quoted" 'single' | pipe"#,
        "`code` *star* _under_ [link](http://x) μ ≤ 0.3 ✓",
        "</testcase><testcase name=\"injected\">",
    ];
    let thresholds = dir.path().join("hostile.toml");
    let toml_string = |s: &str| toml::Value::String(s.to_string()).to_string();
    std::fs::write(
        &thresholds,
        format!(
            "[[check]]\nname = {}\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = 10.0\n\n\
             [[check]]\nname = {}\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.5\nmax = 0.1\n\n\
             [[check]]\nname = {}\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.01\n",
            toml_string(hostile[0]),
            toml_string(hostile[1]),
            toml_string(hostile[2]),
        ),
    )
    .unwrap();
    let xmllint = xmllint();
    for (fail_on_inconclusive, failures, skipped) in [(false, 1, 1), (true, 2, 0)] {
        let mut cmd = quadmc();
        cmd.args([
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            thresholds.to_str().unwrap(),
        ]);
        if fail_on_inconclusive {
            cmd.arg("--fail-on-inconclusive");
        }
        cmd.assert().code(1);
        let junit = std::fs::read_to_string(out.join("checks.junit.xml")).unwrap();
        if let Some(xmllint) = &xmllint {
            schema_valid(xmllint, &junit).unwrap_or_else(|e| panic!("{e}\n{junit}"));
            if let Some(jenkins) = jenkins_schema() {
                valid_against(xmllint, &jenkins, &junit).unwrap_or_else(|e| panic!("junit-10.xsd: {e}\n{junit}"));
            }
        }
        // The reason is the element's text too (GitLab shows only that), not only an attribute.
        for tag in ["failure", "skipped"] {
            assert_eq!(
                junit.matches(&format!("</{tag}>")).count(),
                count_elements(&junit, tag),
                "every <{tag}> has a body: {junit}"
            );
        }
        let body = |tag: &str| {
            let start = junit.find(&format!("<{tag} "))?;
            let open_end = start + junit[start..].find('>')? + 1;
            Some(junit[open_end..open_end + junit[open_end..].find(&format!("</{tag}>"))?].to_string())
        };
        assert!(
            body("failure").is_some_and(|b| b.starts_with("fail: estimate ")),
            "{junit}"
        );
        // The counts say what the test cases say, on the suite and on the document.
        assert_eq!(count_elements(&junit, "testcase"), 3, "{junit}");
        let timed = junit
            .lines()
            .filter(|l| l.trim_start().starts_with("<testcase ") && l.contains(" time=\""))
            .count();
        assert_eq!(timed, 3, "every test case says how long judging took: {junit}");
        assert_eq!(count_elements(&junit, "failure"), failures, "{junit}");
        assert_eq!(count_elements(&junit, "skipped"), skipped, "{junit}");
        for tag in ["testsuites", "testsuite"] {
            assert_eq!(attribute(&junit, tag, "tests"), Some(3), "{tag}: {junit}");
            assert_eq!(attribute(&junit, tag, "failures"), Some(failures), "{tag}: {junit}");
            assert_eq!(attribute(&junit, tag, "errors"), Some(0), "{tag}: {junit}");
        }
        assert_eq!(attribute(&junit, "testsuite", "skipped"), Some(skipped), "{junit}");
        assert!(!junit.contains("name=\"injected\""), "{junit}");
        assert!(
            junit.contains("&lt;b&gt;bold&lt;/b&gt; &amp; &quot;quoted&quot;"),
            "{junit}"
        );

        // Markdown: every row keeps its seven cells, and the names are literal code spans.
        let md = std::fs::read_to_string(out.join("checks.md")).unwrap();
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(rows.len(), 5, "header, rule and three checks: {md}");
        for row in &rows {
            let unescaped_pipes = row
                .match_indices('|')
                .filter(|(i, _)| !row[..*i].ends_with('\\'))
                .count();
            assert_eq!(unescaped_pipes, 8, "seven cells in {row:?}");
        }
        assert!(md.contains(r#"| `<b>bold</b> & "quoted" 'single' \| pipe`"#), "{md}");
        assert!(
            md.contains("| `` `code` *star* _under_ [link](http://x) μ ≤ 0.3 ✓ `` |"),
            "{md}"
        );

        // The report shows the names as text.
        let html = std::fs::read_to_string(out.join("index.html")).unwrap();
        assert!(html.contains("&lt;b&gt;bold&lt;&#x2f;b&gt;"), "escaped in the report");
        assert!(!html.contains("<b>bold</b>"));
    }

    // The schema is strict where consumers are: the attribute quick-junit writes on
    // <testsuites> and a suite without its failure count are both rejected.
    if let Some(xmllint) = &xmllint {
        let junit = std::fs::read_to_string(out.join("checks.junit.xml")).unwrap();
        let with_skipped = junit.replacen(
            "<testsuites name=\"quadmc\"",
            "<testsuites name=\"quadmc\" skipped=\"0\"",
            1,
        );
        assert!(schema_valid(xmllint, &with_skipped).is_err());
        let without_failures = junit.replacen(" failures=\"2\"", "", 2);
        assert_ne!(without_failures, junit);
        assert!(schema_valid(xmllint, &without_failures).is_err());
        let negative_count = junit.replacen("tests=\"3\"", "tests=\"-3\"", 1);
        assert!(schema_valid(xmllint, &negative_count).is_err());
    }

    // Quiet, a failing job still says why on standard error: one line per check that fails it.
    let quiet = quadmc()
        .args([
            "-q",
            "check",
            out.to_str().unwrap(),
            "--thresholds",
            thresholds.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(quiet.status.code(), Some(1));
    assert!(quiet.stdout.is_empty());
    let said = String::from_utf8_lossy(&quiet.stderr);
    let lines: Vec<&str> = said.lines().collect();
    assert_eq!(lines.len(), 1, "{said}");
    assert!(
        lines[0].starts_with("error: check ") && lines[0].contains("[fail]"),
        "{said}"
    );
    assert!(lines[0].contains("*star*"), "the failing check is named: {said}");
}

#[test]
fn check_names_that_xml_or_ci_cannot_carry_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let campaign = std::fs::read_to_string(smoke()).unwrap();
    for (name, expected) in [
        ("\"line\\nbreak\"", "control characters"),
        ("\"bell\\u0007\"", "control characters"),
        ("\"   \"", "not all blank"),
        (&format!("\"{}\"", "x".repeat(201)), "1 to 200 characters"),
    ] {
        let file = dir.path().join("bad.toml");
        std::fs::write(
            &file,
            format!(
                "{campaign}\n[[check]]\nname = {name}\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.1\n"
            ),
        )
        .unwrap();
        let out = dir.path().join("never");
        quadmc()
            .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(".name").and(predicate::str::contains(expected)));
        assert!(!out.exists(), "rejected before anything ran");
    }
    let file = dir.path().join("dup.toml");
    let check =
        "[[check]]\nname = \"same\"\nkind = \"rate\"\ncontroller = \"mrac\"\nmetric = \"divergence_rate\"\nmax = 0.1\n";
    std::fs::write(&file, format!("{campaign}\n{check}\n{check}")).unwrap();
    let out = dir.path().join("never");
    quadmc()
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is also the name of check["));
}

#[test]
fn the_ci_recipes_of_the_docs_are_yaml_whose_quadmc_options_exist() {
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/checks.md")).unwrap();
    let blocks: Vec<&str> = docs
        .split("```yaml\n")
        .skip(1)
        .map(|b| b.split("\n```").next().unwrap())
        .collect();
    assert_eq!(blocks.len(), 2, "a GitHub Actions and a GitLab CI recipe");
    let help = quadmc().args(["run", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    for block in blocks {
        let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(block).unwrap_or_else(|e| panic!("{e}\n{block}"));
        // Every string in the document, where the commands are.
        fn strings(v: &serde_yaml_ng::Value, out: &mut Vec<String>) {
            match v {
                serde_yaml_ng::Value::String(s) => out.push(s.clone()),
                serde_yaml_ng::Value::Sequence(items) => items.iter().for_each(|i| strings(i, out)),
                serde_yaml_ng::Value::Mapping(m) => m.values().for_each(|i| strings(i, out)),
                _ => {}
            }
        }
        let mut all = Vec::new();
        strings(&doc, &mut all);
        let runs: Vec<&String> = all.iter().filter(|s| s.contains("quadmc run ")).collect();
        assert_eq!(runs.len(), 1, "one quadmc run in {block}");
        for word in runs[0].split_whitespace().filter(|w| w.starts_with("--")) {
            assert!(help.contains(&format!("{word} ")), "quadmc run has no {word}");
        }
        assert!(runs[0].contains("--check"), "{}", runs[0]);
        assert!(
            block.contains("checks.junit.xml"),
            "the JUnit file is reported: {block}"
        );
    }
}
