//! Subset simulation (src/stats/subset.rs) on limit states whose failure probability is known
//! exactly, without flights: the linear limit state g(u) = beta - sum(u) / sqrt(d) in d standard
//! normal dimensions fails with probability Phi(-beta) whatever d.

use quadmc::stats::normal_cdf;
use quadmc::stats::subset::{SubsetSettings, subset_simulation};

fn linear(beta: f64, d: usize) -> impl Fn(&[f64]) -> f64 + Sync {
    move |u: &[f64]| beta - u.iter().sum::<f64>() / (d as f64).sqrt()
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
