//! The sequential mode's error rates, by simulation (pure statistics, no flights, fixed seeds):
//! a run that looks after every chunk and stops at the first decided verdict, with the truth
//! exactly at the check's bound, must end Pass or Fail with probability at most 1 − confidence
//! (each wrong verdict within three standard errors of the simulation). The fixed-sample bounds
//! under the same looks must err more than they say, so the repeated-looks bug cannot come back.
//! `cargo test --release --test main sequential -- --nocapture` prints the tables of docs/checks.md.
//!
//! Every check is judged on the count of one outcome among the runs so far: a rate on its
//! events, a quantile on the runs at or below the bound (the order statistic X_(u) is at most the
//! bound exactly when u runs are), a fraction better on the better pairs. So the simulation draws
//! counts chunk by chunk (binomial), and the verdict at each look comes from the check's own
//! bounds ([`bounds::proportion`], [`bounds::quantile`]) through thresholds on that count,
//! computed once per look. The McNemar check has two counts and is judged directly.

use quadmc::checks::bounds::{self, Looks};
use quadmc::checks::result::{Verdict, at_least, at_most};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Binomial, Distribution};
use rayon::prelude::*;

/// When a run looks: after every chunk of `chunk` samples, up to `cap`.
#[derive(Clone, Copy)]
struct Schedule {
    name: &'static str,
    chunk: u64,
    cap: u64,
}

/// The smoke campaign's (chunks of 16, `--max-samples` 1 024) and motor_faults' (125, 16 000).
const SCHEDULES: [Schedule; 2] = [
    Schedule {
        name: "smoke (16 to 1 024)",
        chunk: 16,
        cap: 1024,
    },
    Schedule {
        name: "motor_faults (125 to 16 000)",
        chunk: 125,
        cap: 16_000,
    },
];

/// A check judged on one count: its verdict for `k` counted outcomes of `n`.
#[derive(Clone, Copy)]
enum CountCheck {
    /// kind = "rate", metric = "divergence_rate", max = bound: k diverged runs.
    Rate { bound: f64 },
    /// kind = "quantile", q, max: k runs at or below max (the others above it, e.g. diverged).
    Quantile { q: f64 },
    /// kind = "paired", test = "fraction_better", min = bound: k better pairs.
    FractionBetter { bound: f64 },
}

impl CountCheck {
    fn name(self) -> String {
        match self {
            CountCheck::Rate { bound } => format!("rate <= {bound}"),
            CountCheck::Quantile { q } => format!("p{} <= max", q * 100.0),
            CountCheck::FractionBetter { bound } => format!("fraction better >= {bound}"),
        }
    }

    /// The probability of the counted outcome that puts the truth exactly on the bound.
    fn at_bound(self) -> f64 {
        match self {
            CountCheck::Rate { bound } | CountCheck::FractionBetter { bound } => bound,
            CountCheck::Quantile { q } => q,
        }
    }

    fn verdict(self, k: u64, n: u64, conf: f64, looks: Looks) -> Verdict {
        match self {
            CountCheck::Rate { bound } => {
                let (lo, hi, _) = bounds::proportion(k, n, conf, looks, bound);
                at_most(lo, hi, bound)
            }
            CountCheck::FractionBetter { bound } => {
                let (lo, hi, _) = bounds::proportion(k, n, conf, looks, bound);
                at_least(lo, hi, bound)
            }
            CountCheck::Quantile { q } => {
                // k runs at 0 (at or below max = 0.5), the rest diverged (+inf).
                let max = 0.5;
                let mut v = vec![0.0; k as usize];
                v.resize(n as usize, f64::INFINITY);
                let (lo, hi, _) = bounds::quantile(&v, q, conf, looks);
                at_most(lo, hi, max)
            }
        }
    }

    /// Whether the check passes at many counts (a quantile, a fraction better) or few (a rate).
    fn passes_high(self) -> bool {
        !matches!(self, CountCheck::Rate { .. })
    }

