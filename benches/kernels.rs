//! The scalar kernel against the batched one (one sample per SIMD lane) on the same samples, in
//! one run: simulations per second (one simulation = one sample under one controller) for the
//! default campaign's LQR alone, its MRAC (Gamma = 0.1) alone, and the whole campaign, whose
//! Gamma = 500 MRAC diverges early in most samples; on one thread and on all cores.
//!
//!     cargo bench --bench kernels
//!
//! Every kernel the CPU runs is measured: the scalar one, the batched one with the portable
//! fallback, and with AVX2 and AVX-512 where the CPU has them. `quadmc run` uses the one printed
//! first (AVX-512, else AVX2).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadmc::campaign::Campaign;
use quadmc::runner::fly_samples;
use quadmc::simulation::kernel::{Kernel, KernelChoice};

/// The default campaign with only the controllers named `keep` (all with `None`).
fn campaign(keep: Option<&str>) -> Campaign {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/payload_robustness.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = match keep {
        None => text,
        Some(name) => {
            let (head, tail) = text.split_at(text.find("[[controller]]").unwrap());
            let kept: Vec<&str> = tail
                .split("[[controller]]")
                .filter(|c| c.contains(&format!("name = \"{name}\"")))
                .collect();
            format!("{head}[[controller]]{}", kept.join("[[controller]]"))
        }
    };
    Campaign::parse(&text, "payload_robustness.toml").unwrap()
}

fn kernels(c: &mut Criterion) {
    let best = Kernel::select(KernelChoice::Batched).expect("batched always runs");
    eprintln!("--kernel batched runs: {} ({} lanes)", best.name(), best.lanes());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (label, keep) in [("lqr", Some("lqr")), ("mrac", Some("mrac")), ("mixed", None)] {
        let campaign = campaign(keep);
        let mut group = c.benchmark_group(format!("kernels_{label}"));
        group.sample_size(10);
        let mut threads = vec![1];
        if cores > 1 {
            threads.push(cores);
        }
        for &t in &threads {
            // Each thread flies a few batches, so the lanes are refilled as in a campaign.
            let samples = 64 * t as u64;
            group.throughput(Throughput::Elements(samples * campaign.controllers().len() as u64));
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            for kernel in Kernel::available() {
                group.bench_function(format!("{}/{t}_threads", kernel.name()), |b| {
                    b.iter(|| pool.install(|| fly_samples(&campaign, 0..samples, kernel, &|| {})))
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, kernels);
criterion_main!(benches);
