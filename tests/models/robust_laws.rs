//! The robust modifications of the adaptive law (docs/model.md §4.4). On the linear design plant
//! with a known matched uncertainty (the assumptions of eq. 11-13), the Lyapunov function
//! V = e^T P e + tr(Theta_tilde^T Gamma^-1 Theta_tilde Lambda) decreases wherever the modification's
//! argument says it must; each modification at 0 flies bit for bit like the unmodified law; and
//! where the unmodified law drifts (an unmatched disturbance on the linear plant; Gamma = 500 and
//! Gamma = 10 in the full model) the modified ones stay bounded.

use nalgebra::{SMatrix, SVector, Vector3, Vector4};
use quadmc::campaign::Campaign;
use quadmc::control::ControllerSettings;
use quadmc::control::controller::{Controller, Mixer};
use quadmc::control::design::DesignModel;
use quadmc::control::mrac::{MracBlock, MracSettings, MracState, N_BLOCK_PARAMS, N_PHI_BAR};
use quadmc::model::plant::{Measurement, Plant};
use quadmc::model::vehicle::VehicleParams;
use quadmc::numerics::integrator::rk4_step;
use quadmc::simulation::metrics::Metric;

use crate::models::closed_loop::Pair;
use quadmc::simulation::flight::{NoRecorder, RunResult, simulate_built};
use quadmc::simulation::metrics::Outcome;

type Theta = SMatrix<f64, N_PHI_BAR, 4>;
const G: f64 = 9.81;

/// The linear plant's and the MRAC's state, integrated as one.
type State = Pair<MracState<N_BLOCK_PARAMS>>;

/// The linear design plant x = [z, phi, theta, psi, z_dot, p, q, r] with input effectiveness
/// Lambda, a bias matched by the regressor (through g and the constant f_z), and optionally a
/// per-channel actuator limit |u_j| < u_max (smooth).
struct LinearPlant {
    b: [f64; 4],
    lambda: [f64; 4],
    bias: [f64; 4],
    u_max: Option<[f64; 4]>,
}

impl LinearPlant {
    fn new(lambda: [f64; 4], bias: [f64; 4], u_max: Option<[f64; 4]>) -> Self {
        let d = DesignModel::new(&VehicleParams::paper_nominal());
        let b = [d.b[(8, 0)], d.b[(9, 1)], d.b[(10, 2)], d.b[(11, 3)]];
        Self { b, lambda, bias, u_max }
    }

    fn meas(x: &SVector<f64, 8>) -> Measurement {
        Measurement {
            z: x[0],
            euler: Vector3::new(x[1], x[2], x[3]),
            z_dot: x[4],
            velocity: Vector3::zeros(),
            rates: Vector3::new(x[5], x[6], x[7]),
            specific_force: Vector3::new(0.0, 0.0, -G),
        }
    }

    /// The ideal parameters: -Theta*^T Phi_bar = (Lambda^-1 - I) u_bl - bias, so that the plant
    /// with u = u_bl - Theta*^T Phi_bar behaves like the reference model.
    fn theta_star(&self) -> Theta {
        let mut t = Theta::zeros();
        for j in 0..4 {
            t[(j, j)] = 1.0 - 1.0 / self.lambda[j];
        }
        t[(4, 0)] = self.bias[0] / G; // Phi_bar[4] = g, z channel
        t[(7, 1)] = self.bias[1] / -G; // Phi_bar[7] = f_z, roll channel
        t[(12, 2)] = self.bias[2] / -G; // Phi_bar[12] = f_z, pitch channel
        // A yaw bias has no constant regressor entry to match it: Theta* does not exist then
        // (the drift test uses it exactly for that).
        t
    }

    /// Closed-loop derivative; the hedge, when the controller has one, sees the deficit.
    fn derivative(&self, m: &MracBlock, p: &State, y_c: &Vector4<f64>) -> State {
        let mut ds = p.1;
        let out = m.evaluate(&Self::meas(&p.0), y_c, &p.1, &mut ds);
        let applied = match self.u_max {
            // A smooth limit: RK4 keeps its order (a hard clip's kink inside a step does not).
            Some(u_max) => Vector4::from_fn(|j, _| u_max[j] * (out.u[j] / u_max[j]).tanh()),
            None => out.u,
        };
        if applied != out.u {
            m.hedge(&(applied - out.u), true, &mut ds);
        }
        let mut dx = SVector::<f64, 8>::zeros();
        for i in 0..4 {
            dx[i] = p.0[4 + i];
            dx[4 + i] = self.b[i] * self.lambda[i] * (applied[i] + self.bias[i]);
        }
        Pair(dx, ds)
    }
}

