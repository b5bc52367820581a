//! Subset simulation (src/stats/subset.rs) on limit states whose failure probability is known
//! exactly, without flights: the linear limit state g(u) = beta - sum(u) / sqrt(d) in d standard
//! normal dimensions fails with probability Phi(-beta) whatever d.

use crate::support::{bundled, quadmc};
use quadmc::stats::subset::{SubsetSettings, subset_simulation};
use quadmc::stats::{normal_cdf, pointwise};

fn linear(beta: f64, d: usize) -> impl Fn(&[Vec<f64>]) -> Vec<f64> {
    pointwise(move |u: &[f64]| beta - u.iter().sum::<f64>() / (d as f64).sqrt())
}

/// 50 independent seeds per case: the stated 95% interval must hold the exact probability in at
/// least 90% of them, the mean of the estimates must be within 3 standard errors of it, and the
/// spread of the estimates must lie between the lower and upper stated coefficients of variation.
#[test]
fn subset_simulation_covers_phi_minus_beta_in_2_and_10_dimensions() {
    let settings = SubsetSettings::default();
    let mut report = String::new();
    for d in [2usize, 10] {
        for beta in [3.0, 4.0, 5.0] {
            let exact = normal_cdf(-beta);
            let runs: Vec<_> = (0..50u64)
                .map(|seed| subset_simulation(linear(beta, d), d, &settings, 1000 + seed).unwrap())
                .collect();
            assert!(runs.iter().all(|r| r.converged));
            let covered = runs
                .iter()
                .filter(|r| r.interval.0 <= exact && exact <= r.interval.1)
                .count();
            let p: Vec<f64> = runs.iter().map(|r| r.probability).collect();
            let mean = p.iter().sum::<f64>() / p.len() as f64;
            let sd = (p.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (p.len() - 1) as f64).sqrt();
            let measured_cov = sd / mean;
            let stated_cov = runs.iter().map(|r| r.cov).sum::<f64>() / runs.len() as f64;
            let stated_upper = runs.iter().map(|r| r.cov_upper).sum::<f64>() / runs.len() as f64;
            let evaluations = runs.iter().map(|r| r.evaluations).sum::<u64>() / runs.len() as u64;
            report += &format!(
                "d = {d:2}, beta = {beta}: P = {exact:.3e}, mean estimate {mean:.3e}, covered {covered}/50, \
                 CoV measured {measured_cov:.3}, stated {stated_cov:.3} to {stated_upper:.3}, {evaluations} evaluations\n"
            );
            assert!(covered >= 45, "{report}");
            assert!((mean - exact).abs() < 3.0 * sd / (p.len() as f64).sqrt(), "{report}");
            // The measured spread lies between the two stated CoVs (to the sampling error of a CoV
            // from 50 runs, about 10%).
            assert!(
                stated_cov / 1.25 <= measured_cov && measured_cov <= 1.25 * stated_upper,
                "{report}"
            );
        }
    }
    eprintln!("{report}");
}

