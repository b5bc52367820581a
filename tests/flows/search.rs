//! Worst-case search (`quadmc search`, src/pipeline/search.rs) on real campaigns: the worst point's
//! campaign file replays the search's margin bit for bit under `simulate`, the search is identical
//! for any thread count, the random baseline is the campaign's own samples, categorical
//! uncertainties are searched category by category, and bad inputs exit 2 before anything flies.
//! The optimisers themselves are tested on functions with known minima in src/stats/search.rs.

use std::path::Path;

use crate::support::{bundled, quadmc};
use polars::prelude::*;
use quadmc::campaign::Campaign;
use quadmc::pipeline::Study;
use quadmc::pipeline::folders::Destination;
use quadmc::pipeline::input::Input;
use quadmc::pipeline::search::{SearchOptions, SearchOutcome, SearchPlan, Source, plan};
use quadmc::simulation::kernel::Kernel;
use quadmc::stats::search::{Method, SearchSettings};

fn f64s(df: &DataFrame, name: &str) -> Vec<Option<f64>> {
    df.column(name)
        .unwrap()
        .cast(&DataType::Float64)
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .collect()
}

fn strs(df: &DataFrame, name: &str) -> Vec<Option<String>> {
    df.column(name)
        .unwrap()
        .cast(&DataType::String)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.map(str::to_string))
        .collect()
}

fn read(path: &Path) -> DataFrame {
    quadmc::results::parquet::read(path).unwrap()
}

fn options(controller: &str, seed: u64, baseline: bool) -> SearchOptions {
    SearchOptions {
        controller: controller.into(),
        seed,
        baseline,
        plots: false,
        quiet: true,
        kernel: Kernel::best(),
        threads: 2,
        force: false,
    }
}

fn input(file: &str) -> Input {
    Input::load(Path::new(&bundled(file)), &[]).unwrap()
}

/// The plan of a search written into `dir`.
fn planned(file: &str, settings: SearchSettings, options: SearchOptions, dir: &Path) -> SearchPlan {
    plan(input(file), settings, options, &Destination::Exactly(dir.to_path_buf())).unwrap()
}

fn conduct(plan: &SearchPlan) -> SearchOutcome {
    plan.conduct().unwrap().outcome
}

/// The CLI's search on the rare-failure campaign finds its lowest margin, writes it as a campaign
/// of one vehicle, and `quadmc simulate` on that file gives the same margin, bit for bit, in its
/// metrics.parquet; every other controller was flown there too.
#[test]
fn the_worst_point_replays_its_margin_bit_for_bit_under_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let reports = dir.path().join("reports");
    quadmc()
        .args([
            "search",
            &bundled("rare_failures.toml"),
            "--controller",
            "mrac",
            "--budget",
            "40",
        ])
        .arg("--reports")
        .arg(&reports)
        .arg("--no-plots")
        .assert()
        .success();
    let out = reports.join("rare_failures").join("search-mrac");
    let df = read(&out.join("search.parquet"));
    assert_eq!(df.height(), 80, "40 searched points and 40 random samples");
    let search = strs(&df, "search");
    let margin = f64s(&df, "margin");
    let searched_lowest = (0..df.height())
        .filter(|&i| search[i].as_deref() == Some("cmaes"))
        .filter_map(|i| margin[i])
        .fold(f64::INFINITY, f64::min);
    // The worst point is the lowest of the search and the random samples.
    let lowest = margin.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    let summary: quadmc::results::analyses::SearchSummary =
        quadmc::results::analyses::read_summary(&out.join("search.parquet")).unwrap();
    let worst = summary.worst.expect("a worst point");
    assert_eq!(worst.margin.to_bits(), lowest.to_bits());
    assert_eq!(summary.best_margin.map(f64::to_bits), Some(searched_lowest.to_bits()));
    assert_eq!(worst.controllers.len(), 2);
    // The best-so-far column is the running minimum of each kind.
    let best = f64s(&df, "best_margin");
    assert_eq!(best[39].unwrap().to_bits(), searched_lowest.to_bits());
    // Replay.
    let sim = dir.path().join("sim");
    quadmc()
        .args(["simulate"])
        .arg(out.join("worst.toml"))
        .arg("--out")
        .arg(&sim)
        .arg("--no-plots")
        .assert()
        .success();
    let m = read(&sim.join("metrics.parquet"));
    let controllers = strs(&m, "controller");
    let replayed = f64s(&m, "margin");
    let i = controllers.iter().position(|c| c.as_deref() == Some("mrac")).unwrap();
    assert_eq!(replayed[i].unwrap().to_bits(), lowest.to_bits());
    let j = controllers.iter().position(|c| c.as_deref() == Some("lqr")).unwrap();
    let lqr = worst.controllers.iter().find(|c| c.controller == "lqr").unwrap();
    assert_eq!(replayed[j].map(f64::to_bits), lqr.margin.map(f64::to_bits));
    // The search's own replay of the point, written beside it, agrees with simulate's.
    let own = read(&out.join("worst").join("metrics.parquet"));
    assert!(own.equals_missing(&m));
}

