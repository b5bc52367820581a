//! The campaign runner through the real binary and the library: determinism across threads and
//! shards, merge, rerun, resume after kill -9, outputs readable by polars, bad input rejected.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::support::{assert_rerun_reproduces, frame, quadmc, run_campaign, smoke};
use predicates::prelude::*;
use quadmc::campaign::Campaign;
use quadmc::campaign::spec::SamplingMethod;
use quadmc::results::parquet;
use quadmc::sampling::draw_case;

/// Runs `quadmc run` on the smoke campaign with extra arguments into `out`.
fn run(out: &Path, extra: &[&str]) {
    run_campaign(&smoke(), out, extra);
}

#[test]
fn results_are_bit_identical_for_any_thread_count_and_kernel() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    // One thread with the scalar kernel, two and four with the batched one (the default).
    for (threads, kernel) in [("1", "scalar"), ("2", "batched"), ("4", "batched")] {
        let out = dir.path().join(format!("t{threads}"));
        run(&out, &["--threads", threads, "--kernel", kernel]);
        files.push(std::fs::read(out.join("samples.parquet")).unwrap());
        let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
        let expected = match kernel {
            "scalar" => quadmc::simulation::kernel::Kernel::Scalar,
            _ => quadmc::simulation::kernel::Kernel::best(),
        };
        assert!(
            manifest.contains(&format!("\"kernel\": \"{}\"", expected.name()))
                && manifest.contains(&format!("\"lanes\": {}", expected.lanes())),
            "{manifest}"
        );
    }
    assert!(
        files[0] == files[1] && files[1] == files[2],
        "samples.parquet differs between thread counts or kernels"
    );
    let df = frame(&dir.path().join("t1/samples.parquet"));
    assert_eq!(df.height(), 64 * 2);
    // sorted by (sample, controller), and the seeds are those of the sampling module
    let sample = df.column("sample").unwrap().u64().unwrap();
    let seed = df.column("seed").unwrap().u64().unwrap();
    for i in 0..df.height() {
        assert_eq!(sample.get(i), Some(i as u64 / 2));
        assert_eq!(seed.get(i), Some(quadmc::sampling::sample_seed(7, i as u64 / 2)));
    }
}

#[test]
fn a_three_way_shard_merges_into_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    run(&whole, &[]);
    let mut shard_dirs = Vec::new();
    for k in [2, 0, 1] {
        // shards run in any order
        let out = dir.path().join(format!("shard{k}"));
        run(&out, &["--shard", &format!("{k}/3"), "--threads", "1"]);
        assert!(!out.join("samples.parquet").exists(), "a shard writes chunks only");
        shard_dirs.push(out);
    }
    let merged = dir.path().join("merged");
    let mut args = vec![
        "merge".to_string(),
        "--out".into(),
        merged.to_str().unwrap().into(),
        "--quiet".into(),
    ];
    args.extend(shard_dirs.iter().map(|d| d.to_str().unwrap().to_string()));
    quadmc().args(&args).assert().success();
    let a = frame(&whole.join("samples.parquet"));
    let b = frame(&merged.join("samples.parquet"));
    assert!(a.equals_missing(&b), "merged samples differ from the unsharded run");
    assert!(frame(&whole.join("summary.parquet")).equals_missing(&frame(&merged.join("summary.parquet"))));
    // merging an incomplete set of shards is an input error
    quadmc()
        .args([
            "merge",
            shard_dirs[0].to_str().unwrap(),
            "--out",
            dir.path().join("bad").to_str().unwrap(),
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("miss chunks"));
}

#[test]
fn rerun_reproduces_a_campaign_row_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    run(&out, &[]);
    assert_eq!(
        assert_rerun_reproduces(&smoke(), &out, 37, &dir.path().join("rerun")),
        2
    );
}

