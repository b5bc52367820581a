//! Closed-loop behaviour: both controllers stabilise the nominal plant, the adaptive law does what
//! its Lyapunov argument says on a plant that satisfies its assumptions, the paper's qualitative
//! claim as far as a faithful implementation reproduces it (docs/model.md §7), and the outcome
//! bookkeeping.

use nalgebra::{SVector, Vector3, Vector4};
use quadmc::campaign::Campaign;
use quadmc::control::ControllerSettings;
use quadmc::control::controller::{Controller, Mixer};
use quadmc::control::design::DesignModel;
use quadmc::control::lqr::{GainSource, Lqr, LqrSettings};
use quadmc::control::mrac::{LvSource, MracBlock, MracSettings, ProjectionSettings, RegressorStructure};
use quadmc::model::plant::{Measurement, Plant};
use quadmc::model::scenario::Scenario;
use quadmc::model::vehicle::VehicleParams;
use quadmc::numerics::integrator::{OdeState, rk4_step};
use quadmc::simulation::flight::{NoRecorder, RunResult, TraceRecorder, simulate_built};
use quadmc::simulation::metrics::Metric;
use quadmc::simulation::metrics::{DivergenceReason, Outcome};

fn campaign(file: &str) -> Campaign {
    Campaign::load(std::path::Path::new(&format!(
        "{}/campaigns/{file}",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap()
}

fn fly(plant: &VehicleParams, design: &VehicleParams, settings: &ControllerSettings, scenario: &Scenario) -> RunResult {
    let plant = Plant::new(*plant).unwrap();
    let mixer = Mixer::new(design);
    simulate_built(
        &plant,
        &mixer,
        &settings.build(design).unwrap(),
        scenario,
        &mut NoRecorder,
    )
}

fn lqr() -> ControllerSettings {
    ControllerSettings::Lqr(LqrSettings::default())
}

fn mrac(gamma: f64) -> ControllerSettings {
    ControllerSettings::Mrac(MracSettings {
        gamma,
        ..Default::default()
    })
}

#[test]
fn both_controllers_stabilise_the_nominal_plant() {
    let c = campaign("paper_scenario1.toml");
    let nominal = VehicleParams::paper_nominal();
    let settings = [
        lqr(),
        ControllerSettings::Lqr(LqrSettings {
            gain: GainSource::Paper,
            ..Default::default()
        }),
        mrac(0.1),
        ControllerSettings::Mrac(MracSettings {
            gamma: 0.1,
            l_v: LvSource::Zero,
            ..Default::default()
        }),
        ControllerSettings::Mrac(MracSettings {
            gamma: 0.1,
            l_v: LvSource::Paper,
            ..Default::default()
        }),
    ];
    for s in &settings {
        let r = fly(&nominal, &nominal, s, c.scenario());
        assert_eq!(r.outcome, Outcome::Completed, "{s:?}");
        assert!(
            r.metrics.bounded,
            "{s:?}: final-window error {}",
            r.metrics[Metric::FinalWindowErrorMax]
        );
        assert!(
            r.metrics[Metric::FinalWindowErrorMax] < 0.02,
            "{s:?}: {}",
            r.metrics[Metric::FinalWindowErrorMax]
        );
        assert_eq!(r.metrics[Metric::SaturationFraction], 0.0, "{s:?}");
    }
}

#[test]
fn mrac_with_zero_adaptation_gain_flies_exactly_like_its_lqr_baseline() {
    let c = campaign("paper_scenario2.toml");
    let a = fly(c.plant(), c.design(), &lqr(), c.scenario());
    let b = fly(c.plant(), c.design(), &mrac(0.0), c.scenario());
    assert_eq!(
        a.metrics, b.metrics,
        "Theta_hat stays 0, so u_ad = 0 and the plant trajectory is the LQR's"
    );
}

#[test]
fn simulation_is_deterministic_to_the_bit() {
    let c = campaign("paper_scenario2.toml");
    let a = fly(c.plant(), c.design(), &mrac(1.0), c.scenario());
    let b = fly(c.plant(), c.design(), &mrac(1.0), c.scenario());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

/// Plant and controller state of the linear test plant, integrated as one (also used by
/// `robust_laws`).
#[derive(Clone, Copy)]
pub(crate) struct Pair<S>(pub SVector<f64, 8>, pub S);

impl<S: OdeState<Real = f64>> OdeState for Pair<S> {
    type Real = f64;
    fn set_axpy(&mut self, x: &Self, h: f64, k: &Self) {
        self.0.set_axpy(&x.0, h, &k.0);
        self.1.set_axpy(&x.1, h, &k.1);
    }
    fn add_rk4(&mut self, h: f64, k1: &Self, k2: &Self, k3: &Self, k4: &Self) {
        self.0.add_rk4(h, &k1.0, &k2.0, &k3.0, &k4.0);
        self.1.add_rk4(h, &k1.1, &k2.1, &k3.1, &k4.1);
    }
    fn is_finite(&self) -> bool {
        self.0.is_finite() && self.1.is_finite()
    }
}

/// The linear design plant with a matched uncertainty (the assumptions of eq. 11-13) and no motor
/// lag: the adaptive law must drive the plant onto its reference model.
#[test]
fn adaptive_law_makes_a_matched_linear_plant_follow_the_reference_model() {
    let nominal = VehicleParams::paper_nominal();
    let d = DesignModel::new(&nominal);
    let b_p = [d.b[(8, 0)], d.b[(9, 1)], d.b[(10, 2)], d.b[(11, 3)]];
    let lambda = [1.5 / 1.95, 0.025 / 0.0325, 0.025 / 0.0325, 0.04 / 0.052];
    let bias = [-0.45 * 9.81, 0.05, -0.05, 0.02]; // Theta^T Phi with Phi = g and constants
    let meas = |x: &SVector<f64, 8>| Measurement {
        z: x[0],
        euler: Vector3::new(x[1], x[2], x[3]),
        z_dot: x[4],
        velocity: Vector3::zeros(),
        rates: Vector3::new(x[5], x[6], x[7]),
        specific_force: Vector3::new(0.0, 0.0, -9.81),
    };
    // Tracking error of the plant against the reference model over the last 5 s of 30 s.
    let run = |gamma: f64| -> f64 {
        let m = MracBlock::new(
            &nominal,
            &MracSettings {
                gamma,
                ..Default::default()
            },
        )
        .unwrap();
        let dt = 1e-4;
        let mut x = SVector::<f64, 8>::zeros();
        let mut s = m.initial_state(&meas(&x));
        let mut worst: f64 = 0.0;
        for k in 0..300_000 {
            let y_c = if k >= 10_000 {
                Vector4::new(1.0, 0.1, -0.1, 0.2)
            } else {
                Vector4::zeros()
            };
            // Plant and controller integrated together with the crate's RK4.
            let f = |z: &(SVector<f64, 8>, <MracBlock as Controller>::State<f64>)| {
                let (x, s) = (&z.0, &z.1);
                let mut ds = *s;
                let out = m.evaluate(&meas(x), &y_c, s, &mut ds);
                let mut dx = SVector::<f64, 8>::zeros();
                for i in 0..4 {
                    dx[i] = x[4 + i];
                    dx[4 + i] = b_p[i] * lambda[i] * (out.u[i] + bias[i]);
                }
                Pair(dx, ds)
            };
            let next = rk4_step(&Pair(x, s), dt, |p| f(&(p.0, p.1)));
            (x, s) = (next.0, next.1);
            if k >= 250_000 {
                let e = (x - s.x_ref().fixed_rows::<8>(4)).norm();
                worst = worst.max(e);
            }
        }
        worst
    };
    let without = run(0.0);
    let with = run(10.0);
    assert!(
        without > 1e-3,
        "the uncertainty must be visible without adaptation: {without:e}"
    );
    assert!(
        with < 0.05 * without,
        "adaptation must remove the model-following error: {with:e} vs {without:e}"
    );
}

/// The paper's claim, MRAC below LQR on every channel in both scenarios, checked with the paper's
/// settings (Gamma = 500): a faithful implementation does not reproduce it. docs/model.md §7 shows
/// this and the Gamma study; if this test starts failing, that section must be rewritten.
#[test]
fn paper_gamma_500_does_not_reproduce_the_claim_it_drives_the_motors_into_saturation() {
    for file in ["paper_scenario1.toml", "paper_scenario2.toml"] {
        let c = campaign(file);
        let r = fly(c.plant(), c.design(), &mrac(500.0), c.scenario());
        assert!(
            matches!(r.outcome, Outcome::Diverged { reason: DivergenceReason::ParameterLimit, t_s } if t_s < 5.0),
            "{file}: {:?}",
            r.outcome
        );
        assert!(
            r.metrics[Metric::SaturationFraction] > 0.9,
            "{file}: {}",
            r.metrics[Metric::SaturationFraction]
        );
    }
}

/// ... while small adaptation gains do: MRAC below LQR on every channel in both scenarios.
#[test]
fn small_adaptation_gains_reproduce_the_qualitative_claim_in_both_scenarios() {
    for file in ["paper_scenario1.toml", "paper_scenario2.toml"] {
        let c = campaign(file);
        let base = fly(c.plant(), c.design(), &lqr(), c.scenario());
        for gamma in [0.01, 0.1] {
            let r = fly(c.plant(), c.design(), &mrac(gamma), c.scenario());
            assert_eq!(r.outcome, Outcome::Completed);
            for ch in 0..4 {
                assert!(
                    r.metrics[Metric::RMSE[ch].0] < base.metrics[Metric::RMSE[ch].0],
                    "{file}, gamma {gamma}, channel {ch}: {:?} vs {:?}",
                    &r.metrics.values[..4],
                    &base.metrics.values[..4]
                );
            }
        }
    }
}

#[test]
fn projection_bounds_every_column_of_theta_hat() {
    let c = campaign("paper_scenario1.toml");
    let settings = ControllerSettings::Mrac(MracSettings {
        gamma: 100.0,
        projection: Some(ProjectionSettings {
            theta_max: 0.5,
            epsilon: 0.1,
        }),
        regressor: RegressorStructure::Dense,
        ..Default::default()
    });
    let r = fly(c.plant(), c.design(), &settings, c.scenario());
    // Four columns, each of norm at most 0.5.
    assert!(
        r.metrics[Metric::ThetaHatNormMax] <= 1.0 + 1e-12,
        "{}",
        r.metrics[Metric::ThetaHatNormMax]
    );
    assert!(
        r.metrics[Metric::ThetaHatNormMax] > 0.9,
        "the bound is reached at this gain"
    );
}

#[test]
fn faults_take_effect_at_their_time_and_only_then() {
    let c = campaign("paper_scenario2.toml");
    let plant = Plant::new(*c.plant()).unwrap();
    let mixer = Mixer::new(c.design());
    let built = lqr().build(c.design()).unwrap();
    let mut rec = TraceRecorder::new(&plant, c.scenario(), 1);
    simulate_built(&plant, &mixer, &built, c.scenario(), &mut rec);
    let before = rec.rows.iter().find(|r| (r.t_s - 9.999).abs() < 1e-9).unwrap();
    let after = rec.rows.iter().find(|r| (r.t_s - 10.0).abs() < 1e-9).unwrap();
    assert_eq!(before.gamma, Vector4::new(1.0, 1.0, 1.0, 1.0));
    assert_eq!(after.gamma, Vector4::new(0.75, 0.8, 1.0, 1.0));
}

#[test]
fn a_diverging_run_ends_with_its_reason_and_time_not_a_panic() {
    let c = campaign("paper_scenario1.toml");
    let mut heavy = *c.design();
    heavy.mass = 6.0; // beyond what four 10.2 N motors can lift
    let r = fly(&heavy, c.design(), &lqr(), c.scenario());
    match r.outcome {
        Outcome::Diverged {
            reason: DivergenceReason::AltitudeErrorLimit,
            t_s,
        } => assert!(t_s > 0.5 && t_s < 20.0),
        other => panic!("expected an altitude-error divergence, got {other:?}"),
    }
    assert!(!r.metrics.bounded);
    assert!((r.metrics[Metric::FlownS] - r.outcome.divergence_time_s().unwrap()).abs() < 1e-12);
}

#[test]
fn a_non_finite_divergence_keeps_finite_metrics_of_the_flown_part() {
    // A spin of 1e150 rad/s with the rate limit lifted: the derivative at t = 0 is still finite
    // (omega x I omega ~ 1e298) but overflows inside the first RK4 step, so the state goes
    // non-finite at the second grid point.
    let c = campaign("paper_scenario1.toml");
    let mut s = c.scenario().clone();
    s.initial.rates = Vector3::new(1e150, 1e150, 0.0);
    s.limits.max_rate_rad_s = f64::INFINITY;
    let r = fly(c.plant(), c.design(), &lqr(), &s);
    assert!(
        matches!(
            r.outcome,
            Outcome::Diverged {
                reason: DivergenceReason::NonFinite,
                ..
            }
        ),
        "{:?}",
        r.outcome
    );
    assert_eq!(
        r.outcome.divergence_time_s(),
        Some(s.dt_s),
        "non-finite at the second grid point"
    );
    let m = &r.metrics;
    for v in &m.values[..8] {
        assert!(v.is_finite(), "{m:?}");
    }
    assert!(
        m[Metric::ThrustCmdRmsDev].is_finite() && m[Metric::ThrustCmdVariation].is_finite(),
        "{m:?}"
    );
    assert!((0.0..=1.0).contains(&m[Metric::SaturationFraction]), "{m:?}");
}

#[test]
fn lqr_gain_from_paper_option_is_the_printed_one() {
    let l = Lqr::new(
        &VehicleParams::paper_nominal(),
        &LqrSettings {
            gain: GainSource::Paper,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(l.k_lqr, quadmc::control::design::k_lqr_paper());
}
