//! The wind and the sensing against known solutions: a vehicle trimmed for a steady wind holds
//! its hover against the drag (closed-form tilt), the gust on the grid is the closed form, the
//! Dryden turbulence has the analytic variance and spectrum, and the sensors of a run have the
//! stated noise, hold and delay in the model's units.

use std::f64::consts::PI;

use nalgebra::{Vector3, Vector4};
use quadmc::model::environment::Environment;
use quadmc::model::plant::{self, Measurement, Plant, PlantState};
use quadmc::model::surroundings::Surroundings;
use quadmc::model::vehicle::VehicleParams;
use quadmc::model::wind::dryden::{Dryden, DrydenParams};
use quadmc::numerics::gauss::NormalStream;
use quadmc::numerics::integrator::Rk4;

/// The plant's derivative in the wind `w` with the motors commanded to `cmd`.
fn derivative(plant: &Plant, w: &Vector3<f64>, cmd: &Vector4<f64>, x: &PlantState, dx: &mut PlantState) {
    let gamma = Vector4::repeat(1.0);
    let rb = plant.rigid_body_rates_in(x, &gamma, w);
    plant::assemble_derivative(&rb, &plant.motor_rates(x, cmd), dx);
}

/// A vehicle pitched into a steady wind from the north, at the tilt where thrust, gravity and the
/// drag of the air-relative velocity balance, holds its position and attitude for 10 s. With
/// v = 0, v_a = -R^T w: the body-x balance k_u cos²θ W = m g sin θ (W = w_N |w_N|) gives
/// a sin²θ + sin θ - a = 0, a = k_u W / (m g), and the thrust T = m g cos θ + k_w |sin θ| sin θ W.
#[test]
fn a_vehicle_trimmed_for_a_steady_wind_holds_its_hover_against_the_drag() {
    let mut p = VehicleParams::paper_nominal();
    (p.x_g, p.y_g, p.z_g) = (0.0, 0.0, 0.0);
    (p.k_f_u, p.k_f_v, p.k_f_w) = (0.05, 0.04, 0.1);
    let plant = Plant::new(p).unwrap();
    let wind = Vector3::new(-6.0f64, 0.0, 0.0); // from the north at 6 m/s
    let w2 = wind.x * wind.x.abs();
    let (m, g) = (p.mass, p.gravity);
    let a = p.k_f_u * w2 / (m * g);
    let s = (-1.0 + (1.0 + 4.0 * a * a).sqrt()) / (2.0 * a);
    let theta = s.asin();
    let thrust = m * g * theta.cos() + p.k_f_w * s.abs() * s * w2;
    assert!(theta < -0.01, "the vehicle leans into the wind: theta = {theta}");
    let cmd = Vector4::repeat(thrust / 4.0);
    let x0 = Plant::initial_state(Vector3::new(0.0, theta, 0.0), Vector3::zeros(), Vector3::zeros(), cmd);
    // The trim is an equilibrium: its derivative is zero to rounding.
    let mut dx = x0;
    derivative(&plant, &wind, &cmd, &x0, &mut dx);
    assert!(dx.amax() < 1e-12, "derivative at the trim {dx}");
    // and in still air it is not: the drag is what the tilt balances.
    derivative(&plant, &Vector3::zeros(), &cmd, &x0, &mut dx);
    assert!(dx.amax() > 0.1, "still air: {dx}");
    let mut x = x0;
    let mut k1 = x0;
    let mut rk4 = Rk4::new(&x);
    for _ in 0..10_000 {
        derivative(&plant, &wind, &cmd, &x, &mut k1);
        rk4.step(&mut x, &k1, 1e-3, |x: &PlantState, dx: &mut PlantState| {
            derivative(&plant, &wind, &cmd, x, dx)
        });
        plant::normalize_attitude(&mut x);
    }
    let drift = (x - x0).amax();
    println!(
        "steady wind 6 m/s, theta = {:.4} deg: largest state change over 10 s {drift:.2e}",
        theta.to_degrees()
    );
    assert!(drift < 1e-9, "the trimmed vehicle drifted by {drift}");
}

/// The wind enters only through the drag: with no drag a wind changes nothing, bit for bit, and
/// a vehicle moving with the air feels no drag at all.
#[test]
fn the_wind_acts_through_the_drag_alone() {
    let mut p = VehicleParams::paper_nominal();
    let x = {
        let mut x = Plant::initial_state(
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(0.5, -0.4, 0.2),
            Vector3::new(1.0, 2.0, -0.5),
            Vector4::repeat(4.0),
        );
        x[plant::POS] = 3.0;
        x
    };
    let gamma = Vector4::repeat(1.0);
    let wind = Vector3::new(3.0, -4.0, 1.5);
    (p.k_f_u, p.k_f_v, p.k_f_w) = (0.0, 0.0, 0.0);
    let still = Plant::new(p).unwrap();
    let calm = still.rigid_body_rates(&x, &gamma);
    let windy = still.rigid_body_rates_in(&x, &gamma, &wind);
    assert_eq!(format!("{:?}", calm.vel_dot), format!("{:?}", windy.vel_dot));
    assert_eq!(format!("{:?}", calm.rate_dot), format!("{:?}", windy.rate_dot));
    // Drag on: a vehicle whose ground velocity equals the wind has zero air-relative velocity.
    (p.k_f_u, p.k_f_v, p.k_f_w) = (0.05, 0.05, 0.1);
    let draggy = Plant::new(p).unwrap();
    let v_ned = calm.rotation * Vector3::new(1.0, 2.0, -0.5);
    let with_air = draggy.rigid_body_rates_in(&x, &gamma, &v_ned);
    let no_drag = still.rigid_body_rates(&x, &gamma);
    assert!((with_air.vel_dot - no_drag.vel_dot).amax() < 1e-14);
}

