//! Criterion benchmarks of the simulation inner loop: one closed-loop derivative evaluation, one
//! RK4 step, and one full 20 s simulation at 1 ms per controller, on paper scenario 2; and the
//! environment's per-step work: one standard normal, one Dryden step with its five normals, and
//! one grid point of a run of `campaigns/wind_and_sensing.toml` (wind and every sensor).
//!
//!     cargo bench --bench simulation

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector4};
use quadmc::campaign::Campaign;
use quadmc::control::controller::{Controller, Mixer};
use quadmc::control::{BuiltController, ControllerSettings};
use quadmc::model::plant::{Measurement, Plant};
use quadmc::numerics::integrator::Rk4;
use quadmc::simulation::flight::{ClosedLoopState, NoRecorder, closed_loop_derivative, simulate_built};

fn campaign() -> Campaign {
    Campaign::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/paper_scenario2.toml"
    )))
    .unwrap()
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
    let gamma = Vector4::repeat(1.0);
    let mut dx = x;
    c.bench_function(&format!("derivative/{name}"), |b| {
        b.iter(|| {
            closed_loop_derivative(plant, mixer, ctrl, black_box(&x), &y_c, &gamma, &mut dx);
            dx.plant[0]
        })
    });
    let mut rk4 = Rk4::new(&x);
    c.bench_function(&format!("rk4_step/{name}"), |b| {
        b.iter(|| {
            let mut state = *black_box(&x);
            let mut k1 = state;
            closed_loop_derivative(plant, mixer, ctrl, &state, &y_c, &gamma, &mut k1);
            let f = |s: &ClosedLoopState<C::State<f64>>, d: &mut ClosedLoopState<C::State<f64>>| {
                closed_loop_derivative(plant, mixer, ctrl, s, &y_c, &gamma, d)
            };
            rk4.step(&mut state, &k1, 0.001, f);
            state.plant[0]
        })
    });
}

fn benches(c: &mut Criterion) {
    let campaign = campaign();
    let plant = Plant::new(*campaign.plant()).unwrap();
    let mixer = campaign.mixer();
    for nc in campaign.controllers() {
        match &nc.built {
            BuiltController::Lqr(l) => bench_controller(c, &nc.name, &plant, mixer, l.as_ref()),
            BuiltController::MracBlock(m) => bench_controller(c, &nc.name, &plant, mixer, m.as_ref()),
            BuiltController::MracDense(m) => bench_controller(c, &nc.name, &plant, mixer, m.as_ref()),
        }
    }
    // Full 20 s runs. The MRAC uses gamma = 0.1, which completes the scenario (the paper's 500
    // diverges within 3 s and would time a shortened run).
    let mut group = c.benchmark_group("simulation_20s");
    group.sample_size(20);
    for nc in campaign.controllers() {
        let settings = match &nc.settings {
            ControllerSettings::Mrac(m) => {
                ControllerSettings::Mrac(quadmc::control::mrac::MracSettings { gamma: 0.1, ..*m })
            }
            other => other.clone(),
        };
        let built = settings.build(campaign.design()).unwrap();
        let r = simulate_built(&plant, mixer, &built, campaign.scenario(), &mut NoRecorder);
        assert!(
            r.outcome.is_completed(),
            "{}: the benchmark must time a complete run",
            nc.name
        );
        group.bench_function(&nc.name, |b| {
            b.iter(|| simulate_built(&plant, mixer, &built, black_box(campaign.scenario()), &mut NoRecorder))
        });
    }
    group.finish();
}

/// The environment's work per grid point of one run.
fn environment(c: &mut Criterion) {
    use quadmc::model::surroundings::Surroundings;
    use quadmc::model::wind::dryden::{Dryden, DrydenParams};
    use quadmc::numerics::gauss::NormalStream;
    let mut group = c.benchmark_group("environment");
    let mut normals = NormalStream::for_process(7, 7);
    group.bench_function("standard normal", |b| b.iter(|| normals.next_normal()));
    let p = DrydenParams::low_altitude(10.0, 15.43, 5.0).unwrap();
    let mut dryden = Dryden::stationary(p, 0.001, &mut normals).unwrap();
    group.bench_function("dryden step", |b| b.iter(|| dryden.step(&normals.array::<5>())));
    let windy = Campaign::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/wind_and_sensing.toml"
    )))
    .unwrap();
    let case = quadmc::sampling::draw_case(&windy, 0);
    let s = &case.scenario;
    let mut run = Surroundings::new(&s.environment, s.seed, s.dt_s).unwrap();
    let plant = Plant::new(case.plant).unwrap();
    let x = Plant::initial_state(
        Vector3::zeros(),
        Vector3::zeros(),
        Vector3::zeros(),
        Vector4::repeat(4.0),
    );
    let truth = Measurement::new(&x, &plant.rigid_body_rates(&x, &Vector4::repeat(1.0)));
    group.bench_function("wind and sensors of a grid point", |b| {
        b.iter(|| (run.wind(), run.measure(black_box(&truth))))
    });
    group.finish();
}

criterion_group!(simulation, benches, environment);
criterion_main!(simulation);
