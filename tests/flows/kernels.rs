//! The batched kernel (one sample per SIMD lane) against the scalar kernel: every sample's
//! metrics, outcome, divergence time and envelope bins are the same bits, whatever lane or batch
//! the sample lands in and whichever instruction set runs (the portable fallback, AVX2,
//! AVX-512, as the CPU has them), for the LQR and every adaptive law, diverging runs included.

use crate::support::bundled_text;
use quadmc::campaign::Campaign;
use quadmc::runner::{SampleResult, fly_samples};
use quadmc::simulation::kernel::{self, Kernel, KernelChoice};

/// Every f64 of a sample's results, as bits (Debug prints each f64 exactly; NaN as `NaN`).
fn bits(results: &[SampleResult]) -> Vec<String> {
    results.iter().map(|r| format!("{r:?}")).collect()
}

fn diverged(results: &[SampleResult]) -> usize {
    results
        .iter()
        .flat_map(|r| &r.flights)
        .filter(|f| f.result.outcome.is_diverged())
        .count()
}

/// Flies `range` of `campaign` with every kernel this CPU has and compares each with the scalar
/// kernel; returns the scalar results.
fn same_bits_on_every_kernel(campaign: &Campaign, range: std::ops::Range<u64>) -> Vec<SampleResult> {
    let reference = fly_samples(campaign, range.clone(), Kernel::Scalar, &|| {});
    let expected = bits(&reference);
    let available = Kernel::available();
    // Which vector kernels this machine compares is said, never silently narrowed; a machine
    // meant to cover a kernel sets QUADMC_REQUIRE_KERNELS (e.g. `batched-avx512`).
    let missing: Vec<&str> = Kernel::compiled()
        .into_iter()
        .filter(|k| !available.contains(k))
        .map(Kernel::name)
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "this CPU cannot run {}: not compared with the scalar kernel here",
            missing.join(", ")
        );
    }
    if let Ok(required) = std::env::var("QUADMC_REQUIRE_KERNELS") {
        for name in required.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            assert!(
                !missing.contains(&name),
                "QUADMC_REQUIRE_KERNELS names {name}, which this CPU cannot run"
            );
        }
    }
    for kernel in available.into_iter().skip(1) {
        let got = bits(&fly_samples(campaign, range.clone(), kernel, &|| {}));
        for (i, (e, g)) in expected.iter().zip(&got).enumerate() {
            assert_eq!(
                e,
                g,
                "{}: sample {} differs from the scalar kernel",
                kernel.name(),
                range.start + i as u64
            );
        }
    }
    assert_eq!(
        kernel::fallbacks(),
        0,
        "a batch panicked and was flown by the scalar kernel"
    );
    reference
}

/// The default campaign: LQR, MRAC at Gamma = 0.1 and the paper's Gamma = 500, which diverges
/// in most samples, so lanes are refilled mid-batch; 150 samples span two batches and a part.
#[test]
fn default_campaign_with_diverging_runs_gives_the_scalar_bits() {
    let c = Campaign::parse(&bundled_text("payload_robustness"), "payload_robustness.toml").unwrap();
    let r = same_bits_on_every_kernel(&c, 0..150);
    let d = diverged(&r);
    assert!(
        d > 50 && d < 300,
        "{d} diverged runs: the test must mix diverging and completed runs"
    );
}

/// Motor faults at sampled times (per-lane events) under LQR and MRAC; a range that starts
/// mid-campaign puts samples into other lanes than a run from 0 does.
#[test]
fn motor_faults_give_the_scalar_bits_in_any_lane() {
    let c = Campaign::parse(&bundled_text("motor_faults"), "motor_faults.toml").unwrap();
    let whole = bits(&same_bits_on_every_kernel(&c, 0..72));
    let shifted = bits(&fly_samples(&c, 5..72, Kernel::best(), &|| {}));
    assert_eq!(whole[5..], shifted[..]);
}

/// Every robust adaptive law (projection, sigma, e-modification, dead zone, normalisation,
/// hedging under saturation, the open-loop reference model) at five gains, and a dense regressor.
#[test]
fn every_adaptive_law_gives_the_scalar_bits() {
    let text = bundled_text("adaptive_law_study").replace("samples = 500", "samples = 500\n")
        + "\n[[controller]]\nname = \"dense\"\ntype = \"mrac\"\nregressor = \"dense\"\ngamma = 10.0\nprojection = { theta_max = 3.0 }\n";
    let c = Campaign::parse(&text, "adaptive_law_study.toml").unwrap();
    let r = same_bits_on_every_kernel(&c, 0..2);
    assert!(diverged(&r) > 0);
}

/// Wind (steady, a sampled gust, Dryden turbulence) and noisy, biased, held and delayed sensors:
/// each lane draws from its own sample's streams, so every sample's bits equal the scalar
/// kernel's in whatever lane it lands, and a range started mid-campaign changes nothing.
#[test]
fn wind_and_sensing_give_the_scalar_bits_in_any_lane() {
    let text = crate::flows::environment::three_controllers(&bundled_text("wind_and_sensing"))
        + "\n[uncertainty.gust]\namplitude = { dist = \"uniform\", low = 0.0, high = 4.0 }\nonset = { dist = \"uniform\", low = 2.0, high = 12.0 }\nfrom = { dist = \"uniform\", low = 0.0, high = 360.0 }\n";
    let overrides: Vec<(String, toml::Value)> = [
        ("campaign.samples", toml::Value::Integer(12)),
        ("scenario.sensing.velocity.noise", toml::Value::Float(0.1)),
        ("scenario.sensing.velocity.delay_steps", toml::Value::Integer(5)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let c = Campaign::parse_with_overrides(&text, "wind_and_sensing.toml", &overrides).unwrap();
    assert!(c.scenario().parts.any_wind() && c.scenario().parts.any_sensing());
    let whole = bits(&same_bits_on_every_kernel(&c, 0..12));
    let shifted = bits(&fly_samples(&c, 3..12, Kernel::best(), &|| {}));
    assert_eq!(whole[3..], shifted[..]);
}

/// The dispatch picks AVX2 where the CPU has it and falls back to the scalar kernel elsewhere;
/// the portable 4-lane kernel (the batched code without vector instructions) is compared above
/// with the others on every CPU.
#[test]
fn dispatch_picks_avx512_then_avx2_or_falls_back_to_scalar() {
    let best = Kernel::select(KernelChoice::Batched).unwrap();
    assert!(Kernel::available().contains(&best));
    assert_eq!(Kernel::select(KernelChoice::Scalar), Ok(Kernel::Scalar));
    let avx2 = std::is_x86_feature_detected!("avx2");
    let avx512 = avx2 && std::is_x86_feature_detected!("avx512f");
    let expected = match (avx512, avx2) {
        (true, _) => "batched-avx512",
        (false, true) => "batched-avx2",
        _ => "scalar",
    };
    assert_eq!(best.name(), expected);
    assert!(Kernel::available().contains(&Kernel::Portable4));
    // Each vector kernel by name, where the CPU has it; an error naming what it runs where not.
    for (choice, has) in [(KernelChoice::Avx2, avx2), (KernelChoice::Avx512, avx512)] {
        match Kernel::select(choice) {
            Ok(k) => assert!(has && k.lanes() > 1, "{k:?}"),
            Err(e) => assert!(!has && e.contains("this CPU cannot run") && e.contains("scalar"), "{e}"),
        }
    }
}
