//! A campaign in turbulent wind with noisy sensors through the binary: the same bits for any
//! thread count and kernel, shard split and resume; `rerun` reproduces a row; the sampled values
//! are columns; the time series carry the wind and the measured signals; bad environment input
//! exits 2 naming the field.

use std::path::Path;

use crate::support::{assert_rerun_reproduces, frame, quadmc, repo, run_campaign};
use predicates::prelude::*;

/// The bundled campaign with three of its controllers: the LQR, the unmodified MRAC and the
/// normalised one.
pub(crate) fn three_controllers(text: &str) -> String {
    let cut = text
        .find("[[controller]]\nname = \"open_loop_ref\"")
        .expect("the bundled controllers");
    let normalised = text
        .find("[[controller]]\nname = \"normalised\"")
        .expect("the normalised MRAC");
    format!("{}{}", &text[..cut], &text[normalised..])
}

/// That campaign, 16 samples in chunks of 4, written into `dir`.
fn campaign_file(dir: &Path) -> std::path::PathBuf {
    let text = three_controllers(&std::fs::read_to_string(repo("campaigns/wind_and_sensing.toml")).unwrap())
        .replace("samples = 300", "samples = 16")
        .replace("chunk_size = 50", "chunk_size = 4");
    let file = dir.join("wind_and_sensing.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn small(campaign: &Path, out: &Path, extra: &[&str]) {
    run_campaign(campaign, out, extra);
}

#[test]
fn a_turbulent_noisy_campaign_is_bit_identical_across_threads_kernels_shards_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let campaign = campaign_file(dir.path());
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    small(&campaign, &one, &["--threads", "1", "--kernel", "scalar"]);
    small(&campaign, &two, &["--threads", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("samples.parquet")).unwrap();
    assert!(
        bytes(&one) == bytes(&two),
        "samples.parquet differs between 1 thread scalar and 2 threads batched"
    );
    let whole = frame(&one.join("samples.parquet"));
    // The sampled environment is recorded; parts the campaign does not use are not.
    for column in [
        "wind_speed_m_s",
        "wind_from_deg",
        "turbulence_w20_m_s",
        "sensing_rates_bias_p_deg_s",
        "sensing_attitude_noise_deg",
    ] {
        assert!(whole.column(column).is_ok(), "no column {column}");
    }
    assert!(whole.column("gust_amplitude_m_s").is_err() && whole.column("sensing_velocity_noise_m_s").is_err());
    let w20 = whole.column("turbulence_w20_m_s").unwrap().f64().unwrap().clone();
    assert!(w20.iter().flatten().all(|v| [7.72, 15.43, 23.15].contains(&v)));

    // Two shards, the second first, merge into the unsharded run.
    let mut shards = Vec::new();
    for k in [1, 0] {
        let out = dir.path().join(format!("shard{k}"));
        small(&campaign, &out, &["--shard", &format!("{k}/2"), "--threads", "1"]);
        shards.push(out);
    }
    let merged = dir.path().join("merged");
    quadmc()
        .args(["merge", "--out", merged.to_str().unwrap(), "--quiet"])
        .args(shards.iter().map(|d| d.to_str().unwrap()))
        .assert()
        .success();
    assert!(
        whole.equals_missing(&frame(&merged.join("samples.parquet"))),
        "merged differs"
    );

    // A run that lost a chunk resumes to the same samples.
    let chunk = one.join("chunks/samples/chunk-000001.parquet");
    assert!(chunk.exists());
    std::fs::remove_file(&chunk).unwrap();
    small(&campaign, &one, &["--resume", "--threads", "2"]);
    assert!(
        whole.equals_missing(&frame(&one.join("samples.parquet"))),
        "resumed differs"
    );
}

#[test]
fn rerun_reproduces_a_noisy_turbulent_row_and_records_the_wind_and_the_measurements() {
    let dir = tempfile::tempdir().unwrap();
    let campaign = campaign_file(dir.path());
    let out = dir.path().join("c");
    small(&campaign, &out, &["--threads", "2"]);
    let rerun = dir.path().join("rerun");
    assert_eq!(assert_rerun_reproduces(&campaign, &out, 5, &rerun), 3);
    // The time series: the wind beside the state, each measured signal beside the true one.
    let ts = frame(&rerun.join("timeseries.parquet"));
    let col = |name: &str| ts.column(name).unwrap().f64().unwrap().clone();
    let wind: Vec<f64> = col("wind_n_m_s").iter().flatten().collect();
    assert!(wind.iter().any(|w| *w != wind[0]), "the turbulence moves the wind");
    let (p, p_meas) = (col("p_deg_s"), col("p_meas_deg_s"));
    let diff: Vec<f64> = p
        .iter()
        .zip(p_meas.iter())
        .map(|(a, b)| b.unwrap() - a.unwrap())
        .collect();
    let mean = diff.iter().sum::<f64>() / diff.len() as f64;
    let sd = (diff.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (diff.len() - 1) as f64).sqrt();
    // 0.25 deg/s of noise on a bias within +-0.3 deg/s.
    assert!(
        mean.abs() <= 0.3 + 0.05 && (sd - 0.25).abs() < 0.05,
        "gyro error mean {mean}, sd {sd}"
    );
    for name in ["z_meas_m", "phi_meas_deg", "f_z_meas_m_s2", "f_z_m_s2", "wind_d_m_s"] {
        assert!(ts.column(name).is_ok(), "no column {name}");
    }
}

#[test]
fn bad_environment_input_exits_2_naming_the_field() {
    let campaign = repo("campaigns/wind_and_sensing.toml");
    for (set, field) in [
        ("scenario.sensing.rates.rate_hz=300.0", "scenario.sensing.rates.rate_hz"),
        (
            "scenario.sensing.attitude.delay_steps=300",
            "scenario.sensing.attitude.delay_steps",
        ),
        ("scenario.gust.rise_time=0.0", "scenario.gust.rise_time"),
        ("scenario.turbulence.altitude=400.0", "scenario.turbulence.altitude"),
        ("scenario.turbulence.sigma_u=1.0", "scenario.turbulence.sigma_u"),
    ] {
        quadmc()
            .args(["run", campaign.to_str().unwrap(), "--set", set, "--out"])
            .arg(tempfile::tempdir().unwrap().path().join("x"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(field));
    }
    // Turbulence in calm air has nothing to carry it past the vehicle.
    let text = std::fs::read_to_string(&campaign).unwrap().replace(
        "speed = { dist = \"uniform\", low = 2.0, high = 8.0 }",
        "speed = { dist = \"uniform\", low = 0.0, high = 8.0 }",
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("calm.toml");
    std::fs::write(&file, text).unwrap();
    quadmc()
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(dir.path().join("x"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("scenario.turbulence.airspeed"));
    // A misspelt key under [uncertainty.wind] names its path.
    let text = std::fs::read_to_string(&campaign)
        .unwrap()
        .replace("\nfrom = { dist", "\nform = { dist");
    std::fs::write(&file, text).unwrap();
    quadmc()
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(dir.path().join("y"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("uncertainty.wind.form"));
}
