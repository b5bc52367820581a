//! Physical invariants of the plant: hover equilibrium, free fall, motor lag, and the linear design
//! model against finite differences of the nonlinear plant.

use nalgebra::{Vector3, Vector4};
use quadmc::control::controller::Mixer;
use quadmc::control::design::DesignModel;
use quadmc::model::plant::{self, Measurement, Plant, PlantState};
use quadmc::model::vehicle::VehicleParams;
use quadmc::numerics::integrator::rk4_step;

/// Integrates the plant alone with constant motor commands.
fn integrate(plant: &Plant, x0: PlantState, thrust_cmd: Vector4<f64>, dt: f64, t_end: f64) -> PlantState {
    let gamma = Vector4::repeat(1.0);
    let mut x = x0;
    for _ in 0..(t_end / dt).round() as usize {
        x = rk4_step(&x, dt, |s| plant.derivative(s, &gamma, &thrust_cmd));
        plant::normalize_attitude(&mut x);
    }
    x
}

fn deviation_from_rest(x: &PlantState, thrust: &Vector4<f64>) -> f64 {
    let mut rest = Plant::initial_state(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), *thrust);
    rest[plant::QUAT] = 1.0;
    (x - rest).amax()
}

#[test]
fn hover_is_held_to_1e_9_for_10_s_on_the_nominal_vehicle_with_trim_thrust() {
    let p = VehicleParams::paper_nominal();
    let plant = Plant::new(p).unwrap();
    let trim = Mixer::new(&p).trim_thrust();
    let x0 = Plant::initial_state(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), trim);
    let x = integrate(&plant, x0, trim, 0.001, 10.0);
    let dev = deviation_from_rest(&x, &trim);
    assert!(dev < 1e-9, "hover drifted by {dev:e}");
}

#[test]
fn hover_with_a_cog_offset_is_held_by_the_thrusts_that_cancel_the_gravity_moment() {
    let p = VehicleParams::paper_true();
    let plant = Plant::new(p).unwrap();
    let mg = p.mass * p.gravity;
    // Level hover: thrust moment must cancel r_G x F_g = (y_G m g, -x_G m g, 0).
    let wrench = Vector4::new(mg, -p.y_g * mg, p.x_g * mg, 0.0);
    let trim = plant::allocation_matrix(&p).try_inverse().unwrap() * wrench;
    let x0 = Plant::initial_state(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), trim);
    let x = integrate(&plant, x0, trim, 0.001, 10.0);
    let dev = deviation_from_rest(&x, &trim);
    assert!(dev < 1e-9, "hover with CoG offset drifted by {dev:e}");
    // The front-left motor (2) carries most: the CoG is forward and left of centre.
    assert!(trim[1] > trim[0] && trim[1] > trim[2] && trim[3] < trim[0], "{trim}");
}

#[test]
fn free_fall_follows_half_g_t_squared_without_rotating() {
    let mut p = VehicleParams::paper_true();
    (p.k_f_u, p.k_f_v, p.k_f_w, p.k_m_p, p.k_m_q, p.k_m_r) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let plant = Plant::new(p).unwrap();
    let euler0 = Vector3::new(0.2, -0.1, 0.3);
    let x0 = Plant::initial_state(euler0, Vector3::zeros(), Vector3::zeros(), Vector4::zeros());
    let t = 2.0;
    let x = integrate(&plant, x0, Vector4::zeros(), 0.001, t);
    let z = x[plant::POS + 2];
    assert!((z - 0.5 * p.gravity * t * t).abs() < 1e-9, "z = {z}");
    assert!(x[plant::POS].abs() < 1e-9 && x[plant::POS + 1].abs() < 1e-9);
    assert!(
        x.fixed_rows::<3>(plant::RATE).amax() < 1e-12,
        "a free body under gravity alone does not rotate"
    );
    let e = plant::euler_from_rotation(&plant::rotation(&x.fixed_rows::<4>(plant::QUAT).into_owned()));
    assert!((e - euler0).amax() < 1e-12);
}

#[test]
fn motor_lag_has_unit_dc_gain_and_time_constant_tau() {
    let p = VehicleParams::paper_nominal();
    let plant = Plant::new(p).unwrap();
    let (t0, tc) = (2.0, 5.0);
    let x0 = Plant::initial_state(
        Vector3::zeros(),
        Vector3::zeros(),
        Vector3::zeros(),
        Vector4::repeat(t0),
    );
    for (t, expected) in [
        (p.tau_motor, tc + (t0 - tc) * (-1.0f64).exp()),
        (0.3, tc + (t0 - tc) * (-10.0f64).exp()),
    ] {
        let x = integrate(&plant, x0, Vector4::repeat(tc), 0.001, t);
        assert!(
            (x[plant::THRUST] - expected).abs() < 1e-7,
            "T({t}) = {} vs {expected}",
            x[plant::THRUST]
        );
    }
}

#[test]
fn design_input_matrix_matches_finite_differences_of_the_plant_at_hover() {
    // Altitude positive up, moments about body axes: the signs the design model assumes.
    let p = VehicleParams::paper_nominal();
    let plant = Plant::new(p).unwrap();
    let mixer = Mixer::new(&p);
    let design = DesignModel::new(&p);
    let accel = |u: Vector4<f64>| -> Vector4<f64> {
        let thrust = mixer.thrusts(&u);
        let x = Plant::initial_state(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), thrust);
        let rb = plant.rigid_body_rates(&x, &Vector4::repeat(1.0));
        // climb acceleration = -d^2 z_NED / dt^2 = -(R v_dot)_z at rest
        let z_ddot = -(rb.rotation * rb.vel_dot).z;
        Vector4::new(z_ddot, rb.rate_dot.x, rb.rate_dot.y, rb.rate_dot.z)
    };
    let h = 1e-4;
    for j in 0..4 {
        let mut du = Vector4::zeros();
        du[j] = h;
        let col = (accel(du) - accel(-du)) / (2.0 * h);
        for i in 0..4 {
            let expected = design.b[(8 + i, j)];
            assert!(
                (col[i] - expected).abs() < 1e-6 * expected.abs().max(1.0),
                "dB[{i},{j}] = {} vs {expected}",
                col[i]
            );
        }
    }
    // and at hover the accelerations vanish
    assert!(accel(Vector4::zeros()).amax() < 1e-12);
}

#[test]
fn measurement_reads_altitude_up_and_a_level_accelerometer_reads_minus_g() {
    let p = VehicleParams::paper_nominal();
    let plant = Plant::new(p).unwrap();
    let trim = Mixer::new(&p).trim_thrust();
    let mut x = Plant::initial_state(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), trim);
    x[plant::POS + 2] = -3.0; // 3 m above the start in NED
    let rb = plant.rigid_body_rates(&x, &Vector4::repeat(1.0));
    let m = Measurement::new(&x, &rb);
    assert_eq!(m.z, 3.0);
    assert!((m.specific_force - Vector3::new(0.0, 0.0, -p.gravity)).norm() < 1e-12);
}