/// The interval's CoV, sqrt(cov x cov_upper), covers the exact probability in at least 186 of
/// 200 seeds (93%; a 95% interval is expected to cover 190, with a binomial spread of 3) on four
/// limit states: linear in 2 and 10 dimensions, a series system of two opposite failure modes and
/// a parabola (Der Kiureghian and Dakessian 1998, P by quadrature). `--nocapture` prints it.
#[test]
fn subset_simulation_intervals_cover_over_200_seeds() {
    let settings = SubsetSettings::default();
    let parabola_p = {
        // P = E[Phi(-(5 - 0.5 (u1 - 0.1)^2))] over u1 standard normal, by the midpoint rule.
        let h = 1e-3;
        (0..20_000)
            .map(|i| {
                let x = -10.0 + (i as f64 + 0.5) * h;
                let phi = (-x * x / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
                normal_cdf(-(5.0 - 0.5 * (x - 0.1f64).powi(2))) * phi * h
            })
            .sum::<f64>()
    };
    type Case = (&'static str, usize, f64, fn(&[f64]) -> f64);
    let cases: [Case; 4] = [
        ("linear, beta 4, d 2", 2, normal_cdf(-4.0), |u| {
            4.0 - (u[0] + u[1]) / 2f64.sqrt()
        }),
        ("linear, beta 3, d 10", 10, normal_cdf(-3.0), |u| {
            3.0 - u.iter().sum::<f64>() / 10f64.sqrt()
        }),
        ("series, beta 3.5", 2, 2.0 * normal_cdf(-3.5), |u| {
            (3.5 - u[0]).min(3.5 + u[0])
        }),
        ("parabola", 2, parabola_p, |u| 5.0 - u[1] - 0.5 * (u[0] - 0.1).powi(2)),
    ];
    let mut report = String::new();
    for (name, d, exact, g) in cases {
        let runs: Vec<_> = (0..200u64)
            .map(|seed| subset_simulation(pointwise(g), d, &settings, 5000 + seed).unwrap())
            .collect();
        let covered = runs
            .iter()
            .filter(|r| r.interval.0 <= exact && exact <= r.interval.1)
            .count();
        let narrower = runs.iter().filter(|r| r.cov_interval < r.cov_upper).count();
        report += &format!("{name}: P = {exact:.3e}, covered {covered}/200\n");
        assert!(covered >= 186, "{report}");
        assert_eq!(narrower, 200, "tighter than the fully correlated CoV");
    }
    eprintln!("{report}");
}

/// A limit state with a floor above 0 (g = 1 + u1^2 never fails): the thresholds stall, the levels
/// stop early, and the result is the one-sided bound of level 0's independent draws, not P = 0.
#[test]
fn a_limit_state_that_never_fails_stalls_and_states_an_upper_bound() {
    let settings = SubsetSettings::default();
    let r = subset_simulation(pointwise(|u: &[f64]| 1.0 + u[0] * u[0]), 3, &settings, 11).unwrap();
    assert!(
        r.stalled && !r.converged,
        "{:?}",
        r.levels.iter().map(|l| l.threshold).collect::<Vec<_>>()
    );
    assert!(r.levels.len() <= 6, "stopped early: {} levels", r.levels.len());
    assert!(r.probability.is_nan() && r.interval.0.is_nan());
    let bound = r.upper_bound.unwrap();
    assert!((bound - (1.0 - 0.05f64.powf(1.0 / 1000.0))).abs() < 1e-12, "{bound}");
}

#[test]
fn subset_simulation_is_bit_identical_for_any_thread_count() {
    let settings = SubsetSettings::default();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| subset_simulation(linear(4.0, 10), 10, &settings, 7).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(3));
    assert_eq!(one, run(8));
    assert_eq!(one.levels.len(), 5, "about log(3.2e-5) / log(0.1) levels");
}

#[test]
fn a_common_failure_is_plain_monte_carlo_on_the_first_level() {
    let settings = SubsetSettings::default();
    let r = subset_simulation(linear(0.5, 3), 3, &settings, 3).unwrap();
    assert_eq!(r.levels.len(), 1);
    assert_eq!(r.evaluations, settings.n as u64);
    let fails = r.levels[0].samples.iter().filter(|(_, g)| *g <= 0.0).count();
    assert_eq!(r.probability, fails as f64 / settings.n as f64);
    // Binomial CoV when the samples are independent.
    let p = r.probability;
    assert!((r.cov - ((1.0 - p) / (p * settings.n as f64)).sqrt()).abs() < 1e-15);
}

#[test]
fn settings_that_cannot_split_into_whole_chains_are_refused() {
    let bad = SubsetSettings {
        n: 1000,
        p0: 0.3,
        ..Default::default()
    };
    assert!(subset_simulation(linear(3.0, 2), 2, &bad, 1).is_err());
    let bad = SubsetSettings {
        p0: 1.5,
        ..Default::default()
    };
    assert!(subset_simulation(linear(3.0, 2), 2, &bad, 1).is_err());
}

/// The margin column of samples.parquet follows its definition (docs/analysis.md) row by row:
/// -(T - t_d)/T for a diverged run; for a completed one, recomputed from its columns (limit use
/// beyond the command's, final-window error, thresholds, saturation); positive exactly when the
/// run met the requirement.
#[test]
fn the_margin_is_positive_exactly_for_runs_that_meet_the_requirement_and_graded_on_both_sides() {
    use quadmc::campaign::Campaign;
    let text = std::fs::read_to_string(format!("{}/campaigns/smoke.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let set = |s: &[(&str, &str)]| -> Vec<(String, toml::Value)> {
        s.iter()
            .map(|(k, v)| quadmc::campaign::paths::parse_override(&format!("{k}={v}")).unwrap())
            .collect()
    };
    // Gamma = 20 diverges at different times; a tight bound leaves some completed runs unbounded;
    // the RMSE threshold sits inside the spread of the LQR's RMSE.
    let overrides = set(&[
        ("campaign.samples", "24"),
        ("controller[1].gamma", "20.0"),
        ("scenario.boundedness.bound", "0.01"),
        ("scenario.requirement.max", "{ rmse_z_m = 0.3 }"),
    ]);
    let c = Campaign::parse_with_overrides(&text, "smoke.toml", &overrides).unwrap();
    let results = quadmc::runner::fly_samples(&c, 0..24, quadmc::simulation::kernel::Kernel::Scalar, &|| ());
    let df = quadmc::results::samples::samples_frame(c.controllers(), &results, c.requirement()).unwrap();
    let col = |name: &str| -> Vec<Option<f64>> {
        df.column(name)
            .unwrap()
            .cast(&polars::prelude::DataType::Float64)
            .unwrap()
            .f64()
            .unwrap()
            .iter()
            .collect()
    };
    let outcome: Vec<String> = df
        .column("outcome")
        .unwrap()
        .cast(&polars::prelude::DataType::String)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap().to_string())
        .collect();
    let (margin, t_div, fwe, rmse, bounded, sat) = (
        col("margin"),
        col("divergence_time_s"),
        col("final_window_error_max"),
        col("rmse_z_m"),
        col("bounded"),
        col("saturation_fraction"),
    );
    let uses = [
        "tilt_use_max",
        "altitude_error_use_max",
        "rate_use_max",
        "theta_hat_use_max",
    ]
    .map(col);
    let t = c.scenario().duration_s;
    let (mut diverged, mut unbounded, mut over_threshold, mut passed) = (0, 0, 0, 0);
    for i in 0..df.height() {
        let m = margin[i].unwrap();
        if outcome[i] == "diverged" {
            diverged += 1;
            assert_eq!(m, -(t - t_div[i].unwrap()) / t);
            assert!((-1.0..0.0).contains(&m));
            continue;
        }
        let columns = crate::support::MarginColumns {
            limit_use: [0, 1, 2, 3].map(|k| uses[k][i].unwrap()),
            final_window_error: fwe[i].unwrap(),
            saturation_fraction: sat[i].unwrap(),
            thresholds: vec![(rmse[i].unwrap(), 0.3)],
        };
        let want = crate::support::documented_margin(&c, &columns);
        assert!((m - want).abs() <= 1e-12, "row {i}: {m} against {want}");
        let met = bounded[i] == Some(1.0) && rmse[i].unwrap() <= 0.3;
        assert_eq!(m > 0.0, met, "row {i}: margin {m}");
        unbounded += (bounded[i] == Some(0.0)) as usize;
        over_threshold += (rmse[i].unwrap() > 0.3) as usize;
        passed += met as usize;
    }
    assert!(
        diverged > 0 && unbounded > 0 && over_threshold > 0 && passed > 0,
        "{diverged} {unbounded} {over_threshold} {passed}"
    );
    // An earlier divergence is a more negative margin.
    let mut div: Vec<(f64, f64)> = (0..df.height())
        .filter(|&i| outcome[i] == "diverged")
        .map(|i| (t_div[i].unwrap(), margin[i].unwrap()))
        .collect();
    div.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(div.windows(2).all(|w| w[0].1 <= w[1].1));
}

#[test]
fn an_unknown_metric_in_the_requirement_is_an_input_error_naming_it() {
    let smoke = format!("{}/campaigns/smoke.toml", env!("CARGO_MANIFEST_DIR"));
    for (set, want) in [
        (
            "scenario.requirement.max={ rmse_zz = 0.3 }",
            "scenario.requirement.max.rmse_zz",
        ),
        (
            "scenario.requirement.max={ rmse_z_m = -1 }",
            "scenario.requirement.max.rmse_z_m",
        ),
    ] {
        assert_cmd::Command::cargo_bin("quadmc")
            .unwrap()
            .args(["validate", &smoke, "--set", set])
            .assert()
            .code(2)
            .stderr(predicates::str::contains(want));
    }
}

#[test]
fn estimate_inputs_are_checked_before_anything_flies() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e");
    for (args, want) in [
        (
            vec!["--controller", "pid"],
            "not a controller of the campaign; one of lqr, mrac",
        ),
        (vec!["--controller", "mrac", "--p0", "0.3"], "1 / p0 must be whole"),
        (
            vec!["--controller", "mrac", "--samples-per-level", "0"],
            "--samples-per-level 0: at least 10",
        ),
        // N p0 rounding to no chain (p0 = 2^-40), p0 within rounding of 1, a level that cannot
        // be held, more levels than any probability needs.
        (
            vec!["--controller", "mrac", "--p0", "9.094947017729282e-13"],
            "--p0 9.094947017729282e-13: at least 1 / samples_per_level = 0.001",
        ),
        (
            vec!["--controller", "mrac", "--p0", "0.99999999999"],
            "--p0 0.99999999999: 1 / p0 must be whole and at least 2",
        ),
        (
            vec!["--controller", "mrac", "--samples-per-level", "18446744073709551615"],
            "--samples-per-level 18446744073709551615: at most 1000000",
        ),
        (
            vec!["--controller", "mrac", "--max-levels", "1000000"],
            "--max-levels 1000000: at most 100",
        ),
    ] {
        quadmc()
            .args(["estimate", &bundled("smoke.toml"), "--out", out.to_str().unwrap()])
            .args(&args)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(want));
    }
    quadmc()
        .args([
            "estimate",
            &bundled("paper_scenario1.toml"),
            "--controller",
            "mrac",
            "--out",
        ])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no random uncertainty"));
    assert!(!out.join("estimate.parquet").exists());
}