/// What V and the sets of the modifications need at one instant.
#[derive(Debug, Clone, Copy)]
struct Sample {
    v: f64,
    /// e^T Q e with Q = -(P A_v + A_v^T P).
    e_q_e: f64,
    /// sqrt(e^T P e).
    e_p: f64,
    /// |B^T P e|.
    b_pe: f64,
    /// |Theta_tilde|_Lambda and |Theta*|_Lambda (Frobenius, columns weighted by lambda_j).
    tilde: f64,
    star: f64,
    /// <Theta_tilde, Theta_hat>_Lambda, the inner product the leakage terms add to dV/dt.
    cross: f64,
    theta: SVector<f64, N_BLOCK_PARAMS>,
}

fn sample(m: &MracBlock, plant: &LinearPlant, p: &State) -> Sample {
    let x = quadmc::control::controller::design_state(&p.1.e_i(), &LinearPlant::meas(&p.0));
    let e = x - p.1.x_ref();
    let a_v = m.a_ref - m.l_v;
    let q = -(m.p * a_v + a_v.transpose() * m.p);
    let star = plant.theta_star();
    let hat = m.theta_hat(&p.1);
    let tilde = hat - star;
    let inner = |a: &Theta, b: &Theta| {
        (0..4)
            .map(|j| plant.lambda[j] * a.column(j).dot(&b.column(j)))
            .sum::<f64>()
    };
    Sample {
        v: e.dot(&(m.p * e)) + inner(&tilde, &tilde) / m.gamma,
        e_q_e: e.dot(&(q * e)),
        e_p: e.dot(&(m.p * e)).sqrt(),
        b_pe: (m.p_b.transpose() * e).norm(),
        tilde: inner(&tilde, &tilde).sqrt(),
        star: inner(&star, &star).sqrt(),
        cross: inner(&tilde, &hat),
        theta: p.1.theta,
    }
}

const DT: f64 = 1e-3;

/// Flies the linear plant for `seconds` (a step in every command at 1 s), starting from
/// Theta_hat = `theta0`; returns the samples at every step, the start included.
fn fly_linear(m: &MracBlock, plant: &LinearPlant, theta0: &Theta, seconds: f64) -> Vec<Sample> {
    let mut x = Pair(SVector::zeros(), m.initial_state(&LinearPlant::meas(&SVector::zeros())));
    for (k, &(row, col)) in m.slots.iter().enumerate() {
        x.1.theta[k] = theta0[(row, col)];
    }
    let mut out = vec![sample(m, plant, &x)];
    for k in 0..(seconds / DT).round() as usize {
        let y_c = if k as f64 * DT >= 1.0 {
            Vector4::new(1.0, 0.1, -0.1, 0.2)
        } else {
            Vector4::zeros()
        };
        x = rk4_step(&x, DT, |p| plant.derivative(m, p, &y_c));
        m.after_step(&mut x.1);
        out.push(sample(m, plant, &x));
    }
    out
}

fn mrac(settings: MracSettings) -> MracBlock {
    MracBlock::new(&VehicleParams::paper_nominal(), &settings).unwrap()
}

/// A plant with the paper's mass and inertia ratios as Lambda and biases in z, roll and pitch.
fn matched() -> LinearPlant {
    LinearPlant::new(
        [1.5 / 1.95, 0.025 / 0.0325, 0.025 / 0.0325, 0.04 / 0.052],
        [-0.45 * G, 0.05, -0.05, 0.0],
        None,
    )
}

/// Theta_hat(0): ten times the ideal parameters plus an offset in every free entry, so the
/// run starts outside the sets where the leakage terms may let V grow.
fn far_start(plant: &LinearPlant) -> Theta {
    let mask = quadmc::control::mrac::structure_mask(quadmc::control::mrac::RegressorStructure::Block);
    (plant.theta_star() * 10.0 + Theta::repeat(0.05)).component_mul(&mask)
}

/// Asserts V_k+1 <= V_k on every step that starts and ends in `outside` (the set where the
/// modification's argument makes dV/dt < 0), and that such steps are a real part of the run.
fn assert_v_decreases(name: &str, run: &[Sample], outside: impl Fn(&Sample) -> bool) -> usize {
    assert_v_decreases_to(name, run, outside, 1e-10)
}

