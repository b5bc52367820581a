//! Criterion benchmarks of the simulation inner loop: one closed-loop derivative evaluation, one
//! RK4 step, and one full 20 s simulation at 1 ms per controller, on paper scenario 2.
//!
//!     cargo bench --bench simulation

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector4};
use quadmc::campaign::Campaign;
use quadmc::control::{BuiltController, Controller, ControllerSettings, Mixer};
use quadmc::integrator::rk4_step;
use quadmc::plant::{self, Measurement, Plant};
use quadmc::sim::{ClosedLoopState, NoRecorder, simulate_built};

fn campaign() -> Campaign {
    Campaign::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/paper_scenario2.toml"
    )))
    .unwrap()
}

/// The closed-loop derivative as the simulation evaluates it (rigid body, measurement, controller,
/// mixer, saturation, motors).
fn derivative<C: Controller>(
    plant: &Plant,
    mixer: &Mixer,
    ctrl: &C,
    x: &ClosedLoopState<C::State>,
    y_c: &Vector4<f64>,
) -> ClosedLoopState<C::State> {
    let gamma = Vector4::repeat(1.0);
    let rb = plant.rigid_body_rates(&x.plant, &gamma);
    let meas = Measurement::new(&x.plant, &rb);
    let (out, d_ctrl) = ctrl.evaluate(&meas, y_c, &x.ctrl);
    let (cmd, _) = plant.saturate(&mixer.thrusts(&out.u));
    ClosedLoopState {
        plant: plant::assemble_derivative(&rb, &plant.motor_rates(&x.plant, &cmd)),
        ctrl: d_ctrl,
    }
}

fn bench_controller<C: Controller>(c: &mut Criterion, name: &str, plant: &Plant, mixer: &Mixer, ctrl: &C) {
    let x0 = Plant::initial_state(
        Vector3::new(0.05, -0.03, 0.1),
        Vector3::new(0.1, 0.2, -0.1),
        Vector3::zeros(),
        mixer.trim_thrust(),
    );
    let rb = plant.rigid_body_rates(&x0, &Vector4::repeat(1.0));
    let x = ClosedLoopState {
        plant: x0,
        ctrl: ctrl.initial_state(&Measurement::new(&x0, &rb)),
    };
    let y_c = Vector4::new(1.0, 0.1, 0.0, 0.0);
    c.bench_function(&format!("derivative/{name}"), |b| {
        b.iter(|| derivative(plant, mixer, ctrl, black_box(&x), &y_c))
    });
    c.bench_function(&format!("rk4_step/{name}"), |b| {
        b.iter(|| rk4_step(black_box(&x), 0.001, |s| derivative(plant, mixer, ctrl, s, &y_c)))
    });
}

fn benches(c: &mut Criterion) {
    let campaign = campaign();
    let plant = Plant::new(campaign.plant).unwrap();
    let mixer = Mixer::new(&campaign.design);
    for nc in &campaign.controllers {
        let built = nc.settings.build(&campaign.design).unwrap();
        match &built {
            BuiltController::Lqr(l) => bench_controller(c, &nc.name, &plant, &mixer, l.as_ref()),
            BuiltController::Mrac(m) => bench_controller(c, &nc.name, &plant, &mixer, m.as_ref()),
        }
    }
    // Full 20 s runs. The MRAC uses gamma = 0.1, which completes the scenario (the paper's 500
    // diverges within 3 s and would time a shortened run).
    let mut group = c.benchmark_group("simulation_20s");
    group.sample_size(20);
    for nc in &campaign.controllers {
        let settings = match &nc.settings {
            ControllerSettings::Mrac(m) => {
                ControllerSettings::Mrac(quadmc::control::mrac::MracSettings { gamma: 0.1, ..*m })
            }
            other => other.clone(),
        };
        let built = settings.build(&campaign.design).unwrap();
        let r = simulate_built(&plant, &mixer, &built, &campaign.scenario, &mut NoRecorder);
        assert!(
            r.outcome.is_completed(),
            "{}: the benchmark must time a complete run",
            nc.name
        );
        group.bench_function(&nc.name, |b| {
            b.iter(|| simulate_built(&plant, &mixer, &built, black_box(&campaign.scenario), &mut NoRecorder))
        });
    }
    group.finish();
}

criterion_group!(simulation, benches);
criterion_main!(simulation);