    /// For each look, the verdict of every count. Each verdict is monotone in the count (the
    /// pass counts are a run at one end, the fail counts at the other), so two bisections find
    /// them; at the first looks (n <= 256) every count is judged too and must agree.
    fn thresholds(self, s: Schedule, conf: f64, looks: Looks) -> Vec<Thresholds> {
        looks_of(s)
            .map(|n| {
                let v = |k| self.verdict(k, n, conf, looks);
                // The first count in 0..=n+1 where `pred` turns true (it is false, then true).
                let first = |pred: &dyn Fn(u64) -> bool| {
                    let (mut a, mut b) = (0, n + 1);
                    while a < b {
                        let mid = (a + b) / 2;
                        if pred(mid) { b = mid } else { a = mid + 1 }
                    }
                    a
                };
                let verdicts: Vec<Verdict> = if self.passes_high() {
                    let pass_from = first(&|k| v(k) == Verdict::Pass);
                    let fail_to = first(&|k| v(k) != Verdict::Fail);
                    (0..=n)
                        .map(|k| match k {
                            _ if k >= pass_from => Verdict::Pass,
                            _ if k < fail_to => Verdict::Fail,
                            _ => Verdict::Inconclusive,
                        })
                        .collect()
                } else {
                    let pass_to = first(&|k| v(k) != Verdict::Pass);
                    let fail_from = first(&|k| v(k) == Verdict::Fail);
                    (0..=n)
                        .map(|k| match k {
                            _ if k < pass_to => Verdict::Pass,
                            _ if k >= fail_from => Verdict::Fail,
                            _ => Verdict::Inconclusive,
                        })
                        .collect()
                };
                if n <= 256 {
                    let all: Vec<Verdict> = (0..=n).map(v).collect();
                    assert_eq!(
                        all,
                        verdicts,
                        "{} at n = {n}: verdicts not monotone in the count",
                        self.name()
                    );
                }
                Thresholds { n, verdicts }
            })
            .collect()
    }
}

/// The verdict of every count at one look.
struct Thresholds {
    n: u64,
    verdicts: Vec<Verdict>,
}

fn looks_of(s: Schedule) -> impl Iterator<Item = u64> {
    (1..=s.cap / s.chunk).map(move |i| i * s.chunk)
}

/// What the runs ended with: wrong passes, wrong fails (both wrong with the truth on the bound),
/// inconclusive at the cap, and the mean sample count at stopping.
#[derive(Debug, Clone, Copy, Default)]
struct Outcomes {
    runs: u64,
    pass: u64,
    fail: u64,
    samples: f64,
}

impl Outcomes {
    fn rate(&self, k: u64) -> f64 {
        k as f64 / self.runs as f64
    }

    /// Three standard errors of an estimated probability of `alpha`.
    fn three_se(&self, alpha: f64) -> f64 {
        3.0 * (alpha * (1.0 - alpha) / self.runs as f64).sqrt()
    }
}

/// Runs of a count check with the counted outcome at probability `p`, each stopping at its first
/// decided look.
fn simulate(check: CountCheck, s: Schedule, conf: f64, looks: Looks, p: f64, runs: u64, seed: u64) -> Outcomes {
    let thresholds = check.thresholds(s, conf, looks);
    let per_chunk = Binomial::new(s.chunk, p).unwrap();
    let ends: Vec<(Verdict, u64)> = (0..runs)
        .into_par_iter()
        .map(|run| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut k = 0;
            for t in &thresholds {
                k += per_chunk.sample(&mut rng);
                let v = t.verdicts[k as usize];
                if v != Verdict::Inconclusive {
                    return (v, t.n);
                }
            }
            (Verdict::Inconclusive, s.cap)
        })
        .collect();
    tally(&ends)
}

fn tally(ends: &[(Verdict, u64)]) -> Outcomes {
    let count = |v| ends.iter().filter(|e| e.0 == v).count() as u64;
    Outcomes {
        runs: ends.len() as u64,
        pass: count(Verdict::Pass),
        fail: count(Verdict::Fail),
        samples: ends.iter().map(|e| e.1 as f64).sum::<f64>() / ends.len() as f64,
    }
}

/// McNemar on divergence, `max` = 0.02: only the baseline diverges in 1% of pairs, only the
/// controller in 3%, so the difference is exactly on the bound.
fn simulate_mcnemar(s: Schedule, conf: f64, looks: Looks, runs: u64, seed: u64) -> Outcomes {
    let (only_base, only_ctrl, max) = (0.01, 0.03, 0.02);
    // A chunk's (only baseline, only controller) counts: multinomial, as two binomials.
    let draw = |rng: &mut ChaCha8Rng| {
        let b = Binomial::new(s.chunk, only_base).unwrap().sample(rng);
        let c = Binomial::new(s.chunk - b, only_ctrl / (1.0 - only_base))
            .unwrap()
            .sample(rng);
        (b, c)
    };
    let ends: Vec<(Verdict, u64)> = (0..runs)
        .into_par_iter()
        .map(|run| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let (mut b, mut c) = (0, 0);
            for n in looks_of(s) {
                let (db, dc) = draw(&mut rng);
                (b, c) = (b + db, c + dc);
                let (lo, hi, _) = bounds::rate_difference(c, b, n, conf, looks);
                let v = at_most(lo, hi, max);
                if v != Verdict::Inconclusive {
                    return (v, n);
                }
            }
            (Verdict::Inconclusive, s.cap)
        })
        .collect();
    tally(&ends)
}