#[test]
fn an_interrupted_run_resumes_to_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    run(&whole, &["--set", "campaign.chunk_size=4"]);
    // Start the same run and kill it (SIGKILL) once some chunks are written.
    let out = dir.path().join("killed");
    let bin = assert_cmd::cargo::cargo_bin("quadmc");
    let mut child = std::process::Command::new(bin)
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
            "--set",
            "campaign.chunk_size=4",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let chunks = out.join("chunks/samples");
    let finished_chunks = || {
        std::fs::read_dir(&chunks)
            .map(|d| {
                d.filter(|e| e.as_ref().unwrap().file_name().to_str().unwrap().starts_with("chunk-"))
                    .count()
            })
            .unwrap_or(0)
    };
    let t0 = Instant::now();
    while finished_chunks() < 3 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("samples.parquet").exists(), "killed before the end");
    let done = finished_chunks();
    assert!(done < 16, "the run must be interrupted part-way ({done} chunk files)");
    // No partial file under a final name: every chunk file present is complete.
    for e in std::fs::read_dir(&chunks).unwrap() {
        let p = e.unwrap().path();
        if p.file_name().unwrap().to_str().unwrap().starts_with("chunk-") {
            assert_eq!(frame(&p).height(), 8);
        }
    }
    // A chunk damaged outside quadmc (cut short by a copy, say) is flown again, not fatal.
    let first = chunks.join("chunk-000000.parquet");
    let bytes = std::fs::read(&first).unwrap();
    std::fs::write(&first, &bytes[..bytes.len() / 2]).unwrap();
    run(&out, &["--set", "campaign.chunk_size=4", "--resume"]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert!(
        manifest["runs"][0]["chunks_reused"].as_u64().unwrap() >= 2,
        "{manifest}"
    );
    assert_eq!(
        std::fs::read(whole.join("samples.parquet")).unwrap(),
        std::fs::read(out.join("samples.parquet")).unwrap()
    );
    // --resume refuses chunks of another campaign
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--resume",
            "--set",
            "campaign.chunk_size=4",
            "--set",
            "campaign.seed=8",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does not belong"));
}

#[test]
fn outputs_hold_what_the_plant_flew_and_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    run(&out, &[]);
    let df = frame(&out.join("samples.parquet"));
    for col in [
        "mass_kg",
        "x_g_m",
        "k_f_w_n_s2_per_m2",
        "gamma_1",
        "fault_time_s",
        "fault_motors",
        "outcome",
        "rmse_z_m",
        "rmse_phi_deg",
        "bounded",
        "mrac_gamma",
    ] {
        assert!(df.column(col).is_ok(), "column {col}");
    }
    let c = Campaign::load(&smoke()).unwrap();
    let case = draw_case(&c, 5);
    let mass = df.column("mass_kg").unwrap().f64().unwrap().get(10).unwrap();
    assert_eq!(mass, case.plant.mass);
    assert!((1.6..=2.3).contains(&mass));
    let gamma = df.column("gamma_1").unwrap().f64().unwrap().get(10).unwrap();
    assert_eq!(gamma, case.fault.as_ref().unwrap().gamma[0]);
    let md = parquet::read_metadata(&out.join("samples.parquet")).unwrap();
    for key in [
        "quadmc_version",
        "quadmc_campaign_sha256",
        "quadmc_master_seed",
        "quadmc_git_revision",
    ] {
        assert!(md.iter().any(|(k, _)| k == key), "{key} missing");
    }
    let summary = frame(&out.join("summary.parquet"));
    assert!(summary.height() > 40);
    let resolved = std::fs::read_to_string(out.join("campaign.toml")).unwrap();
    assert_eq!(
        Campaign::parse(&resolved, "resolved").unwrap().resolved_toml(),
        c.resolved_toml(),
        "the resolved campaign parses back to the same campaign"
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert!(manifest["runs"][0]["simulations_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(manifest["runs"][0]["simulations"].as_u64(), Some(128));
    assert!(out.join("traces.parquet").is_file());
}

#[test]
fn latin_hypercube_puts_one_sample_in_every_stratum() {
    let text = std::fs::read_to_string(smoke())
        .unwrap()
        .replace("samples = 64", "samples = 50");
    let c = Campaign::parse(&text, "lhs").unwrap();
    assert_eq!(c.sampling(), SamplingMethod::LatinHypercube);
    let masses: Vec<f64> = (0..50).map(|i| draw_case(&c, i).plant.mass).collect();
    // The mass quantile of each sample falls in a distinct stratum of width 1/50.
    let d = quadmc::campaign::distribution::Distribution::from_spec(
        &quadmc::campaign::spec::uncertainty::DistributionSpec::TruncatedNormal {
            mean: 1.95,
            sd: 0.15,
            low: 1.6,
            high: 2.3,
        },
        "m",
        "kg",
    )
    .unwrap();
    let mut strata: Vec<usize> = masses
        .iter()
        .map(|m| {
            // invert the quantile function by bisection
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if d.quantile(mid) < *m { lo = mid } else { hi = mid }
            }
            (lo * 50.0).floor() as usize
        })
        .collect();
    strata.sort_unstable();
    assert_eq!(strata, (0..50).collect::<Vec<_>>());
}

#[test]
fn invalid_uncertainties_exit_2_naming_the_field_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(smoke()).unwrap();
    let cases = [
        (
            "mass = { dist = \"truncated_normal\", mean = 1.95, sd = 0.15, low = 1.6, high = 2.3 }",
            "mass = { dist = \"normal\", mean = 1.95, sd = -0.1 }",
            "uncertainty.mass.sd = -0.1",
        ),
        (
            "mass = { dist = \"truncated_normal\", mean = 1.95, sd = 0.15, low = 1.6, high = 2.3 }",
            "mass = { dist = \"normal\", mean = 1.95, sd = 0.1 }",
            "truncated_normal",
        ),
        (
            "mass = { dist = \"truncated_normal\", mean = 1.95, sd = 0.15, low = 1.6, high = 2.3 }",
            "mass = { dist = \"uniform\", low = 2.3, high = 1.6 }",
            "no probability mass",
        ),
        (
            "mass = { dist = \"truncated_normal\", mean = 1.95, sd = 0.15, low = 1.6, high = 2.3 }",
            "mas = { dist = \"uniform\", low = 1.6, high = 2.3 }",
            "uncertainty.mas",
        ),
        (
            "gamma_1 = { dist = \"beta\", alpha = 8.0, beta = 2.0, low = 0.5, high = 1.0 }",
            "gamma_1 = { dist = \"uniform\", low = 0.5, high = 1.2 }",
            "uncertainty.gamma_1.high = 1.2",
        ),
        ("samples = 64", "samples = 0", "campaign.samples = 0"),
        (
            "x_g = { dist = \"uniform\", low = -0.03, high = 0.03 }",
            "x_g = { dist = \"uniform\", low = -0.03, high = 0.03, mode = 0.0 }",
            "mode",
        ),
    ];
    for (from, to, expect) in cases {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from}");
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, text).unwrap();
        let out = dir.path().join("out");
        quadmc()
            .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(expect));
        assert!(!out.join("chunks").exists(), "{expect}: nothing may run");
    }
    // a shard spec out of range is a usage error
    quadmc()
        .args(["run", smoke().to_str().unwrap(), "--shard", "3/3"])
        .assert()
        .code(2);
}