/// A search that cannot move (a step of 0.001 from the nominal vehicle) is behind the random
/// samples at half its budget: it restarts from their best point, says so, and its result is the
/// lowest of both, never above the random samples'.
#[test]
fn a_search_behind_the_random_samples_restarts_from_their_best_point_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let text = quadmc()
        .args([
            "search",
            &bundled("payload_robustness.toml"),
            "--controller",
            "lqr",
            "--budget",
            "40",
            "--sigma0",
            "0.001",
            "--no-plots",
        ])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(text).unwrap();
    assert!(
        text.contains("after 20 simulations the search had spent half its budget")
            && text.contains("it restarted from the random samples' best point"),
        "{text}"
    );
    let summary: quadmc::results::analyses::SearchSummary =
        quadmc::results::analyses::read_summary(&out.join("search.parquet")).unwrap();
    let random = summary.random.as_ref().unwrap().best_margin.unwrap();
    assert!(summary.worst.as_ref().unwrap().margin <= random, "{summary:?}");
    assert_eq!(summary.notes.len(), 2, "{:?}", summary.notes);
    // The restart's first population sits within a few steps of the random samples' best point.
    let df = read(&out.join("search.parquet"));
    let (search, restart, margin) = (
        strs(&df, "search"),
        df.column("restart").unwrap().clone(),
        f64s(&df, "margin"),
    );
    let restart: Vec<Option<u32>> = restart.u32().unwrap().iter().collect();
    let best = (0..df.height())
        .filter(|&i| search[i].as_deref() == Some("random"))
        .min_by(|&a, &b| margin[a].unwrap().total_cmp(&margin[b].unwrap()))
        .unwrap();
    let z = f64s(&df, "z_payload_mass");
    let first = restart.iter().position(|r| *r == Some(1)).expect("a restart");
    assert!(
        (z[first].unwrap() - z[best].unwrap()).abs() < 0.01,
        "{:?} {:?}",
        z[first],
        z[best]
    );
}

/// The same seed gives the same search.parquet (and worst point) on 1 and 3 threads, for both
/// optimisers; another seed gives another search.
#[test]
fn a_search_is_identical_for_any_thread_count() {
    for method in [Method::CmaEs, Method::CrossEntropy] {
        let settings = SearchSettings {
            method,
            budget: 30,
            ..Default::default()
        };
        let run = |threads: usize, seed: u64| {
            let dir = tempfile::tempdir().unwrap();
            let o = SearchOptions {
                threads,
                ..options("mrac", seed, true)
            };
            conduct(&planned("rare_failures.toml", settings, o, dir.path()));
            (
                std::fs::read(dir.path().join("search.parquet")).unwrap(),
                std::fs::read(dir.path().join("worst.toml")).unwrap(),
            )
        };
        let a = run(1, 5);
        assert!(a == run(3, 5), "{method:?}");
        assert!(a.0 != run(1, 6).0, "{method:?}");
    }
}