const CHECKS: [CountCheck; 3] = [
    CountCheck::Rate { bound: 0.1 },
    CountCheck::Quantile { q: 0.95 },
    CountCheck::FractionBetter { bound: 0.5 },
];

const RUNS: u64 = 5_000;

#[test]
fn with_the_truth_on_the_bound_the_sequential_mode_errs_at_most_as_often_as_it_says() {
    println!(
        "| check | confidence | schedule | sequential: pass / fail | fixed-sample bounds at every look: pass / fail |"
    );
    println!("|---|---|---|---|---|");
    let mut seed = 20_261_216;
    for conf in [0.95, 0.99] {
        let alpha = 1.0 - conf;
        for s in SCHEDULES {
            for check in CHECKS {
                seed += 1;
                let p = check.at_bound();
                let cs = simulate(check, s, conf, Looks::Sequential, p, RUNS, seed);
                let fixed = simulate(check, s, conf, Looks::Single, p, RUNS, seed);
                println!(
                    "| {} | {conf} | {} | {:.2}% / {:.2}% | {:.1}% / {:.1}% |",
                    check.name(),
                    s.name,
                    100.0 * cs.rate(cs.pass),
                    100.0 * cs.rate(cs.fail),
                    100.0 * fixed.rate(fixed.pass),
                    100.0 * fixed.rate(fixed.fail)
                );
                let limit = alpha + cs.three_se(alpha);
                for (what, k) in [("pass", cs.pass), ("fail", cs.fail), ("either", cs.pass + cs.fail)] {
                    assert!(
                        cs.rate(k) <= limit,
                        "{} at {conf}, {}: sequential wrong {what} {:.4} > {limit:.4}",
                        check.name(),
                        s.name,
                        cs.rate(k)
                    );
                }
                // The repeated-looks bug: fixed-sample bounds at every look err beyond their level.
                let limit = alpha + fixed.three_se(alpha);
                assert!(
                    fixed.rate(fixed.pass) > limit && fixed.rate(fixed.fail) > limit,
                    "{} at {conf}, {}: fixed-sample bounds under repeated looks erred only {:.4} / {:.4}",
                    check.name(),
                    s.name,
                    fixed.rate(fixed.pass),
                    fixed.rate(fixed.fail)
                );
            }
            seed += 1;
            let runs = RUNS / 5;
            let m = simulate_mcnemar(s, conf, Looks::Sequential, runs, seed);
            println!(
                "| McNemar difference <= 0.02 | {conf} | {} | {:.2}% / {:.2}% | |",
                s.name,
                100.0 * m.rate(m.pass),
                100.0 * m.rate(m.fail)
            );
            let limit = alpha + m.three_se(alpha);
            assert!(m.rate(m.pass + m.fail) <= limit, "McNemar at {conf}, {}: {m:?}", s.name);
        }
    }
}

#[test]
fn one_look_at_the_bound_errs_as_the_exact_bounds_say() {
    // The fixed-size mode keeps its exact bounds: one look at the cap errs at most alpha per side.
    println!("| check | confidence | one look at | pass / fail |");
    println!("|---|---|---|---|");
    for conf in [0.95, 0.99] {
        for cap in [1024, 16_000] {
            for check in CHECKS {
                let s = Schedule {
                    name: "one look",
                    chunk: cap,
                    cap,
                };
                let o = simulate(check, s, conf, Looks::Single, check.at_bound(), RUNS, 7 + cap);
                println!(
                    "| {} | {conf} | {cap} | {:.2}% / {:.2}% |",
                    check.name(),
                    100.0 * o.rate(o.pass),
                    100.0 * o.rate(o.fail)
                );
                for k in [o.pass, o.fail] {
                    let alpha = 1.0 - conf;
                    assert!(o.rate(k) <= alpha + o.three_se(alpha), "{}: {o:?}", check.name());
                }
            }
        }
    }
}