/// The margin a search or an estimate evaluates at a point of the unit cube is the margin the
/// campaign records for the sample drawn there, bit for bit.
#[test]
fn the_margin_at_a_samples_point_is_the_margin_of_its_row() {
    use quadmc::campaign::Campaign;
    let c = Campaign::load(std::path::Path::new(&bundled("smoke.toml"))).unwrap();
    let results = quadmc::runner::fly_samples(&c, 0..8, quadmc::simulation::kernel::Kernel::Scalar, &|| ());
    let df = quadmc::results::samples::samples_frame(c.controllers(), &results, c.requirement()).unwrap();
    let margins: Vec<f64> = df
        .column("margin")
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .map(|m| m.unwrap())
        .collect();
    for i in 0..8u64 {
        let seed = quadmc::sampling::sample_seed(c.seed(), i);
        let u = quadmc::sampling::uniforms(&c, seed, i);
        for k in 0..c.controllers().len() {
            let m = quadmc::runner::margin_at(&c, k, &u);
            assert_eq!(m.to_bits(), margins[i as usize * c.controllers().len() + k].to_bits());
        }
    }
}

/// A small estimate on the smoke campaign: estimate.parquet holds every sample of every level, and
/// is byte for byte the same on 1 and 2 threads.
#[test]
fn estimate_writes_every_level_and_is_identical_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: &str| {
        let out = dir.path().join(format!("t{threads}"));
        quadmc()
            .env("RAYON_NUM_THREADS", threads)
            .args(["estimate", &bundled("smoke.toml"), "--controller", "mrac", "-q"])
            .args(["--samples-per-level", "20", "--p0", "0.5", "--max-levels", "2", "--set"])
            .arg("campaign.sampling=random")
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        out.join("estimate.parquet")
    };
    let one = run("1");
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(run("2")).unwrap());
    let df = quadmc::results::parquet::read(&one).unwrap();
    // Smoke's MRAC never fails: the estimate climbs to --max-levels, 3 levels of 20.
    assert_eq!(df.height(), 60);
    let names: Vec<String> = df.get_column_names().iter().map(|n| n.to_string()).collect();
    // Named by parameter key, with the physical values the vehicle flew and the provenance.
    let first = quadmc::sampling::coordinates(
        &quadmc::campaign::Campaign::load(std::path::Path::new(&bundled("smoke.toml"))).unwrap(),
    )[0]
    .column();
    assert_eq!(
        &names[..7],
        [
            "level",
            "final_stage",
            "threshold",
            "margin",
            "weight",
            &format!("z_{first}"),
            &format!("u_{first}")
        ]
    );
    assert!(
        names.iter().any(|n| n == "mass_kg") && names.iter().any(|n| n == "fault_motors"),
        "{names:?}"
    );
    let md = quadmc::results::parquet::read_metadata(&one).unwrap();
    for key in [
        "quadmc_version",
        "quadmc_git_revision",
        "quadmc_campaign_sha256",
        "quadmc_master_seed",
    ] {
        assert!(md.iter().any(|(k, _)| k == key), "{key} missing from estimate.parquet");
    }
}