/// The 1-cosine gust of a run, through the run's surroundings, against its closed form on the
/// 1 ms grid, with a steady wind under it.
#[test]
fn the_gust_on_the_grid_is_the_closed_form() {
    let mut env = Environment::default();
    env.wind.speed = 3.0;
    env.wind.from = 270.0;
    env.gust.amplitude = 4.0;
    env.gust.rise_time = 0.75;
    env.gust.onset = 2.0;
    env.gust.hold = 1.3;
    env.gust.from = 45.0;
    env.gust.elevation = 10.0;
    let dt = 1e-3;
    let mut s = Surroundings::new(&env, 99, dt).unwrap();
    assert!(s.moves() && !s.senses());
    let (az, el) = (45f64.to_radians(), 10f64.to_radians());
    let e = Vector3::new(-el.cos() * az.cos(), -el.cos() * az.sin(), -el.sin());
    let steady = Vector3::new(0.0, 3.0, 0.0);
    let mut worst = 0.0f64;
    for k in 0..8000u32 {
        let t = f64::from(k) * dt;
        let (t0, d, h, vm) = (2.0, 0.75, 1.3, 4.0);
        let g = if t < t0 {
            0.0
        } else if t <= t0 + d {
            vm / 2.0 * (1.0 - (PI * (t - t0) / d).cos())
        } else if t <= t0 + d + h {
            vm
        } else if t <= t0 + 2.0 * d + h {
            vm / 2.0 * (1.0 + (PI * (t - t0 - d - h) / d).cos())
        } else {
            0.0
        };
        let want = steady + e * g;
        worst = worst.max((s.wind() - want).amax());
    }
    println!("gust: largest difference from the closed form {worst:.2e} m/s");
    assert!(worst <= 1e-12, "{worst}");
}

