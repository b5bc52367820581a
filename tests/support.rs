//! What the test files share: the binary under test, paths in the repository and its bundled
//! campaigns, and a campaign run into a folder through the binary.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// The `quadmc` binary this build made.
pub fn quadmc() -> Command {
    Command::cargo_bin("quadmc").unwrap()
}

/// A path in the repository.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The path of a bundled campaign (`campaigns/<file>`), as a string for argument lists.
pub fn bundled(file: &str) -> String {
    repo("campaigns").join(file).to_str().unwrap().to_string()
}

/// The text of a bundled campaign (`campaigns/<name>.toml`).
pub fn bundled_text(name: &str) -> String {
    std::fs::read_to_string(repo("campaigns").join(format!("{name}.toml"))).unwrap()
}

/// The smoke campaign (64 samples, two controllers, six checks): the suite's workhorse.
pub fn smoke() -> PathBuf {
    repo("campaigns/smoke.toml")
}

/// A Parquet file as a frame: runs are compared with `equals_missing`.
pub fn frame(path: &Path) -> polars::prelude::DataFrame {
    quadmc::results::parquet::read(path).unwrap()
}

/// `quadmc run <campaign> --out <out> --quiet <extra...>`, asserted to exit 0.
pub fn run_campaign(campaign: &Path, out: &Path, extra: &[&str]) {
    quadmc()
        .arg("run")
        .arg(campaign)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .assert()
        .success();
}

/// `quadmc rerun <campaign> --sample <n>` into `rerun`, asserted to give the rows of sample `n`
/// in the campaign's `samples.parquet` (folder `out`) bit for bit: every metric and `bounded`.
/// Returns the number of rows (one per controller).
pub fn assert_rerun_reproduces(campaign: &Path, out: &Path, n: u64, rerun: &Path) -> usize {
    use polars::prelude::*;
    quadmc()
        .arg("rerun")
        .arg(campaign)
        .args(["--sample", &n.to_string(), "--no-plots", "--quiet", "--out"])
        .arg(rerun)
        .assert()
        .success();
    let samples = frame(&out.join("samples.parquet"));
    let metrics = frame(&rerun.join("metrics.parquet"));
    let mask = samples
        .column("sample")
        .unwrap()
        .as_materialized_series()
        .equal(n)
        .unwrap();
    let rows = samples.filter(&mask).unwrap();
    assert_eq!(rows.height(), metrics.height(), "rows of sample {n}");
    let columns = quadmc::simulation::metrics::METRICS.iter().map(|d| d.column);
    for name in columns.chain(["bounded"]) {
        let a = rows.column(name).unwrap().as_materialized_series();
        let b = metrics.column(name).unwrap().as_materialized_series();
        if name == "bounded" {
            assert!(a.equals_missing(b), "{name}");
            continue;
        }
        for (x, y) in a.f64().unwrap().iter().zip(b.f64().unwrap().iter()) {
            let (x, y) = (x.unwrap_or(f64::NAN), y.unwrap_or(f64::NAN));
            assert!(
                x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                "{name}: {x} vs {y}"
            );
        }
    }
    rows.height()
}

/// One completed run's columns that its margin is computed from (docs/analysis.md).
pub struct MarginColumns {
    /// tilt, altitude error, rate, theta_hat (`*_use_max`).
    pub limit_use: [f64; 4],
    pub final_window_error: f64,
    pub saturation_fraction: f64,
    /// Each threshold's metric value and threshold.
    pub thresholds: Vec<(f64, f64)>,
}

/// The margin of a completed run recomputed from its columns and the campaign, as docs/analysis.md
/// defines it: each graded limit's use beyond the command's own (Θ̂ on a log scale), the
/// final-window term, the thresholds; the smallest term when one is <= 0, else the product that
/// starts from 1 - w x saturation and multiplies the terms in the documented order.
pub fn documented_margin(c: &quadmc::campaign::Campaign, m: &MarginColumns) -> f64 {
    let s = c.scenario();
    let r = c.requirement();
    let tilt_cmd = s
        .commands
        .iter()
        .map(|k| k.y_c[1].abs().max(k.y_c[2].abs()))
        .fold(0.0, f64::max);
    let mut z = 0.0;
    let mut step: f64 = 0.0;
    for k in &s.commands {
        step = step.max((k.y_c[0] - z).abs());
        z = k.y_c[0];
    }
    let need = [tilt_cmd / s.limits.max_tilt_rad, step / s.limits.max_altitude_error_m];
    let beyond = |used: f64, need: f64| 1.0 - (used - need).max(0.0) / (1.0 - need);
    let theta_max = s.limits.max_theta_hat_norm;
    let all = [
        beyond(m.limit_use[0], need[0]),
        beyond(m.limit_use[1], need[1]),
        1.0 - m.limit_use[2],
        1.0 - (m.limit_use[3] * theta_max).ln_1p() / theta_max.ln_1p(),
    ];
    let mut terms: Vec<f64> = quadmc::simulation::metrics::Limit::ALL
        .iter()
        .zip(all)
        .filter(|(l, _)| r.limits.contains(l))
        .map(|(_, t)| t)
        .collect();
    if r.bounded {
        terms.push(1.0 - m.final_window_error / s.boundedness.bound);
    }
    terms.extend(
        m.thresholds
            .iter()
            .map(|(v, max)| 1.0 - v / max)
            .filter(|t| !t.is_nan()),
    );
    let worst = terms.iter().copied().fold(f64::INFINITY, f64::min);
    if worst <= 0.0 {
        worst
    } else {
        terms
            .iter()
            .fold(1.0 - r.saturation * m.saturation_fraction, |p, t| p * t)
    }
}
