//! Which kernel flies a set of runs: the scalar one (one sample at a time, [`flight::simulate`])
//! or the batched one ([`flight::simulate_lanes`], one sample per SIMD lane), and the instruction
//! set the batched one is compiled for, chosen at run time from what the CPU has. Every choice
//! gives the same bits for every sample: the batched kernel is the scalar kernel's code over a
//! lane type, and every instruction set computes each lane with the same IEEE operations.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use crate::control::BuiltController;
use crate::control::controller::{Controller, Mixer};
use crate::model::plant::Plant;
use crate::model::scenario::Scenario;
use crate::numerics::real::{Portable, Wide};
use crate::simulation::flight::{self, Job, Recorder, RunResult};

/// The kernel a user asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelChoice {
    /// One sample at a time per thread (the reference).
    Scalar,
    /// Several samples per thread, one per SIMD lane (AVX-512 or AVX2), where the CPU has it; the scalar
    /// kernel elsewhere.
    #[default]
    Batched,
    /// Four samples per thread in AVX2 lanes (an error where the CPU has no AVX2).
    Avx2,
    /// Eight samples per thread in AVX-512 lanes (an error where the CPU has no AVX-512).
    Avx512,
}

/// A kernel and the instruction set it runs with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    Scalar,
    /// 4 lanes with baseline x86-64 (or any CPU's) instructions: the fallback.
    Portable4,
    /// 4 lanes of AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// 8 lanes of AVX-512.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The kernel `choice` runs on this CPU.
    /// The kernel asked for, or why this CPU cannot run it (naming the kernels it can).
    pub fn select(choice: KernelChoice) -> Result<Kernel, String> {
        let wanted = match choice {
            KernelChoice::Scalar => return Ok(Kernel::Scalar),
            KernelChoice::Batched => return Ok(Self::best()),
            KernelChoice::Avx2 => "batched-avx2",
            KernelChoice::Avx512 => "batched-avx512",
        };
        let available = Self::available();
        available.iter().copied().find(|k| k.name() == wanted).ok_or_else(|| {
            format!(
                "this CPU cannot run the {} kernel; it runs {}",
                wanted.trim_start_matches("batched-"),
                available
                    .iter()
                    .filter(|k| **k != Kernel::Portable4)
                    .map(|k| k.name().trim_start_matches("batched-"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }

    /// The fastest kernel this CPU runs: AVX-512 where the CPU has it, else AVX2, else the
    /// scalar one.
    ///
    /// Measured (`cargo bench --bench kernels`, 2-core Intel Xeon with AVX-512, see README's
    /// performance section): AVX-512 (8 lanes) flies 2.9-4.6x the scalar kernel's simulations
    /// per second, AVX2 (4 lanes) 2.2-4.0x; the portable 4-lane kernel is not faster than the
    /// scalar one, so it is never picked. All stay available, tested bit for bit.
    pub fn best() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx2") {
                return Kernel::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Kernel::Avx2;
            }
        }
        Kernel::Scalar
    }

    /// Every kernel this build has, scalar first (this CPU may not run them all).
    pub fn compiled() -> Vec<Kernel> {
        #[cfg(target_arch = "x86_64")]
        return vec![Kernel::Scalar, Kernel::Portable4, Kernel::Avx2, Kernel::Avx512];
        #[cfg(not(target_arch = "x86_64"))]
        return vec![Kernel::Scalar, Kernel::Portable4];
    }

    /// Every kernel this CPU runs, scalar first.
    pub fn available() -> Vec<Kernel> {
        let mut v = vec![Kernel::Scalar, Kernel::Portable4];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                v.push(Kernel::Avx2);
            }
            if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx2") {
                v.push(Kernel::Avx512);
            }
        }
        v
    }

    /// Samples flown at once per thread.
    pub fn lanes(self) -> usize {
        match self {
            Kernel::Scalar => 1,
            Kernel::Portable4 => 4,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => 4,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => 8,
        }
    }

    /// Name for logs and the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Portable4 => "batched-portable",
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => "batched-avx2",
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => "batched-avx512",
        }
    }
}