/// [`assert_v_decreases`] with a relative tolerance for RK4's local error (larger where the
/// right-hand side has a kink, as at an actuator limit).
fn assert_v_decreases_to(name: &str, run: &[Sample], outside: impl Fn(&Sample) -> bool, tol: f64) -> usize {
    let mut checked = 0;
    for (k, w) in run.windows(2).enumerate() {
        if outside(&w[0]) && outside(&w[1]) {
            checked += 1;
            assert!(
                w[1].v <= w[0].v * (1.0 + tol),
                "{name}: V grew at step {k} outside the guaranteed set: {} -> {}",
                w[0].v,
                w[1].v
            );
        }
    }
    assert!(checked >= 100, "{name}: only {checked} steps outside the set");
    checked
}

/// V(0) - V(T) against the integral of `rate` = -dV/dt as the modification's algebra gives it
/// (trapezoid rule): equal to 2e-3 relative, so a wrong factor or sign in the law is caught.
/// Returns the integral.
fn assert_v_identity(name: &str, run: &[Sample], rate: impl Fn(&Sample) -> f64) -> f64 {
    let fall = run[0].v - run.last().unwrap().v;
    let integral = integral(run, rate);
    assert!(
        (fall - integral).abs() < 2e-3 * fall.abs().max(1e-12),
        "{name}: V fell by {fall}, the integral of -dV/dt is {integral}"
    );
    integral
}

fn integral(run: &[Sample], f: impl Fn(&Sample) -> f64) -> f64 {
    run.windows(2).map(|w| 0.5 * DT * (f(&w[0]) + f(&w[1]))).sum()
}

const GAMMA: f64 = 5.0;

#[test]
fn unmodified_law_v_never_grows_on_the_matched_linear_plant() {
    let plant = matched();
    let m = mrac(MracSettings {
        gamma: GAMMA,
        ..Default::default()
    });
    let run = fly_linear(&m, &plant, &far_start(&plant), 20.0);
    assert_eq!(assert_v_decreases("unmodified", &run, |_| true), run.len() - 1);
    assert_v_identity("unmodified", &run, |s| s.e_q_e);
}

#[test]
fn sigma_modification_v_decreases_outside_its_residual_set_at_the_rate_its_algebra_gives() {
    let plant = matched();
    let sigma = 0.5;
    let m = mrac(MracSettings {
        gamma: GAMMA,
        sigma,
        ..Default::default()
    });
    let run = fly_linear(&m, &plant, &far_start(&plant), 20.0);
    // dV/dt = -e^T Q e - 2 sigma <T~, T>; <T~, T> >= |T~|^2 - |T~||T*| gives dV/dt < 0 when
    // |T~| > |T*| or e^T Q e > sigma |T*|^2 / 2.
    assert_v_decreases("sigma", &run, |s| {
        s.tilde > s.star || s.e_q_e > 0.5 * sigma * s.star * s.star
    });
    let total = assert_v_identity("sigma", &run, |s| s.e_q_e + 2.0 * sigma * s.cross);
    let leakage = integral(&run, |s| 2.0 * sigma * s.cross);
    assert!(
        leakage.abs() > 0.05 * total,
        "the leakage must matter: {leakage} of {total}"
    );
    // Its cost: Theta_hat settles short of Theta* (the leakage's bias), where the unmodified law
    // converges.
    let last = run.last().unwrap();
    assert!(
        last.tilde > 0.05 * last.star,
        "sigma-mod must leave a bias: {}",
        last.tilde
    );
}

#[test]
fn e_modification_v_decreases_outside_its_residual_set_at_the_rate_its_algebra_gives() {
    let plant = matched();
    let mu = 0.5;
    let m = mrac(MracSettings {
        gamma: GAMMA,
        e_modification: mu,
        ..Default::default()
    });
    let run = fly_linear(&m, &plant, &far_start(&plant), 20.0);
    // dV/dt = -e^T Q e - 2 mu |B^T P e| <T~, T>: < 0 when |T~| > |T*| (and e != 0) or
    // e^T Q e > mu |B^T P e| |T*|^2 / 2.
    assert_v_decreases("e-mod", &run, |s| {
        (s.tilde > s.star && s.b_pe > 0.0) || s.e_q_e > 0.5 * mu * s.b_pe * s.star * s.star
    });
    let total = assert_v_identity("e-mod", &run, |s| s.e_q_e + 2.0 * mu * s.b_pe * s.cross);
    let leakage = integral(&run, |s| 2.0 * mu * s.b_pe * s.cross);
    assert!(
        leakage.abs() > 0.05 * total,
        "the leakage must matter: {leakage} of {total}"
    );
}