#[test]
fn with_the_truth_clearly_on_one_side_the_sequential_mode_stops_early() {
    // Truth well inside (pass) or well outside (fail): the run decides, rightly, long before the
    // cap. Printed for docs/checks.md; asserted: almost always right, on average before the cap.
    println!(
        "| check | truth | schedule | right verdict | mean samples at stop (sequential) | samples one look needs at 95% power |"
    );
    println!("|---|---|---|---|---|---|");
    let conf = 0.95;
    let cases = [
        (CountCheck::Rate { bound: 0.1 }, 0.05, Verdict::Pass),
        (CountCheck::Rate { bound: 0.1 }, 0.2, Verdict::Fail),
        (CountCheck::Rate { bound: 0.01 }, 0.0, Verdict::Pass),
        (CountCheck::Quantile { q: 0.95 }, 0.99, Verdict::Pass),
        (CountCheck::Quantile { q: 0.95 }, 0.9, Verdict::Fail),
        (CountCheck::FractionBetter { bound: 0.5 }, 0.7, Verdict::Pass),
        (CountCheck::FractionBetter { bound: 0.5 }, 0.3, Verdict::Fail),
    ];
    let s = SCHEDULES[1];
    for (i, (check, p, right)) in cases.into_iter().enumerate() {
        let o = simulate(check, s, conf, Looks::Sequential, p, 2_000, 99 + i as u64);
        let wrong = match right {
            Verdict::Pass => o.fail,
            _ => o.pass,
        };
        let right_share = 1.0 - o.rate(wrong) - o.rate(o.runs - o.pass - o.fail);
        let single = one_look_samples(check, p, right, conf);
        println!(
            "| {} | {p} | {} | {:.1}% | {:.0} | {} |",
            check.name(),
            s.name,
            100.0 * right_share,
            o.samples,
            single.map_or("-".into(), |n| n.to_string())
        );
        assert!(right_share > 0.99, "{}: {o:?}", check.name());
        assert!(o.samples < s.cap as f64 / 4.0, "{}: {o:?}", check.name());
    }
}

/// The fewest samples, in multiples of 125, at which one look with the exact bounds reaches the
/// right verdict with probability 0.95 (for comparison with the sequential mode's mean).
fn one_look_samples(check: CountCheck, p: f64, right: Verdict, conf: f64) -> Option<u64> {
    (1..=128u64).map(|i| i * 125).find(|&n| {
        // P(verdict = right) summed over the binomial count.
        let pmf = |k: u64| {
            quadmc::stats::binomial_cdf(k, n, p)
                - if k == 0 {
                    0.0
                } else {
                    quadmc::stats::binomial_cdf(k - 1, n, p)
                }
        };
        let power: f64 = (0..=n)
            .filter(|&k| check.verdict(k, n, conf, Looks::Single) == right)
            .map(pmf)
            .sum();
        power >= 0.95
    })
}

#[test]
fn confidence_sequence_ends_agree_with_an_independent_scipy_implementation() {
    // tests/reference/confseq_reference.py: SciPy's betaln and brentq on the same martingale.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/confseq_reference.json"
    ))
    .unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = reference["intervals"].as_array().unwrap();
    assert!(cases.len() >= 100);
    let mut worst = 0.0f64;
    for case in cases {
        let f = |k: &str| case[k].as_f64().unwrap();
        let u = |k: &str| case[k].as_u64().unwrap();
        let m = quadmc::stats::confseq::BetaMixture { a: f("a"), b: f("b") };
        let (lo, hi) = m.interval(u("s"), u("n"), f("alpha"));
        for (got, want) in [(lo, f("lower")), (hi, f("upper"))] {
            let err = (got - want).abs() / want.abs().max(1e-300);
            let err = if want == 0.0 { got.abs() } else { err };
            worst = worst.max(err);
            assert!(err <= 1e-9, "{case}: {got} against {want}");
        }
    }
    for case in reference["quantile_orders"].as_array().unwrap() {
        let (n, q, conf) = (
            case["n"].as_u64().unwrap(),
            case["q"].as_f64().unwrap(),
            case["conf"].as_f64().unwrap(),
        );
        let m = quadmc::stats::confseq::BetaMixture::centred(q);
        assert_eq!(
            m.quantile_upper_order(n, q, conf),
            case["upper_order"].as_u64(),
            "{case}"
        );
        assert_eq!(
            m.quantile_lower_order(n, q, conf),
            case["lower_order"].as_u64(),
            "{case}"
        );
    }
    println!("largest relative difference from SciPy: {worst:.1e}");
}