/// A controller that never fails (the LQR of the payload campaign): the levels stall above 0, and
/// the estimate says so with the one-sided bound of the first level's independent draws, never
/// P = 0 with an interval [0, 1]. The same for importance sampling.
#[test]
fn an_estimate_that_reaches_no_failure_states_a_bound_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    for method in ["subset", "importance"] {
        let out = dir.path().join(method);
        let assert = quadmc()
            .args(["estimate", &bundled("payload_robustness.toml"), "--controller", "lqr"])
            .args(["--method", method])
            .args(["--samples-per-level", "100", "--final-samples", "100", "--out"])
            .arg(&out)
            .assert()
            .success();
        let text = String::from_utf8(assert.get_output().stdout.clone()).unwrap();
        let summary: quadmc::results::analyses::EstimateSummary =
            quadmc::results::analyses::read_summary(&out.join("estimate.parquet")).unwrap();
        let bound = 1.0 - 0.05f64.powf(1.0 / 100.0);
        assert_eq!(summary.claim, "upper_bound", "{method}: {text}");
        assert!(
            (summary.upper_bound.unwrap() - bound).abs() < 1e-12,
            "{method}: {summary:?}"
        );
        assert!(summary.probability.is_nan(), "{method}");
        assert!(
            text.contains("P(lqr fails) <= 2.95e-2") && text.contains("no failure reached"),
            "{method}: {text}"
        );
        assert!(!text.contains("P(lqr fails) = 0"), "{method}: {text}");
        if method == "subset" {
            assert!(summary.stalled && summary.levels < 13, "stopped early: {summary:?}");
        }
    }
}