/// Every kernel this CPU runs gives the scalar kernel's search: the same points, margins and
/// outcomes in search.parquet, the same worst point and summary; only the kernel recorded in the
/// summary differs. The payload campaign's Gamma = 500 MRAC diverges in most of the box, so
/// lanes end at different steps and are refilled.
#[test]
fn a_search_is_identical_for_every_kernel() {
    for (file, controller) in [
        ("rare_failures.toml", "mrac"),
        ("payload_robustness.toml", "mrac_paper"),
    ] {
        let settings = SearchSettings {
            budget: 40,
            ..Default::default()
        };
        let run = |kernel: Kernel| {
            let dir = tempfile::tempdir().unwrap();
            let opts = SearchOptions {
                kernel,
                ..options(controller, 5, true)
            };
            let r = conduct(&planned(file, settings, opts, dir.path()));
            let df = read(&dir.path().join("search.parquet"));
            let worst = std::fs::read(dir.path().join("worst.toml")).unwrap();
            (r.summary, df, worst)
        };
        let (reference, df, worst) = run(Kernel::Scalar);
        assert!(df.height() == 80, "{}", df.height());
        let diverged = strs(&df, "outcome")
            .iter()
            .filter(|o| o.as_deref() == Some("diverged"))
            .count();
        if controller == "mrac_paper" {
            assert!(
                diverged >= 20,
                "{diverged} of 80 diverged: the test wants diverging lanes"
            );
        }
        for kernel in Kernel::available().into_iter().skip(1) {
            let (mut summary, d, w) = run(kernel);
            assert_eq!(
                (summary.kernel.as_str(), summary.lanes),
                (kernel.name(), kernel.lanes())
            );
            (summary.kernel, summary.lanes) = (reference.kernel.clone(), reference.lanes);
            assert_eq!(summary, reference, "{file} {kernel:?}");
            assert!(d.equals_missing(&df), "{file} {kernel:?}");
            assert_eq!(w, worst, "{file} {kernel:?}");
        }
        assert_eq!(quadmc::simulation::kernel::fallbacks(), 0);
    }
}

/// With the campaign's seed, the random baseline is the campaign's samples 0, 1, ...: each row's
/// margin equals that sample's margin in the per-sample table.
#[test]
fn the_random_baseline_is_the_campaigns_own_samples() {
    let c = Campaign::load(Path::new(&bundled("rare_failures.toml"))).unwrap();
    let settings = SearchSettings {
        budget: 12,
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let r = conduct(&planned(
        "rare_failures.toml",
        settings,
        options("mrac", c.seed(), true),
        dir.path(),
    ));
    let results = quadmc::runner::fly_samples(&c, 0..12, quadmc::simulation::kernel::Kernel::Scalar, &|| ());
    let rows = quadmc::results::samples::samples_frame(c.controllers(), &results, c.requirement()).unwrap();
    let ctrl = strs(&rows, "controller");
    let margins = f64s(&rows, "margin");
    let campaign: Vec<u64> = (0..rows.height())
        .filter(|&i| ctrl[i].as_deref() == Some("mrac"))
        .map(|i| margins[i].unwrap().to_bits())
        .collect();
    let baseline: Vec<u64> = r
        .points
        .iter()
        .filter(|p| p.source == Source::Random)
        .map(|p| p.margin.to_bits())
        .collect();
    assert_eq!(baseline, campaign);
}

/// A second reader: DuckDB (Python), where installed, names search.parquet's columns unquoted
/// and reads its physical values and provenance; skipped, saying so, where it is not.
#[test]
fn duckdb_reads_search_parquet_by_parameter_key() {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import duckdb"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: python3 with duckdb is not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let settings = SearchSettings {
        budget: 16,
        ..Default::default()
    };
    let p = planned(
        "payload_robustness.toml",
        settings,
        options("mrac", 1, true),
        dir.path(),
    );
    conduct(&p);
    let file = dir.path().join("search.parquet");
    let sql = format!(
        "import duckdb; c = duckdb.connect(); \
         print(c.sql(\"select count(*), avg(z_payload_mass), min(u_payload_mass) > 0, max(payload_mass_kg) > 0 from '{f}'\").fetchall()); \
         print(c.sql(\"select value from parquet_kv_metadata('{f}') where key = 'quadmc_campaign_sha256'\").fetchall())",
        f = file.display()
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &sql])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut lines = text.lines();
    let first = lines.next().unwrap();
    assert!(
        first.starts_with("[(32, ") && first.ends_with(", True, True)]"),
        "{first}"
    );
    assert!(lines.next().unwrap().contains(&p.provenance.campaign_sha256), "{text}");
}

