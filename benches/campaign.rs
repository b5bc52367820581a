//! Campaign throughput in simulations per second (one simulation = one sample under one
//! controller, 20 s at 1 ms RK4) on the paired LQR + MRAC motor-fault campaign, at 1 and 2 threads.
//!
//!     cargo bench --bench campaign

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadmc::campaign::Campaign;
use quadmc::runner::fly_samples;
use quadmc::simulation::kernel::Kernel;

fn campaign_throughput(c: &mut Criterion) {
    let campaign = Campaign::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/motor_faults.toml"
    )))
    .unwrap();
    let samples = 32u64;
    let mut group = c.benchmark_group("campaign_motor_faults");
    group.sample_size(10);
    group.throughput(Throughput::Elements(samples * campaign.controllers().len() as u64));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| pool.install(|| fly_samples(&campaign, 0..samples, Kernel::Scalar, &|| {})))
        });
    }
    group.finish();
}

criterion_group!(campaign, campaign_throughput);
criterion_main!(campaign);
