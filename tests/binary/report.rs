//! Campaign reports: rebuilt from Parquet alone, strings from campaign files escaped, the
//! sensitivity analysis names the parameter that drives divergence, and the HTML renders in
//! headless Chromium (when Debian's `chromium` is installed; CI sets QUADMC_REQUIRE_CHROMIUM=1).

use std::path::{Path, PathBuf};

use crate::support::{quadmc, smoke};

fn run_campaign(file: &Path, out: &Path, extra: &[&str]) {
    let mut args: Vec<String> = vec![
        "run".into(),
        file.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--quiet".into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    quadmc().args(&args).assert().success();
}

#[test]
fn the_report_is_rebuilt_identically_from_the_parquet_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    run_campaign(&smoke(), &out, &[]);
    let html = std::fs::read(out.join("index.html")).unwrap();
    let plots: Vec<PathBuf> = std::fs::read_dir(out.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(plots.len() >= 12, "{plots:?}");
    for name in [
        "rmse_ecdf.png",
        "metrics_boxplot.png",
        "paired_mrac.png",
        "parameters_vs_divergence.png",
        "failure_map.png",
        "envelope_lqr.png",
        "convergence.png",
        "sensitivity_mrac.png",
    ] {
        assert!(out.join("plots").join(name).is_file(), "{name}");
    }
    // Remove the report and rebuild it without simulating (the chunks go too).
    std::fs::remove_dir_all(out.join("plots")).unwrap();
    std::fs::remove_file(out.join("index.html")).unwrap();
    std::fs::remove_dir_all(out.join("chunks")).unwrap();
    quadmc()
        .args(["report", out.to_str().unwrap(), "--quiet"])
        .assert()
        .success();
    assert_eq!(
        std::fs::read(out.join("index.html")).unwrap(),
        html,
        "the rebuilt report differs"
    );
    // a folder that is not a campaign is an input error
    quadmc().args(["report", dir.path().to_str().unwrap()]).assert().code(2);
}

#[test]
fn a_rebuilt_report_keeps_verdicts_whose_bounds_are_infinite() {
    // p99 of 64 runs cannot be bounded from above (299 runs are needed): the bound is +inf,
    // written to checks.json as null. `report` must still read the verdicts back.
    let dir = tempfile::tempdir().unwrap();
    let thresholds = dir.path().join("t.toml");
    std::fs::write(
        &thresholds,
        "[[check]]\nname = \"unbounded p99\"\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = 0.99\nmax = 0.35\n",
    )
    .unwrap();
    let out = dir.path().join("c");
    run_campaign(
        &smoke(),
        &out,
        &["--check", "--thresholds", thresholds.to_str().unwrap()],
    );
    let json = std::fs::read_to_string(out.join("checks.json")).unwrap();
    assert!(json.contains("\"high\": null"), "{json}");
    let checks_section = |html: &str| html.contains("Threshold checks") && html.contains("unbounded p99");
    assert!(checks_section(
        &std::fs::read_to_string(out.join("index.html")).unwrap()
    ));
    std::fs::remove_file(out.join("index.html")).unwrap();
    quadmc()
        .args(["report", out.to_str().unwrap(), "--quiet"])
        .assert()
        .success();
    assert!(checks_section(
        &std::fs::read_to_string(out.join("index.html")).unwrap()
    ));
}

#[test]
fn envelopes_are_identical_for_any_thread_count_and_shard_split() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    run_campaign(&smoke(), &a, &["--threads", "1"]);
    run_campaign(&smoke(), &b, &["--threads", "2", "--shard", "0/2"]);
    let b2 = dir.path().join("b2");
    run_campaign(&smoke(), &b2, &["--shard", "1/2"]);
    let merged = dir.path().join("m");
    quadmc()
        .args([
            "merge",
            b.to_str().unwrap(),
            b2.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
            "--quiet",
        ])
        .assert()
        .success();
    assert_eq!(
        std::fs::read(a.join("envelopes.parquet")).unwrap(),
        std::fs::read(merged.join("envelopes.parquet")).unwrap()
    );
    // The report of the merged shards shows the same statistics and figures; only the provenance
    // table differs (three runs instead of one).
    let strip = |p: &Path| {
        let dir = p.parent().unwrap().display().to_string().replace('/', "&#x2f;");
        let html = std::fs::read_to_string(p).unwrap().replace(&dir, "DIR");
        let start = html.find("<section id=\"provenance\">").unwrap();
        let end = html.find("<section id=\"campaign\">").unwrap();
        format!("{}{}", &html[..start], &html[end..])
    };
    assert_eq!(strip(&a.join("index.html")), strip(&merged.join("index.html")));
}

#[test]
fn strings_from_the_campaign_file_are_escaped_and_drivers_are_named() {
    let dir = tempfile::tempdir().unwrap();
    // Heavy vehicles cannot hover on four 10.2 N motors: mass drives divergence.
    let text = std::fs::read_to_string(smoke())
        .unwrap()
        .replace(
            "description = \"Small smoke campaign: 64 Latin-hypercube samples of mass, CoG, drag and a motor fault.\"",
            "description = \"<script>alert('x')</script> & co\"",
        )
        .replace(
            "mass = { dist = \"truncated_normal\", mean = 1.95, sd = 0.15, low = 1.6, high = 2.3 }",
            "mass = { dist = \"uniform\", low = 1.8, high = 4.6 }",
        );
    let file = dir.path().join("escape.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("e");
    run_campaign(&file, &out, &[]);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!html.contains("<script>alert"), "unescaped campaign text in the report");
    assert!(html.contains("&lt;script&gt;alert("), "escaped description missing");
    assert!(
        html.contains(" runs, driven by mass (kg)"),
        "the drivers of divergence must be named"
    );
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.exists());
    let Some(chromium) = chromium else {
        assert!(
            std::env::var("QUADMC_REQUIRE_CHROMIUM").is_err(),
            "QUADMC_REQUIRE_CHROMIUM is set but chromium is not installed"
        );
        eprintln!("chromium not installed: skipping the browser rendering check");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    run_campaign(
        &smoke(),
        &out,
        &["--set", "campaign.samples=16", "--set", "campaign.chunk_size=8"],
    );
    let url = format!("file://{}", out.join("index.html").display());
    let profile = dir.path().join("profile");
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ];
    // A browser starting on a loaded machine now and then exits with an empty document: up to
    // three tries, and what it said on stderr if none gives one.
    let mut dom = String::new();
    let mut said = String::new();
    for _ in 0..3 {
        let o = std::process::Command::new(&chromium)
            .args(flags)
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(["--dump-dom", &url])
            .output()
            .unwrap();
        dom = String::from_utf8_lossy(&o.stdout).into_owned();
        said = String::from_utf8_lossy(&o.stderr).into_owned();
        if dom.contains("</html>") {
            break;
        }
    }
    assert!(dom.contains("</html>"), "chromium gave no document; it said:\n{said}");
    for text in [
        "quadmc campaign report: smoke",
        "Paired comparisons against",
        "Worst samples",
        "quadmc rerun",
        "data:image/png;base64,",
    ] {
        assert!(dom.contains(text), "rendered DOM lacks {text:?}");
    }
    let shot = dir.path().join("shot.png");
    let status = std::process::Command::new(&chromium)
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.display()))
        .args([
            "--window-size=1400,2000",
            &format!("--screenshot={}", shot.display()),
            &url,
        ])
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let png = std::fs::read(&shot).unwrap();
    assert!(
        png.len() > 20_000 && &png[1..4] == b"PNG",
        "screenshot of {} bytes",
        png.len()
    );
}