/// Which motors fail is categorical: each set is searched on its own with an equal share of the
/// budget, and every point of a category flies that set.
#[test]
fn categorical_uncertainties_are_searched_category_by_category() {
    let settings = SearchSettings {
        budget: 110,
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let p = planned("motor_faults.toml", settings, options("mrac", 3, false), dir.path());
    assert_eq!(p.categories.len(), 6);
    conduct(&p);
    let df = read(&dir.path().join("search.parquet"));
    assert_eq!(df.height(), 110);
    let category = strs(&df, "category");
    // A list of motor numbers per row (null without a fault).
    let lists = df.column("fault_motors").unwrap().list().unwrap().clone();
    let motors: Vec<Option<String>> = (0..lists.len())
        .map(|i| lists.get_as_series(i))
        .map(|l| {
            l.map(|s| {
                let v: Vec<String> = s.u32().unwrap().into_no_null_iter().map(|m| m.to_string()).collect();
                v.join(",")
            })
        })
        .collect();
    let mut counts = std::collections::BTreeMap::new();
    for (cat, m) in category.iter().zip(&motors) {
        let cat = cat.clone().unwrap();
        let expected = cat.trim_start_matches("motors ").trim_end_matches(" fail").to_string();
        assert_eq!(m.as_deref(), Some(expected.as_str()));
        *counts.entry(cat).or_insert(0) += 1;
    }
    let mut shares: Vec<usize> = counts.values().copied().collect();
    shares.sort_unstable();
    assert_eq!(shares, vec![18, 18, 18, 18, 19, 19], "{counts:?}");
    // Categorical coordinates have no normal score; the continuous ones stay inside the box.
    assert!(f64s(&df, "z_fault_motors").iter().all(Option::is_none));
    assert!(f64s(&df, "z_gamma_1").iter().all(|z| z.unwrap().abs() <= 3.0));
}

/// A zero budget, an unknown controller, a campaign without uncertainty, one with only
/// categorical uncertainty and a budget too small for its categories all exit 2 before anything
/// flies, naming what is wrong; nothing is written.
#[test]
fn search_inputs_are_checked_before_anything_flies() {
    let dir = tempfile::tempdir().unwrap();
    let only_categories = dir.path().join("categories.toml");
    std::fs::write(
        &only_categories,
        "[campaign]\nname = \"cats\"\nsamples = 4\n[uncertainty]\nmass = { dist = \"choice\", values = [1.4, 1.6] }\n[[controller]]\nname = \"lqr\"\ntype = \"lqr\"\n",
    )
    .unwrap();
    let cases: [(&str, &[&str], &str); 6] = [
        (
            &bundled("rare_failures.toml"),
            &["--controller", "mrac", "--budget", "0"],
            "--budget 0",
        ),
        (
            &bundled("rare_failures.toml"),
            &["--controller", "pid"],
            "--controller pid",
        ),
        (
            &bundled("rare_failures.toml"),
            &["--controller", "mrac", "--radius", "0"],
            "--radius",
        ),
        (
            &bundled("paper_scenario1.toml"),
            &["--controller", "mrac"],
            "no random uncertainty",
        ),
        (
            only_categories.to_str().unwrap(),
            &["--controller", "lqr"],
            "no continuous uncertainty",
        ),
        (
            &bundled("motor_faults.toml"),
            &["--controller", "mrac", "--budget", "30"],
            "at least 108",
        ),
    ];
    for (campaign, args, message) in cases {
        let reports = dir.path().join("reports");
        let out = quadmc()
            .arg("search")
            .arg(campaign)
            .args(args)
            .arg("--reports")
            .arg(&reports)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!reports.exists(), "{args:?} wrote something");
    }
}