#[test]
fn dead_zone_v_decreases_outside_the_zone_and_theta_is_frozen_inside() {
    let plant = matched();
    let e0 = 0.01;
    let m = mrac(MracSettings {
        gamma: GAMMA,
        dead_zone: e0,
        ..Default::default()
    });
    let run = fly_linear(&m, &plant, &far_start(&plant), 20.0);
    assert_v_decreases("dead-zone", &run, |s| s.e_p > e0);
    let mut frozen = 0;
    for w in run.windows(2) {
        // Well inside, every RK4 stage is inside too.
        if w[0].e_p < 0.8 * e0 && w[1].e_p < 0.8 * e0 {
            assert_eq!(w[0].theta, w[1].theta);
            frozen += 1;
        }
    }
    assert!(frozen >= 100, "the run must spend time inside the zone: {frozen}");
    // Its cost: the error is left anywhere inside the zone, where the unmodified law drives it on.
    assert!(run.last().unwrap().e_p > 1e-3 * e0);
}

#[test]
fn normalised_adaptation_divides_the_update_by_one_plus_n_phi_squared_which_bounds_its_rate() {
    let n = 0.005;
    let plain = mrac(MracSettings {
        gamma: GAMMA,
        ..Default::default()
    });
    let normalised = mrac(MracSettings {
        gamma: GAMMA,
        normalization: n,
        ..Default::default()
    });
    let mut worst_ratio: f64 = 0.0;
    for k in 0..200 {
        // Deterministic states from small to large regressors (rates up to 40 rad/s).
        let a = (k as f64 * 0.37).sin() * (1.0 + k as f64 * 0.2);
        let x = SVector::<f64, 8>::from_fn(|i, _| a * ((i + 1) as f64 * 0.7 + k as f64).cos());
        let meas = LinearPlant::meas(&x);
        let mut s = plain.initial_state(&LinearPlant::meas(&SVector::zeros()));
        s.theta = SVector::from_fn(|i, _| 0.01 * ((i * 3 + k) % 7) as f64);
        let y_c = Vector4::new(1.0, -0.2, 0.3, 0.1);
        let (mut d_plain, mut d_norm) = (s, s);
        let out = plain.evaluate(&meas, &y_c, &s, &mut d_plain);
        normalised.evaluate(&meas, &y_c, &s, &mut d_norm);
        let mut phi_bar = SVector::<f64, N_PHI_BAR>::zeros();
        phi_bar.fixed_rows_mut::<4>(0).copy_from(&out.u_bl);
        phi_bar
            .fixed_rows_mut::<13>(4)
            .copy_from(&quadmc::control::mrac::regressor(&meas, G));
        let rho = 1.0 / (1.0 + n * phi_bar.norm_squared());
        for (p, q) in d_plain.theta.iter().zip(d_norm.theta.iter()) {
            assert!((q - rho * p).abs() <= 1e-12 * p.abs().max(1e-300), "{q} vs {rho} x {p}");
        }
        // Column by column |Theta_hat_dot_j| <= Gamma |(B^T P e)_j| / (2 sqrt(n)), whatever Phi_bar.
        let x12 = quadmc::control::controller::design_state(&s.e_i(), &meas);
        let b_pe = normalised.p_b.transpose() * (x12 - s.x_ref());
        let th = normalised.theta_hat(&MracState {
            core: s.core,
            theta: d_norm.theta,
        });
        for j in 0..4 {
            let bound = GAMMA * b_pe[j].abs() / (2.0 * n.sqrt());
            assert!(th.column(j).norm() <= bound * (1.0 + 1e-12), "column {j}");
            worst_ratio = worst_ratio.max(th.column(j).norm() / bound);
        }
    }
    assert!(worst_ratio > 0.3, "the states must come near the bound: {worst_ratio}");
}

/// Half the peak |u_j| the step of [`fly_linear`] asks for without a limit.
/// (2.49 N, 0.0321, 0.0321, 0.0901 N m, measured).
const U_MAX: [f64; 4] = [1.25, 0.016, 0.016, 0.045];