/// Welch's estimate (Hann window, half overlap, segment mean removed) of the one-sided PSD at the
/// bins k of an `n`-point segment, in (m/s)²/Hz, by a direct DFT at those bins (Goertzel).
fn welch_at(x: &[f64], n: usize, fs: f64, bins: &[usize]) -> Vec<f64> {
    let win: Vec<f64> = (0..n)
        .map(|i| 0.5 * (1.0 - (2.0 * PI * i as f64 / n as f64).cos()))
        .collect();
    let s2: f64 = win.iter().map(|w| w * w).sum();
    let step = n / 2;
    let segments = (x.len() - n) / step + 1;
    let mut acc = vec![0.0; bins.len()];
    let mut seg = vec![0.0; n];
    for s in 0..segments {
        let part = &x[s * step..s * step + n];
        let mean = part.iter().sum::<f64>() / n as f64;
        for ((o, v), w) in seg.iter_mut().zip(part).zip(&win) {
            *o = (v - mean) * w;
        }
        for (a, &k) in acc.iter_mut().zip(bins) {
            let c = 2.0 * (2.0 * PI * k as f64 / n as f64).cos();
            let (mut s1, mut s2) = (0.0, 0.0);
            for &v in &seg {
                let s0 = v + c * s1 - s2;
                s2 = s1;
                s1 = s0;
            }
            *a += s1 * s1 + s2 * s2 - c * s1 * s2;
        }
    }
    acc.iter().map(|a| 2.0 * a / (fs * s2 * segments as f64)).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Severe turbulence at 10 m passing at 60 m/s, at the simulation's 1 ms step: over 10^7 steps
/// (10^4 s, 9 000 time constants of u) each component's variance is sigma² within 5% (the
/// estimate's relative standard deviation is sqrt(2 a/T) = 1.5% for u, sqrt(1.25 a/T) = 1.2% for
/// v and 0.3% for w), and its Welch spectrum is the analytic PSD within 10% (median ratio over the
/// decade around the break frequency).
#[test]
fn dryden_turbulence_has_the_analytic_variance_and_spectrum() {
    let dt = 1e-3;
    let p = DrydenParams::low_altitude(10.0, 23.2, 60.0).unwrap();
    let a = [0, 1, 2].map(|c| p.time_constant(c));
    let fb = a.map(|a| 1.0 / (2.0 * PI * a));
    // Each component kept at 400 times its break frequency (a shorter record for the spectrum;
    // the variance is over every step).
    let keep = fb.map(|f| ((1.0 / dt / (400.0 * f)).floor() as usize).max(1));
    let nfft = [0, 1, 2].map(|c| ((40.0 / (dt * keep[c] as f64) / fb[c]).ceil() as usize).next_power_of_two());
    let max_kept = nfft.map(|n| 150 * n / 2 + n);
    let mut kept: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut normals = NormalStream::for_process(2026, 7);
    let mut d = Dryden::stationary(p, dt, &mut normals).unwrap();
    let (mut sum, mut sumsq) = ([0.0f64; 3], [0.0f64; 3]);
    let steps = 10_000_000usize;
    for k in 0..steps {
        let y = d.step(&normals.array::<5>());
        for c in 0..3 {
            sum[c] += y[c];
            sumsq[c] += y[c] * y[c];
            if k % keep[c] == 0 && kept[c].len() < max_kept[c] {
                kept[c].push(y[c]);
            }
        }
    }
    let n = steps as f64;
    for c in 0..3 {
        let mean = sum[c] / n;
        let var = (sumsq[c] - n * mean * mean) / (n - 1.0);
        let ratio = var / (p.sigma[c] * p.sigma[c]);
        let fs = 1.0 / (dt * keep[c] as f64);
        let lo = (nfft[c] as f64 * fb[c] / 10f64.sqrt() / fs).ceil() as usize;
        let hi = (nfft[c] as f64 * fb[c] * 10f64.sqrt() / fs).floor() as usize;
        let bins: Vec<usize> = (lo..=hi).collect();
        let est = welch_at(&kept[c], nfft[c], fs, &bins);
        let ratios: Vec<f64> = bins
            .iter()
            .zip(&est)
            .map(|(&k, e)| {
                let f = k as f64 * fs / nfft[c] as f64;
                (e / (2.0 * PI)) / p.psd(c, 2.0 * PI * f)
            })
            .collect();
        let m = median(ratios);
        println!(
            "dryden {}: a = {:.3} s, variance / sigma² = {ratio:.4}, Welch / PSD median over {} bins = {m:.4}",
            ["u", "v", "w"][c],
            a[c],
            bins.len()
        );
        assert!((ratio - 1.0).abs() < 0.05, "component {c}: variance ratio {ratio}");
        assert!(bins.len() >= 20, "component {c}: {} bins", bins.len());
        assert!((m - 1.0).abs() < 0.10, "component {c}: PSD median ratio {m}");
    }
}

/// The sensors of a run, in the file's units: rate-gyro noise of 0.5 deg/s has that standard
/// deviation in rad/s (mean and variance within their 99.9% intervals over 10^5 samples), an
/// attitude delayed by 3 steps and held at 250 Hz is exactly the true angle of the sample instant
/// three steps earlier, and an altitude bias is added exactly.
#[test]
fn the_sensors_of_a_run_have_their_noise_hold_and_delay() {
    let mut env = Environment::default();
    env.sensing.rates.noise = 0.5;
    env.sensing.attitude.rate_hz = 250.0;
    env.sensing.attitude.delay_steps = 3;
    env.sensing.altitude.bias = 0.25;
    let mut s = Surroundings::new(&env, 7, 1e-3).unwrap();
    assert!(s.senses() && !s.moves());
    let truth = |k: usize| Measurement {
        z: 1.0 + 1e-3 * k as f64,
        euler: Vector3::new((k as f64 * 1e-3).sin(), 0.1, -0.2),
        z_dot: 0.5,
        velocity: Vector3::new(1.0, 2.0, 3.0),
        rates: Vector3::new(0.1, -0.2, 0.3),
        specific_force: Vector3::new(0.0, 0.0, -9.81),
    };
    let n = 100_000;
    let mut noise = Vec::with_capacity(n);
    for k in 0..n {
        let t = truth(k);
        let m = s.measure(&t);
        noise.push(m.rates.x - t.rates.x);
        let ks = 4 * (k / 4);
        let source = truth(ks.saturating_sub(3));
        assert_eq!(m.euler.x.to_bits(), source.euler.x.to_bits(), "step {k}");
        assert_eq!(m.z, t.z + 0.25);
        assert_eq!(m.velocity, t.velocity, "a group without a sensor passes through");
    }
    let sigma = 0.5f64.to_radians();
    let nf = n as f64;
    let mean = noise.iter().sum::<f64>() / nf;
    let var = noise.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nf - 1.0);
    // 99.9%: |mean| < 3.29 sigma/sqrt(n); s²/sigma² within 1 ± 3.29 sqrt(2/(n-1)).
    assert!(mean.abs() < 3.29 * sigma / nf.sqrt(), "mean {mean}");
    assert!(
        (var / (sigma * sigma) - 1.0).abs() < 3.29 * (2.0 / (nf - 1.0)).sqrt(),
        "variance ratio {}",
        var / (sigma * sigma)
    );
}