/// `[scenario.requirement].limits` chooses the limits that grade a completed run: the margin is
/// then made of those limits' terms only (recomputed from their columns), and an unknown or
/// repeated limit name is an input error naming its place in the list.
#[test]
fn the_graded_limits_are_the_ones_the_requirement_lists() {
    let text = std::fs::read_to_string(bundled("smoke.toml")).unwrap();
    let set = |s: &str| quadmc::campaign::paths::parse_override(s).unwrap();
    let c = Campaign::parse_with_overrides(
        &text,
        "smoke.toml",
        &[
            set("campaign.samples=6"),
            set(r#"scenario.requirement.limits=["rate","theta_hat"]"#),
            set("scenario.requirement.bounded=false"),
        ],
    )
    .unwrap();
    let results = quadmc::runner::fly_samples(&c, 0..6, quadmc::simulation::kernel::Kernel::Scalar, &|| ());
    let df = quadmc::results::samples::samples_frame(c.controllers(), &results, c.requirement()).unwrap();
    let (margin, rate, theta, tilt, all) = (
        f64s(&df, "margin"),
        f64s(&df, "rate_use_max"),
        f64s(&df, "theta_hat_use_max"),
        f64s(&df, "tilt_use_max"),
        f64s(&df, "limit_use_max"),
    );
    let outcome = strs(&df, "outcome");
    for i in 0..df.height() {
        if outcome[i].as_deref() != Some("completed") {
            continue;
        }
        let columns = crate::support::MarginColumns {
            limit_use: [tilt[i], f64s(&df, "altitude_error_use_max")[i], rate[i], theta[i]].map(Option::unwrap),
            final_window_error: f64s(&df, "final_window_error_max")[i].unwrap(),
            saturation_fraction: f64s(&df, "saturation_fraction")[i].unwrap(),
            thresholds: Vec::new(),
        };
        let want = crate::support::documented_margin(&c, &columns);
        assert!((margin[i].unwrap() - want).abs() <= 1e-12, "row {i}");
        // Graded by all four limits, the product would hold the tilt and altitude terms too.
        let every = Campaign::parse_with_overrides(&text, "smoke.toml", &[set("campaign.samples=6")]).unwrap();
        let with_all = crate::support::documented_margin(&every, &columns);
        assert!(with_all < want || columns.limit_use[0] <= 1.0 / 6.0, "row {i}");
        let largest = [tilt[i], f64s(&df, "altitude_error_use_max")[i], rate[i], theta[i]]
            .map(Option::unwrap)
            .into_iter()
            .fold(0.0, f64::max);
        assert_eq!(all[i].unwrap(), largest);
    }
    for (value, path) in [
        (r#"["tilt","yaw"]"#, "scenario.requirement.limits[1]"),
        (r#"["rate","rate"]"#, "scenario.requirement.limits[1]"),
        ("[]", "limits = false"),
        ("3", "true, false or a list of limits"),
    ] {
        let err = Campaign::parse_with_overrides(
            &text,
            "smoke.toml",
            &[set(&format!("scenario.requirement.limits={value}"))],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains(path), "{err}");
    }
}

/// A search and an estimate of the campaign a report was made of appear in its index.html (and
/// survive `quadmc report`); a search whose override changed the model stays out of it.
#[test]
fn searches_and_estimates_of_the_same_model_join_the_campaign_report() {
    let dir = tempfile::tempdir().unwrap();
    let reports = dir.path().join("reports");
    let campaign = bundled("rare_failures.toml");
    let ok = |args: &[&str]| {
        quadmc().args(args).arg("--reports").arg(&reports).assert().success();
    };
    ok(&["run", &campaign, "--set", "campaign.samples=8", "--quiet"]);
    ok(&[
        "search",
        &campaign,
        "--controller",
        "mrac",
        "--budget",
        "24",
        "--no-plots",
    ]);
    ok(&[
        "estimate",
        &campaign,
        "--controller",
        "lqr",
        "--samples-per-level",
        "40",
        "--max-levels",
        "1",
    ]);
    let html = || std::fs::read_to_string(reports.join("rare_failures").join("index.html")).unwrap();
    let page = html();
    assert!(page.contains(r#"<section id="worst-case">"#));
    assert!(page.contains("Worst-case search") && page.contains("Failure probability"));
    assert!(page.contains("search-mrac"));
    // Another model (a heavier vehicle): warned about and left out.
    let out = quadmc()
        .args([
            "search",
            &campaign,
            "--controller",
            "lqr",
            "--budget",
            "12",
            "--no-plots",
        ])
        .args(["--set", "plant.mass=1.6"])
        .arg("--reports")
        .arg(&reports)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("another model"));
    quadmc()
        .arg("report")
        .arg(reports.join("rare_failures"))
        .assert()
        .success();
    let page = html();
    assert!(page.contains("search-mrac"), "kept by report");
    assert!(!page.contains("search-lqr"), "another model's search joined the report");
}
