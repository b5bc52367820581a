//! The design equations against SciPy reference values (tests/reference/design_reference.json,
//! produced by tests/reference/design_reference.py) and by their residuals.

use nalgebra::DMatrix;
use quadmc::control::design::{self, DesignModel, LqrWeights, Mat12, dyn_of, k_lqr_paper, observer_design};
use quadmc::control::mrac::{LvSource, MracBlock, MracSettings};
use quadmc::model::vehicle::VehicleParams;
use quadmc::numerics::linalg;
use serde_json::Value;

fn reference() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/design_reference.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn eigen_reference(v: &Value) -> Vec<(f64, f64)> {
    let re = v["real"].as_array().unwrap();
    let im = v["imag"].as_array().unwrap();
    re.iter()
        .zip(im)
        .map(|(a, b)| (a.as_f64().unwrap(), b.as_f64().unwrap()))
        .collect()
}

/// Every reference eigenvalue is matched by one of ours (as multisets, within `tol`).
fn assert_same_spectrum(ours: &[(f64, f64)], theirs: &[(f64, f64)], tol: f64) {
    assert_eq!(ours.len(), theirs.len());
    let mut used = vec![false; ours.len()];
    for t in theirs {
        let k = (0..ours.len())
            .filter(|&k| !used[k])
            .min_by(|&a, &b| {
                let da = (ours[a].0 - t.0).hypot(ours[a].1 - t.1);
                let db = (ours[b].0 - t.0).hypot(ours[b].1 - t.1);
                da.total_cmp(&db)
            })
            .unwrap();
        let d = (ours[k].0 - t.0).hypot(ours[k].1 - t.1);
        assert!(
            d < tol * t.0.hypot(t.1).max(1.0),
            "eigenvalue {t:?} not found (nearest {:?})",
            ours[k]
        );
        used[k] = true;
    }
}

fn design() -> DesignModel {
    DesignModel::new(&VehicleParams::paper_nominal())
}

#[test]
fn design_matrices_equal_the_reference() {
    let r = reference();
    let d = design();
    assert!((dyn_of(&d.a) - matrix(&r["A"])).amax() == 0.0);
    assert!((dyn_of(&d.b) - matrix(&r["B"])).amax() < 1e-15);
}

#[test]
fn lqr_gain_matches_scipy_and_the_errata_values() {
    let r = reference();
    let k = design().lqr_gain(&LqrWeights::default()).unwrap();
    let k_ref = matrix(&r["lqr"]["K"]);
    let err = (dyn_of(&k) - &k_ref).amax();
    assert!(err < 1e-9, "K differs from SciPy by {err:e}");
    // The values listed in ERRATA.md (4 decimals).
    for (ch, [ki, kp, kd]) in [
        (0, [18.7083, 16.6443, 7.1367]),
        (1, [18.7083, 7.3307, 1.1690]),
        (3, [18.7083, 7.5776, 1.2674]),
    ] {
        assert!(
            (k[(ch, ch)] - ki).abs() < 5e-5
                && (k[(ch, 4 + ch)] - kp).abs() < 5e-5
                && (k[(ch, 8 + ch)] - kd).abs() < 5e-5
        );
    }
    // ... and not the printed eq. 21.
    assert!((k - k_lqr_paper()).amax() > 1.0);
}

#[test]
fn care_residual_is_near_machine_precision_and_the_closed_loop_matches_scipy() {
    let r = reference();
    let d = design();
    let w = LqrWeights::default();
    let p = linalg::solve_care(&dyn_of(&d.a), &dyn_of(&d.b), &w.q(), &w.r()).unwrap();
    let res = linalg::care_residual(&dyn_of(&d.a), &dyn_of(&d.b), &w.q(), &w.r(), &p);
    assert!(res < 1e-10, "CARE residual {res:e}");
    assert!((&p - matrix(&r["lqr"]["P"])).amax() < 1e-8);
    let k = d.lqr_gain(&w).unwrap();
    let ev = linalg::eigenvalues(&dyn_of(&d.a_ref(&k))).unwrap();
    assert_same_spectrum(&ev, &eigen_reference(&r["lqr"]["A_cl_eigenvalues"]), 1e-7);
}