#[test]
fn hedging_keeps_v_falling_through_actuator_saturation_where_the_unhedged_law_lets_it_grow() {
    // Lambda = I and no bias: the deficit is exactly what the plant misses, and hedging removes it
    // from the error dynamics: dV/dt = -e^T Q e again.
    let plant = LinearPlant::new([1.0; 4], [0.0; 4], Some(U_MAX));
    let settings = MracSettings {
        gamma: GAMMA,
        ..Default::default()
    };
    let hedged = mrac(MracSettings {
        hedging: true,
        ..settings
    });
    let mask = quadmc::control::mrac::structure_mask(quadmc::control::mrac::RegressorStructure::Block);
    let start = Theta::repeat(0.05).component_mul(&mask);
    let run = fly_linear(&hedged, &plant, &start, 10.0);
    assert_eq!(assert_v_decreases("hedged", &run, |_| true), run.len() - 1);
    assert_v_identity("hedged", &run, |s| s.e_q_e);
    // Without the hedge the same check fails by orders of magnitude more than that tolerance.
    let unhedged = fly_linear(&mrac(settings), &plant, &start, 10.0);
    let grew = unhedged.windows(2).filter(|w| w[1].v > w[0].v * (1.0 + 1e-5)).count();
    let worst = unhedged.windows(2).map(|w| w[1].v / w[0].v - 1.0).fold(0.0, f64::max);
    assert!(
        grew > 10,
        "the limit must be active and hurt the unhedged law ({grew} steps, worst {worst:e})"
    );
}