/// Every kernel this CPU runs gives the scalar kernel's estimate: the same estimate.parquet rows
/// and summary (only the recorded kernel differs), through the chains of three levels of the
/// rare-failure MRAC and on the payload campaign's Gamma = 500 MRAC, which diverges in most runs.
#[test]
fn an_estimate_is_identical_for_every_kernel() {
    use quadmc::simulation::kernel::Kernel;
    for (file, controller, levels) in [
        ("rare_failures.toml", "mrac", 2),
        ("payload_robustness.toml", "mrac_paper", 1),
    ] {
        use quadmc::pipeline::Study;
        use quadmc::pipeline::estimate::{EstimateOptions, plan};
        use quadmc::pipeline::folders::Destination;
        let input = quadmc::pipeline::input::Input::load(std::path::Path::new(&bundled(file)), &[]).unwrap();
        use quadmc::pipeline::estimate::Estimator;
        let subset = Estimator::Subset(SubsetSettings {
            n: 40,
            p0: 0.25,
            max_levels: levels,
            ..Default::default()
        });
        let importance = Estimator::Importance(quadmc::stats::importance::ImportanceSettings {
            n: 40,
            rho: 0.25,
            max_levels: levels,
            n_final: 40,
            ..Default::default()
        });
        for settings in [subset, importance] {
            let run = |kernel: Kernel| {
                let dir = tempfile::tempdir().unwrap();
                let options = EstimateOptions {
                    controller: controller.into(),
                    seed: 3,
                    kernel,
                    threads: 2,
                    quiet: true,
                    force: false,
                };
                let destination = Destination::Exactly(dir.path().to_path_buf());
                let done = plan(input.clone(), settings, options, &destination)
                    .unwrap()
                    .conduct()
                    .unwrap();
                let df = quadmc::results::parquet::read(&dir.path().join("estimate.parquet")).unwrap();
                (done.outcome.summary, df)
            };
            let (reference, df) = run(Kernel::Scalar);
            let final_stage = usize::from(matches!(settings, Estimator::Importance(_)));
            assert_eq!(df.height(), 40 * (reference.levels + final_stage), "{file}");
            // The weights phi / h belong to the final stage's 40 points, in (0, 20] (the defensive
            // component bounds them), and to no other row.
            let column = |name: &str| df.column(name).unwrap().clone();
            let stage: Vec<bool> = column("final_stage")
                .bool()
                .unwrap()
                .iter()
                .map(|b| b.unwrap())
                .collect();
            let weight: Vec<Option<f64>> = column("weight").f64().unwrap().iter().collect();
            assert_eq!(stage.iter().filter(|b| **b).count(), 40 * final_stage, "{file}");
            for (s, w) in stage.iter().zip(&weight) {
                assert_eq!(*s, w.is_some(), "{file}");
                assert!(w.is_none_or(|w| w > 0.0 && w <= 20.0 + 1e-9), "{file}: {w:?}");
            }
            // As JSON: a NaN field (no interval when no failure was reached) equals itself there.
            let json = |s: &quadmc::results::analyses::EstimateSummary| serde_json::to_string(s).unwrap();
            for kernel in Kernel::available().into_iter().skip(1) {
                let (mut summary, d) = run(kernel);
                assert_eq!(
                    (summary.kernel.as_str(), summary.lanes),
                    (kernel.name(), kernel.lanes())
                );
                (summary.kernel, summary.lanes) = (reference.kernel.clone(), reference.lanes);
                assert_eq!(json(&summary), json(&reference), "{file} {kernel:?}");
                assert!(d.equals_missing(&df), "{file} {kernel:?}");
            }
        }
    }
    assert_eq!(quadmc::simulation::kernel::fallbacks(), 0);
}

/// Points with no flight (NaN margin, whichever sign bit) never fail and are never chosen as seeds:
/// with half the space NaN the estimate is of the other half's failures.
#[test]
fn nan_points_count_as_no_failure_and_never_seed_a_level() {
    let g = |u: &[f64]| if u[1] < 0.0 { -f64::NAN } else { 3.0 - u[0] };
    let r = subset_simulation(pointwise(g), 2, &SubsetSettings::default(), 11).unwrap();
    let exact = 0.5 * normal_cdf(-3.0);
    assert!(
        r.interval.0 <= exact && exact <= r.interval.1,
        "{} {:?}",
        r.probability,
        r.interval
    );
    for level in &r.levels[1..] {
        assert!(level.samples.iter().all(|(_, g)| !g.is_nan()));
    }
}
