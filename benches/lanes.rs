//! The Euler angles' inverse trigonometry of 4 samples: `libm` called per sample (what the scalar
//! kernel does) against `numerics::lanes` (bit-identical, for a lane-batched kernel), the latter
//! compiled for the default x86-64 target and, where the machine has it, for AVX2.
//!
//!     cargo bench --bench lanes

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quadmc::numerics::lanes::{self, LANES, Lanes};

/// 1024 batches of rotation-matrix-like entries.
fn inputs() -> Vec<(Lanes, Lanes, Lanes)> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        s = quadmc::numerics::splitmix64(s);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 1.6 - 0.8
    };
    (0..1024)
        .map(|_| {
            let a: Lanes = std::array::from_fn(|_| next());
            let b: Lanes = std::array::from_fn(|_| next().abs() + 0.2);
            let c: Lanes = std::array::from_fn(|_| 0.45 * next());
            (a, b, c)
        })
        .collect()
}

fn euler_libm(v: &[(Lanes, Lanes, Lanes)]) -> f64 {
    let mut acc = 0.0;
    for (y, x, s) in v {
        for k in 0..LANES {
            acc += libm::atan2(y[k], x[k]) + libm::asin(s[k]) + libm::atan2(x[k], y[k]);
        }
    }
    acc
}

#[inline(always)]
fn euler_lanes(v: &[(Lanes, Lanes, Lanes)]) -> f64 {
    let mut acc = 0.0;
    for (y, x, s) in v {
        let (a, b, c) = (lanes::atan2(*y, *x), lanes::asin(*s), lanes::atan2(*x, *y));
        for k in 0..LANES {
            acc += a[k] + b[k] + c[k];
        }
    }
    acc
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn euler_lanes_avx2(v: &[(Lanes, Lanes, Lanes)]) -> f64 {
    euler_lanes(v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn euler_intrinsics(v: &[(Lanes, Lanes, Lanes)]) -> f64 {
    let mut acc = 0.0;
    for (y, x, s) in v {
        // SAFETY: this function runs only where AVX2 is.
        let (a, c) = unsafe { (lanes::avx2::atan2(*y, *x), lanes::avx2::atan2(*x, *y)) };
        let b = lanes::asin(*s);
        for k in 0..LANES {
            acc += a[k] + b[k] + c[k];
        }
    }
    acc
}

fn benches(c: &mut Criterion) {
    let v = inputs();
    assert_eq!(euler_libm(&v).to_bits(), euler_lanes(&v).to_bits());
    let mut g = c.benchmark_group("euler_angles_of_4096_samples");
    g.throughput(Throughput::Elements((v.len() * LANES) as u64));
    g.bench_function("libm_per_sample", |b| b.iter(|| euler_libm(black_box(&v))));
    g.bench_function("lanes_default_target", |b| b.iter(|| euler_lanes(black_box(&v))));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        g.bench_function("lanes_avx2", |b| b.iter(|| unsafe { euler_lanes_avx2(black_box(&v)) }));
        // SAFETY: as above.
        assert_eq!(unsafe { euler_intrinsics(&v) }.to_bits(), euler_libm(&v).to_bits());
        g.bench_function("lanes_avx2_intrinsics", |b| {
            // SAFETY: as above.
            b.iter(|| unsafe { euler_intrinsics(black_box(&v)) })
        });
    }
    g.finish();
}

criterion_group!(lanes_bench, benches);
criterion_main!(lanes_bench);
