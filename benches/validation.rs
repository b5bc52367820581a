//! Validation time of the largest inputs a campaign may hold, as `quadmc validate` reads them: a
//! sweep of 1 000 combinations (each controller designed), 32 000 checks, 20 000 command steps,
//! and a type error in the last check or step (located by field path). Every one must take
//! seconds, not minutes: validation grows as n log n of the file.
//!
//!     cargo bench --bench validation

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use quadmc::pipeline::input::Input;

const BASE: &str = include_str!("../campaigns/payload_robustness.toml");

/// The default campaign with its controllers replaced by the LQR and an MRAC whose gain takes
/// 999 values: 1 000 controllers (traces thinned so that 1 000 of them fit the trace limit).
fn sweep() -> String {
    let head = BASE.split("[[controller]]").next().unwrap();
    let gammas: Vec<String> = (1..1000).map(|i| format!("{}", i as f64 * 0.01)).collect();
    format!(
        "{head}[[controller]]\nname = \"lqr\"\ntype = \"lqr\"\n\n[[controller]]\nname = \"mrac\"\ntype = \"mrac\"\nsweep.gamma = [{}]\n\n[scenario]\nrecord_every = 20\n",
        gammas.join(", ")
    )
}

fn checks(n: usize, last_bad: bool) -> String {
    let mut text = BASE.to_string();
    for i in 0..n {
        let q = if last_bad && i + 1 == n {
            "\"high\"".to_string()
        } else {
            "0.95".to_string()
        };
        text.push_str(&format!(
            "\n[[check]]\nkind = \"quantile\"\ncontroller = \"mrac\"\nmetric = \"rmse_z_m\"\nquantile = {q}\nmax = {}\n",
            0.3 + i as f64 * 1e-6
        ));
    }
    text
}

fn steps(n: usize, last_bad: bool) -> String {
    let mut text = BASE.to_string();
    for i in 0..n {
        let t = if last_bad && i + 1 == n {
            "\"late\"".to_string()
        } else {
            format!("{}", i as f64 * 1e-3)
        };
        text.push_str(&format!(
            "\n[[scenario.commands]]\nt_s = {t}\nz_m = {}\n",
            (i % 7) as f64 * 0.1
        ));
    }
    text
}

fn validation(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("sweep_1000_combinations", sweep(), true),
        ("checks_32000", checks(32_000, false), true),
        ("checks_32000_type_error_in_last", checks(32_000, true), false),
        ("command_steps_20000", steps(20_000, false), true),
        ("command_steps_20000_type_error_in_last", steps(20_000, true), false),
    ];
    let mut group = c.benchmark_group("validate");
    group.sample_size(10);
    for (name, text, valid) in cases {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, &text).unwrap();
        let load = |p: &Path| Input::load(p, &[]);
        match load(&path) {
            Ok(_) => assert!(valid, "{name} should be refused"),
            Err(e) => {
                assert!(!valid, "{name} should validate: {e}");
                let message = e.to_string();
                let last = if name.starts_with("checks") {
                    "check[31999].quantile"
                } else {
                    "commands[19999].t_s"
                };
                assert!(message.contains(last), "{name}: {message}");
            }
        }
        group.bench_function(name, |b| b.iter(|| load(&path)));
    }
    group.finish();
}

criterion_group!(benches, validation);
criterion_main!(benches);