#[test]
fn a_sobol_count_that_is_not_a_power_of_two_warns() {
    let dir = tempfile::tempdir().unwrap();
    quadmc()
        .args([
            "run",
            smoke().to_str().unwrap(),
            "--out",
            dir.path().join("s").to_str().unwrap(),
            "--quiet",
            "--set",
            "campaign.sampling=sobol",
            "--set",
            "campaign.samples=24",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("not a power of two"));
}

#[test]
fn unphysical_samples_and_panics_are_rows_not_aborts() {
    // A CoG spread wide enough that some samples have no positive-definite inertia about the CoG.
    let text = std::fs::read_to_string(smoke())
        .unwrap()
        .replace("x_g = { dist = \"uniform\", low = -0.03, high = 0.03 }", "x_g = { dist = \"uniform\", low = -0.2, high = 0.2 }\nz_g = { dist = \"uniform\", low = 0.0, high = 0.14 }")
        .replace("samples = 64", "samples = 16");
    let c = Campaign::parse(&text, "wide").unwrap();
    let results = quadmc::runner::fly_samples(&c, 0..16, quadmc::simulation::kernel::Kernel::best(), &|| {});
    let invalid = results
        .iter()
        .filter(|r| r.flights[0].result.outcome == quadmc::simulation::metrics::Outcome::Invalid)
        .count();
    assert!(invalid > 0 && invalid < 16, "{invalid} invalid samples");
    let df = quadmc::results::samples::samples_frame(c.controllers(), &results, c.requirement()).unwrap();
    let outcomes = df.column("outcome").unwrap().str().unwrap();
    assert!(outcomes.iter().any(|o| o == Some("invalid")));
    // A panic inside a simulation becomes a row with reason `panic`.
    let (r, msg) = quadmc::simulation::flight::catch_simulation(|| panic!("boom"));
    assert_eq!(
        r.outcome.reason(),
        Some(quadmc::simulation::metrics::DivergenceReason::Panic)
    );
    assert_eq!(msg.as_deref(), Some("boom"));
}