/// Flies `ctrl` over every `(plant, scenario)` with `kernel`, each run with the recorder
/// `recorder(index)` makes; returns the results and recorders in the order of `runs`. A panic
/// inside a batch flies that batch again with the scalar kernel, which turns the panicking run
/// into a `panic` row ([`flight::simulate_catching`]) and gives the others their usual results.
pub fn fly_runs<R: Recorder>(
    kernel: Kernel,
    mixer: &Mixer,
    ctrl: &BuiltController,
    runs: &[(&Plant, &Scenario)],
    recorder: impl Fn(usize) -> R,
) -> Vec<((RunResult, Option<String>), R)> {
    if kernel != Kernel::Scalar {
        let mut recorders: Vec<R> = (0..runs.len()).map(&recorder).collect();
        let batched = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut dynamic: Vec<&mut dyn Recorder> = recorders.iter_mut().map(|r| r as &mut dyn Recorder).collect();
            fly_batched(kernel, mixer, ctrl, runs, &mut dynamic)
        }));
        match batched {
            Ok(results) => {
                return results
                    .into_iter()
                    .zip(recorders)
                    .map(|(r, rec)| ((r, None), rec))
                    .collect();
            }
            Err(_) => {
                FALLBACKS.fetch_add(1, Ordering::Relaxed);
                log::warn!(
                    "a batch of {} runs panicked in the {} kernel: flown again one at a time with the scalar kernel",
                    runs.len(),
                    kernel.name()
                );
            }
        }
    }
    runs.iter()
        .enumerate()
        .map(|(i, (plant, scenario))| {
            let mut rec = recorder(i);
            let r = flight::simulate_catching(plant, mixer, ctrl, scenario, &mut rec);
            (r, rec)
        })
        .collect()
}

/// The batched kernel over `runs` with their recorders, dynamic so that the kernel is generated
/// once per controller and instruction set, whatever records.
fn fly_batched(
    kernel: Kernel,
    mixer: &Mixer,
    ctrl: &BuiltController,
    runs: &[(&Plant, &Scenario)],
    recorders: &mut [&mut dyn Recorder],
) -> Vec<RunResult> {
    match ctrl {
        BuiltController::Lqr(c) => fly_lanes(kernel, mixer, c.as_ref(), runs, recorders),
        BuiltController::MracBlock(c) => fly_lanes(kernel, mixer, c.as_ref(), runs, recorders),
        BuiltController::MracDense(c) => fly_lanes(kernel, mixer, c.as_ref(), runs, recorders),
    }
}

/// Batches that panicked and were flown again with the scalar kernel, since the process started.
static FALLBACKS: AtomicU64 = AtomicU64::new(0);

/// How many batches fell back to the scalar kernel after a panic (tests check it stays 0, so a
/// comparison of kernels cannot pass by falling back).
pub fn fallbacks() -> u64 {
    FALLBACKS.load(Ordering::Relaxed)
}

fn fly_lanes<C: Controller>(
    kernel: Kernel,
    mixer: &Mixer,
    ctrl: &C,
    runs: &[(&Plant, &Scenario)],
    recorders: &mut [&mut dyn Recorder],
) -> Vec<RunResult> {
    let jobs = runs
        .iter()
        .zip(recorders.iter_mut())
        .map(|((plant, scenario), recorder)| Job {
            plant,
            scenario,
            recorder: &mut **recorder,
        });
    let mut out: Vec<Option<RunResult>> = vec![None; runs.len()];
    let done = |i: usize, r: RunResult, _| out[i] = Some(r);
    match kernel {
        Kernel::Scalar => unreachable!("the scalar kernel flies runs one at a time"),
        Kernel::Portable4 => flight::simulate_lanes::<Wide<4, Portable>, C, _>(mixer, ctrl, jobs, done),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Kernel::Avx2` is only selected (`best`, `available`) when the CPU has AVX2.
        Kernel::Avx2 => unsafe { x86::avx2(mixer, ctrl, jobs, done) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Kernel::Avx512` is only selected when the CPU has AVX-512F and AVX2.
        Kernel::Avx512 => unsafe { x86::avx512(mixer, ctrl, jobs, done) },
    }
    out.into_iter().map(|r| r.expect("every job ends")).collect()
}

/// The batched kernel compiled for x86-64 extensions: the whole kernel is inlined into these
/// entry points, so it is generated for their instruction sets.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::numerics::real::x86::{Avx2x4, Avx512x8};

    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn avx2<'a, C: Controller, R: Recorder>(
        mixer: &Mixer,
        ctrl: &C,
        jobs: impl Iterator<Item = Job<'a, R>>,
        done: impl FnMut(usize, RunResult, R),
    ) {
        flight::simulate_lanes::<Avx2x4, C, R>(mixer, ctrl, jobs, done)
    }

    /// # Safety
    /// The CPU must have AVX-512F and AVX2.
    #[target_feature(enable = "avx512f,avx2")]
    pub(super) unsafe fn avx512<'a, C: Controller, R: Recorder>(
        mixer: &Mixer,
        ctrl: &C,
        jobs: impl Iterator<Item = Job<'a, R>>,
        done: impl FnMut(usize, RunResult, R),
    ) {
        flight::simulate_lanes::<Avx512x8, C, R>(mixer, ctrl, jobs, done)
    }
}