fn campaign(file: &str) -> Campaign {
    Campaign::load(std::path::Path::new(&format!(
        "{}/campaigns/{file}",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap()
}

fn fly(c: &Campaign, settings: MracSettings) -> RunResult {
    fly_on(c, c.plant(), settings)
}

fn fly_on(c: &Campaign, plant: &VehicleParams, settings: MracSettings) -> RunResult {
    let plant = Plant::new(*plant).unwrap();
    simulate_built(
        &plant,
        &Mixer::new(c.design()),
        &ControllerSettings::Mrac(settings).build(c.design()).unwrap(),
        c.scenario(),
        &mut NoRecorder,
    )
}

#[test]
fn every_modification_at_zero_flies_bit_for_bit_like_the_unmodified_law() {
    for file in ["paper_scenario1.toml", "paper_scenario2.toml"] {
        let c = campaign(file);
        for gamma in [1.0, 500.0] {
            let base = MracSettings {
                gamma,
                ..Default::default()
            };
            let reference = fly(&c, base);
            // The zero values written out, as a campaign file would set them.
            let zero: MracSettings = toml::from_str(&format!(
                "gamma = {gamma}\nsigma = 0.0\ne_modification = 0.0\ndead_zone = 0.0\nnormalization = 0.0\nhedging = false"
            ))
            .unwrap();
            assert_eq!(zero, base);
            assert_eq!(
                format!("{:?}", fly(&c, zero)),
                format!("{reference:?}"),
                "{file}, gamma {gamma}"
            );
        }
    }
    // Hedging on a run that never saturates (the nominal vehicle) changes nothing either.
    let c = campaign("paper_scenario1.toml");
    let calm = MracSettings {
        gamma: 0.1,
        ..Default::default()
    };
    let r = fly_on(&c, c.design(), calm);
    assert_eq!(r.metrics[Metric::SaturationFraction], 0.0);
    let hedged = fly_on(&c, c.design(), MracSettings { hedging: true, ..calm });
    assert_eq!(format!("{hedged:?}"), format!("{r:?}"));
}

#[test]
fn at_high_gain_the_unmodified_law_drifts_to_the_parameter_limit_and_the_modified_ones_stay_bounded() {
    let c = campaign("paper_scenario1.toml");
    let base = MracSettings {
        gamma: 500.0,
        ..Default::default()
    };
    let r = fly(&c, base);
    assert!(
        matches!(r.outcome, Outcome::Diverged { t_s, .. } if t_s < 3.0),
        "{:?}",
        r.outcome
    );
    let variants = [
        ("sigma = 5", MracSettings { sigma: 5.0, ..base }),
        ("dead_zone = 0.2", MracSettings { dead_zone: 0.2, ..base }),
        (
            "normalization = 1",
            MracSettings {
                normalization: 1.0,
                ..base
            },
        ),
        (
            "normalization = 1 with hedging",
            MracSettings {
                normalization: 1.0,
                hedging: true,
                ..base
            },
        ),
    ];
    for (name, s) in variants {
        let r = fly(&c, s);
        assert_eq!(r.outcome, Outcome::Completed, "{name}");
        assert!(r.metrics.bounded, "{name}");
        assert!(
            r.metrics[Metric::ThetaHatNormMax] < 1e4,
            "{name}: {}",
            r.metrics[Metric::ThetaHatNormMax]
        );
    }
    // Hedging alone does not hold Gamma = 500, but it does hold Gamma = 10, where the unmodified law
    // drifts to the parameter limit at 12 s with the motors saturated almost all the time.
    let base = MracSettings {
        gamma: 10.0,
        ..Default::default()
    };
    let r = fly(&c, base);
    assert!(
        matches!(
            r.outcome,
            Outcome::Diverged {
                reason: quadmc::simulation::metrics::DivergenceReason::ParameterLimit,
                ..
            }
        ),
        "{:?}",
        r.outcome
    );
    let r = fly(&c, MracSettings { hedging: true, ..base });
    assert_eq!(r.outcome, Outcome::Completed);
    assert!(
        r.metrics.bounded && r.metrics[Metric::ThetaHatNormMax] < 100.0,
        "{}",
        r.metrics[Metric::ThetaHatNormMax]
    );
}

#[test]
fn a_negative_or_non_finite_modification_is_an_input_error_naming_the_field() {
    let smoke = format!("{}/campaigns/smoke.toml", env!("CARGO_MANIFEST_DIR"));
    for (set, field) in [
        ("controller[1].sigma=-0.1", "controller[1].sigma"),
        ("controller[1].e_modification=nan", "controller[1].e_modification"),
        ("controller[1].dead_zone=-1", "controller[1].dead_zone"),
        ("controller[1].normalization=inf", "controller[1].normalization"),
        ("controller[1].hedging=1", "controller[1].hedging"),
    ] {
        assert_cmd::Command::cargo_bin("quadmc")
            .unwrap()
            .args(["validate", &smoke, "--set", set])
            .assert()
            .code(2)
            .stderr(predicates::str::contains(field));
    }
}

/// Parameter drift, the failure the leakage and dead-zone laws exist for: a constant yaw
/// disturbance that no regressor entry matches, under regulation (no command, so nothing
/// excites the adaptation). The LQR's integrator holds the plant, but the closed-loop reference
/// model is left a small persistent error, and the unmodified law integrates it for ever:
/// |Theta_hat| grows linearly. sigma-mod, e-mod and a dead zone wider than that error stop it.
#[test]
fn an_unmatched_constant_disturbance_makes_the_unmodified_law_drift_and_the_modified_ones_settle() {
    let mut plant = LinearPlant::new([1.0; 4], [0.0; 4], None);
    plant.bias = [0.0, 0.0, 0.0, 0.01];
    let norms = |s: MracSettings| {
        let run = fly_regulation(&mrac(s), &plant, 300.0);
        let at = |t: f64| run[(t / DT) as usize].theta.norm();
        (at(150.0), at(300.0), run.last().unwrap().e_p)
    };
    let base = MracSettings {
        gamma: GAMMA,
        ..Default::default()
    };
    let (mid, end, e_p) = norms(base);
    assert!(
        end > 0.2 && end > 1.4 * mid,
        "the unmodified law must drift: {mid} -> {end}"
    );
    assert!(e_p > 1e-3, "the persistent error that feeds it: {e_p}");
    for (name, s) in [
        ("sigma = 0.1", MracSettings { sigma: 0.1, ..base }),
        (
            "e_modification = 0.5",
            MracSettings {
                e_modification: 0.5,
                ..base
            },
        ),
        (
            "dead_zone = 0.002",
            MracSettings {
                dead_zone: 0.002,
                ..base
            },
        ),
    ] {
        let (m, e, _) = norms(s);
        assert!((e - m).abs() <= 1e-3 * m, "{name}: still moving, {m} -> {e}");
        assert!(
            e < end / 5.0,
            "{name}: settled at {e}, the unmodified law reached {end}"
        );
    }
}

/// Flies the linear plant with no command for `seconds`, from Theta_hat = 0.
fn fly_regulation(m: &MracBlock, plant: &LinearPlant, seconds: f64) -> Vec<Sample> {
    let mut x = Pair(SVector::zeros(), m.initial_state(&LinearPlant::meas(&SVector::zeros())));
    let mut out = vec![sample(m, plant, &x)];
    for _ in 0..(seconds / DT).round() as usize {
        x = rk4_step(&x, DT, |p| plant.derivative(m, p, &Vector4::zeros()));
        m.after_step(&mut x.1);
        out.push(sample(m, plant, &x));
    }
    out
}