#[test]
fn observer_gain_l_v_of_eq24_matches_scipy_and_p_tilde_satisfies_eq31() {
    let r = reference();
    let d = design();
    let k = d.lqr_gain(&LqrWeights::default()).unwrap();
    let a_ref = d.a_ref(&k);
    let obs = observer_design(&a_ref, 0.1, 0.0, 0.0).unwrap();
    let lv_ref = matrix(&r["lv_computed"]["L_v"]);
    let err = (dyn_of(&obs.l_v) - &lv_ref).amax();
    assert!(err < 1e-8, "L_v differs from SciPy by {err:e}");
    // The diagonal ERRATA.md lists.
    let diag = [
        9.96, 3.00, 3.00, 3.44, 10.09, 9.56, 9.56, 9.56, 12.60, 91.61, 91.61, 75.91,
    ];
    for (i, v) in diag.iter().enumerate() {
        assert!(
            (obs.l_v[(i, i)] - v).abs() < 0.006,
            "L_v[{i},{i}] = {}",
            obs.l_v[(i, i)]
        );
    }
    // Riccati residual of eq. 24 and the Lyapunov identity of eq. 31.
    let r_inv = obs.r_v.try_inverse().unwrap();
    let ric = obs.p_v * a_ref.transpose() + a_ref * obs.p_v - obs.p_v * r_inv * obs.p_v + obs.q_v;
    assert!(ric.amax() < 1e-9, "eq. 24 residual {:e}", ric.amax());
    let a_v = a_ref - obs.l_v;
    let id = a_v.transpose() * obs.p_tilde + obs.p_tilde * a_v + r_inv + obs.p_tilde * obs.q_v * obs.p_tilde;
    assert!(id.amax() < 1e-8, "eq. 31 residual {:e}", id.amax());
    assert!((dyn_of(&obs.p_tilde) - matrix(&r["lv_computed"]["P_tilde"])).amax() < 1e-8);
    assert_same_spectrum(
        &linalg::eigenvalues(&dyn_of(&a_v)).unwrap(),
        &eigen_reference(&r["lv_computed"]["A_v_eigenvalues"]),
        1e-7,
    );
}

#[test]
fn lyapunov_solution_for_classical_mrac_matches_scipy() {
    let r = reference();
    let d = design();
    let a_ref = d.a_ref(&d.lqr_gain(&LqrWeights::default()).unwrap());
    let x = design::lyapunov(&a_ref, &Mat12::identity()).unwrap();
    let res = (a_ref.transpose() * x + x * a_ref + Mat12::identity()).amax();
    assert!(res < 1e-10, "Lyapunov residual {res:e}");
    assert!((dyn_of(&x) - matrix(&r["lyap_classical"]["X"])).amax() < 1e-8);
    // The MRAC with L_v = 0 uses exactly this P.
    let m = MracBlock::new(
        &VehicleParams::paper_nominal(),
        &MracSettings {
            l_v: LvSource::Zero,
            ..Default::default()
        },
    )
    .unwrap();
    assert!((m.p - x).amax() < 1e-12);
}

#[test]
fn the_printed_gains_give_the_reference_closed_loop_and_observer() {
    let r = reference();
    let d = design();
    let kp = k_lqr_paper();
    assert!((dyn_of(&kp) - matrix(&r["lqr_paper"]["K"])).amax() == 0.0);
    let a_ref = d.a_ref(&kp);
    assert_same_spectrum(
        &linalg::eigenvalues(&dyn_of(&a_ref)).unwrap(),
        &eigen_reference(&r["lqr_paper"]["A_cl_eigenvalues"]),
        1e-7,
    );
    let obs = observer_design(&a_ref, 0.1, 0.0, 0.0).unwrap();
    assert!((dyn_of(&obs.l_v) - matrix(&r["lqr_paper"]["lv"]["L_v"])).amax() < 1e-8);
}

/// Every design ends in bounded time for ordinary settings: a dense scan of the MRAC's nu, gamma,
/// q0 and r0 and of the LQR weights. nalgebra's uncapped Schur iteration cycled for minutes on nu = 0.013
/// and 0.005; the capped iteration with its Lyapunov fallback designs each of these in about a
/// millisecond. The bound (1 s a design) is far above that, so the test guards against a hang, not
/// against a slow machine.
#[test]
fn every_design_of_a_dense_scan_of_settings_ends_in_bounded_time() {
    use quadmc::control::ControllerSettings;
    use quadmc::control::lqr::LqrSettings;
    let nominal = VehicleParams::paper_nominal();
    let log_scan = |lo: f64, hi: f64, n: usize| (0..n).map(move |i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64));
    let mut settings: Vec<ControllerSettings> = Vec::new();
    for nu in log_scan(1e-4, 10.0, 400).chain([0.005, 0.013]) {
        settings.push(ControllerSettings::Mrac(MracSettings {
            nu,
            ..Default::default()
        }));
    }
    for gamma in log_scan(1e-3, 1e3, 40) {
        settings.push(ControllerSettings::Mrac(MracSettings {
            gamma,
            ..Default::default()
        }));
    }
    for (q0, r0) in log_scan(1e-3, 1e3, 40).zip(log_scan(1e3, 1e-3, 40)) {
        settings.push(ControllerSettings::Mrac(MracSettings {
            q0,
            r0,
            ..Default::default()
        }));
    }
    for scale in log_scan(1e-3, 1e3, 60) {
        let mut weights = LqrWeights::default();
        weights.q_integral.iter_mut().for_each(|q| *q *= scale);
        weights.r.iter_mut().for_each(|r| *r /= scale.sqrt());
        settings.push(ControllerSettings::Lqr(LqrSettings {
            weights,
            ..Default::default()
        }));
    }
    let mut slowest = (0.0, String::new());
    for s in &settings {
        let t = std::time::Instant::now();
        // A design may be refused (no stabilising solution); it must not hang.
        let _ = s.build(&nominal);
        let dt = t.elapsed().as_secs_f64();
        if dt > slowest.0 {
            slowest = (dt, format!("{s:?}"));
        }
    }
    assert!(slowest.0 < 1.0, "{:.3} s for {}", slowest.0, slowest.1);
}
